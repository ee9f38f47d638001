"""LinuxCNC 2.9's Cartesian trajectory planner (the trapezoidal one), as a deterministic mimic.

Mimicked from LinuxCNC's sources (github.com/LinuxCNC/linuxcnc, src/emc/tp/ and src/emc/task/):

- queueing (tp.c ``tpAddLine`` / ``tpAddCircle``): each segment gets its requested velocity (the
  programmed feed), its maximum velocity and acceleration reduced by the per-axis limits the way
  emccanon.cc ``getStraightVelocity`` / ``getStraightAcceleration`` do (the time each axis needs at
  its own limit; the slowest axis sets the segment's tangential limit), ``tcClampVelocityByLength``
  (at most one segment per trajectory period), ``tcUpdateArcLimits`` for arcs (normal acceleration
  sqrt(1 - 0.5^2) a_max, tangential 0.5 a_max), ``handleModeChange`` (no blend between a rapid and a
  feed move);
- the terminal condition of each segment (``tpSetTermCond``): G61.1 exact stop = TC_TERM_COND_STOP,
  G61 exact path = TC_TERM_COND_EXACT (stops at corners, passes tangent joints), G64 =
  TC_TERM_COND_PARABOLIC with its P tolerance; ``tpSetupTangent`` (nearly tangent joints become
  TC_TERM_COND_TANGENT with the kink velocity and acceleration reduction, sharp reversals stop; no
  tangency where a segment moves a rotary axis: here, where the tool orientation changes);
- G64 arc blends between two lines (tp.c ``tpCreateLineLineBlend``, blendmath.c
  ``blendInit3FromLineLine``, ``blendParamKinematics``, ``blendComputeParameters``,
  ``blendFindPoints3``, tc.c ``tcFindBlendTolerance``, ``tcConnectBlendArc``): the blend arc keeps
  within P of the corner; ``tpChooseBestBlend`` picks the arc, the tangent or the parabolic blend by
  their velocities; arc blends are switched off where the orientation changes
  (``tpCheckBlendArcType`` / ``tcRotaryMotionCheck``), so those corners get a parabolic blend;
- the look-ahead (``tpRunOptimization`` / ``tpComputeOptimalVelocity``: the "rising tide" backward
  pass over tangent joints, v^2 = v_f^2 + 2 a d);
- every trajectory period (``tpRunCycle``): ``tpCalculateTrapezoidalAccel`` (the discrete
  trapezoid that stops exactly at the end), ``tcUpdateDistFromAccel`` (trapezoidal integration),
  ``tpCheckEndCondition`` / ``tpHandleSplitCycle`` (a tangent segment ending inside a period hands
  the rest of the period to the next one), ``tpHandleRegularCycle`` / ``tpComputeBlendVelocity`` /
  ``tcIsBlending`` / ``tpUpdateBlend`` (the parabolic blend: the next segment starts while this one
  decelerates, the displacements add).

The G64 Q naive-CAM merge is the interpreter's (rs274ngc: consecutive G1 lines whose points lie
within Q of one straight line become that line). What is simplified is listed in docs/controllers.md
("linuxcnc profile: what is mimicked and what is simplified").

Pure core: numpy and the hexa_cam segment objects, no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexa_cam import paths
from hexa_cnc.exceptions import FollowerError

# tp_types.h / tc_types.h / blendmath.h constants
TP_POS_EPSILON = 1e-12
TP_ANGLE_EPSILON = 1e-6
TP_MIN_ARC_LENGTH = 1e-6
TP_MIN_ARC_ANGLE = 1e-3
TP_MIN_SEGMENT_CYCLES = 1.02
BLEND_DIST_FRACTION = 0.5
BLEND_ACC_RATIO_TANGENTIAL = 0.5
BLEND_ACC_RATIO_NORMAL = math.sqrt(1.0 - BLEND_ACC_RATIO_TANGENTIAL**2)
SHARP_CORNER_DEG = 2.0
# An orientation that turns less than this over a segment is no rotary motion (tp.c TP_PURE_ROTATION_EPSILON).
ROTARY_EPSILON_RAD = 1e-6

STOP, EXACT, PARABOLIC, TANGENT = 'stop', 'exact', 'parabolic', 'tangent'
_MODE_TERM = {'exact_stop': STOP, 'exact_path': EXACT, 'blend': PARABOLIC}

#: A safety net: a program needs at most this many trajectory periods.
MAX_CYCLES = 50_000_000


def _fail(field: str, what: str) -> FollowerError:
    return FollowerError(f'{__name__}: {field}: {what}')


def check_number(name: str, value) -> float:
    """A parameter as a float (not a bool, not NaN); FollowerError naming it otherwise."""
    if isinstance(value, (bool, np.bool_)):
        raise _fail(name, f'expected a number, got {value!r}')
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise _fail(name, f'expected a number, got {value!r}') from None
    if math.isnan(x):
        raise _fail(name, 'expected a number, got nan')
    return x


@dataclass(frozen=True)
class PlannerLimits:
    """The [TRAJ]/[AXIS_*] settings of the mimic (mm, s, rad).

    max_velocity_mm_s, max_acceleration_mm_s2: per Cartesian axis X Y Z (AXIS_X..Z MAX_VELOCITY /
    MAX_ACCELERATION); max_linear_velocity_mm_s: [TRAJ] MAX_LINEAR_VELOCITY (tp->vLimit);
    max_angular_velocity_rad_s, max_angular_acceleration_rad_s2: the rotary axes, applied to the
    rotation angle of the tool orientation; the arc-blend settings are [TRAJ] ARC_BLEND_ENABLE,
    ARC_BLEND_GAP_CYCLES, ARC_BLEND_TANGENT_KINK_RATIO (defaults of LinuxCNC 2.9).
    """

    max_velocity_mm_s: tuple = (1000.0, 1000.0, 1000.0)
    max_acceleration_mm_s2: tuple = (10000.0, 10000.0, 10000.0)
    max_linear_velocity_mm_s: float = math.inf
    max_angular_velocity_rad_s: float = math.radians(360.0)
    max_angular_acceleration_rad_s2: float = math.radians(3600.0)
    arc_blend_enable: bool = True
    arc_blend_gap_cycles: float = 4.0
    arc_blend_tangent_kink_ratio: float = 0.1
    max_feed_scale: float = 1.0

    def __post_init__(self):
        for name in ('max_velocity_mm_s', 'max_acceleration_mm_s2'):
            value = getattr(self, name)
            try:
                v = np.broadcast_to(np.asarray(value, dtype=float), (3,))
            except (TypeError, ValueError):
                raise _fail(name, f'expected a number or 3 numbers (X Y Z), got {value!r}') from None
            if not np.all(np.isfinite(v)) or np.any(v <= 0.0):
                raise _fail(name, f'expected 3 finite values > 0, got {v.tolist()}')
            object.__setattr__(self, name, tuple(float(x) for x in v))
        for name in (
            'max_linear_velocity_mm_s',
            'max_angular_velocity_rad_s',
            'max_angular_acceleration_rad_s2',
            'arc_blend_gap_cycles',
            'arc_blend_tangent_kink_ratio',
            'max_feed_scale',
        ):
            x = check_number(name, getattr(self, name))
            if not x > 0.0:
                raise _fail(name, f'must be > 0, got {x!r}')
            object.__setattr__(self, name, x)
        ratio = self.arc_blend_tangent_kink_ratio
        object.__setattr__(
            self, 'arc_blend_tangent_kink_ratio', min(max(ratio, 0.001), 0.7071)
        )  # tpGetTangentKinkRatio


# ------------------------------------------------------------------------------ geometry helpers


def _norm(v) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _unit(v):
    n = _norm(v)
    return v / n if n > 0.0 else v


def inscribed_limit(normal, bounds) -> float:
    """blendmath.c ``calculateInscribedDiameter``: the limit in the plane with this unit normal."""
    n = np.asarray(normal, dtype=float)
    extents = []
    for i in range(3):
        planar = -n[i] * n
        planar[i] += 1.0
        planar = np.abs(planar)
        planar[i] = max(planar[i], TP_POS_EPSILON)
        extents.append(bounds[i] / _norm(planar))
    return min(extents)


def _straight_limit(direction, bounds) -> float:
    """emccanon.cc ``getStraightVelocity`` / ``getStraightAcceleration`` for a unit direction: the
    tangential value at which the slowest axis reaches its own limit."""
    t = max(abs(direction[i]) / bounds[i] for i in range(3))
    return 1.0 / t


def _coordinate_axis(n):
    """0, 1 or 2 when the unit vector n is along X, Y or Z (a G17/G18/G19 arc), else None."""
    if n is None:
        return None
    n = np.abs(np.asarray(n, dtype=float))
    i = int(np.argmax(n))
    return i if n[i] > 1.0 - 1e-12 else None


def _rotation_angle(R0, R1) -> float:
    D = R0.T @ R1
    s = 0.5 * math.sqrt((D[2, 1] - D[1, 2]) ** 2 + (D[0, 2] - D[2, 0]) ** 2 + (D[1, 0] - D[0, 1]) ** 2)
    return math.atan2(s, 0.5 * (np.trace(D) - 1.0))


class _TC:
    """One queued segment (tc_types.h TC_STRUCT: the fields the queueing uses; the per-period state
    lives in hexa_cnc.tp_kernels.run_cycles)."""

    __slots__ = (
        'seg', 'ori', 'source', 's_offset', 'motion', 'rapid', 'rotary', 'target', 'nominal_length',
        'reqvel', 'maxvel', 'maxaccel', 'acc_ratio_tan', 'radius', 'term_cond', 'tolerance',
        'kink_vel', 'kink_accel_reduce', 'kink_accel_reduce_prev', 'blend_prev', 'finalvel', 'finalized',
        'start', 'end', 'u_start', 'u_end', 'is_blend_arc',
    )  # fmt: skip

    def __init__(self, **kw):
        self.s_offset = 0.0
        self.kink_vel = -1.0
        self.kink_accel_reduce = 0.0
        self.kink_accel_reduce_prev = 0.0
        self.blend_prev = False
        self.finalvel = 0.0
        self.finalized = False
        self.acc_ratio_tan = BLEND_ACC_RATIO_TANGENTIAL
        self.radius = math.inf
        self.is_blend_arc = False
        for k, v in kw.items():
            setattr(self, k, v)

    # tangents of the geometry (the segment's own, trimmed lines keep their direction)
    def tangent_start(self):
        return self.u_start

    def tangent_end(self):
        return self.u_end


def _set_term_cond(prev, tc, cond):
    """tc.c ``tcSetTermCond``."""
    if tc is not None:
        tc.blend_prev = cond == PARABOLIC
    if prev is not None:
        prev.term_cond = cond


def _overall_max_accel(tc) -> float:
    """tc.c ``tcGetOverallMaxAccel`` (2.9: the parabolic halving applies whenever the segment blends)."""
    a = tc.maxaccel * (1.0 - max(tc.kink_accel_reduce, tc.kink_accel_reduce_prev))
    if tc.blend_prev or tc.term_cond == PARABOLIC:
        a *= 0.5
    return a


def _tangential_max_accel(tc) -> float:
    """tc.c ``tcGetTangentialMaxAccel``."""
    a = _overall_max_accel(tc)
    if tc.motion == 'circular':
        a *= tc.acc_ratio_tan
    return a


# ------------------------------------------------------------------------------------- planner


@dataclass
class PlannedPath:
    """The planner's output, one row per trajectory period k (t = k T_traj), k = 0 .. K.

    position_mm (K+1, 3), R (K+1, 3, 3), speed_mm_s (K+1,) (the planner's current velocity, the sum
    of both segments' during a parabolic blend, as emcmotStatus->current_vel), segment_speeds_mm_s
    (K+1, 2) (the active segment's and the blending next one's), segment (K+1,) index into ``tcs`` of
    the active segment, overlap (K+1,) True where a parabolic blend moves two segments, blends: the
    blend arcs inserted (each a hexa_cam.paths.Helix) with the corner they round.
    """

    period_s: float
    t_s: np.ndarray
    position_mm: np.ndarray
    R: np.ndarray
    speed_mm_s: np.ndarray
    segment_speeds_mm_s: np.ndarray
    segment: np.ndarray
    overlap: np.ndarray
    blends: list

    @property
    def n_cycles(self) -> int:
        return self.t_s.shape[0] - 1


class TrajectoryPlanner:
    """LinuxCNC's trajectory planner over a hexa task (see the module docstring).

    task: a hexa_cam Task (its geometry, orientations, feeds, rapid flags, path_controls); the task's
    own timing is not used. period_s: the trajectory period (EMCMOT TRAJ_PERIOD). limits: PlannerLimits.
    default_path_control: the mode of segments the program gave none ({'mode': 'blend'} is G64 without
    P); None takes it from the task's transition (stop, which stops at corners only: G61 exact path;
    blend: G64 without P).
    """

    def __init__(
        self, task, period_s: float = 0.001, limits: PlannerLimits | None = None, *, default_path_control=None
    ):
        try:
            self.period_s = float(period_s)
        except (TypeError, ValueError):
            raise _fail('trajectory_period_s', f'{period_s!r} is not a number') from None
        if not (math.isfinite(self.period_s) and self.period_s > 0.0):
            raise _fail('trajectory_period_s', f'must be finite and > 0 s, got {period_s!r}')
        self.limits = limits if limits is not None else PlannerLimits()
        self.task = task
        if default_path_control is None:  # transition: stop stops at corners, not at tangent joints: G61
            default_path_control = (
                {'mode': 'exact_path'} if getattr(task, 'transition', 'stop') == 'stop' else {'mode': 'blend'}
            )
        self.default_path_control = default_path_control
        self.blends = []
        self.tcs = []
        self._angles = {}
        for item in self._merged_items():
            self._add(item)
        # The program end: the queue runs dry and the planner stops on the last segment, which is
        # never finalized (tcFinalizeLength runs on a segment when the next one is added) and keeps
        # the terminal condition its mode gave it: a G64 program's last move is still
        # TC_TERM_COND_PARABOLIC, so tcGetOverallMaxAccel halves its acceleration (measured against
        # the real LinuxCNC 2.9: tests/hexa_cnc/test_linuxcnc_mimic.py). plan() stops it at its end.
        self._optimize()

    # ------------------------------------------------------------------ the queue (tpAddLine / tpAddCircle)
    def _controls(self):
        task = self.task
        controls = getattr(task, 'path_controls', None) or (None,) * len(task.segments)
        return [c if c is not None else self.default_path_control for c in controls]

    def _merged_items(self):
        """(segment, orientation, feed, rapid, control, source index) per queued move, with G64 Q's
        naive-CAM merge of nearly collinear lines (rs274ngc's naive CAM detector)."""
        task = self.task
        controls = self._controls()
        items = []
        for i, seg in enumerate(task.segments):
            items.append([seg, task.orientations[i], float(task.feeds_mm_s[i]), bool(task.rapid[i]), controls[i], i])
        out = []
        for item in items:
            seg, ori, feed, rapid, control, i = item
            q = float(control.get('naive_tolerance', 0.0) or 0.0) if control.get('mode') == 'blend' else 0.0
            if out and q > 0.0 and self._mergeable(out[-1], item, q):
                prev = out[-1]
                pts = prev[6] + [seg.end_mm]
                out[-1] = [paths.Line(pts[0], seg.end_mm, feed), ori, feed, rapid, control, prev[5], pts]
                continue
            out.append(item + [[seg.start_mm, seg.end_mm]] if seg.kind == 'line' else item + [None])
        return [tuple(x[:6]) for x in out]

    def _mergeable(self, prev, item, q):
        """Whether line ``item`` joins the run of feed lines ``prev``: every point of the run within q
        of the straight line from its first start to this end, in order along it."""
        seg, ori, feed, rapid, control, _ = item
        if seg.kind != 'line' or prev[0].kind != 'line' or prev[6] is None:
            return False
        if rapid or prev[3] or feed != prev[2] or self._rotary(seg, ori) or self._rotary(prev[0], prev[1]):
            return False
        if float(prev[4].get('naive_tolerance', 0.0) or 0.0) <= 0.0:
            return False
        pts = prev[6] + [seg.end_mm]
        a, b = pts[0], pts[-1]
        d = b - a
        L = _norm(d)
        if L <= TP_POS_EPSILON:
            return False
        for p in pts[1:-1]:
            lam = float((p - a) @ d) / (L * L)
            if not 0.0 < lam < 1.0 or _norm(p - (a + lam * d)) > q:
                return False
        return True

    @staticmethod
    def _rotary(seg, ori) -> bool:
        R = np.asarray(ori.rotation(np.array([0.0, seg.duration_s])))
        return _rotation_angle(R[0], R[1]) > ROTARY_EPSILON_RAD

    def _limits_of(self, seg, ori):
        """(maxvel, maxaccel, motion, radius, rotary) of a segment from the per-axis limits."""
        lim = self.limits
        vb, ab = lim.max_velocity_mm_s, lim.max_acceleration_mm_s2
        L = seg.length_mm
        R = np.asarray(ori.rotation(np.array([0.0, seg.duration_s])))
        angle = _rotation_angle(R[0], R[1])
        rotary = angle > ROTARY_EPSILON_RAD
        if seg.kind == 'line':
            d = seg.direction
            vmax, amax = _straight_limit(d, vb), _straight_limit(d, ab)
            motion, radius = 'linear', math.inf
        else:
            motion = 'circular'
            n = getattr(seg, 'normal', None)
            axis = _coordinate_axis(n)
            radius = getattr(seg, 'radius_mm', None)
            if axis is not None and radius is not None:
                vmax, amax = self._arc_feed_limits(seg, axis, radius, angle)
                return vmax, amax, motion, radius, rotary
            # a plane not normal to X, Y or Z (a fillet, a spiral, a spline: no G2/G3 of LinuxCNC's):
            # the inscribed limit of the plane (calculateInscribedDiameter), a helix's axial part
            # limited by the axes along its axis
            if n is None:
                n = _unit(np.cross(seg.velocity(0.0), seg.acceleration(0.0)))
                if not _norm(n) > 0.5:
                    n = np.array([0.0, 0.0, 1.0])
            rise = abs(getattr(seg, 'rise_mm', 0.0))
            sin_g = rise / L if L > 0.0 else 0.0
            cos_g = math.sqrt(max(0.0, 1.0 - sin_g * sin_g))
            vp, ap = inscribed_limit(n, vb), inscribed_limit(n, ab)
            va, aa = _straight_limit(n, vb), _straight_limit(n, ab)
            vmax = min(vp / cos_g if cos_g > 0.0 else math.inf, va / sin_g if sin_g > 0.0 else math.inf)
            amax = min(ap / cos_g if cos_g > 0.0 else math.inf, aa / sin_g if sin_g > 0.0 else math.inf)
            if radius is None:  # spiral / spline: the smallest radius of curvature (sampled)
                k = np.asarray(seg.curvature(np.linspace(0.0, seg.duration_s, 257)))
                radius = 1.0 / float(np.max(k)) if np.max(k) > 0.0 else math.inf
            vmax = min(vmax, math.sqrt(BLEND_ACC_RATIO_NORMAL * min(ap, aa) * radius))
        if rotary:  # emccanon: the rotary axes' time enters tmax (one angular axis: the rotation angle)
            t_v = max(L / vmax, angle / lim.max_angular_velocity_rad_s)
            t_a = max(L / amax, angle / lim.max_angular_acceleration_rad_s2)
            vmax, amax = L / t_v, L / t_a
        return vmax, amax, motion, radius, rotary

    def _arc_feed_limits(self, seg, axis, radius, angle):
        """emccanon.cc ``ARC_FEED`` (2.9): the arc's maximum velocity and acceleration.

        The in-plane axes' smallest limits, the centripetal cap sqrt(sqrt(3)/2 a r), the straight
        (chord) displacement's axis times (``getStraightVelocity`` / ``getStraightAcceleration``,
        which carry the helical axis and the rotary one), the slower of the two times."""
        lim = self.limits
        vb, ab = lim.max_velocity_mm_s, lim.max_acceleration_mm_s2
        a1, a2 = (axis + 1) % 3, (axis + 2) % 3
        v_max_axes = min(vb[a1], vb[a2])
        a_max_axes = min(ab[a1], ab[a2])
        v_max_planar = min(math.sqrt(a_max_axes * math.sqrt(3.0) / 2.0 * radius), v_max_axes)
        chord = np.abs(seg.end_mm - seg.start_mm)
        t_motion = max(chord[i] / vb[i] for i in range(3))
        tt_motion = max(chord[i] / ab[i] for i in range(3))
        if angle > ROTARY_EPSILON_RAD:
            t_motion = max(t_motion, angle / lim.max_angular_velocity_rad_s)
            tt_motion = max(tt_motion, angle / lim.max_angular_acceleration_rad_s2)
        spiral_length = radius * abs(seg.sweep_rad)
        total_length = math.hypot(spiral_length, getattr(seg, 'rise_mm', 0.0))
        v_max = total_length / max(t_motion, spiral_length / v_max_planar)
        a_max = total_length / max(tt_motion, spiral_length / a_max_axes)
        return v_max, a_max

    def _add(self, item):
        seg, ori, feed, rapid, control, index = item
        vmax, amax, motion, radius, rotary = self._limits_of(seg, ori)
        if rapid and seg.kind == 'line':  # emccanon STRAIGHT_TRAVERSE: a G0 requests its maximum velocity
            feed = vmax
        tc = _TC(
            seg=seg, ori=ori, source=index, motion=motion, rapid=rapid, rotary=rotary,
            target=seg.length_mm, nominal_length=seg.length_mm, reqvel=feed, maxvel=vmax, maxaccel=amax,
            radius=radius, term_cond=_MODE_TERM[control.get('mode', 'exact_stop')],
            tolerance=float(control.get('tolerance', 0.0) or 0.0),
            start=seg.start_mm.copy(), end=seg.end_mm.copy(),
            u_start=seg.tangent_start(), u_end=seg.tangent_end(),
        )  # fmt: skip
        tc.maxvel = min(tc.maxvel, tc.target / self.period_s)  # tcClampVelocityByLength
        prev = self.tcs[-1] if self.tcs else None
        if prev is not None:
            if prev.rapid != tc.rapid:  # handleModeChange
                _set_term_cond(prev, tc, STOP)
            if self.limits.arc_blend_enable:
                self._handle_blend_arc(prev, tc)
            self._finalize(prev)
        self.tcs.append(tc)

    def _finalize(self, tc):
        """tc.c ``tcFinalizeLength``: ``tcClampVelocityByLength`` and ``tcUpdateArcLimits``."""
        if tc.finalized:
            return
        tc.maxvel = min(tc.maxvel, tc.target / self.period_s)
        if tc.motion == 'circular' and math.isfinite(tc.radius):
            a_max = _overall_max_accel(tc)
            a_n_cut = BLEND_ACC_RATIO_NORMAL * a_max
            a_n_vmax = tc.maxvel**2 / tc.radius
            if a_n_vmax > a_n_cut:
                tc.maxvel = math.sqrt(a_n_cut * tc.radius)
                tc.acc_ratio_tan = BLEND_ACC_RATIO_TANGENTIAL
            else:
                tc.acc_ratio_tan = math.sqrt(1.0 - (a_n_vmax / a_max) ** 2)
        tc.finalized = True

    def _max_target_vel(self, tc, scale=None) -> float:
        """tc.c ``tcGetMaxTargetVel`` with tp.c ``tpGetMaxTargetVel``'s vLimit."""
        scale = self.limits.max_feed_scale if scale is None else scale
        if tc.is_blend_arc:
            scale = min(scale, 1.0)
        return min(tc.reqvel * scale, tc.maxvel, self.limits.max_linear_velocity_mm_s)

    def _setup_tangent(self, prev, tc) -> str:
        """tp.c ``tpSetupTangent``: 'fail', 'ok' (tangent) or 'no_action' (try a blend arc)."""
        if tc.rotary or prev.rotary:
            return 'fail'
        if prev.term_cond == STOP:
            return 'fail'
        u1, u2 = prev.tangent_end(), tc.tangent_start()
        eps = (math.pi * SHARP_CORNER_DEG / 180.0) ** 2
        if float(np.sum((u1 + u2) ** 2)) < eps:  # pmCartCartAntiParallel
            _set_term_cond(prev, tc, STOP)
            return 'fail'
        v_max = min(self._max_target_vel(prev), self._max_target_vel(tc))
        a_inst = v_max / self.period_s + tc.maxaccel
        acc_diff = (u2 - u1) * a_inst
        ab = self.limits.max_acceleration_mm_s2
        acc_scale = max(abs(acc_diff[i]) / ab[i] for i in range(3))
        if prev.motion == 'circular' or tc.motion == 'circular':
            acc_scale /= BLEND_ACC_RATIO_TANGENTIAL
        kink = self.limits.arc_blend_tangent_kink_ratio
        if acc_scale < kink:
            _set_term_cond(prev, tc, TANGENT)
            self._kink(prev, tc, v_max, acc_scale)
            return 'ok'
        self._kink(prev, tc, v_max * kink / acc_scale, kink)
        return 'no_action'

    @staticmethod
    def _kink(prev, tc, kink_vel, reduce):
        """tc.c ``tcSetKinkProperties``."""
        prev.kink_vel = kink_vel
        prev.kink_accel_reduce = max(reduce, prev.kink_accel_reduce)
        tc.kink_accel_reduce_prev = max(reduce, tc.kink_accel_reduce_prev)

    @staticmethod
    def _remove_kink(prev, tc):
        prev.kink_vel = -1.0
        prev.kink_accel_reduce = 0.0
        tc.kink_accel_reduce_prev = 0.0

    def _handle_blend_arc(self, prev, tc):
        """tp.c ``tpHandleBlendArc``."""
        res = self._setup_tangent(prev, tc)
        if res != 'no_action':
            return
        blend = None
        if prev.term_cond == PARABOLIC and prev.motion == 'linear' and tc.motion == 'linear':
            blend = self._line_line_blend(prev, tc)
        if blend is None:
            self._choose_best_blend(prev, tc, None)

    def _triangle_vel(self, tc) -> float:
        """tp.c ``tpCalculateTriangleVel`` (an unfinalized segment may lose half its length)."""
        length = tc.target if tc.finalized else tc.target / 2.0
        return math.sqrt(_tangential_max_accel(tc) * length)

    def _blend_velocity(self, tc, nexttc, v_target_this, v_target_next):
        """tp.c ``tpComputeBlendVelocity``: (v_blend_this, v_blend_next, v_blend_net)."""
        acc_this, acc_next = _tangential_max_accel(tc), _tangential_max_accel(nexttc)
        v_r_this = min(self._triangle_vel(tc), v_target_this)
        v_r_next = min(self._triangle_vel(nexttc), v_target_next)
        if v_r_this <= 0.0 or v_r_next <= 0.0:
            return 0.0, 0.0, 0.0
        t_max_reachable = min(tc.target / v_r_this, nexttc.target / v_r_next)
        t_max_blend = max(v_r_this / acc_this, v_r_next / acc_next)
        t_blend = min(t_max_reachable, t_max_blend)
        v_this = min(v_r_this, t_blend * acc_this)
        v_next = min(v_r_next, t_blend * acc_next)
        key = (id(tc), id(nexttc))
        angles = self._angles.get(key)
        if angles is None:  # the geometry is fixed once queued: one findIntersectionAngle per pair
            dot = min(max(float(tc.tangent_end() @ nexttc.tangent_start()), -1.0), 1.0)
            theta = math.acos(-dot) / 2.0  # blendmath.c findIntersectionAngle
            angles = self._angles[key] = (math.cos(theta), math.sin(theta))
        cos_theta, sin_theta = angles
        if tc.tolerance > 0.0 and cos_theta > math.cos(math.pi / 2.0 - TP_MIN_ARC_ANGLE):
            tblend_vel = 2.0 * math.sqrt(acc_this * tc.tolerance / cos_theta)
            v_this = min(v_this, tblend_vel)
            v_next = min(v_next, tblend_vel)
        return v_this, v_next, sin_theta * (v_this + v_next) / 2.0

    def _choose_best_blend(self, prev, tc, blend_maxvel):
        """tp.c ``tpChooseBestBlend``: 'parabolic', 'tangent', 'arc' or None."""
        if prev.term_cond in (EXACT, STOP):
            return None
        perf_parabolic = self._blend_velocity(prev, tc, self._max_target_vel(prev), self._max_target_vel(tc))[2] / 2.0
        perf = [perf_parabolic, prev.kink_vel, blend_maxvel if blend_maxvel is not None else 0.0]
        best = int(np.argmax(perf))  # the first of equals, as find_max_element
        if best == 0:
            self._remove_kink(prev, tc)
            _set_term_cond(prev, tc, PARABOLIC)
            return 'parabolic'
        if best == 1:
            _set_term_cond(prev, tc, TANGENT)
            return 'tangent'
        self._remove_kink(prev, tc)
        return 'arc'

    def _line_line_blend(self, prev, tc):
        """tp.c ``tpCreateLineLineBlend`` with blendmath.c; inserts the arc and trims the lines."""
        lim = self.limits
        u1, u2 = prev.u_end, tc.u_start
        P = prev.end
        dot = float(np.clip(u1 @ u2, -1.0, 1.0))
        theta = math.acos(-dot) / 2.0
        if math.pi / 2.0 - theta < TP_ANGLE_EPSILON or theta < TP_ANGLE_EPSILON:
            return None
        binormal = _unit(np.cross(u1, u2))
        normal = _unit(u2 - u1)
        L1 = min(prev.target, prev.nominal_length * BLEND_DIST_FRACTION)
        L2 = tc.target * BLEND_DIST_FRACTION
        # blendParamKinematics
        phi = math.pi - 2.0 * theta
        # tcFindBlendTolerance
        T1 = prev.tolerance or prev.nominal_length * 0.25
        T2 = tc.tolerance or tc.nominal_length * 0.25
        tolerance = min(T1, T2, prev.nominal_length * 0.25, tc.nominal_length * 0.25)
        a_max = inscribed_limit(binormal, lim.max_acceleration_mm_s2)
        a_n_max = a_max * BLEND_ACC_RATIO_NORMAL
        v_req = max(self._max_target_vel(prev, 1.0), self._max_target_vel(tc, 1.0))
        v_goal = max(self._max_target_vel(prev), self._max_target_vel(tc))
        v_planar_max = inscribed_limit(binormal, lim.max_velocity_mm_s)
        phi_eff = min(phi, math.pi * 0.49)
        v_max1 = min(prev.maxvel, tc.maxvel / math.cos(phi_eff))
        v_max2 = min(tc.maxvel, prev.maxvel / math.cos(phi_eff))
        v_area = v_max1 * v_max2 / 2.0 * math.sin(phi)
        base = _norm(u2 * v_max2 - u1 * v_max1)
        v_max_alt = 2.0 * v_area / base if base > 0.0 else 0.0
        v_goal = min(v_goal, max(v_max_alt, v_planar_max))
        # blendComputeParameters
        h_tol = tolerance / (1.0 - math.sin(theta))
        d_tol = math.cos(theta) * h_tol
        d_geom = min(L1, L2, d_tol)
        R_geom = math.tan(theta) * d_geom
        v_plan = min(math.sqrt(a_n_max * R_geom), v_goal)
        a_parabolic = a_max * 0.5
        v_triangle = math.sqrt(2.0 * a_parabolic * d_geom)
        t_blend = min(v_triangle, v_plan) / a_parabolic
        s_blend = t_blend * v_plan
        R_blend = min(s_blend / phi, R_geom)
        R_accel = v_plan**2 / a_n_max
        R_plan = max(R_accel, R_blend)
        s_arc = R_plan * phi
        d_plan = R_plan / math.tan(theta)
        if R_plan < TP_POS_EPSILON or s_arc < TP_MIN_ARC_LENGTH:
            return None
        # blendFindPoints3
        center = P + normal * (R_plan / math.sin(theta))
        arc_start = P - u1 * d_plan
        arc_end = P + u2 * d_plan
        if prev.target - d_plan <= TP_POS_EPSILON or tc.target - d_plan <= TP_POS_EPSILON:
            return None
        # tpInitBlendArcFromPrev: velocity v_req, max velocity v_plan, acceleration a_max, tangent to tc
        arc = paths.Helix(center, arc_start, phi, 0.0, max(v_req, 1e-9), axis=binormal)
        blend = _TC(
            seg=arc, ori=prev.ori, source=prev.source, motion='circular', rapid=prev.rapid, rotary=False,
            target=arc.length_mm, nominal_length=arc.length_mm, reqvel=v_req, maxvel=v_plan, maxaccel=a_max,
            radius=R_plan, term_cond=TANGENT, tolerance=0.0,
            start=arc_start, end=arc.end_mm.copy(), u_start=u1.copy(), u_end=u2.copy(), is_blend_arc=True,
        )  # fmt: skip
        blend.s_offset = 0.0
        self._finalize(blend)
        if self._choose_best_blend(prev, tc, blend.maxvel) != 'arc':
            return None
        # tcConnectBlendArc (blendCheckConsume's consumption of a short previous line: not mimicked)
        prev.end = arc_start.copy()
        prev.target = prev.target - d_plan
        _set_term_cond(prev, blend, TANGENT)
        tc.s_offset += d_plan
        tc.start = arc_end.copy()
        tc.target = tc.target - d_plan
        _set_term_cond(blend, tc, TANGENT)
        self.tcs.append(blend)
        self.blends.append({'arc': arc, 'corner_mm': P.copy(), 'tolerance_mm': tolerance, 'radius_mm': R_plan})
        return blend

    def _optimize(self):
        """tp.c ``tpRunOptimization`` / ``tpComputeOptimalVelocity`` over the whole (finalized) queue."""
        for i in range(len(self.tcs) - 1, 0, -1):
            tc, prev = self.tcs[i], self.tcs[i - 1]
            if prev.term_cond != TANGENT:
                continue
            if not tc.finalized:
                # the last segment: the worst case of tpCalculateOptimizationInitialVel (its
                # triangle velocity over its whole length), capped by the kink velocity
                triangle = min(math.sqrt(_tangential_max_accel(tc) * tc.target), self._max_target_vel(tc))
                prev.finalvel = min(prev.maxvel, triangle)
                if prev.kink_vel >= 0.0:
                    prev.finalvel = min(prev.finalvel, prev.kink_vel)
                continue
            vs_back = math.sqrt(tc.finalvel**2 + 2.0 * _tangential_max_accel(tc) * tc.target)
            vf_limit = min(tc.maxvel, prev.maxvel)
            if prev.kink_vel >= 0.0:
                vf_limit = min(vf_limit, prev.kink_vel)
            prev.finalvel = min(vs_back, vf_limit)
            tc.maxvel = min(tc.maxvel, tc.target / (self.period_s * TP_MIN_SEGMENT_CYCLES))

    # ------------------------------------------------------------------ the cycle (tpRunCycle)
    def _real_target_vel(self, tc) -> float:
        """tp.c ``tpGetRealTargetVel`` (feed override 1; an unsynchronized move targets its reqvel)."""
        if tc is None:
            return 0.0
        return min(tc.reqvel, self._max_target_vel(tc))

    def plan(self) -> PlannedPath:
        """Run the planner every trajectory period until the queue is empty (tp.c ``tpRunCycle``).

        The loop is hexa_cnc.tp_kernels.run_cycles (compiled; the LinuxCNC functions it follows are
        named there). Once the queue is finalized and with the feed override at 1, a segment's
        tangential acceleration (``tcGetTangentialMaxAccel``), target velocity
        (``tpGetRealTargetVel``), final velocity (``tpGetRealFinalVel``) and the blend velocity of
        each pair (``tpComputeBlendVelocity``) are constants: computed once here.
        """
        from hexa_cnc.tp_kernels import run_cycles  # numba's import only where a program is run

        tcs = self.tcs
        n = len(tcs)
        v_t = [self._real_target_vel(tc) for tc in tcs]
        vf = [
            min(tcs[i].finalvel, v_t[i], v_t[i + 1] if i + 1 < n else 0.0) if tcs[i].term_cond == TANGENT else 0.0
            for i in range(n)
        ]
        bv_this = np.zeros(n)
        for i in range(n - 1):
            bv_this[i] = self._blend_velocity(tcs[i], tcs[i + 1], v_t[i], v_t[i + 1])[0]
        # the last segment stops at its end whatever its terminal condition (no next segment)
        last = n - 1
        flags = lambda cond: np.array(  # noqa: E731
            [(cond(STOP) if i == last else cond(tc.term_cond)) for i, tc in enumerate(tcs)], dtype=np.bool_
        )
        seg_a, prog_a, seg_b, prog_b, vel_a, vel_b = run_cycles(
            self.period_s,
            np.array([tc.target for tc in tcs]),
            np.array([_tangential_max_accel(tc) for tc in tcs]),
            np.array(v_t),
            np.array(vf),
            flags(lambda c: c in (STOP, EXACT)),
            flags(lambda c: c == PARABOLIC),
            flags(lambda c: c == TANGENT),
            bv_this,
            MAX_CYCLES,
        )
        if seg_a.shape[0] == 0:
            raise _fail('plan', f'the program needs more than {MAX_CYCLES} trajectory periods')
        return self._poses(seg_a, prog_a, seg_b, prog_b, vel_a, vel_b)

    # ------------------------------------------------------------------ poses
    def _eval(self, idx, s):
        """Positions (m, 3) and rotations (m, 3, 3) of queue segments idx (m,) at progress s (m,)."""
        m = idx.shape[0]
        P = np.empty((m, 3))
        R = np.empty((m, 3, 3))
        order = np.argsort(idx, kind='stable')
        values, first = np.unique(idx[order], return_index=True)
        for k, part in zip(values, np.split(order, first[1:])):
            tc = self.tcs[int(k)]
            sk = s[part]
            seg = tc.seg
            if tc.seg.kind == 'line' and not tc.is_blend_arc:
                d = tc.end - tc.start
                L = _norm(d)
                P[part] = tc.start + (sk / L if L > 0 else sk * 0.0)[:, None] * d
            else:
                P[part] = seg.position(sk / seg.feed_mm_s)
            # the orientation runs along the source segment (trimmed lines have a constant one)
            u = np.clip((sk + tc.s_offset) / self.task.feeds_mm_s[tc.source], 0.0, None)
            if tc.is_blend_arc:
                u = np.full(sk.shape, self.task.segments[tc.source].duration_s)
            R[part] = np.asarray(tc.ori.rotation(u)).reshape(-1, 3, 3)
        return P, R

    def _poses(self, a, sa, b, sb, vel_a, vel_b) -> PlannedPath:
        P, R = self._eval(a, sa)
        both = np.flatnonzero(b >= 0)
        if both.size:
            Pb, Rb = self._eval(b[both], sb[both])
            P0, R0 = self._eval(b[both], np.zeros(both.size))
            P[both] += Pb - P0  # the displacements of both segments add (tpAddCurrentPos)
            R[both] = R[both] @ np.transpose(R0, (0, 2, 1)) @ Rb
        k = np.arange(a.shape[0])
        speeds = np.stack([vel_a, vel_b], axis=1)
        return PlannedPath(
            self.period_s, k * self.period_s, P, R, speeds[:, 0] + speeds[:, 1], speeds, a, b >= 0, list(self.blends)
        )
