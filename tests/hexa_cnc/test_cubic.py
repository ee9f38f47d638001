"""hexa_cnc.cubic against an independent re-implementation of LinuxCNC's cubic.c state machine.

The oracle below is cubic.c's control flow transcribed as it runs in motion's controller
(control.c, EMCMOT_MOTION_COORD): ``while (cubicNeedNextPoint) { tpRunCycle; cubicAddPoint }``
then ``cubicInterpolate`` every servo period, one scalar joint at a time, with the
interpolation time accumulated as cubic.c does. The module under test is a closed form over
all periods at once.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexa_cnc.cubic import CubicInterpolator


class CubicC:
    """cubic.c, one joint (cubicInit + cubicSetSegmentTime + cubicSetInterpolationRate)."""

    def __init__(self, segment_time, rate):
        self.T = segment_time
        self.rate = rate
        self.inc = segment_time / rate
        self.filled = False
        self.need = True

    def add(self, point):
        if not self.filled:
            self.x0 = self.x1 = self.x2 = self.x3 = point
            self.filled = True
        else:
            self.x0, self.x1, self.x2, self.x3 = self.x1, self.x2, self.x3, point
        wp0 = (self.x0 + 4.0 * self.x1 + self.x2) / 6.0
        wp1 = (self.x1 + 4.0 * self.x2 + self.x3) / 6.0
        v0 = (self.x2 - self.x0) / (2.0 * self.T)
        v1 = (self.x3 - self.x1) / (2.0 * self.T)
        T = self.T
        self.d, self.c = wp0, v0
        self.b = 3 * (wp1 - wp0) / (T * T) - (2 * v0 + v1) / T
        self.a = (v1 - v0) / (3.0 * (T * T)) - (2.0 * self.b) / (3.0 * T)
        self.t = 0.0
        self.need = False

    def interpolate(self):
        if self.need:
            self.add(self.x3)
        t = self.t
        x = self.a * t**3 + self.b * t**2 + self.c * t + self.d
        v = 3.0 * self.a * t**2 + 2.0 * self.b * t + self.c
        acc = 6.0 * self.a * t + 2.0 * self.b
        self.t += self.inc
        if abs(self.T - self.t) < 0.5 * self.inc:
            self.need = True
        return x, v, acc


def run_controller(points, T, rate, n_ticks):
    """control.c's loop: the planner's points q_1.. are pulled when the cubic needs one; q_0 is the
    position the interpolator holds before the program starts (added once: it fills all four slots)."""
    c = CubicC(T, rate)
    c.add(points[0])
    c.need = True  # the program starts at a period boundary: the next servo tick pulls q_1
    k = 1
    out = []
    for _ in range(n_ticks):
        while c.need:
            c.add(points[min(k, len(points) - 1)])
            k += 1
        out.append(c.interpolate())
    return np.array(out)


def _oracle_with_rest(points, T, rate, n_ticks):
    # cubic.c has held q_0 for a while before the program: all four slots hold q_0
    return run_controller(points, T, rate, n_ticks)


@pytest.mark.parametrize('rate', [1, 2, 5])
def test_matches_cubic_c_at_servo_ticks(rate):
    rng = np.random.default_rng(rate)
    q = np.cumsum(rng.normal(size=(40, 3)), axis=0)
    T = 0.001
    n_ticks = (q.shape[0] + 3) * rate
    ci = CubicInterpolator(q, T)
    t = np.arange(n_ticks) * (T / rate)
    pos, vel, acc = ci.evaluate(t)
    for j in range(3):
        ref = _oracle_with_rest(q[:, j], T, rate, n_ticks)
        np.testing.assert_allclose(pos[:, j], ref[:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(vel[:, j], ref[:, 1], rtol=0, atol=1e-6)
        np.testing.assert_allclose(acc[:, j], ref[:, 2], rtol=0, atol=1e-2)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-100, 100, allow_nan=False), min_size=1, max_size=12), st.integers(1, 4))
def test_property_matches_cubic_c(values, rate):
    q = np.array(values)[:, None]
    T = 0.004
    n_ticks = (len(values) + 4) * rate
    ci = CubicInterpolator(q, T)
    pos = ci.evaluate(np.arange(n_ticks) * (T / rate))[0][:, 0]
    ref = run_controller(q[:, 0], T, rate, n_ticks)[:, 0]
    np.testing.assert_allclose(pos, ref, rtol=0, atol=1e-9)


def test_starts_at_rest_and_settles_on_the_last_point():
    q = np.array([[0.0], [1.0], [3.0], [6.0]])
    ci = CubicInterpolator(q, 0.01)
    assert ci.duration_s == pytest.approx(5 * 0.01)  # K = 3 points after q_0, two periods to settle
    pos, vel, _ = ci.evaluate(np.array([0.0, ci.duration_s, ci.duration_s + 1.0]))
    assert pos[0, 0] == 0.0 and vel[0, 0] == 0.0
    assert pos[1, 0] == pytest.approx(6.0, abs=1e-12) and pos[2, 0] == 6.0 and vel[2, 0] == 0.0
    # the knots are the B-spline way points (x_{j-2} + 4 x_{j-1} + x_j) / 6, by hand
    knots = ci.evaluate(np.array([0.02, 0.03]))[0][:, 0]
    np.testing.assert_allclose(knots, [(0 + 4 * 1 + 3) / 6, (1 + 4 * 3 + 6) / 6], atol=1e-12)
