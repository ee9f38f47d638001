"""hexa_cam.gcode_writer: a task written as G-code reads back through hexa's own front end
(hexa_cam.gcode, the independent oracle here) as the same geometry, within 1e-6 mm."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexa_cam.exceptions import TaskError
from hexa_cam.gcode import parse_gcode
from hexa_cam.gcode_writer import GcodeWriteError, task_to_gcode, write_gcode
from hexa_cam.task import builtin_tasks, load_task, task_from_document, task_from_yaml

TOL_MM = 1e-6
ROT_TOL = 1e-9
FRACTIONS = np.linspace(0.0, 1.0, 41)


def _read_back(task):
    text = task_to_gcode(task)
    return text, parse_gcode(text, 'written.ngc', rapid_m_min=task.to_document()['rapid_m_min'])


def _same_geometry(a, b):
    """Max position (mm) and rotation-entry differences over every segment, at the same fractions of
    each segment's local time; the kinds of moves (rapid or not) must match too."""
    assert len(a.segments) == len(b.segments)
    assert a.rapid == b.rapid
    dp = dr = 0.0
    for s1, s2, o1, o2 in zip(a.segments, b.segments, a.orientations, b.orientations):
        u1, u2 = FRACTIONS * s1.duration_s, FRACTIONS * s2.duration_s
        dp = max(dp, float(np.abs(s1.position(u1) - s2.position(u2)).max()))
        dr = max(dr, float(np.abs(o1.rotation(u1) - o2.rotation(u2)).max()))
        assert s1.length_mm == pytest.approx(s2.length_mm, abs=TOL_MM)
    return dp, dr


@pytest.mark.parametrize('name', builtin_tasks())
def test_builtin_tasks_round_trip(name):
    task = load_task(name)
    text, back = _read_back(task)
    dp, dr = _same_geometry(task, back)
    assert dp <= TOL_MM and dr <= ROT_TOL, (dp, dr)
    assert text.rstrip().endswith('M2')
    assert back.segments[0].start_mm.tolist() == pytest.approx(task.segments[0].start_mm.tolist(), abs=TOL_MM)


def test_paper_line_program_is_what_a_controller_reads():
    # The lead-in, the cut and the lead-out along y = 20, z = 1200 at 30 m/min (30000 mm/min).
    lines = task_to_gcode(load_task('paper-line')).splitlines()
    moves = [ln for ln in lines if ln.startswith(('G0', 'G1'))]
    assert moves[0].startswith('G0 X') and 'Y20 Z1200' in moves[0]
    assert moves[1].startswith('G1 ') and 'F30000' in moves[1]
    assert moves[2].split()[:4] == ['G1', 'X1500', 'Y20', 'Z1200']
    assert lines[-1] == 'M2'


TILTED = """
name: tilted
feed_m_min: 6
start: [0, 0, 1000]
segments:
  - line: {to: [100, 0, 1000]}
    orientation: {type: rotary, a_deg: [0, 10], b_deg: [0, -5]}
  - arc: {to: [100, 0, 1040], center: [100, 0, 1020], direction: cw, plane: yz}
    orientation: {type: rotary, a_deg: [10, 10], b_deg: [-5, -5]}
  - helix: {center: [60, 0, 1040], sweep_deg: -400, rise: -15, axis: [0, -1, 0]}
    orientation: {type: rotary, a_deg: [10, 0], b_deg: [-5, 0]}
  - line: {to: [0, 0, 1100]}
    rapid: true
"""


def test_five_axis_arcs_in_every_plane_and_helices_about_negative_axes():
    task = task_from_yaml(TILTED, 'tilted.yaml')
    text, back = _read_back(task)
    assert 'G19 G2' in text and 'G18' in text and 'A10' in text and 'B-5' in text
    dp, dr = _same_geometry(task, back)
    assert dp <= TOL_MM and dr <= ROT_TOL, (dp, dr)


def test_constant_tilt_about_x_is_an_a_word():
    s = math.sin(math.radians(20.0))
    doc = {
        'name': 'tilt',
        'feed_m_min': 3,
        'orientation': {'type': 'constant', 'axis': [0.0, -s, math.cos(math.radians(20.0))]},
        'start': [0, 0, 1000],
        'segments': [{'line': {'to': [50, 0, 1000]}}],
    }
    task = task_from_document(doc)
    text, back = _read_back(task)
    assert ' A20' in text
    dp, dr = _same_geometry(task, back)
    assert dp <= TOL_MM and dr <= ROT_TOL


@pytest.mark.parametrize(
    ('segment', 'words'),
    [
        ({'spiral': {'center': [0, 0, 1000], 'end_radius': 5, 'sweep_deg': 720}}, ['segments[1]', 'spiral']),
        ({'spline': {'through': [[20, 5, 1000], [30, 0, 1000]]}}, ['segments[1]', 'spline']),
        (
            {'helix': {'center': [0, 0, 1000], 'sweep_deg': 90, 'rise': 1, 'axis': [0, 1, 1]}},
            ['segments[1]', 'not X, Y or Z'],
        ),
        (
            {'line': {'to': [20, 20, 1000]}, 'orientation': {'type': 'axis_angle', 'axis': [0, 0, 1], 'to_deg': 30}},
            ['segments[1]', 'about z'],
        ),
    ],
)
def test_what_g_code_cannot_express_is_refused_in_one_line_naming_the_segment(segment, words):
    doc = {
        'name': 'refused',
        'feed_m_min': 3,
        'start': [10, 0, 1000],
        'transition': 'stop',
        'segments': [{'line': {'to': [20, 0, 1000]}}, segment],
    }
    task = task_from_document(doc, 'refused.yaml')
    with pytest.raises(GcodeWriteError) as err:
        task_to_gcode(task)
    message = str(err.value)
    assert '\n' not in message and message.startswith('refused.yaml: ')
    for w in words:
        assert w in message
    assert isinstance(err.value, TaskError)


def test_write_gcode_writes_the_program(tmp_path):
    task = load_task('pocket')
    path = write_gcode(task, tmp_path / 'pocket.ngc')
    assert path.read_text() == task_to_gcode(task)


# -- property: random chains of lines and arcs (every plane, helical, multi-turn), tilted by A/B

_coord = st.floats(-200.0, 200.0, allow_nan=False).map(lambda x: round(x, 3))
_step = st.tuples(_coord, _coord, _coord).filter(lambda p: math.dist(p, (0, 0, 0)) > 1.0)


@st.composite
def _tasks(draw):
    position = np.array([0.0, 0.0, 1000.0])
    a = b = 0.0
    segments = []
    for _ in range(draw(st.integers(1, 6))):
        a1 = draw(st.floats(-30, 30).map(lambda x: round(x, 4)))
        b1 = draw(st.floats(-30, 30).map(lambda x: round(x, 4)))
        ori = {'type': 'rotary', 'a_deg': [a, a1], 'b_deg': [b, b1]}
        if draw(st.booleans()):
            step = np.array(draw(_step))
            position = position + step
            spec = {'line': {'to': position.tolist()}}
        else:
            plane = draw(st.sampled_from(['xy', 'yz', 'zx']))
            radius = draw(st.floats(2.0, 100.0))
            sweep = draw(st.floats(20.0, 900.0)) * draw(st.sampled_from([-1, 1]))
            spec = {
                'arc': {
                    'center': (position + radius * np.array(_radial(plane))).tolist(),
                    'sweep_deg': sweep,
                    'plane': plane,
                }
            }
        spec['orientation'] = ori
        if draw(st.booleans()):
            spec['feed_m_min'] = draw(st.sampled_from([1.0, 2.5, 7.0]))
        segments.append(spec)
        a, b = a1, b1
        if 'arc' in spec:
            built = task_from_document(
                {'name': 't', 'feed_m_min': 2, 'start': [0, 0, 1000], 'transition': 'stop', 'segments': segments}
            )
            position = built.segments[-1].end_mm.copy()
    return {'name': 'random', 'feed_m_min': 2, 'start': [0, 0, 1000], 'transition': 'stop', 'segments': segments}


def _radial(plane):
    return {'xy': (1.0, 0.0, 0.0), 'yz': (0.0, 1.0, 0.0), 'zx': (0.0, 0.0, 1.0)}[plane]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_tasks())
def test_random_tasks_round_trip(doc):
    task = task_from_document(doc)
    try:
        text, back = _read_back(task)
    except GcodeWriteError as exc:
        # only an arc within G-code's full-circle tolerance of a whole turn may be refused
        assert 'full circle' in str(exc)
        return
    dp, dr = _same_geometry(task, back)
    assert dp <= TOL_MM and dr <= ROT_TOL, (dp, dr, text)
