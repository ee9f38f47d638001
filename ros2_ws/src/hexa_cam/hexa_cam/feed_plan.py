"""Feed planning: the highest feed along the path the legs can hold (``feed: auto``).

The path parameter is the task's own time at its programmed feed, s in [0, T] (so ds/dt = 1 is the
programmed timing, with its ramps, corners and F; the planned timing never runs faster than that:
the tool never exceeds the programmed F). The legs' lengths are q(s), with q'(s) and q''(s) the leg
speeds and accelerations of the programmed timing, exact (hexa_plant.kinematics.leg_rates).

0. If the programmed timing already holds every limit, it is the answer (s_dot = 1 is the cap).
1. TOPP-RA (Pham & Pham, "A new approach to time-optimal path parameterization based on
   reachability analysis", IEEE T-RO 34(3), 2018; the ``toppra`` package): the time-optimal
   ds/dt(s) under |q' s_dot| <= v_max, |q'' s_dot^2 + q' s_ddot| <= a_max, s_dot <= cap(s) <= 1.
2. TOPP-RA has no jerk: its s_ddot jumps. The profile r(s) = s_dot is eroded (a running minimum)
   and averaged twice over the same half-width in s, which keeps it under the TOPP profile at every
   grid point (each average only mixes values that are <= the centre's) and makes s_ddot continuous;
   the timing is a C2 quintic Hermite s(t) through nodes where s, s_dot = r(s), s_ddot = r'(s) r(s).
3. The result is checked (hexa_cam.check, speed, acceleration and jerk every dt_s, refined between
   samples); wherever it is over a limit, the cap on s_dot there is lowered by (limit/peak)^(1/p)
   (p = 1, 2, 2: speed and acceleration scale as s_dot, s_dot^2; the jerk as s_dot^3 where the path is
   smooth but as s_dot^2 across a curvature jump, a step of the acceleration seen over +-dt) and 1-2
   are run again.

The retimed task (RetimedTask) is a Task: the CAM's set-point table, the theoretical path, hexa sim
and the evaluation take it unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexa_cam.exceptions import FeedPlanError, TaskError
from hexa_cam.task import Task
from hexa_common.limits import Limit
from hexa_plant import kinematics

#: TOPP-RA grid step in the task's own time (s), and at most this many grid points.
GRID_STEP_S = 4e-3
MAX_GRID = 40_000
#: Limits handed to TOPP-RA, as a fraction of the machine's: room for the smoothing.
TOPP_MARGIN = 0.97
#: Half-width of the smoothing in the task's own time (s).
SMOOTH_HALF_S = 0.01
NODES_PER_CELL = 2
MAX_ROUNDS = 12
CAP_SAFETY = 0.95


#: The cam node's ``feed_plan`` parameter (hexa_ros.params.ParamSpec.of): the task's programmed timing,
#: or the plan (its cap: the node's feed_m_min, else the task's F). A task's ``feed: auto`` plans
#: whatever the parameter says.
FEED_PLAN_LIMIT = Limit(
    str, choices=('programmed', 'auto'), help="the task's timing, or the highest feed the legs hold"
)


def wants_plan(task: Task, auto: bool) -> bool:
    """Whether ``task`` is to be planned: feed auto asked for (--feed auto, a node's feed_plan) or
    in the task (``feed: auto``); never a task already planned."""
    return (auto or task.feed_auto) and not isinstance(task, RetimedTask)


def planned(task: Task, machine, auto: bool = False, **kwargs) -> 'FeedPlan | None':
    """The feed plan of ``task`` on ``machine`` where wants_plan(task, auto), else None."""
    return plan_feed(task, machine, **kwargs) if wants_plan(task, auto) else None


def auto_feed(value):
    """(True, programmed F in m/min or None) for 'auto' and 'auto:F' (plan under F instead of the
    task's own); (False, value) for anything else."""
    if isinstance(value, str) and value.strip().lower().startswith('auto'):
        rest = value.strip()[4:]
        if not rest:
            return True, None
        if rest[0] != ':':
            raise TaskError(f'feed {value!r}: expected auto or auto:F (F in m/min)')
        try:
            return True, float(rest[1:])
        except ValueError:
            raise TaskError(f'feed {value!r}: expected auto or auto:F (F in m/min)') from None
    return False, value


# ============================================================================ the retimed task


def _quintic(t0, t1, y0, y1, t):
    """Quintic Hermite on [t0, t1] through y = (s, s', s'') at both ends, evaluated at t: (s, s', s'', s''')."""
    h = t1 - t0
    x = (t - t0) / h
    p0, v0, a0 = y0[..., 0], y0[..., 1] * h, y0[..., 2] * h * h
    p1, v1, a1 = y1[..., 0], y1[..., 1] * h, y1[..., 2] * h * h
    # coefficients of p(x) = c0 + c1 x + ... + c5 x^5
    c0, c1, c2 = p0, v0, a0 / 2.0
    c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    s = c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * c5))))
    d1 = c1 + x * (2 * c2 + x * (3 * c3 + x * (4 * c4 + x * 5 * c5)))
    d2 = 2 * c2 + x * (6 * c3 + x * (12 * c4 + x * 20 * c5))
    d3 = 6 * c3 + x * (24 * c4 + x * 60 * c5)
    return s, d1 / h, d2 / (h * h), d3 / (h**3)


class TimeMap:
    """s(t): the task's own time as a function of the planned time, C2 (quintic Hermite on nodes)."""

    def __init__(self, t_nodes, s_nodes, sd_nodes, sdd_nodes):
        self.t = np.asarray(t_nodes, float)
        self.y = np.stack([s_nodes, sd_nodes, sdd_nodes], axis=1)
        self.duration_s = float(self.t[-1])

    def __call__(self, t):
        """(s, s_dot, s_ddot) at planned times t (held at the ends outside [0, T])."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration_s)
        j = np.clip(np.searchsorted(self.t, t, side='right') - 1, 0, self.t.size - 2)
        s, sd, sdd, _ = _quintic(self.t[j], self.t[j + 1], self.y[j], self.y[j + 1], t)
        return np.clip(s, self.y[0, 0], self.y[-1, 0]), sd, sdd

    def inverse(self, s):
        """Planned time at which the task's own time is s (Newton from linear interpolation)."""
        s = np.asarray(s, float)
        t = np.interp(s, self.y[:, 0], self.t)
        for _ in range(4):
            val, sd, _ = self(t)
            ok = sd > 1e-12
            t = np.where(ok, t - (val - s) / np.where(ok, sd, 1.0), t)
        return np.clip(t, 0.0, self.duration_s)


class RetimedTask(Task):
    """``base`` run on the planned timing: the same path, segments and sources; evaluate(t) is
    base.evaluate(s(t)) with the chain rule on the rates."""

    def __init__(self, base: Task, time_map: TimeMap):
        self.__dict__.update({k: v for k, v in base.__dict__.items() if k != 'junction_positions_mm'})
        self.base = base
        self.time_map = time_map
        self.duration_s = time_map.duration_s
        self.start_times_s = time_map.inverse(base.start_times_s)
        self.start_times_s[0] = 0.0

    def __repr__(self):
        return f'RetimedTask({self.name!r}, {self.duration_s:.6f} s, programmed {self.base.duration_s:.6f} s)'

    def locate(self, t_s):
        t = np.asarray(t_s, dtype=float).reshape(-1)
        if not np.all(np.isfinite(t)):
            raise ValueError('evaluate: times must be finite')
        s, sd, sdd = self.time_map(t)
        i, u, ud, udd = self.base.locate(s)
        outside = (t < 0.0) | (t > self.duration_s)
        return i, u, np.where(outside, 0.0, ud * sd), np.where(outside, 0.0, udd * sd * sd + ud * sdd)

    def time_at(self, segment, u) -> np.ndarray:
        return self.time_map.inverse(self.base.time_at(segment, u))

    def to_document(self) -> dict:
        doc = self.base.to_document()
        doc['feed'] = 'auto'  # rebuilt and planned on the same machine, the same timing
        return doc


# ============================================================================ planning


class _LegPath:
    """The legs' lengths as a toppra geometric path of s (the task's own time), plus s itself as a
    seventh coordinate whose speed limit is the cap on s_dot."""

    def __init__(self, task: Task, machine):
        self.task, self.machine = task, machine
        self._cache = {}

    def _at(self, s):
        key = (s.size, float(s[0]), float(s[-1]))
        if key not in self._cache:
            smp = self.task.evaluate(s)
            L = kinematics.ikp(self.machine, smp.position_mm, smp.R)
            v, a = kinematics.leg_rates(
                self.machine,
                smp.position_mm,
                smp.R,
                smp.velocity_mm_s,
                smp.omega_rad_s,
                smp.accel_mm_s2,
                smp.alpha_rad_s2,
            )
            one = np.ones((s.size, 1))
            self._cache = {key: (np.hstack([L, s[:, None]]), np.hstack([v, one]), np.hstack([a, 0 * one]))}
        return self._cache[key]

    def __call__(self, s, order=0):
        s = np.atleast_1d(np.asarray(s, float))
        return self._at(s)[order]

    def eval(self, s):
        return self(s, 0)

    def evald(self, s):
        return self(s, 1)

    def evaldd(self, s):
        return self(s, 2)

    @property
    def dof(self):
        return 7

    @property
    def path_interval(self):
        return np.array([0.0, self.task.duration_s])

    @property
    def waypoints(self):
        return None


def _topp(path, grid, v_max, a_max, cap):
    """TOPP-RA's s_dot at the grid points under leg speed/acceleration limits and s_dot <= cap."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    toppra.setup_logging('WARNING')

    class CapVelocity(toppra.constraint.JointVelocityConstraintVarying):
        """Leg speeds within v_max and s_dot within cap(s) (piecewise linear in s)."""

        def __init__(self):
            super().__init__(lambda s: np.zeros((7, 2)))

        def compute_constraint_params(self, path_, gridpoints):
            lim = np.empty((gridpoints.size, 7, 2))
            lim[:, :6, 0], lim[:, :6, 1] = -v_max, v_max
            c = np.interp(gridpoints, grid, cap)
            lim[:, 6, 0], lim[:, 6, 1] = -c, c
            qs = path_(gridpoints, 1)
            xlimit = np.zeros((gridpoints.size, 2))
            with np.errstate(divide='ignore'):
                ratio = np.where(np.abs(qs) > 1e-12, lim[:, :, 1] / np.abs(qs), np.inf)
            xlimit[:, 1] = np.min(ratio, axis=1) ** 2
            return None, None, None, None, None, None, xlimit

    big = 1e12
    alim = np.array([[-a_max, a_max]] * 6 + [[-big, big]])
    constraints = [CapVelocity(), toppra.constraint.JointAccelerationConstraint(alim)]
    algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper='seidel')
    for start in (float(cap[0]), 0.0):
        sdd, sd, _ = algo.compute_parameterization(start, min(float(cap[-1]), start) if start else 0.0)
        if sd is not None and np.all(np.isfinite(sd)):
            return np.minimum(sd, cap)
    raise FeedPlanError(
        f'{path.task.source}: feed plan: no timing keeps the legs within '
        f'{v_max:g} mm/s and {a_max:g} mm/s^2 (TOPP-RA found the path uncontrollable)'
    )


def _smooth(r: np.ndarray, half: int) -> np.ndarray:
    """Erode (running minimum over +-half) then average twice over +-half/2: never above r."""
    from scipy.ndimage import minimum_filter1d, uniform_filter1d

    if half < 1:
        return r.copy()
    e = minimum_filter1d(r, size=2 * half + 1, mode='nearest')
    w = max(1, half // 2)
    return uniform_filter1d(uniform_filter1d(e, size=2 * w + 1, mode='nearest'), size=2 * w + 1, mode='nearest')


def _time_map(grid, r) -> TimeMap:
    """TimeMap through nodes on a grid NODES_PER_CELL times finer, s_dot = r(s) by PCHIP (no overshoot)."""
    from scipy.interpolate import PchipInterpolator

    rr = PchipInterpolator(grid, r)
    drr = rr.derivative()
    s = np.linspace(grid[0], grid[-1], (grid.size - 1) * NODES_PER_CELL + 1)
    mid = 0.5 * (s[1:] + s[:-1])
    inv = 1.0 / np.maximum(rr(s), 1e-12)
    dt = (s[1:] - s[:-1]) / 6.0 * (inv[:-1] + 4.0 / np.maximum(rr(mid), 1e-12) + inv[1:])  # Simpson
    t = np.concatenate([[0.0], np.cumsum(dt)])
    sd = rr(s)
    return TimeMap(t, s, sd, drr(s) * sd)


@dataclass
class FeedPlan:
    """A planned timing and what it achieves."""

    task: RetimedTask
    programmed_feed_mm_s: float  # the task's F (its top-level feed, else its first cutting segment's)
    programmed_duration_s: float
    duration_s: float
    rounds: int  # TOPP-RA runs (0: the programmed timing holds every limit and is kept)
    feasible: bool  # the retimed task is within the speed, acceleration and jerk limits
    plan_s: float  # wall time of the planning
    position_mm: np.ndarray  # path position (arc length) ...
    feed_mm_s: np.ndarray  # ... and the planned tool speed there

    def summary(self) -> dict:
        cut = _cutting_feed(self.task)
        return {
            'programmed_feed_m_min': self.programmed_feed_mm_s * 0.06,
            'programmed_mean_feed_m_min': _cutting_feed(self.task.base)['mean_mm_s'] * 0.06,
            'achieved_mean_feed_m_min': cut['mean_mm_s'] * 0.06,
            'achieved_min_cruise_feed_m_min': cut['min_mm_s'] * 0.06,
            'programmed_cycle_s': self.programmed_duration_s,
            'cycle_s': self.duration_s,
            'plan_rounds': self.rounds,
            'plan_feasible': self.feasible,
            'plan_s': self.plan_s,
        }


def _cutting_feed(task) -> dict:
    """Mean tool speed over the cutting segments (their length over their time) and the least speed
    over the middle 90 % of each cutting segment (ramps into stop corners excluded)."""
    starts = np.concatenate([task.start_times_s, [task.duration_s]])
    length = time = 0.0
    low = math.inf
    for k, cutting in enumerate(task.cutting):
        if not cutting:
            continue
        a, b = starts[k], starts[k + 1]
        length += task.segments[k].length_mm
        time += b - a
        t = np.linspace(a + 0.05 * (b - a), b - 0.05 * (b - a), 64)
        low = min(low, float(np.min(np.linalg.norm(task.evaluate(t).velocity_mm_s, axis=1))))
    return {'mean_mm_s': length / time if time > 0 else 0.0, 'min_mm_s': low if math.isfinite(low) else 0.0}


def plan_feed(task: Task, machine, *, dt_s: float = 1e-3, max_rounds: int = MAX_ROUNDS) -> FeedPlan:
    """The highest feed along ``task`` that keeps every leg of ``machine`` within its speed, acceleration
    and jerk limits, never above the programmed timing (module docstring). A machine without a
    limit is not held to it; a machine without any dynamic limit gets the programmed timing back."""
    import time as _time

    from hexa_cam.check import check

    wall0 = _time.perf_counter()
    T = task.duration_s
    inf = math.inf
    v_max = machine.leg_speed_max_mm_s or inf
    a_max = machine.leg_accel_max_mm_s2 or inf
    j_max = machine.leg_jerk_max_mm_s3
    n = int(min(MAX_GRID, max(64, math.ceil(T / GRID_STEP_S)))) + 1
    grid = np.linspace(0.0, T, n)
    cap = np.ones(n)
    path = _LegPath(task, machine)
    # s_ddot rises to ~a_max/|q'| over the smoothing: a half-width of a_max/j_max keeps q' s_dddot near j_max
    ds = grid[1] - grid[0]
    half_s = max(SMOOTH_HALF_S, a_max / j_max if j_max and a_max < inf else 0.0)
    half = max(1, int(round(half_s / ds)))
    margin = TOPP_MARGIN
    dyn = {'leg_speed': 1.0, 'leg_accel': 2.0, 'leg_jerk': 2.0}
    feasible = False
    retimed = None
    # Where the programmed timing holds every limit, s_dot = 1 everywhere is the time-optimal answer
    # (the cap s_dot <= 1 binds everywhere): no TOPP needed. Round 0.
    from hexa_cam.check import over_at_samples

    if (
        not over_at_samples(task, machine, dt_s, tuple(dyn))
        and not check(task, machine, dt_s, measures=tuple(dyn)).violations
    ):
        ones = np.ones(n)
        retimed = RetimedTask(task, TimeMap(grid, grid, ones, np.zeros(n)))
        return _finish(task, retimed, 0, True, wall0)
    for rounds in range(1, max_rounds + 1):
        if math.isinf(v_max) and math.isinf(a_max):
            r = cap.copy()
        else:
            r = _topp(path, grid, v_max * margin if v_max < inf else 1e12, a_max * margin if a_max < inf else 1e12, cap)
        r = _smooth(np.maximum(r, 1e-9), half)
        r = np.maximum(r, 1e-6)
        retimed = RetimedTask(task, _time_map(grid, r))
        report = check(retimed, machine, dt_s, measures=tuple(dyn))
        bad = [v for v in report.violations if v.measure in dyn]
        if not bad:
            feasible = True
            break
        # lower the cap where each violation is, over the smoothing's reach around it; a jerk left
        # over also widens the smoothing (s_dddot falls as the width grows)
        r_grid = r
        if any(v.measure == 'leg_jerk' for v in bad):
            half = min(int(half * 1.3) + 1, max(1, n // 4))
        for v in bad:
            s_a, s_b = retimed.time_map(np.array([v.t_start_s, v.t_end_s]))[0]
            factor = CAP_SAFETY * (v.limit / v.peak) ** (1.0 / dyn[v.measure])
            reach = ds * 2 * half
            inside = (grid >= s_a - reach) & (grid <= s_b + reach)
            cap[inside] = np.minimum(cap[inside], r_grid[inside] * factor)
        cap = np.maximum(cap, 1e-6)
    return _finish(task, retimed, rounds, feasible, wall0)


def _finish(task, retimed, rounds, feasible, wall0) -> FeedPlan:
    import time as _time

    s_grid = np.linspace(0.0, retimed.duration_s, 2001)
    smp = retimed.evaluate(s_grid)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(smp.position_mm, axis=0), axis=1))])
    plan = FeedPlan(
        retimed,
        task.feed_mm_s,
        task.duration_s,
        retimed.duration_s,
        rounds,
        feasible,
        _time.perf_counter() - wall0,
        arc,
        np.linalg.norm(smp.velocity_mm_s, axis=1),
    )
    retimed.plan_summary = plan.summary()
    return plan
