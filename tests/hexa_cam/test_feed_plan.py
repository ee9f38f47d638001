"""hexa_cam.feed_plan: the planned timing keeps every leg within its limits, checked densely by code
independent of the planner and of the checker (hexa_plant.kinematics.leg_rates, every 0.2 ms), and
never runs faster than the programmed timing."""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from hexa_cam.check import check
from hexa_cam.feed_plan import auto_feed, plan_feed
from hexa_cam.setpoints import setpoint_table
from hexa_cam.task import TaskError, load_task, task_from_document
from hexa_plant.config import load_machine
from hexa_plant.kinematics import leg_rates

PAPER = load_machine('paper')
#: Legs slower than the paper's, so that most random programs cross a limit at their programmed feed.
TIGHT = dataclasses.replace(PAPER, leg_speed_max_mm_s=300.0, leg_accel_max_mm_s2=4000.0, leg_jerk_max_mm_s3=2e5)
DENSE_S = 2e-4


def dense_dynamics(task, machine, step_s=DENSE_S, h_s=1e-3):
    """|leg speed|, |acceleration| every step_s, and the jerk as the limit defines it: the central
    difference of the acceleration over +-h_s (docs/check.md). Straight from kinematics.leg_rates."""
    t = np.arange(0.0, task.duration_s + step_s, step_s)

    def rates(times):
        s = task.evaluate(times)
        return leg_rates(machine, s.position_mm, s.R, s.velocity_mm_s, s.omega_rad_s, s.accel_mm_s2, s.alpha_rad_s2)

    v, a = rates(t)
    jerk = (rates(t + h_s)[1] - rates(t - h_s)[1]) / (2 * h_s)
    tool = np.linalg.norm(task.evaluate(t).velocity_mm_s, axis=1)
    return t, np.abs(v).max(), np.abs(a).max(), np.abs(jerk).max(), tool


def test_paper_line_at_60_is_infeasible_at_constant_feed_and_feasible_planned():
    task = load_task('paper-line', feed_m_min=60)
    assert not check(task, PAPER).feasible
    plan = plan_feed(task, PAPER)
    assert plan.feasible
    _, v, a, j, tool = dense_dynamics(plan.task, PAPER)
    assert v <= PAPER.leg_speed_max_mm_s * (1 + 1e-6)
    assert a <= PAPER.leg_accel_max_mm_s2 * (1 + 1e-6)
    assert j <= PAPER.leg_jerk_max_mm_s3 * (1 + 1e-3)
    assert tool.max() <= 1000.0 * (1 + 1e-9)
    # the legs' speed is what binds: planned within 3 % of the limit, and the cycle longer than at F
    assert v == pytest.approx(500.0, rel=0.03)
    s = plan.summary()
    assert 1.475 < s['cycle_s'] < 1.475 * 1.5
    assert 35.0 < s['achieved_mean_feed_m_min'] < 60.0


def test_a_feasible_task_keeps_its_programmed_timing():
    task = load_task('paper-arc')  # 30 m/min, nothing binds on the paper machine
    plan = plan_feed(task, PAPER)
    assert plan.rounds == 0 and plan.feasible  # s_dot = 1 holds: no TOPP needed, nothing changed
    assert plan.duration_s == task.duration_s
    t = np.linspace(0, task.duration_s, 1001)
    a, b = plan.task.evaluate(t), task.evaluate(t)
    assert_allclose(a.position_mm, b.position_mm, atol=1e-12)
    assert_allclose(a.velocity_mm_s, b.velocity_mm_s, atol=1e-9)
    assert_allclose(a.accel_mm_s2, b.accel_mm_s2, atol=1e-6)


def test_retimed_task_is_a_task_for_the_cam():
    plan = plan_feed(load_task('paper-line', feed_m_min=60), PAPER)
    rt = plan.task
    table = setpoint_table(rt, PAPER, 0.01)
    assert table.t_s[-1] >= rt.duration_s
    # the table's analytic rates (chain rule through the time map) are the derivatives of the lengths
    from hexa_plant.kinematics import ikp

    h = 1e-6
    inner = (table.t_s > h) & (table.t_s < rt.duration_s - h)
    ta = table.t_s[inner]
    up, down = rt.evaluate(ta + h), rt.evaluate(ta - h)
    fd = (ikp(PAPER, up.position_mm, up.R) - ikp(PAPER, down.position_mm, down.R)) / (2 * h)
    assert_allclose(table.velocity_mm_s[inner], fd, atol=1e-3)
    # the path is the programmed one: every planned point on the nominal curve
    t = np.linspace(0, rt.duration_s, 3001)
    assert rt.base.deviation(rt.evaluate(t).position_mm, rt.time_map(t)[0]).max() < 1e-9
    # the planned time of each segment start maps back to the programmed start
    assert_allclose(rt.time_map(rt.start_times_s)[0], rt.base.start_times_s, atol=1e-9)


def test_auto_feed_values():
    assert auto_feed('auto') == (True, None)
    assert auto_feed('auto:45') == (True, 45.0)
    assert auto_feed(30.0) == (False, 30.0)
    for bad in ('auto45', 'auto:', 'auto:x'):
        with pytest.raises(TaskError):
            auto_feed(bad)


def _program(moves, feed_m_min, transition):
    """A small program around the paper machine's home: lines by offsets (mm)."""
    pos = np.array([0.0, 0.0, 1000.0])
    segments = []
    for d in moves:
        pos = pos + np.array(d)
        segments.append({'line': {'to': pos.tolist()}})
    return task_from_document(
        {
            'name': 'random',
            'units': 'mm',
            'feed_m_min': feed_m_min,
            'accel_m_s2': 10,
            'transition': transition,
            'blend_radius': 15.0,
            'orientation': {'type': 'constant', 'axis': [0, 0, 1]},
            'start': [0.0, 0.0, 1000.0],
            'segments': segments,
        },
        'random.yaml',
    )


move = st.tuples(st.floats(-250, 250), st.floats(-250, 250), st.floats(-60, 60)).filter(
    lambda d: np.linalg.norm(d) > 20.0
)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    moves=st.lists(move, min_size=1, max_size=3),
    feed=st.floats(20.0, 90.0),
    transition=st.sampled_from(['stop', 'blend']),
)
def test_planned_timing_never_exceeds_a_limit_nor_the_programmed_feed(moves, feed, transition):
    try:
        task = _program(moves, feed, transition)
    except TaskError:
        return  # e.g. a blend that does not fit: not a program
    machine = TIGHT
    plan = plan_feed(task, machine)
    assert plan.feasible
    _, v, a, j, tool = dense_dynamics(plan.task, machine)
    assert v <= machine.leg_speed_max_mm_s * (1 + 1e-6)
    assert a <= machine.leg_accel_max_mm_s2 * (1 + 1e-6)
    assert j <= machine.leg_jerk_max_mm_s3 * (1 + 1e-3)
    assert tool.max() <= feed / 0.06 * (1 + 1e-9)
    # never faster than the programmed timing at the same place on the path (s_dot <= 1)
    t = np.arange(0.0, plan.duration_s, DENSE_S)
    assert plan.task.time_map(t)[1].max() <= 1.0 + 1e-9
    assert plan.duration_s >= task.duration_s * (1 - 1e-9)


# -- feed: auto in a task ------------------------------------------------------------------------
def _line_yaml(feed_line: str) -> str:
    from hexa_cam.task import builtin_task_text

    return builtin_task_text('paper-line') + feed_line + '\n'


def test_feed_auto_in_a_task_is_the_same_plan_as_the_option(tmp_path):
    from hexa_cam.feed_plan import planned, wants_plan
    from hexa_cam.task import task_from_yaml

    asked = task_from_yaml(_line_yaml('feed: auto:60'), 'line.yaml')
    assert asked.feed_auto and asked.to_document()['feed'] == 'auto'
    assert asked.feed_mm_s == pytest.approx(1000.0, abs=1e-12)  # auto:F sets the cutting feeds to F
    option = load_task('paper-line', feed_m_min=60)
    assert not option.feed_auto and not wants_plan(option, False) and wants_plan(option, True)
    a, b = planned(asked, PAPER), planned(option, PAPER, True)
    assert a.rounds == b.rounds == 1 and a.duration_s == b.duration_s
    t = np.linspace(0.0, a.duration_s, 997)
    assert np.array_equal(setpoint_table(a.task, PAPER, 0.01).length_mm, setpoint_table(b.task, PAPER, 0.01).length_mm)
    assert np.array_equal(a.task.evaluate(t).position_mm, b.task.evaluate(t).position_mm)
    # a planned task is not planned again, and its document asks for the same plan
    assert not wants_plan(a.task, True)
    again = planned(task_from_document(a.task.to_document(), 'doc'), PAPER)
    assert again.duration_s == a.duration_s
    # the normal form is a fixed point; `programmed` (the default) leaves the key out
    doc = asked.to_document()
    assert task_from_document(doc).to_document() == doc
    plain = task_from_yaml(_line_yaml('feed: programmed'), 'line.yaml')
    assert 'feed' not in plain.to_document() and not plain.feed_auto
    assert planned(plain, PAPER) is None


def test_feed_auto_under_the_tasks_own_feed_and_a_command_line_feed():
    from hexa_cam.task import task_from_yaml

    own = task_from_yaml(_line_yaml('feed: auto'), 'line.yaml')
    assert own.feed_auto and own.feed_mm_s == pytest.approx(500.0)  # the task's 30 m/min
    assert plan_feed(own, PAPER).rounds == 0  # 30 m/min holds on the paper machine: kept
    over = task_from_yaml(_line_yaml('feed: auto'), 'line.yaml', feed_m_min=60)
    assert over.feed_auto and over.feed_mm_s == pytest.approx(1000.0)  # --feed 60: planned under 60


@pytest.mark.parametrize(
    'value, shown',
    [
        ('fast', "'fast'"),
        ('auto:-5', "'auto:-5'"),
        ('auto:0', "'auto:0'"),
        ('auto:2000', "'auto:2000'"),
        ('auto:nan', "'auto:nan'"),
        ('autox', "'autox'"),
        ('60', '60'),
        ('true', 'true'),
    ],
)
def test_a_bad_feed_value_is_one_line_with_its_position(value, shown):
    from hexa_cam.task import task_from_yaml

    text = _line_yaml(f'feed: {value}')
    line = text.splitlines().index(f'feed: {value}') + 1
    with pytest.raises(TaskError) as err:
        task_from_yaml(text, 'part.yaml')
    msg = str(err.value)
    assert len(msg.splitlines()) == 1
    assert msg.startswith(f'part.yaml:{line}:7: feed: expected programmed, auto or auto:F (F in m/min, 0.001 to 1000)')
    assert shown in msg
