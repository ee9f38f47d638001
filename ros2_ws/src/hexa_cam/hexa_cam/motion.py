"""The timed nominal motion of a milling task (paper §3.2-3.5): the Task, built from the normal form.

A task is a start point and a chain of segments (``hexa_cam.paths``) with their tool
orientations (``hexa_cam.orientation``), feedrates and corner handling, built from the
normal form of the task document (``hexa_cam.document``). Each segment is a curve P_i(u)
in its own local time u in [0, tau_i] at its constant feedrate; the task adds the timing
(``hexa_cam.timing``), a time warp u(t) with speed ratio u' in [0, 1] that starts and ends
the motion at rest and ramps the speed at feed changes and corners *along* the path
(quintic smoothstep, peak tangential acceleration = accel_m_s2), so the geometry never
depends on the timing:

    P(t) = P_i(u),  V = P_i'(u) u',  A = P_i''(u) u'^2 + P_i'(u) u''     (chain rule, exact)

and likewise omega = omega_i(u) u', alpha = alpha_i(u) u'^2 + omega_i(u) u'' for the
orientation.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexa_cam import orientation as orient
from hexa_cam import paths
from hexa_cam.document import (
    BLEND_MAX_TURN_DEG,
    GEOMETRY,
    MIN_SEGMENT_MM,
    ORIENTATION_MATCH_TOL_RAD,
    START_MATCH_TOL_MM,
    Reader,
    apply_feed,
    normalize,
)
from hexa_cam.timing import SMOOTHSTEP_PEAK, Timing, plan, turn_angle, unwarp, warp
from hexa_common.yaml_source import YamlSource

# ========================================================================= building geometry


def _feed_mm_s(feed_m_min: float) -> float:
    return feed_m_min * 1000.0 / 60.0


def _build_segment(r: Reader, spec: dict, path, current: np.ndarray):
    kind = next(k for k in GEOMETRY if k in spec)
    g = spec[kind]
    feed = _feed_mm_s(spec['feed_m_min'])
    gpath = path + (kind,)
    cw = g.get('direction') == 'cw'
    try:
        if kind == 'line':
            seg = paths.Line(current, g['to'], feed)
        elif kind == 'arc':
            if 'sweep_deg' in g:
                seg = paths.Arc.from_sweep(current, g['center'], math.radians(g['sweep_deg']), feed, plane=g['plane'])
            elif 'start_angle_deg' in g:
                seg = paths.Arc.from_angles(
                    g['center'],
                    g['radius'],
                    math.radians(g['start_angle_deg']),
                    math.radians(g['end_angle_deg']),
                    feed,
                    clockwise=cw,
                    plane=g['plane'],
                )
                gap = float(np.linalg.norm(seg.start_mm - current))
                if gap > START_MATCH_TOL_MM:
                    r.fail(
                        gpath,
                        f'the arc starts at {np.round(seg.start_mm, 6).tolist()}, {gap:.6g} mm from '
                        f'where the tool is, {np.round(current, 6).tolist()}',
                        at=gpath + ('start_angle_deg',),
                    )
            elif 'center' in g:
                seg = paths.Arc.from_center(
                    current, g['to'], g['center'], feed, clockwise=cw, plane=g['plane'], turns=g['turns']
                )
            else:
                seg = paths.Arc.from_radius(current, g['to'], g['radius'], feed, clockwise=cw, plane=g['plane'])
        elif kind == 'circle':
            seg = paths.Circle.from_start(current, g['center'], feed, turns=g['turns'], clockwise=cw, plane=g['plane'])
        elif kind == 'helix':
            seg = paths.Helix(g['center'], current, math.radians(g['sweep_deg']), g['rise'], feed, axis=g['axis'])
        elif kind == 'spiral':
            seg = paths.Spiral.from_start_point(
                current,
                g['center'],
                g['end_radius'],
                math.radians(g['sweep_deg']),
                feed,
                plane=g['plane'],
                mode=g['mode'],
            )
        else:
            seg = paths.Spline(np.vstack([current, np.array(g['through'])]), feed)
    except paths.PathError as exc:
        r.fail(gpath, str(exc))
    if not (math.isfinite(seg.length_mm) and seg.length_mm >= MIN_SEGMENT_MM):
        r.fail(gpath, f'the segment has no length ({seg.length_mm:.3g} mm; a segment must move the tool)')
    return seg


def _build_orientation(r: Reader, spec: dict, duration_s: float, path):
    kind = spec['type']
    try:
        if kind == 'constant':
            return orient.ConstantAxis(spec['axis'])
        if kind == 'rotary':
            a0, a1 = (math.radians(x) for x in spec['a_deg'])
            b0, b1 = (math.radians(x) for x in spec['b_deg'])
            return orient.RotaryAB(a0, a1, b0, b1, duration_s)
        if kind == 'axis_angle':
            # Rodrigues about a fixed axis with the angle linear in time (any range, unlike R0 -> R1 forms)
            return orient.FixedAxisRotation(
                spec['axis'], math.radians(spec['from_deg']), math.radians(spec['to_deg']), duration_s
            )
        return orient.Slerp.from_tool_axes(spec['from_axis'], spec['to_axis'], duration_s)
    except orient.OrientationError as exc:
        r.fail(path, str(exc))


def _rotation_gap_rad(R0: np.ndarray, R1: np.ndarray) -> float:
    """Angle of the rotation R0^T R1 (rad), accurate near 0 (from the skew part, not the trace)."""
    D = R0.T @ R1
    s = 0.5 * math.sqrt((D[2, 1] - D[1, 2]) ** 2 + (D[0, 2] - D[2, 0]) ** 2 + (D[1, 0] - D[0, 1]) ** 2)
    c = 0.5 * (np.trace(D) - 1.0)
    return math.atan2(s, c)


def _unit(v) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 and math.isfinite(n) else np.full(3, np.nan)


@dataclass
class _Piece:
    """One built segment with what the timing and the messages need."""

    segment: object
    orientation: object
    orientation_spec: dict
    feed_mm_s: float
    rapid: bool
    kind: str
    origin: str  # 'segments[3]' or the segment's source (e.g. 'part.nc:17')
    doc_index: int


def _blend(r: Reader, pieces: list, radius: float, corner_tol: float) -> list:
    """Replace each line-line corner by a tangent fillet arc of ``radius`` (transition: blend)."""
    n = len(pieces)
    trims = [[0.0, 0.0] for _ in range(n)]
    fillets = {}
    for j in range(1, n):
        a, b = pieces[j - 1], pieces[j]
        phi = turn_angle(a.segment.tangent_end(), b.segment.tangent_start())
        if phi <= corner_tol:
            continue
        pair = f'segments[{a.doc_index}] -> segments[{b.doc_index}]'
        at = ('segments', b.doc_index)
        if a.kind != 'line' or b.kind != 'line':
            r.fail(
                at,
                f'blend is supported between two lines only, not {a.kind} -> {b.kind} ({pair}); use transition: stop',
            )
        if a.orientation_spec['type'] != 'constant' or b.orientation_spec['type'] != 'constant':
            r.fail(at, f'blend needs a constant tool orientation on both lines ({pair}); use transition: stop')
        if math.degrees(phi) > BLEND_MAX_TURN_DEG:
            r.fail(
                at, f'blend cannot round a reversal (turn of {math.degrees(phi):.3f} deg, {pair}); use transition: stop'
            )
        trim = radius * math.tan(phi / 2.0)
        trims[j - 1][1] = trim
        trims[j][0] = trim
        d1, d2 = a.segment.tangent_end(), b.segment.tangent_start()
        normal = _unit(np.cross(d1, d2))
        fillets[j] = (trim, d1, d2, normal, phi)
    if not fillets:
        return pieces
    for i, (t0, t1) in enumerate(trims):
        length = pieces[i].segment.length_mm
        if t0 + t1 > length - MIN_SEGMENT_MM and (t0 or t1):
            r.fail(
                ('segments', pieces[i].doc_index),
                f'blend radius {radius:g} mm trims {t0 + t1:.6g} mm off this line, which is only '
                f'{length:.6g} mm long; use a smaller blend_radius or transition: stop',
            )
    out = []
    current = pieces[0].segment.start_mm
    for i, piece in enumerate(pieces):
        if i in fillets:
            trim, d1, d2, normal, phi = fillets[i]
            prev = pieces[i - 1]
            feed = min(prev.feed_mm_s, piece.feed_mm_s)
            center = current + radius * np.cross(normal, d1)
            try:
                arc = paths.Helix(center, current, phi, 0.0, feed, axis=normal)
            except paths.PathError as exc:
                r.fail(('segments', piece.doc_index), f'blend fillet: {exc}')
            out.append(
                _Piece(
                    arc,
                    prev.orientation,
                    prev.orientation_spec,
                    feed,
                    prev.rapid and piece.rapid,
                    'fillet',
                    f'fillet {prev.origin} -> {piece.origin}',
                    piece.doc_index,
                )
            )
            current = arc.end_mm
        seg = piece.segment
        t0, t1 = trims[i]
        if t0 or t1:
            end = seg.end_mm - t1 * seg.tangent_end()
            seg = paths.Line(current, end, piece.feed_mm_s)
        out.append(
            _Piece(
                seg,
                piece.orientation,
                piece.orientation_spec,
                piece.feed_mm_s,
                piece.rapid,
                piece.kind,
                piece.origin,
                piece.doc_index,
            )
        )
        current = seg.end_mm
    return out


def groups(index: np.ndarray):
    """(value, positions) for each distinct value of an int array, in O(n log n) (not one mask per value)."""
    order = np.argsort(index, kind='stable')
    values, first = np.unique(index[order], return_index=True)
    for k, part in zip(values, np.split(order, first[1:])):
        yield int(k), part


# ================================================================================= the task


@dataclass
class TaskSample:
    """The nominal motion at n times (base frame, mm, s, rad)."""

    t_s: np.ndarray  # (n,)
    position_mm: np.ndarray  # (n, 3)
    velocity_mm_s: np.ndarray  # (n, 3)
    accel_mm_s2: np.ndarray  # (n, 3)
    R: np.ndarray  # (n, 3, 3) platform -> base
    omega_rad_s: np.ndarray  # (n, 3)
    alpha_rad_s2: np.ndarray  # (n, 3)
    segment: np.ndarray  # (n,) int, index into Task.segments
    u: np.ndarray  # (n,) local time of that segment

    # names of hexa/notes/api.md
    @property
    def omega(self):
        return self.omega_rad_s

    @property
    def alpha(self):
        return self.alpha_rad_s2

    @property
    def segment_index(self):
        return self.segment


class Task:
    """A timed milling task (build it with task_from_document / load_task; see the module docstring).

    Attributes: name, source, segments, orientations (one per segment), feeds_mm_s (cruise feed per
    segment), rapid, kinds, origins, T_c_s, chord_mm, accel_mm_s2, transition, corner_tol_rad,
    start_times_s, duration_s, length_mm.
    """

    def __init__(self, document: dict, source: str, pieces: list, timing: Timing):
        self._document = document
        self.source = source
        self.name = document['name']
        self.segments = tuple(p.segment for p in pieces)
        self.orientations = tuple(p.orientation for p in pieces)
        self.feeds_mm_s = np.array([p.feed_mm_s for p in pieces])
        self.rapid = tuple(p.rapid for p in pieces)
        self.kinds = tuple(p.kind for p in pieces)
        #: Segments where the tool cuts: not rapids, not lead moves. Metrics are taken on these.
        self.cutting = tuple(not p.rapid and p.kind != 'lead' for p in pieces)
        self.origins = tuple(p.origin for p in pieces)
        #: Per segment: the G61 / G61.1 / G64 mode the program set for it ({mode, tolerance, naive_tolerance},
        #: docs/task-format.md), None where none was given and on fillets and leads. A CNC mimic reads it.
        self.path_controls = tuple(
            copy.deepcopy(document['segments'][p.doc_index].get('path_control'))
            if p.doc_index >= 0 and p.kind not in ('fillet', 'lead')
            else None
            for p in pieces
        )
        self.T_c_s = document['T_c_ms'] / 1000.0
        self.chord_mm = document['chord_um'] / 1000.0
        self.accel_mm_s2 = document['accel_m_s2'] * 1000.0
        self.transition = document['transition']
        self.corner_tol_rad = math.radians(document['corner_tol_deg'])
        self._timing = timing
        self.start_times_s = timing.t0.copy()
        self.junction_speeds_mm_s = timing.junction_mm_s.copy()
        self.duration_s = timing.duration_s
        self.length_mm = float(sum(s.length_mm for s in self.segments))

    @functools.cached_property
    def junction_positions_mm(self) -> np.ndarray:
        """Where each segment meets the next, (n_segments - 1, 3) (the task is immutable: cached)."""
        return self.evaluate(self.start_times_s[1:]).position_mm

    # -- aliases used across the project
    @property
    def feeds(self) -> np.ndarray:
        """Cruise feedrate of each segment, mm/s (= feeds_mm_s)."""
        return self.feeds_mm_s

    @property
    def accel(self) -> float:
        """Ramp acceleration, mm/s^2 (= accel_mm_s2)."""
        return self.accel_mm_s2

    @property
    def feed_mm_s(self) -> float:
        """The task's cutting feedrate: the top-level one, else the first cutting segment's (mm/s)."""
        if 'feed_m_min' in self._document:
            return _feed_mm_s(self._document['feed_m_min'])
        cutting = [f for f, rapid in zip(self.feeds_mm_s, self.rapid) if not rapid]
        return float(cutting[0] if cutting else self.feeds_mm_s[0])

    @property
    def feed_auto(self) -> bool:
        """The task asks for the highest feed the legs hold (``feed: auto``; hexa_cam.feed_plan.planned)."""
        return self._document.get('feed') == 'auto'

    def __repr__(self):
        return f'Task({self.name!r}, {len(self.segments)} segments, {self.length_mm:.3f} mm, {self.duration_s:.6f} s)'

    # -- documents
    def to_document(self) -> dict:
        """The normal-form task document (JSON-able; docs/task-format.md)."""
        return copy.deepcopy(self._document)

    to_dict = to_document

    @classmethod
    def from_document(cls, doc: dict, source: str = '<document>') -> 'Task':
        return task_from_document(doc, source)

    from_dict = from_document

    # -- evaluation
    def locate(self, t_s):
        """Segment index, local time u, u' and u'' at times t (held at the ends outside [0, duration])."""
        t = np.asarray(t_s, dtype=float).reshape(-1)
        if not np.all(np.isfinite(t)):
            raise ValueError('evaluate: times must be finite')
        tc = np.clip(t, 0.0, self.duration_s)
        i = np.clip(np.searchsorted(self._timing.t0, tc, side='right') - 1, 0, len(self.segments) - 1)
        u, ud, udd = warp(self._timing, i, tc - self._timing.t0[i])
        outside = (t < 0.0) | (t > self.duration_s)
        ud = np.where(outside, 0.0, ud)
        udd = np.where(outside, 0.0, udd)
        return i, u, ud, udd

    def evaluate(self, t_s) -> TaskSample:
        """Nominal pose, velocity, acceleration, rotation and its rates at times t_s (n,)."""
        t = np.asarray(t_s, dtype=float).reshape(-1)
        i, u, ud, udd = self.locate(t)
        n = t.shape[0]
        P = np.empty((n, 3))
        Vu = np.empty((n, 3))
        Au = np.empty((n, 3))
        R = np.empty((n, 3, 3))
        Wu = np.empty((n, 3))
        Lu = np.empty((n, 3))
        for k, m in groups(i):
            uk = u[m]
            seg, ori = self.segments[k], self.orientations[k]
            P[m] = seg.position(uk)
            Vu[m] = seg.velocity(uk)
            Au[m] = seg.acceleration(uk)
            R[m] = ori.rotation(uk)
            Wu[m] = ori.omega(uk)
            Lu[m] = ori.alpha(uk)
        a, b = ud[:, None], udd[:, None]
        return TaskSample(t, P, Vu * a, Au * a * a + Vu * b, R, Wu * a, Lu * a * a + Wu * b, i, u)

    def time_at(self, segment, u) -> np.ndarray:
        """Task time (n,) at which segment ``segment`` (int or (n,)) is at local time u (n,)."""
        u = np.asarray(u, dtype=float).reshape(-1)
        i = np.broadcast_to(np.asarray(segment, dtype=int), u.shape).copy()
        return self._timing.t0[i] + unwarp(self._timing, i, np.clip(u, 0.0, self._timing.tau[i]))

    # -- deviation (paper §4.3-4.4)
    def closest(self, points_mm, t_s):
        """Closest point of the nominal curve to each point, searched on the segment active at t and its
        two neighbours: (distance_mm (n,), time_s (n,), segment (n,))."""
        best, best_seg, best_u = self._closest_local(points_mm, t_s)
        return best, self.time_at(best_seg, best_u), best_seg

    def _closest_local(self, points_mm, t_s, sample=None):
        """(distance_mm, segment, local time u) of the closest nominal point (see closest)."""
        p = np.asarray(points_mm, dtype=float).reshape(-1, 3)
        if sample is not None and sample.t_s.shape == (p.shape[0],) and np.array_equal(sample.t_s, t_s):
            i, u = sample.segment, sample.u
        else:
            t = np.broadcast_to(np.asarray(t_s, dtype=float).reshape(-1), (p.shape[0],))
            i, u, _, _ = self.locate(t)
        n, n_seg = p.shape[0], len(self.segments)
        # Candidates per point, in the order ties are decided: its own segment, the one before
        # (searched from its end), the one after (from its start). One distance call per segment
        # for all the points that need it, whichever their slot.
        rows, slots, segs, guesses = [], [], [], []
        for slot, offset in enumerate((0, -1, 1)):
            j = i + offset
            valid = np.flatnonzero((j >= 0) & (j < n_seg))
            rows.append(valid)
            slots.append(np.full(valid.size, slot))
            segs.append(j[valid])
            guesses.append(
                u[valid] if offset == 0 else (np.zeros(valid.size) if offset > 0 else self._timing.tau[j[valid]])
            )
        rows, slots, segs, guesses = (np.concatenate(a) for a in (rows, slots, segs, guesses))
        dist = np.full((n, 3), np.inf)
        local = np.zeros((n, 3))
        for k, part in groups(segs):
            r, sl = rows[part], slots[part]
            dist[r, sl], local[r, sl] = self.segments[k].distance(p[r], guesses[part])
        dist[np.isnan(dist)] = np.inf  # never chosen (a NaN point stays at inf)
        choice = np.argmin(dist, axis=1)  # the first of equals: own segment, before, after
        at = np.arange(n)
        best = dist[at, choice]
        return best, i + (choice == 2) - (choice == 1), np.where(np.isinf(best), u, local[at, choice])

    def deviation(self, points_mm, t_s, sample: TaskSample | None = None) -> np.ndarray:
        """Distance (mm, (n,)) of each point to the nominal curve (paper §4.3, eq. 45). ``sample``:
        this task's evaluate(t_s), if the caller has it (saves locating t_s again)."""
        # The distance needs no task time: skip inverting the feed ramps (a third of the cost).
        return self._closest_local(points_mm, t_s, sample)[0]

    def closest_time(self, points_mm, t_guess_s) -> np.ndarray:
        """Time of the nominal point closest to each point (minimiser of G(t), eq. 44)."""
        return self.closest(points_mm, t_guess_s)[1]


# ============================================================================ entry points


def _check_orientation_continuity(r: Reader, pieces: list):
    for j in range(1, len(pieces)):
        a, b = pieces[j - 1], pieces[j]
        Ra = np.asarray(a.orientation.rotation(np.array([a.segment.duration_s])))[0]
        Rb = np.asarray(b.orientation.rotation(np.array([0.0])))[0]
        gap = _rotation_gap_rad(Ra, Rb)
        if gap > ORIENTATION_MATCH_TOL_RAD:
            r.fail(
                ('segments', b.doc_index, 'orientation'),
                f'the tool orientation jumps by {math.degrees(gap):.6g} deg from the end of '
                f'segments[{a.doc_index}] (orientation must be continuous; a pure rotation is no segment)',
            )


def build(r: Reader, normal: dict, source: str) -> Task:
    pieces = []
    current = np.array(normal['start'], dtype=float)
    constant = {}  # a constant orientation does not depend on the segment: build each axis once
    for k, spec in enumerate(normal['segments']):
        path = ('segments', k)
        seg = _build_segment(r, spec, path, current)
        o = spec['orientation']
        key = tuple(o['axis']) if o['type'] == 'constant' else None
        if key is not None and key in constant:
            ori = constant[key]
        else:
            ori = _build_orientation(r, o, seg.duration_s, path + ('orientation',))
            if key is not None:
                constant[key] = ori
        kind = next(g for g in GEOMETRY if g in spec)
        origin = spec.get('source', f'segments[{k}]')
        pieces.append(_Piece(seg, ori, spec['orientation'], seg.feed_mm_s, spec['rapid'], kind, origin, k))
        current = seg.end_mm
    _check_orientation_continuity(r, pieces)
    corner_tol = math.radians(normal['corner_tol_deg'])
    if normal['transition'] == 'blend':
        pieces = _blend(r, pieces, normal['blend_radius'], corner_tol)
    if normal.get('lead', 'none') == 'tangent':
        pieces = _add_leads(r, pieces, normal)
    timing = plan([p.segment for p in pieces], normal['accel_m_s2'] * 1000.0, corner_tol)
    if not math.isfinite(timing.duration_s):
        r.fail(('segments',), 'the task has no finite duration')
    return Task(normal, source, pieces, timing)


#: Cruise kept on each lead between the end of the ramp and the cut, so that the ramp's last
#: discontinuity (its snap) lies several path-following intervals before the cut (at 10 ms).
LEAD_CRUISE_S = 0.05


def lead_length_mm(feed_mm_s: float, accel_mm_s2: float) -> float:
    """Lead length: the rest-to-feed quintic ramp (F T_r / 2, T_r = 1.875 F / a) plus LEAD_CRUISE_S."""
    return SMOOTHSTEP_PEAK * feed_mm_s**2 / (2.0 * accel_mm_s2) + feed_mm_s * LEAD_CRUISE_S


def _continuation(seg, d: float, before: bool):
    """The curve of ``seg`` continued by length d before its start or after its end: a planar arc
    goes on along its circle (no curvature jump where the cut starts), anything else along its
    end tangent."""
    if type(seg) in (paths.Arc, paths.Circle) and seg.rise_mm == 0.0:
        step = math.copysign(d / seg.radius_mm, seg.sweep_rad)
        start = seg.start_angle_rad - step if before else seg.end_angle_rad
        return paths.Arc(seg.center_mm, seg.radius_mm, start, step, seg.feed_mm_s, plane=seg.plane)
    if before:
        return paths.Line(seg.start_mm - d * seg.tangent_start(), seg.start_mm, seg.feed_mm_s)
    return paths.Line(seg.end_mm, seg.end_mm + d * seg.tangent_end(), seg.feed_mm_s)


def _add_leads(r: Reader, pieces: list, normal: dict) -> list:
    """Lead-in and lead-out moves (paper §3.2: transitions are not the functional path).

    The tool accelerates from rest on a continuation of the first segment before its start and
    stops on one of the last segment after its end, so the cut itself runs at the feedrate from
    its first point to its last. Lead moves are not cutting: the evaluation skips them.
    """
    first, last = pieces[0], pieces[-1]
    for piece, where in ((first, 'first'), (last, 'last')):
        if piece.orientation_spec['type'] != 'constant':
            r.fail(('lead',), f'lead: tangent needs a constant tool orientation on the {where} segment')
    accel = normal['accel_m_s2'] * 1000.0
    d_in = normal.get('lead_mm') or lead_length_mm(first.feed_mm_s, accel)
    d_out = normal.get('lead_mm') or lead_length_mm(last.feed_mm_s, accel)
    lead_in = _continuation(first.segment, d_in, before=True)
    lead_out = _continuation(last.segment, d_out, before=False)
    return (
        [_Piece(lead_in, first.orientation, first.orientation_spec, first.feed_mm_s, False, 'lead', 'lead-in', -1)]
        + pieces
        + [_Piece(lead_out, last.orientation, last.orientation_spec, last.feed_mm_s, False, 'lead', 'lead-out', -1)]
    )


def _default_name(source: str) -> str:
    if source and not source.startswith('<'):
        stem = Path(source).stem
        if stem:
            return stem
    return 'task'


def from_source(src: YamlSource, source: str, feed_m_min=None, default_name=None) -> Task:
    """The Task of a parsed document: normal form, the feed override if any, then the build."""
    r = Reader(src)
    normal = normalize(r, default_name or _default_name(source))
    return build(r, apply_feed(normal, feed_m_min), source)


def task_from_document(doc: dict, source: str = '<document>') -> Task:
    """Validate a task document (docs/task-format.md) and build the Task; TaskError names the field."""
    return from_source(YamlSource(doc, source, {}), source)
