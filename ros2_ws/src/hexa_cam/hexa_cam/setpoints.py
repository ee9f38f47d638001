"""CAM sampling of a task and the actuator set-point table (paper §2.7, §3.6-3.7).

Three products of the CAM stage, all computed with the NOMINAL machine (what the CNC believes):

- the *theoretical path* (paper §3.6-3.7): the nominal motion digitized at the CAM period T_c and
  refined until every chord between consecutive points stays within the chord error E_c of the
  nominal curve; the points the CAM considers joined by straight lines;
- the *set-point table* (§2.7): leg lengths by the IKP at t_k = k T_p with their first and second
  time derivatives, either analytic (from the task's V, omega, A, alpha) or by finite differences of
  the lengths alone (what a CNC that is given only positions would compute), or what other senders
  of a JointTrajectory put in it: positions only, or analytic velocities with accelerations of 0;
- a *workspace check* of the task against the machine's leg stroke and joint angle limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexa_cam import paths
from hexa_cam.exceptions import TaskError
from hexa_cam.motion import Task, groups
from hexa_plant import kinematics

# Chord error of a non-circular interval: the curve is sampled at this many interior points, then the
# largest distance to the chord is refined by golden-section search around the best sample.
CHORD_SAMPLES = 16
CHORD_GOLDEN_ITERATIONS = 40
#: Intervals whose chord error is sampled at a time: every interval is measured on its own, and
#: all of a long helical program's at once held ~400 MB of samples (LinuxCNC's tort.ngc, 538 s).
CHORD_CHUNK = 2048
# Refinement stops after this many passes (each pass at least halves every offending interval).
CHORD_MAX_PASSES = 60
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
# Default sampling step of check_task (s): 1 ms, the servo period the project uses by default.
CHECK_DT_S = 1e-3
CHECK_CHUNK = 20_000
MAX_TABLE_POINTS = 50_000_000


@dataclass
class TheoreticalPath:
    """The theoretical Cartesian path (paper §3.7): nominal poses at t = c T_c (c = 0, 1, ...; computed
    as c * T_c, not accumulated) plus the end time, with extra points inserted wherever the chord between
    two consecutive points deviates from the nominal curve by more than E_c (chord_mm)."""

    t_s: np.ndarray  # (m,) increasing
    position_mm: np.ndarray  # (m, 3)
    R: np.ndarray  # (m, 3, 3)
    T_c_s: float
    chord_mm: float

    @property
    def n_points(self) -> int:
        return int(self.t_s.shape[0])


#: What the table's rates are (``setpoint_table(derivatives=...)``); hexa_common.limits.DERIVATIVES.
DERIVATIVES = ('analytic', 'finite', 'positions_only', 'zero_accelerations')


@dataclass
class SetpointTable:
    """Actuator set-points L_i(k T_p), k = 0..K-1, with K - 1 = ceil(duration / T_p): the last rows hold
    the end pose at rest. Lengths from the IKP of the nominal machine; rates as ``derivatives`` says.

    ``velocity_mm_s`` and ``accel_mm_s2`` are always (K, 6) arrays: a rate the table does not send is 0
    there (what a receiver that needs one fills an absent field with, as joint_trajectory_controller
    does). What the JointTrajectory to the CNC carries is ``sent()``: None for an absent field."""

    t_s: np.ndarray  # (K,)
    length_mm: np.ndarray  # (K, 6)
    velocity_mm_s: np.ndarray  # (K, 6)
    accel_mm_s2: np.ndarray  # (K, 6)
    T_p_s: float
    derivatives: str = 'analytic'

    @property
    def sends_velocities(self) -> bool:
        """Whether the table's message carries velocities (all but positions_only)."""
        return self.derivatives != 'positions_only'

    @property
    def sends_accelerations(self) -> bool:
        """Whether the table's message carries accelerations (zero_accelerations sends zeros)."""
        return self.derivatives != 'positions_only'

    def sent(self) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(length_mm, velocity_mm_s or None, accel_mm_s2 or None): the fields of the JointTrajectory
        the CAM sends (hexa_cam.cam_node); a receiver picks its spline from what is there."""
        return (
            self.length_mm,
            self.velocity_mm_s if self.sends_velocities else None,
            self.accel_mm_s2 if self.sends_accelerations else None,
        )


# ============================================================================ theoretical path


def _positive(value, name) -> float:
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f'{name}: expected a finite number > 0, got {value!r}')
    return x


def _first_digitization(duration_s: float, T_c_s: float) -> np.ndarray:
    count = int(math.floor(duration_s / T_c_s))
    t = np.arange(count + 1, dtype=float) * T_c_s
    t = t[t <= duration_s]
    if t[-1] < duration_s:
        t = np.append(t, duration_s)
    return t


def _chord_distance(x, a, b):
    """Distance (...,) of points x (..., 3) to the chords [a, b] (..., 3)."""
    ab = b - a
    L2 = np.einsum('...i,...i->...', ab, ab)
    lam = np.einsum('...i,...i->...', x - a, ab) / np.where(L2 > 0.0, L2, 1.0)
    lam = np.clip(lam, 0.0, 1.0)
    d = x - a - lam[..., None] * ab
    return np.sqrt(np.einsum('...i,...i->...', d, d))


def _planar_circle(seg) -> bool:
    return isinstance(seg, paths.Arc) and seg.rise_mm == 0.0


def _vertex_chord_error(task: Task, ta, tb, pa, pb):
    """Largest distance of the segment junctions strictly inside (ta, tb) to the chords [pa, pb]."""
    m = ta.shape[0]
    err = np.zeros(m)
    starts = task.start_times_s[1:]
    first = np.searchsorted(starts, ta, side='right')
    count = np.maximum(np.searchsorted(starts, tb, side='left') - first, 0)
    owner = np.repeat(np.arange(m), count)
    if owner.size:
        offset = np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count)
        xj = task.junction_positions_mm[first[owner] + offset]
        np.maximum.at(err, owner, _chord_distance(xj, pa[owner], pb[owner]))
    return err


def _sampled_chord_error(task: Task, ta, tb, pa, pb):
    """Largest distance of the curve on (ta, tb) to the chord [pa, pb], per interval: dense samples, the
    segment junctions inside the interval (corners are where the maximum sits), then golden-section
    refinement around the best sample."""
    m = ta.shape[0]
    if m > CHORD_CHUNK:
        return np.concatenate(
            [
                _sampled_chord_error(
                    task,
                    ta[i : i + CHORD_CHUNK],
                    tb[i : i + CHORD_CHUNK],
                    pa[i : i + CHORD_CHUNK],
                    pb[i : i + CHORD_CHUNK],
                )
                for i in range(0, m, CHORD_CHUNK)
            ]
        )
    frac = np.arange(1, CHORD_SAMPLES + 1) / (CHORD_SAMPLES + 1)
    ts = ta[:, None] + (tb - ta)[:, None] * frac[None, :]
    xs = task.evaluate(ts.ravel()).position_mm.reshape(m, CHORD_SAMPLES, 3)
    d = _chord_distance(xs, pa[:, None, :], pb[:, None, :])
    best = np.argmax(d, axis=1)
    err = d[np.arange(m), best]
    step = (tb - ta) / (CHORD_SAMPLES + 1)
    lo = np.maximum(ts[np.arange(m), best] - step, ta)
    hi = np.minimum(ts[np.arange(m), best] + step, tb)

    def f(t):
        return _chord_distance(task.evaluate(t).position_mm, pa, pb)

    # golden-section maximisation on [lo, hi], x1 < x2
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(CHORD_GOLDEN_ITERATIONS):
        left = f1 > f2  # the maximum is in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        nx1 = np.where(left, hi - _GOLDEN * (hi - lo), x2)
        nx2 = np.where(left, x1, lo + _GOLDEN * (hi - lo))
        fe = f(np.where(left, nx1, nx2))
        f1, f2 = np.where(left, fe, f2), np.where(left, f1, fe)
        x1, x2 = nx1, nx2
    err = np.maximum(err, np.maximum(f1, f2))
    return np.maximum(err, _vertex_chord_error(task, ta, tb, pa, pb))


def _chord_errors(task: Task, sample):
    """Chord error of each interval [t_k, t_k+1] of a TaskSample and, for circular-arc intervals, how many
    equal pieces bring it within E_c (0 where unknown: bisect)."""
    ta, tb = sample.t_s[:-1], sample.t_s[1:]
    pa, pb = sample.position_mm[:-1], sample.position_mm[1:]
    seg_a, ua = sample.segment[:-1], sample.u[:-1]
    seg_b, ub = sample.segment[1:], sample.u[1:]
    err = np.zeros(ta.shape[0])
    exact = np.zeros(ta.shape[0], dtype=bool)
    same = seg_a == seg_b
    in_one = np.flatnonzero(same)
    for k, part in groups(seg_a[in_one]):
        seg = task.segments[k]
        m = in_one[part]
        if isinstance(seg, paths.Line):
            exact[m] = True  # a chord of a line is the line
        elif _planar_circle(seg):
            # closed form (paper §3.7): E = R (1 - cos(theta / 2)) for the angle theta the chord spans
            theta = np.abs(seg.sweep_rad) * (ub[m] - ua[m]) / seg.duration_s
            err[m] = seg.radius_mm * (1.0 - np.cos(theta / 2.0))
            exact[m] = True
    # an interval over a chain of lines only: the farthest curve point from the chord is a vertex
    curved = np.cumsum([0] + [not isinstance(seg, paths.Line) for seg in task.segments])
    polyline = ~exact & (curved[seg_b + 1] - curved[seg_a] == 0)
    if np.any(polyline):
        err[polyline] = _vertex_chord_error(task, ta[polyline], tb[polyline], pa[polyline], pb[polyline])
        exact |= polyline
    rest = ~exact
    if np.any(rest):
        err[rest] = _sampled_chord_error(task, ta[rest], tb[rest], pa[rest], pb[rest])
    return err, seg_a, ua, ub, same


def arc_chord_angle(radius_mm: float, chord_mm: float) -> float:
    """Largest angle (rad) a chord of an arc of radius R may span with chord error E_c:
    theta = 2 arccos(1 - E_c / R) (paper §3.7); pi when E_c >= R (no limit below a half turn)."""
    ratio = chord_mm / radius_mm
    return 2.0 * math.acos(1.0 - ratio) if ratio < 1.0 else math.pi


def theoretical_path(task: Task, T_c_s: float | None = None, chord_mm: float | None = None) -> TheoreticalPath:
    """Digitize ``task`` at T_c and refine it to the chord error E_c (paper §3.7).

    First digitization: t = c T_c for c = 0, 1, ..., floor(duration / T_c), plus the end time. Then every
    interval whose chord deviates from the nominal curve by more than E_c is cut: an interval on one
    circular arc into n = ceil(theta / theta_max) equal time pieces (theta_max = 2 arccos(1 - E_c/R), so at
    constant feed exactly the §3.7 count), any other into halves (bisection in time); the chord error of
    non-circular intervals is measured by dense sampling plus golden-section maximisation. Passes repeat
    until no interval exceeds E_c. Defaults: the task's T_c_s and chord_mm.
    """
    T_c = _positive(task.T_c_s if T_c_s is None else T_c_s, 'T_c_s')
    E_c = _positive(task.chord_mm if chord_mm is None else chord_mm, 'chord_mm')
    t = _first_digitization(task.duration_s, T_c)
    for _ in range(CHORD_MAX_PASSES):
        sample = task.evaluate(t)  # also the result, when no interval needs cutting
        err, seg_a, ua, ub, same = _chord_errors(task, sample)
        bad = np.flatnonzero(err > E_c)
        if bad.size == 0:
            break
        pieces = np.full(bad.size, 2)
        for n, k in enumerate(bad):
            seg = task.segments[seg_a[k]]
            if same[k] and _planar_circle(seg):
                theta = abs(seg.sweep_rad) * (ub[k] - ua[k]) / seg.duration_s
                pieces[n] = max(2, int(math.ceil(theta / arc_chord_angle(seg.radius_mm, E_c))))
        inserted = [t[k] + (t[k + 1] - t[k]) * np.arange(1, p) / p for k, p in zip(bad, pieces)]
        t = np.sort(np.concatenate([t] + inserted))
    else:
        raise TaskError(
            f'{task.source}: theoretical path: chord error {E_c * 1000:g} um not reached after '
            f'{CHORD_MAX_PASSES} refinement passes'
        )
    return TheoreticalPath(t, sample.position_mm, sample.R, T_c, E_c)


# ============================================================================ set-point table


def _finite_rates(length: np.ndarray, T: float):
    """Second-order finite differences of the length table: central inside, one-sided at the ends."""
    K = length.shape[0]
    vel = np.zeros_like(length)
    acc = np.zeros_like(length)
    if K < 4:
        # too few points for second-order stencils: first-order where possible
        if K >= 2:
            vel[:] = (length[-1] - length[0]) / ((K - 1) * T)
        return vel, acc
    vel[1:-1] = (length[2:] - length[:-2]) / (2.0 * T)
    vel[0] = (-3.0 * length[0] + 4.0 * length[1] - length[2]) / (2.0 * T)
    vel[-1] = (3.0 * length[-1] - 4.0 * length[-2] + length[-3]) / (2.0 * T)
    acc[1:-1] = (length[2:] - 2.0 * length[1:-1] + length[:-2]) / (T * T)
    acc[0] = (2.0 * length[0] - 5.0 * length[1] + 4.0 * length[2] - length[3]) / (T * T)
    acc[-1] = (2.0 * length[-1] - 5.0 * length[-2] + 4.0 * length[-3] - length[-4]) / (T * T)
    return vel, acc


def setpoint_times(task: Task, T_p_s: float) -> np.ndarray:
    """t_k = k T_p, k = 0..K-1 with K - 1 = ceil(duration / T_p) (k T_p computed, not accumulated)."""
    T = _positive(T_p_s, 'T_p_s')
    steps = int(math.ceil(task.duration_s / T))
    if steps + 1 > MAX_TABLE_POINTS:
        raise ValueError(
            f'T_p_s: {T:g} s gives {steps + 1} set-points for a {task.duration_s:g} s task (limit {MAX_TABLE_POINTS})'
        )
    return np.arange(steps + 1, dtype=float) * T


def setpoint_table(
    task: Task, machine, T_p_s: float, *, derivatives: str = 'analytic', cad_resolution_mm: float = 0.0
) -> SetpointTable:
    """Leg lengths of the nominal machine at t_k = k T_p and their rates (paper §2.7).

    derivatives='analytic': hexa_plant.kinematics.leg_rates from the task's V, omega, A, alpha (exact);
    'finite': differences of the length table alone, second order (central inside, one-sided at the
    ends), as a CNC given only positions would compute them; 'positions_only': no rates are sent
    (``SetpointTable.sent()`` has None; the arrays hold 0); 'zero_accelerations': the analytic
    velocities with accelerations of 0, what many JointTrajectory senders fill the field with.
    cad_resolution_mm > 0 models the CAD file precision (paper §4.9): the Cartesian set-point positions
    are rounded to multiples of it before the IKP (the orientation and the analytic rates are not).
    """
    if derivatives not in DERIVATIVES:
        raise ValueError(f'derivatives: expected one of {", ".join(DERIVATIVES)}, got {derivatives!r}')
    resolution = float(cad_resolution_mm)
    if not (math.isfinite(resolution) and resolution >= 0.0):
        raise ValueError(f'cad_resolution_mm: expected a finite number >= 0, got {cad_resolution_mm!r}')
    t = setpoint_times(task, T_p_s)
    length, vel, acc = np.empty((t.shape[0], 6)), np.empty((t.shape[0], 6)), np.empty((t.shape[0], 6))
    # CHECK_CHUNK set-points at a time: each row is its own pose, and the rates' (n, 6, 3)
    # temporaries of a long program's whole table took ~80 MB.
    for start in range(0, t.shape[0], CHECK_CHUNK):
        rows = slice(start, start + CHECK_CHUNK)
        s = task.evaluate(t[rows])
        position = np.round(s.position_mm / resolution) * resolution if resolution > 0.0 else s.position_mm
        length[rows] = kinematics.ikp(machine, position, s.R)
        if derivatives in ('analytic', 'zero_accelerations'):
            vel[rows], acc[rows] = kinematics.leg_rates(
                machine, position, s.R, s.velocity_mm_s, s.omega_rad_s, s.accel_mm_s2, s.alpha_rad_s2
            )
    if derivatives == 'finite':
        vel, acc = _finite_rates(length, float(T_p_s))
    elif derivatives == 'positions_only':
        vel, acc = np.zeros_like(length), np.zeros_like(length)
    elif derivatives == 'zero_accelerations':
        acc = np.zeros_like(length)
    return SetpointTable(t, length, vel, acc, float(T_p_s), derivatives)


# ============================================================================ workspace check


def _segment_label(task: Task, k: int) -> str:
    origin = task.origins[k]
    extra = '' if origin == f'segments[{k}]' else f', {origin}'
    return f'segment {k} ({task.kinds[k]}{extra})'


def check_task(task: Task, machine, dt_s: float = CHECK_DT_S) -> None:
    """Sample the task every dt_s (and at its end) and check the machine's leg stroke and joint angle
    limits (those it has). The first violation in time raises TaskError naming the segment, the time and
    the leg (legs numbered 1..6), e.g. ``paper-arc.yaml: segment 0 (arc) at t=0.512 s: leg 4 length
    1432.1 mm exceeds max 1400 mm``. Limits are checked at the samples only (a shorter excursion between
    two samples is not seen)."""
    dt = _positive(dt_s, 'dt_s')
    steps = int(math.ceil(task.duration_s / dt))
    t_all = np.minimum(np.arange(steps + 1, dtype=float) * dt, task.duration_s)
    checks = []
    if machine.leg_min_mm is not None:
        checks.append(('min_length', machine.leg_min_mm))
    if machine.leg_max_mm is not None:
        checks.append(('max_length', machine.leg_max_mm))
    if machine.base_joint_max_rad is not None:
        checks.append(('base_joint', machine.base_joint_max_rad))
    if machine.platform_joint_max_rad is not None:
        checks.append(('platform_joint', machine.platform_joint_max_rad))
    if not checks:
        return
    need_angles = any(name.endswith('joint') for name, _ in checks)
    for start in range(0, t_all.shape[0], CHECK_CHUNK):
        t = t_all[start : start + CHECK_CHUNK]
        s = task.evaluate(t)
        length = kinematics.ikp(machine, s.position_mm, s.R)
        if need_angles:
            base, plat = kinematics.joint_angles(machine, s.position_mm, s.R)
        violations = []  # (sample index, leg, message)
        for name, limit in checks:
            if name == 'min_length':
                bad = length < limit
                values = length
            elif name == 'max_length':
                bad = length > limit
                values = length
            elif name == 'base_joint':
                bad = base > limit
                values = base
            else:
                bad = plat > limit
                values = plat
            if np.any(bad):
                n, leg = np.unravel_index(np.argmax(bad), bad.shape)  # first sample, then first leg
                violations.append((n, leg, name, values[n, leg], limit))
        if violations:
            n, leg, name, value, limit = min(violations, key=lambda v: (v[0], v[1]))
            what = {
                'min_length': f'length {value:.1f} mm is below min {limit:g} mm',
                'max_length': f'length {value:.1f} mm exceeds max {limit:g} mm',
                'base_joint': f'base joint angle {math.degrees(value):.2f} deg exceeds max {math.degrees(limit):g} deg',
                'platform_joint': f'platform joint angle {math.degrees(value):.2f} deg exceeds max '
                f'{math.degrees(limit):g} deg',
            }[name]
            raise TaskError(
                f'{task.source}: {_segment_label(task, int(s.segment[n]))} at t={t[n]:.3f} s: '
                f'leg {leg + 1} {what} (machine {machine.name})'
            )
