"""The task document: its limits, its validation and its normal form (docs/task-format.md).

Both front ends stand on this layer: the YAML loader (hexa_cam.task) hands it the parsed
document, the G-code front end (hexa_cam.gcode) the document it translated a program into, and
checks the same limits at the G-code words. ``normalize`` turns a raw document into its normal
form (every default written out, lengths in mm); hexa_cam.motion builds the Task from that.

Every failure is one TaskError line ``source[:line:col]: field.path: what and why``, and carries
its location as attributes too (TaskError.at): a front end maps it to its own source from the
field path and segment index, never from the message text.
"""

from __future__ import annotations

import copy
import math
import numbers

import numpy as np

from hexa_cam.exceptions import TaskError
from hexa_common.yaml_source import YamlSource, number_text

# -------------------------------------------------------------------------------- document defaults
RAPID_M_MIN_DEFAULT = 60.0
ACCEL_M_S2_DEFAULT = 10.0
T_C_MS_DEFAULT = 10.0
CHORD_UM_DEFAULT = 1.0
CORNER_TOL_DEG_DEFAULT = 0.5
INCH_MM = 25.4

# ------------------------------------------------------------------------- sanity bounds on input
MAX_COORD_MM = 1e6  # |coordinate|, after unit conversion
MIN_FEED_M_MIN, MAX_FEED_M_MIN = 1e-3, 1000.0
MIN_ACCEL_M_S2, MAX_ACCEL_M_S2 = 1e-3, 1000.0
MIN_T_C_MS, MAX_T_C_MS = 1e-3, 1000.0
MIN_CHORD_UM, MAX_CHORD_UM = 1e-3, 1e6
MAX_ANGLE_DEG = 360.0 * 1000  # sweeps, orientation angles
MAX_TURNS = 1000
MAX_SPLINE_POINTS = 100_000
# A segment shorter than this is no motion (1 nm): its tangent and its timing are undefined.
MIN_SEGMENT_MM = 1e-6
# The angle form of an arc defines its own start point: it must be where the tool is.
START_MATCH_TOL_MM = 1e-6
# The rotation at a segment's start must equal the previous segment's rotation at its end.
ORIENTATION_MATCH_TOL_RAD = 1e-6
# Blending a reversal (turn of nearly 180 deg) would need an infinite trim.
BLEND_MAX_TURN_DEG = 179.0

GEOMETRY = ('line', 'arc', 'circle', 'helix', 'spiral', 'spline')
_SEGMENT_EXTRAS = ('feed_m_min', 'rapid', 'orientation', 'path_control', 'source')
# G61 / G61.1 / G64: the CNC's path-control mode in effect for a segment (read by a CNC mimic, such as
# hexa_cnc.trajectory_planner; the task's own timing follows `transition`).
PATH_CONTROL_MODES = ('exact_path', 'exact_stop', 'blend')
_TOP_KEYS = (
    'name',
    'units',
    'feed_m_min',
    'feed',
    'rapid_m_min',
    'accel_m_s2',
    'T_c_ms',
    'chord_um',
    'transition',
    'corner_tol_deg',
    'blend_radius',
    'lead',
    'lead_mm',
    'orientation',
    'start',
    'segments',
)
_LEADS = ('none', 'tangent')
_ORIENTATION_KEYS = {
    'constant': ('type', 'axis'),
    'rotary': ('type', 'a_deg', 'b_deg'),
    'axis_angle': ('type', 'axis', 'from_deg', 'to_deg'),
    'slerp': ('type', 'from_axis', 'to_axis'),
}
_ARC_FORMS = {
    'centre': ('to', 'center', 'direction', 'plane', 'turns'),
    'radius': ('to', 'radius', 'direction', 'plane'),
    'sweep': ('center', 'sweep_deg', 'plane'),
    'angles': ('center', 'radius', 'start_angle_deg', 'end_angle_deg', 'direction', 'plane'),
}
_PLANES = ('xy', 'yz', 'zx')
_DIRECTIONS = ('ccw', 'cw')
_SPIRAL_MODES = ('constant_feed', 'constant_angular')


# ====================================================================== reading the document


def _describe(value) -> str:
    if value is None:
        return 'nothing (null)'
    if isinstance(value, (bool, np.bool_)):
        return f'{str(bool(value)).lower()} (a boolean)'
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + '...'
        return f'{text!r} (a string)'
    if isinstance(value, dict):
        return 'a mapping'
    if isinstance(value, (list, tuple)):
        return f'a list of {len(value)}'
    if isinstance(value, numbers.Number):
        return repr(value)
    return f'a {type(value).__name__}'


class Reader:
    """Typed access to the raw document; every failure is one TaskError line at its field."""

    def __init__(self, src: YamlSource):
        self.src = src

    def fail(self, path, message, *, at=None):
        mark = self.src.mark(tuple(at if at is not None else path))
        raise TaskError.at(self.src.filename, path, message, mark)

    def mapping(self, value, path, what='a mapping'):
        if not isinstance(value, dict):
            self.fail(path, f'expected {what}, got {_describe(value)}')
        return value

    def keys(self, m: dict, path, allowed, required=()):
        for key in m:
            if key not in allowed:
                self.fail(path, f'unknown key {key!r} (expected one of {", ".join(allowed)})', at=tuple(path) + (key,))
        for key in required:
            if key not in m:
                self.fail(path, f'missing required key {key!r}')

    def number(self, value, path, *, lo=None, hi=None, lo_open=True, what='a number'):
        if type(value) is float and lo is None and hi is None and math.isfinite(value):
            return value  # the common case, fast
        if isinstance(value, str) and ('e' in value or 'E' in value) and number_text(value) is not None:
            value = number_text(value)  # YAML 1.1 reads '1e3' as text; a user writing it means a number
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            self.fail(path, f'expected {what}, got {_describe(value)}')
        try:
            x = float(value)
        except (OverflowError, ValueError):
            self.fail(path, f'expected {what}, got a number too large')
        if not math.isfinite(x):
            self.fail(path, f'expected a finite number, got {x}')
        if lo is not None and (x <= lo if lo_open else x < lo):
            self.fail(path, f'expected a number {">" if lo_open else ">="} {lo:g}, got {x:g}')
        if hi is not None and x > hi:
            self.fail(path, f'expected a number <= {hi:g}, got {x:g}')
        return x

    def integer(self, value, path, *, lo, hi):
        x = self.number(value, path, what='an integer')
        if x != int(x):
            self.fail(path, f'expected an integer, got {x:g}')
        if not lo <= x <= hi:
            self.fail(path, f'expected an integer in [{lo}, {hi}], got {int(x)}')
        return int(x)

    def numbers(self, value, path, count, what):
        if not isinstance(value, (list, tuple, np.ndarray)):
            self.fail(path, f'expected {what}, got {_describe(value)}')
        if len(value) != count:
            self.fail(path, f'expected {what}, got a list of {len(value)}')
        return [self.number(v, tuple(path) + (k,)) for k, v in enumerate(value)]

    def point(self, value, path, scale):
        xyz = [x * scale for x in self.numbers(value, path, 3, '3 numbers [x, y, z]')]
        for k, x in enumerate(xyz):
            if abs(x) > MAX_COORD_MM:
                self.fail(tuple(path) + (k,), f'coordinate {x:g} mm is beyond +-{MAX_COORD_MM:g} mm')
        return xyz

    def direction(self, value, path):
        v = self.numbers(value, path, 3, '3 numbers [x, y, z]')
        if math.hypot(*v) < 1e-12:
            self.fail(path, 'expected a non-zero direction')
        return v

    def length(self, value, path, scale, *, positive=True, nonzero=False):
        x = self.number(value, path, lo=0.0 if positive else None, lo_open=True) * scale
        if nonzero and x == 0.0:
            self.fail(path, 'expected a non-zero length')
        if abs(x) > MAX_COORD_MM:
            self.fail(path, f'length {x:g} mm is beyond {MAX_COORD_MM:g} mm')
        return x

    def angle(self, value, path, *, nonzero=False):
        x = self.number(value, path, lo=-MAX_ANGLE_DEG, hi=MAX_ANGLE_DEG, lo_open=False)
        if nonzero and x == 0.0:
            self.fail(path, 'expected a non-zero angle')
        return x

    def choice(self, value, path, choices):
        if not isinstance(value, str) or value not in choices:
            self.fail(path, f'expected one of {", ".join(choices)}, got {_describe(value)}')
        return value

    def boolean(self, value, path):
        if not isinstance(value, (bool, np.bool_)):
            self.fail(path, f'expected true or false, got {_describe(value)}')
        return bool(value)

    def text(self, value, path):
        if not isinstance(value, str) or not value.strip():
            self.fail(path, f'expected a non-empty string, got {_describe(value)}')
        return value


# ========================================================================= normal form


def normalize(r: Reader, default_name: str) -> dict:
    """The raw document -> its normal form (docs/task-format.md): defaults written out, mm."""
    doc = r.mapping(r.src.value, (), 'a task mapping with start and segments')
    r.keys(doc, (), _TOP_KEYS, required=('start', 'segments'))
    units = r.choice(doc.get('units', 'mm'), ('units',), ('mm', 'inch'))
    scale = INCH_MM if units == 'inch' else 1.0
    out = {'name': r.text(doc['name'], ('name',)) if 'name' in doc else default_name, 'units': 'mm'}

    def rate(key, lo, hi, default):
        return r.number(doc[key], (key,), lo=lo, hi=hi, lo_open=False) if key in doc else default

    feed = rate('feed_m_min', MIN_FEED_M_MIN, MAX_FEED_M_MIN, None)
    if feed is not None:
        out['feed_m_min'] = feed
    out['rapid_m_min'] = rate('rapid_m_min', MIN_FEED_M_MIN, MAX_FEED_M_MIN, RAPID_M_MIN_DEFAULT)
    out['accel_m_s2'] = rate('accel_m_s2', MIN_ACCEL_M_S2, MAX_ACCEL_M_S2, ACCEL_M_S2_DEFAULT)
    out['T_c_ms'] = rate('T_c_ms', MIN_T_C_MS, MAX_T_C_MS, T_C_MS_DEFAULT)
    out['chord_um'] = rate('chord_um', MIN_CHORD_UM, MAX_CHORD_UM, CHORD_UM_DEFAULT)
    out['transition'] = r.choice(doc.get('transition', 'stop'), ('transition',), ('stop', 'blend'))
    if 'corner_tol_deg' in doc:
        tol = r.number(doc['corner_tol_deg'], ('corner_tol_deg',), lo=0.0, lo_open=False)
        if tol >= 90.0:
            r.fail(('corner_tol_deg',), f'expected an angle below 90 deg, got {tol:g}')
        out['corner_tol_deg'] = tol
    else:
        out['corner_tol_deg'] = CORNER_TOL_DEG_DEFAULT
    if 'blend_radius' in doc:
        out['blend_radius'] = r.length(doc['blend_radius'], ('blend_radius',), scale)
    elif out['transition'] == 'blend':
        r.fail(('transition',), 'transition: blend needs blend_radius (the fillet radius)')
    out['lead'] = r.choice(doc.get('lead', 'none'), ('lead',), _LEADS)
    if 'lead_mm' in doc:
        if out['lead'] == 'none':
            r.fail(('lead_mm',), 'lead_mm needs lead: tangent')
        out['lead_mm'] = r.length(doc['lead_mm'], ('lead_mm',), scale)
    default_orientation = (
        _orientation_spec(r, doc['orientation'], ('orientation',))
        if 'orientation' in doc
        else {'type': 'constant', 'axis': [0.0, 0.0, 1.0]}
    )
    out['orientation'] = default_orientation
    out['start'] = r.point(doc['start'], ('start',), scale)
    items = doc['segments']
    if not isinstance(items, (list, tuple)):
        r.fail(('segments',), f'expected a list of segments, got {_describe(items)}')
    if not items:
        r.fail(('segments',), 'expected at least one segment')
    out['segments'] = [
        _segment_spec(r, item, ('segments', i), scale, out, default_orientation) for i, item in enumerate(items)
    ]
    if 'feed' in doc:
        plan, cap = feed_plan_value(r, doc['feed'], ('feed',))
        if plan == 'auto':
            out = apply_feed(out, cap) if cap is not None else out
            out['feed'] = 'auto'
    return out


#: ``feed:`` of a task: the programmed timing (the default), or the highest feed the legs hold
#: (hexa_cam.feed_plan: planned on the machine the task runs on, never above F).
FEED_PLANS = ('programmed', 'auto')


def feed_plan_value(r: Reader, value, path) -> tuple[str, float | None]:
    """('programmed' | 'auto', F in m/min or None) of a ``feed:`` value: programmed, auto or auto:F
    (auto:F plans under F, as --feed auto:F: every cutting segment's feedrate becomes F)."""
    rule = f'programmed, auto or auto:F (F in m/min, {MIN_FEED_M_MIN:g} to {MAX_FEED_M_MIN:g})'
    why = f'expected {rule}, got {_describe(value)}'
    if not isinstance(value, str):
        r.fail(path, why)
    text = value.strip()
    if text in FEED_PLANS:
        return text, None
    head, sep, rest = text.partition(':')
    if head != 'auto' or not sep:
        r.fail(path, why)
    try:
        cap = float(rest)
    except ValueError:
        r.fail(path, why)
    if not (math.isfinite(cap) and MIN_FEED_M_MIN <= cap <= MAX_FEED_M_MIN):
        r.fail(path, why)
    return 'auto', float(cap)


def _segment_spec(r: Reader, item, path, scale, top, default_orientation) -> dict:
    m = r.mapping(item, path, 'a segment mapping (line:, arc:, circle:, helix:, spiral: or spline:)')
    kinds = [k for k in m if k in GEOMETRY]
    for key in m:
        if key not in GEOMETRY and key not in _SEGMENT_EXTRAS:
            r.fail(
                path, f'unknown key {key!r} (expected one of {", ".join(GEOMETRY + _SEGMENT_EXTRAS)})', at=path + (key,)
            )
    if len(kinds) != 1:
        got = 'none' if not kinds else ' and '.join(kinds)
        r.fail(path, f'expected exactly one of {", ".join(GEOMETRY)}, got {got}')
    kind = kinds[0]
    geometry = _GEOMETRY_READERS[kind](r, m[kind], path + (kind,), scale)
    out = {kind: geometry}
    rapid = r.boolean(m['rapid'], path + ('rapid',)) if 'rapid' in m else False
    if 'feed_m_min' in m:
        feed = r.number(m['feed_m_min'], path + ('feed_m_min',), lo=MIN_FEED_M_MIN, hi=MAX_FEED_M_MIN, lo_open=False)
    elif rapid:
        feed = top['rapid_m_min']
    elif 'feed_m_min' in top:
        feed = top['feed_m_min']
    else:
        r.fail(path, 'no feedrate: give feed_m_min on this segment or at the top level')
    out['feed_m_min'] = feed
    out['rapid'] = rapid
    out['orientation'] = (
        _orientation_spec(r, m['orientation'], path + ('orientation',))
        if 'orientation' in m
        else copy.deepcopy(default_orientation)
    )
    if 'path_control' in m:
        out['path_control'] = _path_control_spec(r, m['path_control'], path + ('path_control',), scale)
    if 'source' in m:
        out['source'] = r.text(m['source'], path + ('source',))
    return out


def _path_control_spec(r: Reader, value, path, scale) -> dict:
    """{mode: exact_path (G61) | exact_stop (G61.1) | blend (G64), tolerance: P, naive_tolerance: Q}."""
    m = r.mapping(value, path, 'a mapping {mode: exact_path | exact_stop | blend, tolerance, naive_tolerance}')
    r.keys(m, path, ('mode', 'tolerance', 'naive_tolerance'), required=('mode',))
    out = {'mode': r.choice(m['mode'], path + ('mode',), PATH_CONTROL_MODES)}
    for key in ('tolerance', 'naive_tolerance'):
        if key in m:
            if out['mode'] != 'blend':
                r.fail(path + (key,), f'{key} goes with mode: blend (G64 P Q), not {out["mode"]}')
            out[key] = r.number(m[key], path + (key,), lo=0.0, lo_open=False) * scale
    return out


def _line_spec(r, value, path, scale):
    m = r.mapping(value, path, 'a mapping {to: [x, y, z]}')
    r.keys(m, path, ('to',), required=('to',))
    return {'to': r.point(m['to'], path + ('to',), scale)}


def _arc_spec(r, value, path, scale):
    m = r.mapping(value, path, 'an arc mapping (see docs/task-format.md)')
    if 'sweep_deg' in m:
        form = 'sweep'
    elif 'start_angle_deg' in m or 'end_angle_deg' in m:
        form = 'angles'
    elif 'center' in m:
        form = 'centre'
    elif 'radius' in m:
        form = 'radius'
    else:
        r.fail(
            path,
            'give center (centre form), radius (R form), sweep_deg (sweep form) or '
            'start_angle_deg/end_angle_deg (angle form)',
        )
    allowed = _ARC_FORMS[form]
    for key in m:
        if key not in allowed:
            r.fail(
                path,
                f'unknown key {key!r} for the {form} form of an arc (expected one of {", ".join(allowed)})',
                at=path + (key,),
            )
    required = {
        'centre': ('to', 'center'),
        'radius': ('to', 'radius'),
        'sweep': ('center', 'sweep_deg'),
        'angles': ('center', 'radius', 'start_angle_deg', 'end_angle_deg'),
    }[form]
    r.keys(m, path, allowed, required)
    out = {}
    if 'to' in m:
        out['to'] = r.point(m['to'], path + ('to',), scale)
    if 'center' in m:
        out['center'] = r.point(m['center'], path + ('center',), scale)
    if 'radius' in m:
        out['radius'] = r.length(m['radius'], path + ('radius',), scale, positive=(form == 'angles'), nonzero=True)
    if form == 'sweep':
        out['sweep_deg'] = r.angle(m['sweep_deg'], path + ('sweep_deg',), nonzero=True)
    if form == 'angles':
        out['start_angle_deg'] = r.angle(m['start_angle_deg'], path + ('start_angle_deg',))
        out['end_angle_deg'] = r.angle(m['end_angle_deg'], path + ('end_angle_deg',))
    if 'direction' in allowed:
        out['direction'] = r.choice(m.get('direction', 'ccw'), path + ('direction',), _DIRECTIONS)
    out['plane'] = r.choice(m.get('plane', 'xy'), path + ('plane',), _PLANES)
    if form == 'centre':
        out['turns'] = r.integer(m['turns'], path + ('turns',), lo=0, hi=MAX_TURNS) if 'turns' in m else 0
    return out


def _circle_spec(r, value, path, scale):
    m = r.mapping(value, path, 'a mapping {center: [x, y, z], turns: 1, direction: ccw, plane: xy}')
    r.keys(m, path, ('center', 'turns', 'direction', 'plane'), required=('center',))
    return {
        'center': r.point(m['center'], path + ('center',), scale),
        'turns': r.number(m['turns'], path + ('turns',), lo=0.0, hi=MAX_TURNS) if 'turns' in m else 1.0,
        'direction': r.choice(m.get('direction', 'ccw'), path + ('direction',), _DIRECTIONS),
        'plane': r.choice(m.get('plane', 'xy'), path + ('plane',), _PLANES),
    }


def _helix_spec(r, value, path, scale):
    m = r.mapping(value, path, 'a mapping {center, sweep_deg, rise, axis}')
    r.keys(m, path, ('center', 'sweep_deg', 'rise', 'axis'), required=('center', 'sweep_deg'))
    return {
        'center': r.point(m['center'], path + ('center',), scale),
        'sweep_deg': r.angle(m['sweep_deg'], path + ('sweep_deg',), nonzero=True),
        'rise': r.length(m['rise'], path + ('rise',), scale, positive=False) if 'rise' in m else 0.0,
        'axis': r.direction(m['axis'], path + ('axis',)) if 'axis' in m else [0.0, 0.0, 1.0],
    }


def _spiral_spec(r, value, path, scale):
    m = r.mapping(value, path, 'a mapping {center, end_radius, sweep_deg, plane, mode}')
    r.keys(
        m, path, ('center', 'end_radius', 'sweep_deg', 'plane', 'mode'), required=('center', 'end_radius', 'sweep_deg')
    )
    out = {
        'center': r.point(m['center'], path + ('center',), scale),
        'end_radius': r.number(m['end_radius'], path + ('end_radius',), lo=0.0, lo_open=False, hi=MAX_COORD_MM / scale)
        * scale,
        'sweep_deg': r.angle(m['sweep_deg'], path + ('sweep_deg',), nonzero=True),
        'plane': r.choice(m.get('plane', 'xy'), path + ('plane',), _PLANES),
        'mode': r.choice(m.get('mode', 'constant_feed'), path + ('mode',), _SPIRAL_MODES),
    }
    if out['mode'] == 'constant_feed' and out['end_radius'] == 0.0:
        r.fail(
            path + ('end_radius',),
            'a constant-feed spiral cannot reach radius 0 (its angular '
            'velocity would be unbounded); stop at a minimum radius',
        )
    return out


def _spline_spec(r, value, path, scale):
    m = r.mapping(value, path, 'a mapping {through: [[x, y, z], ...]}')
    r.keys(m, path, ('through',), required=('through',))
    pts = m['through']
    if not isinstance(pts, (list, tuple)) or not pts:
        r.fail(path + ('through',), f'expected a list of points [[x, y, z], ...], got {_describe(pts)}')
    if len(pts) > MAX_SPLINE_POINTS:
        r.fail(path + ('through',), f'at most {MAX_SPLINE_POINTS} points, got {len(pts)}')
    return {'through': [r.point(p, path + ('through', k), scale) for k, p in enumerate(pts)]}


_GEOMETRY_READERS = {
    'line': _line_spec,
    'arc': _arc_spec,
    'circle': _circle_spec,
    'helix': _helix_spec,
    'spiral': _spiral_spec,
    'spline': _spline_spec,
}


def _orientation_spec(r: Reader, value, path) -> dict:
    m = r.mapping(value, path, 'an orientation mapping {type: constant|rotary|axis_angle|slerp, ...}')
    if 'type' not in m:
        r.fail(path, f"missing required key 'type' (one of {', '.join(_ORIENTATION_KEYS)})")
    kind = r.choice(m['type'], path + ('type',), tuple(_ORIENTATION_KEYS))
    allowed = _ORIENTATION_KEYS[kind]
    required = {'constant': (), 'rotary': (), 'axis_angle': ('axis', 'to_deg'), 'slerp': ('from_axis', 'to_axis')}[kind]
    r.keys(m, path, allowed, required)
    out = {'type': kind}
    if kind == 'constant':
        out['axis'] = r.direction(m['axis'], path + ('axis',)) if 'axis' in m else [0.0, 0.0, 1.0]
    elif kind == 'rotary':
        for key in ('a_deg', 'b_deg'):
            out[key] = (
                [
                    r.angle(v, path + (key, k))
                    for k, v in enumerate(r.numbers(m[key], path + (key,), 2, f'a pair [{key[0]}0, {key[0]}1]'))
                ]
                if key in m
                else [0.0, 0.0]
            )
    elif kind == 'axis_angle':
        out['axis'] = r.direction(m['axis'], path + ('axis',))
        out['from_deg'] = r.angle(m['from_deg'], path + ('from_deg',)) if 'from_deg' in m else 0.0
        out['to_deg'] = r.angle(m['to_deg'], path + ('to_deg',))
    else:
        out['from_axis'] = r.direction(m['from_axis'], path + ('from_axis',))
        out['to_axis'] = r.direction(m['to_axis'], path + ('to_axis',))
    return out


def apply_feed(normal: dict, feed_m_min) -> dict:
    if feed_m_min is None:
        return normal
    if (
        isinstance(feed_m_min, bool)
        or not isinstance(feed_m_min, numbers.Real)
        or not MIN_FEED_M_MIN <= float(feed_m_min) <= MAX_FEED_M_MIN
    ):
        raise TaskError(
            f'feed_m_min: expected a feedrate in [{MIN_FEED_M_MIN:g}, {MAX_FEED_M_MIN:g}] m/min, got {feed_m_min!r}'
        )
    out = copy.deepcopy(normal)
    out['feed_m_min'] = float(feed_m_min)
    for seg in out['segments']:
        if not seg['rapid']:
            seg['feed_m_min'] = float(feed_m_min)
    return out
