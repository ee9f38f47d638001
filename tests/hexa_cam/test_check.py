"""hexa_cam.check: every violation, between samples too, against oracles computed by hand."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexa_cam.check import MEASURES, check
from hexa_cam.setpoints import check_task
from hexa_cam.task import load_task, task_from_yaml
from hexa_plant.config import load_machine


def _ring(radius, degrees, z):
    a = np.radians(degrees)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(6, z)])


# The compact machine's geometry unrounded (its file gives 3 decimals): base joints on a 400 mm
# circle at 80, 100, 200, 220, 320, 340 deg; platform joints on a 200 mm circle 150 mm up at 50, 130,
# 170, 250, 290, 10 deg. Exactly symmetric: every leg the same for a vertical move.
COMPACT = dataclasses.replace(
    load_machine('compact'),
    base_mm=_ring(400.0, [80, 100, 200, 220, 320, 340], 0.0),
    platform_mm=_ring(200.0, [50, 130, 170, 250, 290, 10], 150.0),
)
PAPER = load_machine('paper')

VERTICAL = """
name: vertical
units: mm
feed_m_min: 6
accel_m_s2: 1
orientation: {type: constant, axis: [0, 0, 1]}
start: [0, 0, 650]
segments:
  - line: {to: [0, 0, 850]}
"""

UP_AND_DOWN = """
name: up-and-down
units: mm
feed_m_min: 6
accel_m_s2: 1
transition: stop
orientation: {type: constant, axis: [0, 0, 1]}
start: [0, 0, 650]
segments:
  - line: {to: [0, 0, 750]}
  - line: {to: [0, 0, 650]}
"""


def _no_limits(machine):
    return dataclasses.replace(
        machine,
        leg_min_mm=None,
        leg_max_mm=None,
        base_joint_max_rad=None,
        platform_joint_max_rad=None,
        leg_speed_max_mm_s=None,
        leg_accel_max_mm_s2=None,
        leg_jerk_max_mm_s3=None,
        strut_diameter_mm=None,
        clearance_min_mm=None,
        conditioning_min=None,
    )


def _hand_legs(machine, z_mm):
    """Vertical moves of a symmetric machine, R = I: every leg has the same horizontal offset d and height
    h = z + b_z - a_z, so L = sqrt(d^2 + h^2) and, at vertical speed V, L' = h V / L."""
    a, b = machine.base_mm[0], machine.platform_mm[0]
    d = math.hypot(b[0] - a[0], b[1] - a[1])
    h = np.asarray(z_mm) + b[2] - a[2]
    return d, h, np.sqrt(d * d + h * h)


def test_pure_vertical_move_leg_speeds_by_hand():
    task = task_from_yaml(VERTICAL, 'vertical.yaml')
    report = check(task, COMPACT, keep_series=True)
    s = report.series
    smp = task.evaluate(s['t_s'])
    d, h, L = _hand_legs(COMPACT, smp.position_mm[:, 2])
    offsets = np.hypot(*(COMPACT.platform_mm[:, :2] - COMPACT.base_mm[:, :2]).T)
    assert_allclose(offsets, d, rtol=1e-14)
    assert_allclose(s['leg_length_max'], np.repeat(L[:, None], 6, axis=1), rtol=1e-13)
    speed = h * smp.velocity_mm_s[:, 2] / L
    assert_allclose(s['leg_speed'], np.repeat(np.abs(speed)[:, None], 6, axis=1), rtol=1e-12, atol=1e-12)
    # at cruise: V = 100 mm/s exactly, and l'' = (V^2 - l'^2) / L
    cruise = np.abs(smp.velocity_mm_s[:, 2] - 100.0) < 1e-12
    assert cruise.sum() > 1000
    assert_allclose(s['leg_accel'][cruise, 0], (100.0**2 - speed[cruise] ** 2) / L[cruise], rtol=1e-10)
    # the peak speed is at the end of the cruise, the same for every leg
    peak = [p for p in report.peaks if p.measure == 'leg_speed']
    assert len(peak) == 6
    # the true peak lies between samples: by hand on a 0.1 us grid around the best sample
    j = int(np.argmax(np.abs(speed)))
    fine = np.linspace(s['t_s'][j] - 1e-3, s['t_s'][j] + 1e-3, 20001)
    f = task.evaluate(fine)
    _, hf, Lf = _hand_legs(COMPACT, f.position_mm[:, 2])
    top = np.max(np.abs(hf * f.velocity_mm_s[:, 2] / Lf))
    assert top > np.max(np.abs(speed))
    for p in peak:
        assert p.value == pytest.approx(top, rel=1e-12)
    # no limit crossed: the compact machine's stroke is 600-1100 mm, 400 mm/s
    assert report.feasible, [v.describe() for v in report.violations]


def test_every_violation_not_the_first():
    task = task_from_yaml(VERTICAL, 'vertical.yaml')
    d, h, L_end = _hand_legs(COMPACT, 850.0)
    limit = float(L_end) - 10.0  # every leg crosses it near the end, at the same time
    machine = dataclasses.replace(_no_limits(COMPACT), leg_max_mm=limit, leg_min_mm=1.0)
    report = check(task, machine)
    assert not report.feasible
    over = [v for v in report.violations if v.measure == 'leg_length_max']
    assert sorted(v.channel for v in over) == list(range(6))
    # when z + 150 = sqrt(limit^2 - d^2): the crossing time from the task's own timing
    z_cross = math.sqrt(limit**2 - d**2) - 150.0
    t = np.linspace(0, task.duration_s, 200001)
    t_cross = t[np.searchsorted(task.evaluate(t).position_mm[:, 2], z_cross)]
    for v in over:
        assert v.t_start_s == pytest.approx(t_cross, abs=2e-5)
        assert v.t_end_s == pytest.approx(task.duration_s, abs=1e-3)
        assert v.peak == pytest.approx(float(L_end), abs=1e-9)
        assert v.excess_pct == pytest.approx(100 * (float(L_end) - limit) / limit, abs=1e-3)
        assert not v.between_samples
        assert 'segment 0 (line)' in v.where


def test_a_limit_crossed_between_two_samples_is_found():
    task = task_from_yaml(UP_AND_DOWN, 'up.yaml')
    t_top = float(task.start_times_s[1])  # the stop at z = 750: the legs' longest
    d, h, L_top = _hand_legs(COMPACT, 750.0)
    # the limit the legs exceed for 0.3 ms around the stop: the length 0.15 ms before it
    z_before = task.evaluate([t_top - 1.5e-4]).position_mm[0, 2]
    limit = float(_hand_legs(COMPACT, z_before)[2])
    assert 0.0 < L_top - limit < 1e-3  # a tiny excursion (um)
    machine = dataclasses.replace(_no_limits(COMPACT), leg_min_mm=1.0, leg_max_mm=limit)
    # samples about every 1 ms, the stop exactly mid-way between two of them: no sample is over
    k = math.floor(t_top / 1e-3)
    dt = t_top / (k + 0.5)
    check_task(task, machine, dt_s=dt)  # the old check, at samples only, sees nothing
    report = check(task, machine, dt)
    over = [v for v in report.violations if v.measure == 'leg_length_max']
    assert sorted(v.channel for v in over) == list(range(6))
    for v in over:
        assert v.between_samples
        # at rest the length is flat to the 4th order (L_top - L ~ t^4): the peak's value is exact to
        # rounding, its time only to where L stops changing in floating point (~ 50 us here)
        assert v.peak == pytest.approx(float(L_top), abs=1e-9)
        assert v.t_peak_s == pytest.approx(t_top, abs=1e-4)
        # symmetric about the stop (the ramps down and up are mirror images): 0.15 ms each side
        assert v.t_start_s == pytest.approx(t_top - 1.5e-4, abs=5e-6)
        assert v.t_end_s == pytest.approx(t_top + 1.5e-4, abs=5e-6)


def test_gcode_violation_names_its_line(tmp_path):
    prog = tmp_path / 'fast.nc'
    prog.write_text(
        'G21 G90 G17\n'
        'G0 X0 Y0 Z1000\n'
        'G1 X20 F600\n'
        'G1 X1020 F60000\n'  # line 4: 1 m/s, too fast for 500 mm/s legs
        'G1 X1040 F600\n'
        'M2\n'
    )
    task = load_task(prog)
    report = check(task, PAPER)
    speed = [v for v in report.violations if v.measure == 'leg_speed']
    assert speed, [v.describe() for v in report.violations]
    assert all(f'{prog}:4' in v.where for v in speed)
    d = speed[0].to_dict()
    assert (
        d['limit'] == 500.0
        and d['peak'] > 500.0
        and d['excess_pct'] == pytest.approx(100 * (d['peak'] - 500) / 500, rel=1e-12)
    )


def test_jerk_is_the_central_difference_of_the_acceleration():
    from hexa_plant.kinematics import leg_rates

    task = load_task('paper-arc')
    dt = 1e-3
    report = check(task, PAPER, dt, keep_series=True)
    t = report.series['t_s']
    acc = []
    for shift in (-dt, dt):
        s = task.evaluate(t + shift)
        acc.append(
            leg_rates(PAPER, s.position_mm, s.R, s.velocity_mm_s, s.omega_rad_s, s.accel_mm_s2, s.alpha_rad_s2)[1]
        )
    assert_allclose(report.series['leg_jerk'], np.abs(acc[1] - acc[0]) / (2 * dt), rtol=1e-7, atol=1e-3)


def test_peaks_cover_every_measure_and_limits_absent_are_not_checked():
    task = load_task('paper-line', feed_m_min=60)
    report = check(task, _no_limits(PAPER))
    assert report.feasible and report.limits == {}
    assert {p.measure for p in report.peaks} == set(MEASURES)
    doc = report.to_dict()
    assert doc['n_violations'] == 0 and doc['feasible']


def test_paper_line_at_60_exceeds_the_paper_legs_speed():
    report = check(load_task('paper-line', feed_m_min=60), PAPER)
    kinds = {v.measure for v in report.violations}
    assert kinds == {'leg_speed'}
    worst = max(v.peak for v in report.violations)
    # independently: the leg speeds every 10 us from kinematics.leg_rates
    from hexa_plant.kinematics import leg_rates

    task = load_task('paper-line', feed_m_min=60)
    t = np.arange(0.0, task.duration_s, 1e-5)
    s = task.evaluate(t)
    dense = np.abs(leg_rates(PAPER, s.position_mm, s.R, s.velocity_mm_s, s.omega_rad_s)[0]).max()
    assert worst >= dense - 1e-9  # refined: at least the dense maximum
    assert worst == pytest.approx(dense, abs=1e-4)  # and no more than what is there
    assert worst == pytest.approx(770.14, abs=0.01)  # leg 6 on the lead-out
    assert check(load_task('paper-line'), PAPER).feasible  # at its own 30 m/min


def test_bad_dt_is_refused():
    task = load_task('paper-line')
    for bad in (0.0, -1.0, math.nan, math.inf, 2.0):
        with pytest.raises(ValueError, match='dt_s'):
            check(task, PAPER, bad)


# -- a controller's set-points at the servo ticks (check_ticks) -----------------------------------
def test_tick_rates_are_the_exact_central_differences_of_a_sinusoid():
    """For q = L0 + A (1 - cos w t), the stencils' exact values at the ticks (not the derivatives):
    v = A sin(w t) sin(w h) / h, a = A cos(w t) 4 sin^2(w h / 2) / h^2,
    j = -A sin(w t) sin(w h) 4 sin^2(w h / 2) / h^3."""
    from hexa_cam.check import tick_rates

    h, A, w = 1e-3, 40.0, 2 * math.pi * 3.0
    t = np.arange(0, 1001) * h  # three periods: at rest (v = 0) at both ends, a = A w^2 there
    q = 1500.0 + A * (1 - np.cos(w * t))[:, None] * np.array([1, -0.5, 0.25, 1, 2, -1])[None, :]
    r = tick_rates(q, h)
    gain = np.array([1, -0.5, 0.25, 1, 2, -1])[None, :]
    s, c, s2 = np.sin(w * t)[:, None], np.cos(w * t)[:, None], 4 * math.sin(w * h / 2) ** 2
    inner = slice(2, -2)  # the ends see the rest before and the hold after
    assert_allclose(r['speed'][inner], (A * s * math.sin(w * h) / h * gain)[inner], rtol=0, atol=1e-6)
    assert_allclose(r['accel'][inner], (A * c * s2 / h**2 * gain)[inner], rtol=0, atol=1e-4)
    assert_allclose(r['jerk'][inner], (-A * s * math.sin(w * h) * s2 / h**3 * gain)[inner], rtol=0, atol=0.5)
    # the ends: the acceleration of the cosine meets the rest (a step of A w^2 read over 2h)
    assert r['jerk'][0, 0] == pytest.approx(A * math.cos(w * h) * s2 / h**2 / (2 * h), rel=1e-9)  # a_1 vs a_-1 = 0


def test_check_ticks_reports_every_tick_over_a_limit_once():
    from hexa_cam.check import check_ticks, tick_rates

    h, A, w = 1e-3, 40.0, 2 * math.pi * 3.0
    t = np.arange(0, 1001) * h
    q = 1500.0 + A * (1 - np.cos(w * t))[:, None] * np.ones((1, 6))
    v_peak = A * math.sin(w * h) / h  # the stencil's peak, at sin(w t) = +-1
    machine = dataclasses.replace(
        PAPER, leg_speed_max_mm_s=0.9 * v_peak, leg_accel_max_mm_s2=None, leg_jerk_max_mm_s3=None
    )
    seg = (t > 0.0835).astype(int)  # two "segments": the first run over the limit is cut at its peak
    report = check_ticks(t, q, machine, h, seg, lambda k: f'segment {k}', name='sine')
    assert set(report.limits) == {'leg_speed'} and {v.measure for v in report.violations} == {'leg_speed'}
    over = np.abs(tick_rates(q, h)['speed'][:, 0]) > 0.9 * v_peak
    runs = np.diff(np.concatenate([[0], over.astype(int), [0]]))
    n_runs = int((runs == 1).sum()) + int(over[t > 0.0835][0] and over[t <= 0.0835][-1])  # + the cut one
    assert n_runs == 7 and len(report.violations) == 7 * 6  # 6 half-waves over, one cut in two; 6 legs
    for v in report.violations:
        span = (t >= v.t_start_s) & (t <= v.t_end_s)
        assert over[span].all() and not v.between_samples
        assert v.peak == pytest.approx(np.abs(tick_rates(q, h)['speed'][span, 0]).max(), rel=1e-12)
        assert v.where == f'segment {v.segment}' and v.limit == 0.9 * v_peak
    peak = max(p.value for p in report.peaks if p.measure == 'leg_speed')
    assert peak == pytest.approx(v_peak, rel=1e-5)
