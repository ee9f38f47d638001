"""hexa_cnc.trajectory_planner (LinuxCNC 2.9's trapezoidal planner) against hand-computed profiles.

Oracles: the continuous trapezoid of one move (accelerate at a to the feed F, cruise, decelerate:
t_a = F / a, T = L / F + F / a; too short for F: triangle, v_peak = sqrt(a L), T = 2 sqrt(L / a)),
which LinuxCNC's discrete planner follows to within a couple of trajectory periods; the geometry of
a blend arc at a 90 deg corner; per-axis limits by hand.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexa_cam import paths
from hexa_cam.task import task_from_document
from hexa_cnc.trajectory_planner import PlannerLimits, TrajectoryPlanner

T = 0.001  # trajectory period


def task(points, feed_mm_s, controls=None):
    segs = []
    for i, p in enumerate(points[1:]):
        s = {'line': {'to': list(p)}}
        if controls is not None and controls[i] is not None:
            s['path_control'] = controls[i]
        segs.append(s)
    return task_from_document({'start': list(points[0]), 'feed_m_min': feed_mm_s * 0.06, 'segments': segs})


def plan(tk, vel=1000.0, acc=1000.0, **kw):
    return TrajectoryPlanner(tk, T, PlannerLimits(max_velocity_mm_s=vel, max_acceleration_mm_s2=acc, **kw)).plan()


def test_one_line_trapezoid_times_by_hand():
    L, F, a = 100.0, 50.0, 1000.0
    path = plan(task([(0, 0, 0), (L, 0, 0)], F, [{'mode': 'exact_stop'}]), acc=a)
    v = path.speed_mm_s
    t_acc, total = F / a, L / F + F / a  # 0.05 s, 2.05 s
    reached = path.t_s[np.argmax(v >= F * (1 - 1e-12))]
    leaves = path.t_s[np.flatnonzero(v >= F * (1 - 1e-12))[-1]]
    assert reached == pytest.approx(t_acc, abs=1.5 * T)
    assert path.t_s[-1] - leaves == pytest.approx(t_acc, abs=2.5 * T)
    assert path.t_s[-1] == pytest.approx(total, abs=2.5 * T)
    assert v.max() == pytest.approx(F, rel=1e-12)
    np.testing.assert_allclose(path.position_mm[-1], [L, 0, 0], atol=1e-9)
    # the ramp is a constant acceleration a (trapezoidal integration: exact on the ramp)
    ramp = v[1 : int(0.04 / T)]
    np.testing.assert_allclose(np.diff(ramp) / T, a, rtol=1e-9)


def test_short_line_is_a_triangle():
    L, F, a = 1.0, 50.0, 1000.0  # F^2 / a = 2.5 mm > L: never reaches F
    path = plan(task([(0, 0, 0), (0, L, 0)], F, [{'mode': 'exact_stop'}]), acc=a)
    assert path.speed_mm_s.max() == pytest.approx(math.sqrt(a * L), abs=a * T)  # 31.6 mm/s
    assert path.t_s[-1] == pytest.approx(2.0 * math.sqrt(L / a), abs=2.5 * T)  # 63.2 ms
    np.testing.assert_allclose(path.position_mm[-1], [0, L, 0], atol=1e-9)


def test_per_axis_limits_reduce_the_tangential_limits():
    # a 45 deg line in XY with X at 30 mm/s and 300 mm/s^2: the tangent may go 30 sqrt(2) mm/s (emccanon)
    F = 100.0
    tk = task([(0, 0, 0), (100, 100, 0)], F, [{'mode': 'exact_stop'}])
    p = TrajectoryPlanner(
        tk, T, PlannerLimits(max_velocity_mm_s=(30.0, 1000.0, 1000.0), max_acceleration_mm_s2=(300.0, 1e4, 1e4))
    )
    assert p.tcs[0].maxvel == pytest.approx(30.0 * math.sqrt(2.0), rel=1e-12)
    assert p.tcs[0].maxaccel == pytest.approx(300.0 * math.sqrt(2.0), rel=1e-12)
    path = p.plan()
    vx = np.diff(path.position_mm[:, 0]) / T
    assert vx.max() <= 30.0 * (1 + 1e-9)
    assert vx.max() == pytest.approx(30.0, rel=1e-9)


@pytest.mark.parametrize('P', [0.05, 0.5])
def test_g64_p_bounds_the_corner_deviation(P):
    corner = np.array([100.0, 0.0, 0.0])
    tk = task([(0, 0, 0), corner, (100, 100, 0)], 100.0, [{'mode': 'blend', 'tolerance': P}, None])
    planner = TrajectoryPlanner(tk, T, PlannerLimits(max_velocity_mm_s=1000.0, max_acceleration_mm_s2=1000.0))
    path = planner.plan()
    assert len(planner.blends) == 1  # tcArcBlend, not the parabolic fallback
    # the path's closest approach to the corner, on the arc itself (dense) and on the planned points
    arc = planner.blends[0]['arc']
    dense = arc.position(np.linspace(0.0, arc.duration_s, 20001))
    dev = np.linalg.norm(dense - corner, axis=1).min()
    # by hand: a 90 deg blend arc of radius R keeps R (sqrt(2) - 1) from the corner
    R = planner.blends[0]['radius_mm']
    assert dev == pytest.approx(R * (math.sqrt(2.0) - 1.0), rel=1e-6)
    assert 0.0 < dev <= P * (1 + 1e-9)
    # every planned point stays within P of the programmed path (the two lines), and some leave it
    lines = [paths.Line((0, 0, 0), corner, 100.0), paths.Line(corner, (100, 100, 0), 100.0)]
    off = np.min([ln.distance(path.position_mm)[0] for ln in lines], axis=0)
    assert 0.0 < off.max() <= P * (1 + 1e-9)
    assert path.speed_mm_s.min() > 0.0 or np.flatnonzero(path.speed_mm_s == 0.0).tolist() == [0, path.n_cycles]


def test_g61_stops_at_the_corner():
    corner = np.array([50.0, 0.0, 0.0])
    tk = task([(0, 0, 0), corner, (50, 50, 0)], 100.0, [{'mode': 'exact_path'}, {'mode': 'exact_path'}])
    path = plan(tk)
    at = np.flatnonzero(np.linalg.norm(path.position_mm - corner, axis=1) < 1e-9)
    assert at.size >= 1
    assert np.all(path.speed_mm_s[at] == 0.0)
    # and the planner passes the corner exactly (no blend), taking the two trapezoids' time; LinuxCNC
    # keeps tpSetupTangent's kink acceleration reduction (ARC_BLEND_TANGENT_KINK_RATIO = 0.1) on both
    # moves of a G61 corner (tpChooseBestBlend returns before tcRemoveKinkProperties): a = 0.9 * 1000
    one = 50.0 / 100.0 + 100.0 / (0.9 * 1000.0)
    assert path.t_s[-1] == pytest.approx(2 * one, abs=4 * T)


def test_g61_passes_a_collinear_joint_without_stopping():
    tk = task([(0, 0, 0), (50, 0, 0), (100, 0, 0)], 100.0, [{'mode': 'exact_path'}, {'mode': 'exact_path'}])
    path = plan(tk)
    inner = path.speed_mm_s[1:-1]
    assert inner.min() > 0.0
    assert path.t_s[-1] == pytest.approx(100.0 / 100.0 + 100.0 / 1000.0, abs=3 * T)


def test_g64_q_merges_nearly_collinear_short_lines():
    pts = [(0, 0, 0), (10, 0.001, 0), (20, -0.001, 0), (30, 0, 0)]
    merged = TrajectoryPlanner(task(pts, 100.0, [{'mode': 'blend', 'naive_tolerance': 0.01}] * 3), T)
    assert len(merged.tcs) == 1
    kept = TrajectoryPlanner(task(pts, 100.0, [{'mode': 'blend', 'naive_tolerance': 0.0001}] * 3), T)
    assert len(kept.tcs) >= 3


def test_no_arc_blend_where_the_orientation_changes():
    doc = {
        'start': [0, 0, 0],
        'feed_m_min': 6,
        'segments': [
            {'line': {'to': [50, 0, 0]}, 'orientation': {'type': 'rotary', 'a_deg': [0, 5], 'b_deg': [0, 0]},
             'path_control': {'mode': 'blend', 'tolerance': 0.5}},
            {'line': {'to': [50, 50, 0]}, 'orientation': {'type': 'rotary', 'a_deg': [5, 5], 'b_deg': [0, 0]}},
        ],
    }  # fmt: skip
    planner = TrajectoryPlanner(task_from_document(doc), T)
    assert planner.blends == []
    assert planner.tcs[0].term_cond == 'parabolic'
    path = planner.plan()
    np.testing.assert_allclose(path.position_mm[-1], [50, 50, 0], atol=1e-9)


def test_path_control_from_gcode():
    from hexa_cam.gcode import parse_gcode

    tk = parse_gcode('G21 G90\nG0 X0 Y0 Z0\nG64 P0.2 Q0.01\nG1 X10 F600\nG61\nY10\nG61.1\nX0\n')
    modes = [c and c['mode'] for c in tk.path_controls]
    assert modes == ['blend', 'exact_path', 'exact_stop']  # the first G0 is the start point, no segment
    assert tk.path_controls[0] == {'mode': 'blend', 'tolerance': 0.2, 'naive_tolerance': 0.01}


line_programs = st.lists(
    st.tuples(st.floats(-40, 40), st.floats(-40, 40), st.floats(-40, 40)).filter(
        lambda p: math.dist(p, (0, 0, 0)) > 1.0
    ),
    min_size=1,
    max_size=4,
)
modes = st.sampled_from(
    [{'mode': 'exact_stop'}, {'mode': 'exact_path'}, {'mode': 'blend'}, {'mode': 'blend', 'tolerance': 0.1}]
)


@settings(max_examples=60, deadline=None)
@given(line_programs, st.lists(modes, min_size=4, max_size=4), st.floats(10.0, 400.0), st.floats(200.0, 5000.0))
def test_property_speed_within_feed_and_limits_and_ends_at_the_end(steps, controls, feed, acc):
    pts = [np.zeros(3)]
    for s in steps:
        pts.append(pts[-1] + np.array(s))
    tk = task([tuple(p) for p in pts], feed, controls[: len(steps)])
    vmax = (300.0, 250.0, 200.0)
    path = plan(tk, vel=vmax, acc=acc)
    P = path.position_mm
    np.testing.assert_allclose(P[-1], pts[-1], atol=1e-9)
    np.testing.assert_allclose(P[0], pts[0], atol=1e-12)
    # every segment's own speed stays within the feed and its limits, in every period
    assert path.segment_speeds_mm_s.max() <= feed * (1 + 1e-9)
    # the path's speed too (the mean velocity of every 1 ms trajectory period, per axis and in norm),
    # except where a G64 parabolic blend overlaps two moves: LinuxCNC 2.9 adds their speeds there
    # (tpDoParabolicBlending), which exceeds F when their accelerations differ (docs/controllers.md)
    step = np.diff(P, axis=0) / T
    alone = ~(path.overlap[1:] | path.overlap[:-1])
    assert np.linalg.norm(step[alone], axis=1).max(initial=0.0) <= feed * (1 + 1e-9) + 1e-9
    assert np.all(np.abs(step[alone]).max(axis=0, initial=0.0) <= np.array(vmax) * (1 + 1e-9) + 1e-9)
    assert path.speed_mm_s[~path.overlap].max() <= feed * (1 + 1e-9)


def test_arc_speed_and_tangential_acceleration_by_hand():
    # three quarters of a circle of r = 10 mm in XY (long enough to reach the cap) at F = 200 mm/s,
    # 1000 mm/s^2 per axis: tcUpdateArcLimits gives v <= sqrt(sqrt(1 - 0.5^2) * 1000 * 10) = 93.06 mm/s,
    # tangential acceleration 0.5 * 1000
    doc = {
        'start': [0, 0, 0],
        'feed_m_min': 12,
        'segments': [
            {'line': {'to': [50, 0, 0]}, 'path_control': {'mode': 'exact_stop'}},
            {'arc': {'center': [50, 10, 0], 'sweep_deg': 270}, 'path_control': {'mode': 'exact_stop'}},
        ],
    }
    planner = TrajectoryPlanner(task_from_document(doc), T, PlannerLimits(max_acceleration_mm_s2=1000.0))
    path = planner.plan()
    on_arc = path.segment == 1
    v_cap = math.sqrt(math.sqrt(0.75) * 1000.0 * 10.0)
    assert planner.tcs[1].maxvel == pytest.approx(v_cap, rel=1e-12)
    assert path.speed_mm_s[on_arc].max() == pytest.approx(v_cap, rel=1e-9)
    assert np.abs(np.diff(path.speed_mm_s[on_arc])).max() <= 0.5 * 1000.0 * T * (1 + 1e-9)
    # the planned points lie on the circle
    r = np.linalg.norm(path.position_mm[on_arc] - [50, 10, 0], axis=1)
    np.testing.assert_allclose(r, 10.0, atol=1e-9)
    np.testing.assert_allclose(path.position_mm[-1], [40, 10, 0], atol=1e-9)


def test_parabolic_blend_adds_the_two_speeds():
    # LinuxCNC 2.9's parabolic blend (a G64 corner with a rotary move: no arc blend) runs both moves
    # at once; the path speed is their sum (tpDoParabolicBlending), each move within its feed
    doc = {
        'start': [0, 0, 0],
        'feed_m_min': 6,
        'segments': [
            {'line': {'to': [30, 0, 0]}, 'orientation': {'type': 'rotary', 'a_deg': [0, 2], 'b_deg': [0, 0]},
             'path_control': {'mode': 'blend'}},
            {'line': {'to': [30, 30, 0]}, 'orientation': {'type': 'rotary', 'a_deg': [2, 4], 'b_deg': [0, 0]}},
        ],
    }  # fmt: skip
    path = TrajectoryPlanner(task_from_document(doc), T, PlannerLimits(max_acceleration_mm_s2=1000.0)).plan()
    assert path.overlap.sum() > 10
    both = path.overlap
    np.testing.assert_allclose(path.speed_mm_s[both], path.segment_speeds_mm_s[both].sum(axis=1), rtol=1e-12)
    assert np.all(path.segment_speeds_mm_s[both] > 0.0)
    assert path.segment_speeds_mm_s.max() <= 100.0 * (1 + 1e-12)
    # the corner is cut: the path never reaches (30, 0, 0) but ends at the program's end
    assert np.linalg.norm(path.position_mm - [30, 0, 0], axis=1).min() > 0.01
    np.testing.assert_allclose(path.position_mm[-1], [30, 30, 0], atol=1e-9)


def test_the_last_segment_is_planned_unfinalized():
    # LinuxCNC 2.9 never finalizes the program's last segment: the look-ahead assumes the worst case
    # of tpCalculateOptimizationInitialVel, the triangle velocity sqrt(a L) of the last move (not the
    # sqrt(2 a L) that would stop exactly at its end). A 1 mm last move at 1000 mm/s^2: 31.6 mm/s.
    tk = task([(0, 0, 0), (100, 0, 0), (101, 0, 0)], 200.0, [{'mode': 'blend'}, None])
    planner = TrajectoryPlanner(tk, T, PlannerLimits(max_acceleration_mm_s2=1000.0))
    assert planner.tcs[0].term_cond == 'tangent'
    assert planner.tcs[0].finalvel == pytest.approx(math.sqrt(1000.0 * 1.0), rel=1e-12)
    path = planner.plan()
    at = np.argmax(path.position_mm[:, 0] >= 100.0)
    assert path.speed_mm_s[at - 1 : at + 1].max() == pytest.approx(math.sqrt(1000.0), abs=1000.0 * T)
    np.testing.assert_allclose(path.position_mm[-1], [101, 0, 0], atol=1e-9)


def test_a_rapid_runs_at_the_axis_limits_not_at_the_rapid_feed():
    doc = {
        'start': [0, 0, 0],
        'feed_m_min': 6,
        'rapid_m_min': 6,
        'segments': [{'line': {'to': [0, 0, 200]}, 'rapid': True}, {'line': {'to': [10, 0, 200]}}],
    }
    planner = TrajectoryPlanner(task_from_document(doc), T, PlannerLimits(max_velocity_mm_s=(500.0, 500.0, 250.0)))
    assert planner.tcs[0].reqvel == 250.0 and planner.tcs[0].term_cond == 'stop'  # no blend rapid -> feed
    path = planner.plan()
    assert path.speed_mm_s[path.segment == 0].max() == pytest.approx(250.0, rel=1e-12)
    assert path.speed_mm_s[path.segment == 1].max() <= 100.0 * (1 + 1e-12)


@pytest.mark.parametrize(
    ('mode', 'a_end'), [({'mode': 'blend', 'tolerance': 0.05}, 500.0), ({'mode': 'exact_path'}, 1000.0)]
)
def test_the_last_move_keeps_its_terminal_condition(mode, a_end):
    """LinuxCNC sets no stop on a program's last move: a G64 one stays parabolic, so tc.c's
    tcGetOverallMaxAccel halves its acceleration (the real LinuxCNC 2.9 re-accelerates a G64 corner's
    second line at a/2: tests/hexa_cnc/test_linuxcnc_mimic.py); a G61 one keeps a (here no kink: one move)."""
    L, F, a = 100.0, 100.0, 1000.0
    path = plan(task([(0, 0, 0), (L, 0, 0)], F, [mode]), acc=a)
    v = path.speed_mm_s
    ramp = v[1 : int(0.9 * F / a_end / T)]
    np.testing.assert_allclose(np.diff(ramp) / T, a_end, rtol=1e-9)
    assert v[-1] == 0.0
    np.testing.assert_allclose(path.position_mm[-1], [L, 0, 0], atol=1e-9)
