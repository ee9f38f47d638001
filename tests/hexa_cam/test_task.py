"""hexa_cam.task: the task document, its validation and the timed nominal motion."""

import copy
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexa_cam.motion import LEAD_CRUISE_S, lead_length_mm
from hexa_cam.task import (
    Task,
    TaskError,
    builtin_task_text,
    builtin_tasks,
    load_task,
    task_from_document,
    task_from_yaml,
)
from hexa_cam.timing import SMOOTHSTEP_PEAK

F30 = 500.0  # 30 m/min in mm/s
A10 = 10_000.0  # 10 m/s^2 in mm/s^2


def line_doc(**top):
    doc = {'name': 't', 'feed_m_min': 30, 'start': [0, 0, 0], 'segments': [{'line': {'to': [100, 0, 0]}}]}
    doc.update(top)
    return doc


def dense(task, n=20001):
    return np.linspace(0.0, task.duration_s, n)


def tangential_accel(sample):
    v = sample.velocity_mm_s
    speed = np.linalg.norm(v, axis=1)
    moving = speed > 1e-9 * max(speed.max(), 1.0)
    out = np.zeros(speed.shape)
    out[moving] = np.einsum('ij,ij->i', sample.accel_mm_s2[moving], v[moving]) / speed[moving]
    return out


# ================================================================================ loading


def test_builtins_are_listed_and_load():
    names = builtin_tasks()
    assert {'paper-line', 'paper-arc', 'pocket', 'helix'} <= set(names)
    for name in names:
        task = load_task(name)
        assert task.name == name
        assert task.duration_s > 0 and task.length_mm > 0
        assert task.source == f'{name}.yaml'


def test_paper_line_is_the_papers_line():
    task = load_task('paper-line')
    assert task.kinds == ('lead', 'line', 'lead') and task.cutting == (False, True, False)
    cut = task.segments[1]
    assert cut.length_mm == 1000.0
    assert_allclose([cut.start_mm, cut.end_mm], [[500, 20, 1200], [1500, 20, 1200]], atol=1e-12)
    assert_allclose(task.feeds_mm_s, [F30] * 3, rtol=1e-15)
    # the lead-in ramps up over T_r = F 1.875 / a, then cruises LEAD_CRUISE_S before the cut
    ramp = F30 * SMOOTHSTEP_PEAK / A10
    assert ramp == pytest.approx(0.09375, rel=1e-15)
    lead = lead_length_mm(F30, A10)
    assert lead == pytest.approx(F30 * ramp / 2 + F30 * LEAD_CRUISE_S, rel=1e-15)
    assert task.length_mm == pytest.approx(1000.0 + 2 * lead, rel=1e-14)
    assert task.duration_s == pytest.approx(task.length_mm / F30 + ramp, rel=1e-14)
    # the cut starts and ends at the feedrate: the ramps are on the leads
    t_cut = task.start_times_s[1], task.start_times_s[2]
    s = task.evaluate(np.array(t_cut))
    assert_allclose(s.position_mm, [[500, 20, 1200], [1500, 20, 1200]], atol=1e-9)
    assert_allclose(np.linalg.norm(s.velocity_mm_s, axis=1), F30, rtol=1e-12)
    assert_allclose(s.R, np.broadcast_to(np.eye(3), (2, 3, 3)), atol=1e-15)
    rest = task.evaluate(np.array([0.0, task.duration_s]))
    assert_allclose(rest.velocity_mm_s, 0.0, atol=1e-9)


def test_paper_arc_is_the_papers_arc():
    task = load_task('paper-arc')
    cut = task.segments[1]
    assert cut.length_mm == pytest.approx(250.0 * math.pi, rel=1e-14)
    # the leads go on along the same circle: no curvature jump where the cut starts or ends
    s = task.evaluate(dense(task, 2001))
    radius = np.linalg.norm(s.position_mm - [100, 100, 700], axis=1)
    assert_allclose(radius, 500.0, rtol=1e-13)
    assert_allclose(s.position_mm[:, 2], 700.0, atol=1e-12)
    t0, t1 = task.start_times_s[1], task.start_times_s[2]
    ends = task.evaluate(np.array([t0, t1])).position_mm
    assert_allclose(ends, [[100, 600, 700], [-400, 100, 700]], atol=1e-9)
    # counter-clockwise: the middle of the cut is at 135 deg
    mid = task.evaluate([(t0 + t1) / 2]).position_mm[0]
    assert_allclose(mid, [100 + 500 * math.cos(0.75 * math.pi), 100 + 500 * math.sin(0.75 * math.pi), 700], atol=1e-9)


def test_lead_none_keeps_the_ramps_on_the_path():
    text = builtin_task_text('paper-line').replace('lead: tangent', 'lead: none')
    task = task_from_yaml(text, 'paper-line.yaml')
    assert task.kinds == ('line',) and task.cutting == (True,)
    assert task.duration_s == pytest.approx(1000.0 / F30 + F30 * SMOOTHSTEP_PEAK / A10, rel=1e-14)
    with pytest.raises(TaskError, match='lead_mm needs lead: tangent'):
        task_from_yaml(text + 'lead_mm: 5\n', 'paper-line.yaml')


def test_feed_override_changes_cutting_feeds_only():
    task = load_task('paper-arc', feed_m_min=45)
    assert_allclose(task.feeds_mm_s, [750.0] * 3, rtol=1e-15)
    speed = np.linalg.norm(task.evaluate([task.duration_s / 2]).velocity_mm_s, axis=1)
    assert_allclose(speed, 750.0, rtol=1e-12)
    pocket = load_task('pocket', feed_m_min=20)
    feeds = dict(zip(range(10), pocket.feeds_mm_s))
    assert_allclose([feeds[k] for k in range(9)], 20_000 / 60, rtol=1e-15)
    assert feeds[9] == pytest.approx(60_000 / 60)  # the rapid retract keeps rapid_m_min
    with pytest.raises(TaskError, match='feed_m_min'):
        load_task('paper-line', feed_m_min=-1)


def test_yaml_file_and_inch_units(tmp_path):
    path = tmp_path / 'slot.yaml'
    path.write_text('units: inch\nfeed_m_min: 1\nstart: [0, 0, 0]\nsegments:\n  - line: {to: [2, 0, 0]}\n')
    task = load_task(path)
    assert task.name == 'slot'
    assert task.length_mm == pytest.approx(50.8, rel=1e-15)
    doc = task.to_document()
    assert doc['units'] == 'mm' and doc['segments'][0]['line']['to'] == [50.8, 0.0, 0.0]


def test_unknown_names_and_types():
    with pytest.raises(TaskError, match='no such task'):
        load_task('no-such-task')
    with pytest.raises(TaskError, match='unknown task file type'):
        load_task(__file__)
    with pytest.raises(TaskError, match='no such built-in task'):
        builtin_task_text('nope')


# ============================================================================ validation

BAD_DOCUMENTS = [
    (lambda d: d.pop('start'), "bad.yaml: missing required key 'start'"),
    (lambda d: d.update(feedrate=3), "unknown key 'feedrate'"),
    (lambda d: d.update(feed_m_min='fast'), "feed_m_min: expected a number, got 'fast' (a string)"),
    (lambda d: d.update(feed_m_min=float('nan')), 'feed_m_min: expected a finite number, got nan'),
    (lambda d: d.update(feed_m_min=-3), 'feed_m_min: expected a number >= 0.001, got -3'),
    (lambda d: d.update(accel_m_s2=True), 'accel_m_s2: expected a number, got true (a boolean)'),
    (lambda d: d.update(start=[0, 0]), 'start: expected 3 numbers [x, y, z], got a list of 2'),
    (lambda d: d.update(start=[0, None, 0]), 'start[1]: expected a number, got nothing (null)'),
    (lambda d: d.update(start=[0, 0, 1e9]), 'start[2]: coordinate 1e+09 mm is beyond'),
    (lambda d: d.update(units='furlong'), 'units: expected one of mm, inch'),
    (lambda d: d.update(transition='round'), 'transition: expected one of stop, blend'),
    (lambda d: d.update(transition='blend'), 'transition: transition: blend needs blend_radius'),
    (lambda d: d.update(segments=[]), 'segments: expected at least one segment'),
    (lambda d: d.update(segments={'line': {}}), 'segments: expected a list of segments, got a mapping'),
    (lambda d: d['segments'].append(7), 'segments[1]: expected a segment mapping'),
    (lambda d: d['segments'].append({'lin': {'to': [1, 2, 3]}}), "segments[1]: unknown key 'lin'"),
    (
        lambda d: d['segments'].append({'line': {'to': [1, 2, 3]}, 'arc': {}}),
        'segments[1]: expected exactly one of line, arc, circle, helix, spiral, spline, got line and arc',
    ),
    (lambda d: d['segments'].append({'feed_m_min': 3}), 'segments[1]: expected exactly one of'),
    (lambda d: d['segments'].append({'line': {'to': [1, 2, 3], 'via': 1}}), "segments[1].line: unknown key 'via'"),
    (lambda d: d['segments'].append({'line': {'to': [100, 0, 0]}}), 'segments[1].line: line: start and end are'),
    (
        lambda d: d['segments'].append({'arc': {'to': [0, 0, 0], 'center': [1, 2]}}),
        'segments[1].arc.center: expected 3 numbers [x, y, z], got a list of 2',
    ),
    (
        lambda d: d['segments'].append({'arc': {'to': [0, 0, 0], 'center': [50, 0, 0], 'plane': 'xz'}}),
        'segments[1].arc.plane: expected one of xy, yz, zx',
    ),
    (
        lambda d: d['segments'].append({'arc': {'to': [0, 0, 0], 'center': [50, 0, 0], 'turns': 1.5}}),
        'segments[1].arc.turns: expected an integer, got 1.5',
    ),
    (
        lambda d: d['segments'].append({'arc': {'to': [0, 20, 0], 'center': [50, 0, 0]}}),
        'segments[1].arc: arc: end point',
    ),
    (
        lambda d: d['segments'].append({'arc': {'to': [0, 20, 0], 'radius': 50, 'turns': 1}}),
        "segments[1].arc: unknown key 'turns' for the radius form",
    ),
    (lambda d: d['segments'].append({'arc': {'to': [0, 20, 0]}}), 'segments[1].arc: give center'),
    (
        lambda d: d['segments'].append(
            {'arc': {'center': [50, 0, 0], 'radius': 10, 'start_angle_deg': 0, 'end_angle_deg': 90}}
        ),
        'segments[1].arc: the arc starts at [60.0, 0.0, 0.0]',
    ),
    (
        lambda d: d['segments'].append({'spiral': {'center': [150, 0, 0], 'end_radius': 0, 'sweep_deg': 90}}),
        'segments[1].spiral.end_radius: a constant-feed spiral cannot reach radius 0',
    ),
    (lambda d: d['segments'].append({'spline': {'through': []}}), 'segments[1].spline.through: expected a list'),
    (
        lambda d: d['segments'].append({'line': {'to': [0, 0, 0]}, 'rapid': 'yes'}),
        "segments[1].rapid: expected true or false, got 'yes' (a string)",
    ),
    (lambda d: d['segments'][0].update(source=''), 'segments[0].source: expected a non-empty string'),
    (lambda d: d.update(orientation={'type': 'euler'}), 'orientation.type: expected one of constant, rotary'),
    (lambda d: d.update(orientation={'axis': [0, 0, 1]}), "orientation: missing required key 'type'"),
    (
        lambda d: d.update(orientation={'type': 'constant', 'axis': [0, 0, 0]}),
        'orientation.axis: expected a non-zero direction',
    ),
    (
        lambda d: d.update(orientation={'type': 'slerp', 'from_axis': [0, 0, 1]}),
        "orientation: missing required key 'to_axis'",
    ),
    (
        lambda d: d.update(orientation={'type': 'rotary', 'a_deg': [0, 1, 2]}),
        'orientation.a_deg: expected a pair [a0, a1], got a list of 3',
    ),
    (
        lambda d: d['segments'].append(
            {'line': {'to': [0, 0, 0]}, 'orientation': {'type': 'constant', 'axis': [1, 0, 0]}}
        ),
        'segments[1].orientation: the tool orientation jumps by 90 deg',
    ),
    (
        lambda d: (
            d.pop('feed_m_min'),
            d['segments'][0].update(feed_m_min=3),
            d['segments'].append({'line': {'to': [0, 0, 0]}}),
        ),
        'segments[1]: no feedrate: give feed_m_min on this segment or at the top level',
    ),
]


@pytest.mark.parametrize('mutate, expected', BAD_DOCUMENTS)
def test_bad_documents_give_one_line_naming_the_field(mutate, expected):
    doc = line_doc()
    mutate(doc)
    with pytest.raises(TaskError) as info:
        task_from_document(doc, 'bad.yaml')
    message = str(info.value)
    assert '\n' not in message
    assert message.startswith('bad.yaml: ')
    assert expected in message, message


def test_bad_root_and_blend_pairs():
    with pytest.raises(TaskError, match=r'^<document>: expected a task mapping'):
        task_from_document([1, 2])
    doc = line_doc(transition='blend', blend_radius=5)
    doc['segments'].append({'arc': {'center': [150, 0, 0], 'sweep_deg': 90}})  # starts along -y
    with pytest.raises(
        TaskError,
        match=r'segments\[1\]: blend is supported between two lines only, '
        r'not line -> arc',
    ):
        task_from_document(doc)
    doc = line_doc(transition='blend', blend_radius=500)
    doc['segments'].append({'line': {'to': [100, 100, 0]}})
    with pytest.raises(TaskError, match=r'segments\[0\]: blend radius 500 mm trims 500 mm off this line'):
        task_from_document(doc)


YAML_TEXT = """name: t
feed_m_min: 30
start: [0, 0, 0]
segments:
  - line: {to: [100, 0, 0]}
  - arc: {to: [0, 0, 0], center: [1, 2]}
"""


def test_yaml_errors_carry_line_and_column():
    with pytest.raises(TaskError) as info:
        task_from_yaml(YAML_TEXT, 'pocket.yaml')
    assert str(info.value) == 'pocket.yaml:6:34: segments[1].arc.center: expected 3 numbers [x, y, z], got a list of 2'
    with pytest.raises(TaskError, match=r'^pocket.yaml:5:10: segments\[0\]: unknown key \'lin\''):
        task_from_yaml(YAML_TEXT.replace('line', 'lin'), 'pocket.yaml')
    with pytest.raises(TaskError, match=r'^pocket.yaml:2:1: invalid YAML'):
        task_from_yaml('a: 1\n- b\n', 'pocket.yaml')
    with pytest.raises(TaskError, match=r"^pocket.yaml:4:3: duplicate key 'c'"):
        task_from_yaml('a: 1\nb:\n  c: 2\n  c: 3\n', 'pocket.yaml')
    # YAML 1.1 reads 1e3 as text; the loader takes it as the number the user meant
    assert task_from_yaml(
        YAML_TEXT.replace('30', '3e1').replace('  - arc: {to: [0, 0, 0], center: [1, 2]}\n', '')
    ).feeds_mm_s[0] == pytest.approx(F30)


# ================================================================================ timing


def test_starts_and_ends_at_rest():
    for name in builtin_tasks():
        task = load_task(name)
        s = task.evaluate([0.0, task.duration_s])
        assert_allclose(s.velocity_mm_s, 0.0, atol=1e-12)
        assert_allclose(s.accel_mm_s2, 0.0, atol=1e-9)
        assert_allclose(s.omega_rad_s, 0.0, atol=1e-15)
        assert_allclose(s.alpha_rad_s2, 0.0, atol=1e-15)


def test_holds_start_and_end_pose_outside():
    task = load_task('paper-arc')
    s = task.evaluate([-1.0, -1e-9, task.duration_s + 1e-9, task.duration_s + 5.0])
    start, end = task.evaluate([0.0, task.duration_s]).position_mm
    assert_allclose(s.position_mm[:2], [start, start], atol=0)
    assert_allclose(s.position_mm[2:], [end, end], atol=0)
    assert np.all(s.velocity_mm_s == 0.0) and np.all(s.accel_mm_s2 == 0.0)
    assert list(s.segment) == [0, 0, 2, 2]  # held on the lead-in before, on the lead-out after


def test_cruise_speed_is_the_feedrate():
    line = load_task('paper-line')
    ramp = F30 * SMOOTHSTEP_PEAK / A10
    t = np.linspace(ramp, line.duration_s - ramp, 1001)
    assert_allclose(np.linalg.norm(line.evaluate(t).velocity_mm_s, axis=1), F30, rtol=1e-13)
    arc = load_task('paper-arc', feed_m_min=60)
    ramp = 1000.0 * SMOOTHSTEP_PEAK / A10
    t = np.linspace(ramp, arc.duration_s - ramp, 1001)
    s = arc.evaluate(t)
    assert_allclose(np.linalg.norm(s.velocity_mm_s, axis=1), 1000.0, rtol=1e-13)
    # at constant feed on the arc the acceleration is centripetal, F^2 / R
    assert_allclose(np.linalg.norm(s.accel_mm_s2, axis=1), 1000.0**2 / 500.0, rtol=1e-12)


def _curvature_jumps(task):
    """Task times of junctions where the curvature changes (there A legitimately jumps)."""
    out = []
    for j in range(1, len(task.segments)):
        if task.junction_speeds_mm_s[j] > 0 and task.kinds[j - 1] != task.kinds[j]:
            out.append(task.start_times_s[j])
    return np.array(out)


@pytest.mark.parametrize('name', ['paper-line', 'paper-arc', 'pocket', 'helix', 'feed-change'])
def test_velocity_and_acceleration_are_the_derivatives(name):
    if name == 'feed-change':
        doc = line_doc()
        doc['segments'] += [
            {'line': {'to': [200, 0, 0]}, 'feed_m_min': 12},
            {'line': {'to': [260, 0, 0]}, 'feed_m_min': 40},
        ]
        task = task_from_document(doc)
    else:
        task = load_task(name)
    h = 1e-6
    t = np.concatenate(
        [np.linspace(2 * h, task.duration_s - 2 * h, 4001), task.start_times_s[1:] + 0.0, task.start_times_s[1:] + 3e-4]
    )
    jumps = _curvature_jumps(task)
    if jumps.size:
        t = t[np.min(np.abs(t[:, None] - jumps[None, :]), axis=1) > 3 * h]
    s = task.evaluate(t)
    p_plus, p_minus = task.evaluate(t + h), task.evaluate(t - h)
    v_fd = (p_plus.position_mm - p_minus.position_mm) / (2 * h)
    a_fd = (p_plus.velocity_mm_s - p_minus.velocity_mm_s) / (2 * h)
    scale_v = np.abs(s.velocity_mm_s).max()
    scale_a = np.abs(s.accel_mm_s2).max()
    assert_allclose(s.velocity_mm_s, v_fd, rtol=0, atol=1e-6 * scale_v)
    assert_allclose(s.accel_mm_s2, a_fd, rtol=0, atol=1e-5 * scale_a)


def test_stop_at_corners_and_no_ramp_at_tangent_junctions():
    task = load_task('pocket')
    speeds = task.junction_speeds_mm_s
    feed = 10_000 / 60
    assert speeds[0] == 0 and speeds[-1] == 0
    assert speeds[1] == 0.0 and speeds[9] == 0.0  # plunge -> contour, contour -> retract: corners
    assert_allclose(speeds[2:9], feed, rtol=1e-15)  # line <-> arc, all tangent, same feed
    s = task.evaluate(task.start_times_s[[1, 9]])
    assert_allclose(s.velocity_mm_s, 0.0, atol=1e-12)
    assert_allclose(s.accel_mm_s2, 0.0, atol=1e-9)
    assert_allclose(s.position_mm, [[-80, -60, 1000], [-80, -60, 1000]], atol=1e-9)
    # the whole contour (segments 2..7 are entered and left at full speed) runs at the feed
    t = np.linspace(task.start_times_s[2], task.start_times_s[8], 2001)
    assert_allclose(np.linalg.norm(task.evaluate(t).velocity_mm_s, axis=1), feed, rtol=1e-12)


def test_feed_change_ramps_between_speed_ratios():
    doc = line_doc()
    doc['segments'].append({'line': {'to': [300, 0, 0]}, 'feed_m_min': 15})
    task = task_from_document(doc)
    assert_allclose(task.junction_speeds_mm_s, [0, 250, 0], atol=1e-12)
    # the faster side ramps: segment 0 decelerates from 500 to 250 before the junction,
    # segment 1 starts cruising at its own feed
    t1 = task.start_times_s[1]
    ramp = (F30 - 250.0) * SMOOTHSTEP_PEAK / A10
    before = task.evaluate(np.linspace(t1 - ramp, t1, 501))
    speed = np.linalg.norm(before.velocity_mm_s, axis=1)
    assert speed[0] == pytest.approx(F30, rel=1e-12) and speed[-1] == pytest.approx(250.0, rel=1e-12)
    assert np.all(np.diff(speed) <= 1e-9)
    after = task.evaluate(np.linspace(t1, t1 + 0.2, 501))
    assert_allclose(np.linalg.norm(after.velocity_mm_s, axis=1), 250.0, rtol=1e-12)


def test_peak_tangential_acceleration_is_accel():
    for task in [load_task(n) for n in builtin_tasks()] + [load_task('paper-line', feed_m_min=60)]:
        a_t = tangential_accel(task.evaluate(dense(task, 200_001)))
        accel = task.accel_mm_s2
        assert np.abs(a_t).max() <= accel * (1 + 1e-6), task.name
        assert np.abs(a_t).max() >= accel * (1 - 1e-6), task.name  # the ramps do use it


def test_short_segment_gets_a_lower_peak():
    doc = line_doc()
    doc['segments'][0]['line']['to'] = [10, 0, 0]  # a full ramp to 500 mm/s needs 23.4 mm
    task = task_from_document(doc)
    s = task.evaluate(dense(task, 100_001))
    peak = math.sqrt(A10 * 10.0 / SMOOTHSTEP_PEAK)  # v_p^2 = (2 a L / 1.875 + v_in^2 + v_out^2) / 2
    assert np.linalg.norm(s.velocity_mm_s, axis=1).max() == pytest.approx(peak, rel=1e-8)
    assert np.abs(tangential_accel(s)).max() <= A10 * (1 + 1e-6)
    assert task.duration_s == pytest.approx(2 * 2 * 5.0 / peak, rel=1e-12)  # two ramps, mean speed peak/2


def test_chain_of_short_tangent_segments_never_exceeds_accel():
    doc = line_doc()
    doc['segments'] = [{'line': {'to': [k * 2.0, 0, 0]}} for k in range(1, 40)]
    task = task_from_document(doc)
    s = task.evaluate(dense(task, 100_001))
    assert np.abs(tangential_accel(s)).max() <= A10 * (1 + 1e-6)
    assert np.linalg.norm(s.velocity_mm_s, axis=1).max() == pytest.approx(F30, rel=1e-12)
    assert_allclose(s.position_mm[-1], [78, 0, 0], atol=1e-9)


def test_blend_replaces_a_corner_by_a_fillet():
    doc = line_doc(transition='blend', blend_radius=5)
    doc['segments'] += [{'line': {'to': [100, 100, 0]}}, {'line': {'to': [0, 100, 0]}}]
    task = task_from_document(doc)
    assert task.kinds == ('line', 'fillet', 'line', 'fillet', 'line')
    assert_allclose(task.junction_speeds_mm_s, [0, F30, F30, F30, F30, 0], rtol=1e-12)
    s = task.evaluate(dense(task, 50_001))
    # the tool passes the corner at r (1/cos(45 deg) - 1) and never stops in between
    gap = np.linalg.norm(s.position_mm - [100, 0, 0], axis=1).min()
    assert gap == pytest.approx(5 * (math.sqrt(2) - 1), rel=1e-6)
    fillet = task.segments[1]
    assert fillet.radius_mm == pytest.approx(5.0) and fillet.length_mm == pytest.approx(2.5 * math.pi)
    assert task.length_mm == pytest.approx(300 - 4 * 5 + 2 * 2.5 * math.pi, rel=1e-12)
    assert np.abs(tangential_accel(s)).max() <= task.accel_mm_s2 * (1 + 1e-6)


def test_round_trip_through_json_is_bit_identical():
    for name in builtin_tasks():
        task = load_task(name, feed_m_min=45)
        doc = task.to_document()
        again = Task.from_document(json.loads(json.dumps(doc)), source=task.source)
        assert again.to_document() == doc
        t = np.concatenate([dense(task, 3001), [-1.0, task.duration_s + 1.0]])
        a, b = task.evaluate(t), again.evaluate(t)
        for field in (
            'position_mm',
            'velocity_mm_s',
            'accel_mm_s2',
            'R',
            'omega_rad_s',
            'alpha_rad_s2',
            'segment',
            'u',
        ):
            assert np.array_equal(getattr(a, field), getattr(b, field)), (name, field)
    # the normal form is a fixed point and spells out every default
    doc = task_from_document(line_doc()).to_document()
    assert doc == task_from_document(copy.deepcopy(doc)).to_document()
    assert doc['rapid_m_min'] == 60.0 and doc['T_c_ms'] == 10.0 and doc['chord_um'] == 1.0
    assert doc['segments'][0] == {
        'line': {'to': [100.0, 0.0, 0.0]},
        'feed_m_min': 30.0,
        'rapid': False,
        'orientation': {'type': 'constant', 'axis': [0.0, 0.0, 1.0]},
    }


def test_deviation_and_closest_time():
    arc = load_task('paper-arc')
    t = np.linspace(0.0, arc.duration_s, 97)
    s = arc.evaluate(t)
    radial = (s.position_mm - [100, 100, 700]) / 500.0
    offsets = np.linspace(-0.02, 0.02, t.size)
    points = s.position_mm + offsets[:, None] * radial + [0, 0, 0.003]
    # guess times off by 2 ms: the closest point is still found
    dev = arc.deviation(points, t + 0.002)
    assert_allclose(dev, np.hypot(offsets, 0.003), rtol=1e-9, atol=1e-12)
    found = arc.closest_time(s.position_mm, t + 0.002)
    # at rest near the ends the position hardly changes with time: compare the points found
    assert_allclose(arc.evaluate(found).position_mm, s.position_mm, atol=1e-9)
    assert_allclose(found[5:-5], t[5:-5], atol=1e-9)
    pocket = load_task('pocket')
    t = np.linspace(pocket.start_times_s[1], pocket.start_times_s[9], 201)[1:-1]  # the contour, z = 1000
    s = pocket.evaluate(t)
    assert_allclose(pocket.deviation(s.position_mm + [0, 0, 0.01], t), 0.01, rtol=1e-9)


def _rotvec(R):
    """Rotation vectors (n, 3) of rotation matrices (n, 3, 3) (scipy as an independent oracle)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


def test_orientation_follows_the_warp_with_the_chain_rule():
    doc = {
        'name': 'tilt',
        'feed_m_min': 12,
        'accel_m_s2': 2,
        'start': [0, 0, 1000],
        'segments': [
            {'line': {'to': [40, 0, 1000]}, 'orientation': {'type': 'rotary', 'a_deg': [0, 10], 'b_deg': [0, -5]}},
            {'line': {'to': [40, 30, 1000]}, 'orientation': {'type': 'rotary', 'a_deg': [10, 10], 'b_deg': [-5, 20]}},
            {
                'arc': {'center': [40, 50, 1000], 'sweep_deg': -90},
                'feed_m_min': 6,
                'orientation': {'type': 'rotary', 'a_deg': [10, 0], 'b_deg': [20, 0]},
            },
            {
                'line': {'to': [60, 80, 1000]},
                'orientation': {'type': 'axis_angle', 'axis': [0, 0, 1], 'from_deg': 0, 'to_deg': 200},
            },
        ],
    }
    task = task_from_document(doc)
    assert task.junction_speeds_mm_s[1] == 0.0  # 90 deg corner: stop
    h = 1e-6
    t = np.linspace(2 * h, task.duration_s - 2 * h, 3001)
    s, sp, sm = task.evaluate(t), task.evaluate(t + h), task.evaluate(t - h)
    # omega (base frame): R(t+h) R(t-h)^T = exp([omega] 2h)
    w_fd = _rotvec(np.einsum('nij,nkj->nik', sp.R, sm.R)) / (2 * h)
    assert_allclose(s.omega_rad_s, w_fd, rtol=0, atol=1e-7 * np.abs(s.omega_rad_s).max())
    alpha_fd = (sp.omega_rad_s - sm.omega_rad_s) / (2 * h)
    assert_allclose(s.alpha_rad_s2, alpha_fd, rtol=0, atol=1e-5 * np.abs(s.alpha_rad_s2).max())
    # the rotation is continuous everywhere and at rest at both ends
    ends = task.evaluate([0.0, task.duration_s])
    assert_allclose(ends.omega_rad_s, 0.0, atol=1e-15)
    assert_allclose(ends.R[0], np.eye(3), atol=1e-15)
    # the last segment turns 200 deg about z: at its end R = Rot(z, 200 deg)
    c, sn = math.cos(math.radians(200)), math.sin(math.radians(200))
    assert_allclose(ends.R[1], [[c, -sn, 0], [sn, c, 0], [0, 0, 1]], atol=1e-12)
    # the tool axis is +z rotated by Rx(10 deg) Ry(-5 deg) at the end of segment 0
    R = task.evaluate([task.start_times_s[1]]).R[0]
    ca, sa, cb, sb = (
        math.cos(math.radians(10)),
        math.sin(math.radians(10)),
        math.cos(math.radians(-5)),
        math.sin(math.radians(-5)),
    )
    Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    assert_allclose(R, Rx @ Ry, atol=1e-12)


def test_every_complete_example_in_the_format_documentation_loads():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / 'docs' / 'task-format.md').read_text(encoding='utf-8')
    examples = [b for b in re.findall(r'```yaml\n(.*?)```', text, re.S) if 'start:' in b and 'segments:' in b]
    assert len(examples) >= 3
    for k, block in enumerate(examples):
        task = task_from_yaml(block, f'task-format.md example {k}')
        assert task.duration_s > 0


def test_path_control_is_kept_per_segment_and_round_trips():
    doc = line_doc(units='inch')
    doc['segments'][0]['path_control'] = {'mode': 'blend', 'tolerance': 0.01, 'naive_tolerance': 0.001}
    doc['segments'].append({'line': {'to': [0, 50, 0]}, 'path_control': {'mode': 'exact_path'}})
    doc['segments'].append({'line': {'to': [0, 0, 0]}})
    task = task_from_document(doc)
    assert task.path_controls == (
        {'mode': 'blend', 'tolerance': 0.254, 'naive_tolerance': 0.0254},  # inch -> mm
        {'mode': 'exact_path'},
        None,
    )
    again = task_from_document(task.to_document())
    assert again.path_controls == task.path_controls
    # the task's own timing does not depend on it
    plain = task_from_document(line_doc(units='inch', segments=[{'line': {'to': [100, 0, 0]}}, *doc['segments'][1:]]))
    assert plain.duration_s == task.duration_s


@pytest.mark.parametrize(
    'control, expected',
    [
        ({'mode': 'G64'}, 'segments[0].path_control.mode: expected one of exact_path, exact_stop, blend'),
        ({'mode': 'exact_stop', 'tolerance': 0.1}, 'tolerance goes with mode: blend (G64 P Q), not exact_stop'),
        ({'mode': 'blend', 'tolerance': -1}, 'segments[0].path_control.tolerance'),
        ({'tolerance': 1}, 'segments[0].path_control'),
        ({'mode': 'blend', 'p': 1}, "unknown key 'p'"),
    ],
)
def test_bad_path_control(control, expected):
    doc = line_doc()
    doc['segments'][0]['path_control'] = control
    with pytest.raises(TaskError) as info:
        task_from_document(doc, 'bad.yaml')
    assert '\n' not in str(info.value)
    assert expected in str(info.value), str(info.value)
