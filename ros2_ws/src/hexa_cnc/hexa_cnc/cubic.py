"""LinuxCNC's cubic joint interpolator (src/emc/kinematics/cubic.c), vectorized over joints.

In coordinated mode motion's controller (src/emc/motion/control.c, EMCMOT_MOTION_COORD) runs the
trajectory planner once per trajectory period, converts the pose to joints (kinematicsInverse) and
adds each joint position to that joint's cubic (``cubicAddPoint``); every servo period it takes
``cubicInterpolate``. The interpolation rate is trajectory period / servo period.

cubic.c keeps the last four points x0..x3 and interpolates, over one trajectory period T, the cubic
(``cubicCoeff``) between the way points and velocities

    wp0 = (x0 + 4 x1 + x2) / 6,   v0 = (x2 - x0) / (2 T)      (``wayPoint``, ``velPoint``)
    wp1 = (x1 + 4 x2 + x3) / 6,   v1 = (x3 - x1) / (2 T)

i.e. the uniform cubic B-spline of the points, one period behind the newest one. The first point
fills all four slots (``cubicAddPoint`` on an empty interpolator); when the planner has stopped the
last point keeps being added. This module evaluates that piecewise cubic at any time t >= 0 (the
servo ticks): with points q_0 (the rest position before the program), q_1, q_2, ... added at the
starts of periods 0, 1, 2, ..., period j holds x0..x3 = q_{j-2}, q_{j-1}, q_j, q_{j+1} (indices
clamped to [0, K]), so f(0) = q_0 and f(t) = q_K for t >= (K + 2) T.
"""

from __future__ import annotations

import numpy as np


def coefficients(x0, x1, x2, x3, T):
    """cubic.c ``cubicAddPoint`` / ``cubicCoeff``: (a, b, c, d) of a t^3 + b t^2 + c t + d on one period."""
    wp0 = (x0 + 4.0 * x1 + x2) / 6.0
    wp1 = (x1 + 4.0 * x2 + x3) / 6.0
    v0 = (x2 - x0) / (2.0 * T)
    v1 = (x3 - x1) / (2.0 * T)
    d = wp0
    c = v0
    b = 3.0 * (wp1 - wp0) / (T * T) - (2.0 * v0 + v1) / T
    a = (v1 - v0) / (3.0 * (T * T)) - (2.0 * b) / (3.0 * T)
    return a, b, c, d


class CubicInterpolator:
    """The cubic of cubic.c over a table of joint positions added every period T.

    points: (K+1, n) joint positions q_0 .. q_K (q_0 the position at rest before the first period).
    """

    def __init__(self, points, period_s: float):
        q = np.asarray(points, dtype=float)
        if q.ndim != 2 or q.shape[0] < 1:
            raise ValueError(f'points: expected (K+1, n_joints), got shape {q.shape}')
        self.period_s = float(period_s)
        self.points = q
        K = q.shape[0] - 1
        self.n_periods = K + 2  # after (K+2) T the output is q_K
        j = np.arange(self.n_periods + 1)
        idx = lambda o: np.clip(j + o, 0, K)  # noqa: E731
        self._a, self._b, self._c, self._d = coefficients(q[idx(-2)], q[idx(-1)], q[idx(0)], q[idx(1)], self.period_s)

    @property
    def duration_s(self) -> float:
        return self.n_periods * self.period_s

    def evaluate(self, t_s):
        """(position (m, n), velocity (m, n), acceleration (m, n)) at times t_s (m,) (cubicInterpolate)."""
        t = np.asarray(t_s, dtype=float).reshape(-1)
        T = self.period_s
        j = np.floor(t / T).astype(np.int64)
        j = np.clip(j, 0, self.n_periods)
        tau = t - j * T
        tau = np.where(j >= self.n_periods, 0.0, tau)[:, None]
        a, b, c, d = self._a[j], self._b[j], self._c[j], self._d[j]
        pos = a * (tau * tau * tau) + b * (tau * tau) + c * tau + d
        vel = 3.0 * a * (tau * tau) + 2.0 * b * tau + c
        acc = 6.0 * a * tau + 2.0 * b
        return pos, vel, acc
