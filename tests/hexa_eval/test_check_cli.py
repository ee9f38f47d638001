"""`hexa check`: exit codes, one-line errors for every bad option, JSON, plots and the set-point table."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexa_eval.cli.main import main


def hexa(*args):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *args], capture_output=True, text=True, env=env, timeout=300
    )


def test_exit_codes_as_a_user_sees_them():
    ok = hexa('check', 'paper-line')
    assert ok.returncode == 0, ok.stderr
    assert 'FEASIBLE' in ok.stdout
    bad = hexa('check', 'paper-line', '--feed', '60', '--json')
    assert bad.returncode == 1, bad.stderr
    doc = json.loads(bad.stdout)
    assert doc['feasible'] is False and doc['exit'] == 1 and doc['n_violations'] == 12
    assert {v['measure'] for v in doc['violations']} == {'leg_speed'}
    assert max(v['peak'] for v in doc['violations']) == pytest.approx(770.14, abs=0.05)
    wrong = hexa('check', 'paper-line', '--machine', 'nowhere.yaml')
    assert wrong.returncode == 2 and len(wrong.stderr.strip().splitlines()) == 1


def test_feed_auto_compared_with_the_constant_feed(tmp_path, capsys):
    code = main(
        [
            'check',
            'paper-line',
            '--feed',
            'auto:60',
            '--json',
            '--table',
            str(tmp_path / 't.csv'),
            '--tp',
            '10',
            '--plot',
            str(tmp_path / 'plots'),
        ]
    )
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc['feasible']
    assert doc['programmed']['feasible'] is False and doc['programmed']['n_violations'] == 12
    plan = doc['feed_plan']
    assert plan['programmed_feed_m_min'] == 60.0
    assert 35.0 < plan['achieved_mean_feed_m_min'] < 60.0
    assert plan['cycle_s'] > plan['programmed_cycle_s'] == pytest.approx(1.475, abs=1e-9)
    speed = max(p['value'] for p in doc['peaks'] if p['measure'] == 'leg_speed')
    assert 480.0 < speed <= 500.0
    table = np.loadtxt(tmp_path / 't.csv', delimiter=',', skiprows=1)
    assert table.shape == (int(np.ceil(plan['cycle_s'] / 0.01)) + 1, 19)
    assert np.abs(table[:, 7:13]).max() <= 500.0 * (1 + 1e-6)  # the legs' speeds in the table
    names = sorted(p.name for p in (tmp_path / 'plots').iterdir())
    assert names == ['paper-line-legs.png', 'paper-line-margins.png', 'paper-line-workspace.png']
    assert all((tmp_path / 'plots' / n).stat().st_size > 10_000 for n in names)


def test_gcode_line_in_the_report(tmp_path, capsys):
    prog = tmp_path / 'fast.nc'
    prog.write_text('G21 G90 G17\nG0 X0 Y0 Z1000\nG1 X20 F600\nG1 X1020 F60000\nG1 X1040 F600\nM2\n')
    assert main(['check', str(prog)]) == 1
    out = capsys.readouterr().out
    speed = [line for line in out.splitlines() if ' speed ' in line and 'limit 500' in line and '>' in line]
    assert speed and all(f'{prog}:4' in line for line in speed)


OPTIONS = {
    '--feed': ['nan', 'inf', '-inf', '0', '-5', '1e300', 'fast', '', 'auto:', 'auto:nan', 'auto:-1', 'auto:1e9'],
    '--dt': ['nan', 'inf', '0', '-1', '1e9', 'x', ''],
    '--tp': ['nan', 'inf', '0', '-10', '1e12', 'ten', ''],
}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(option_value=st.sampled_from([(k, v) for k, vs in OPTIONS.items() for v in vs]))
def test_every_bad_option_is_exit_2_and_one_line(option_value, capsys):
    option, value = option_value
    code = main(['check', 'paper-line', f'{option}={value}'])  # '=': '-inf' is a value, not an option
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith(option), err


def test_output_paths_checked_before_any_work(tmp_path, capsys):
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    for option, value in (('--plot', str(blocker)), ('--table', str(tmp_path)), ('--table', str(blocker / 't.csv'))):
        assert main(['check', 'paper-line', option, value]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith(option), err


def test_bad_task_is_exit_2():
    out = hexa('check', 'no-such-task')
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_sim_runs_the_planned_timing_and_reports_the_feeds():
    from hexa_eval.runner import SimConfig, simulate
    from hexa_plant.errors import ErrorModel

    planned = simulate(SimConfig(task='paper-line', feed_m_min='auto:60', errors=ErrorModel.off()))
    f = planned.to_dict()['feed_plan']
    assert f['programmed_feed_m_min'] == 60.0 and f['programmed_cycle_s'] == pytest.approx(1.475, abs=1e-9)
    assert f['simulated_mean_cutting_feed_m_min'] == pytest.approx(f['achieved_mean_feed_m_min'], rel=1e-3)
    assert 35.0 < f['achieved_mean_feed_m_min'] < 60.0
    assert planned.simulated_s == pytest.approx(f['cycle_s'], abs=0.011)  # T_p granularity
    # third order, no errors: the planned timing is followed as closely as the constant one
    assert planned.summary.finish_um < 0.05
    constant = simulate(SimConfig(task='paper-line', feed_m_min=60.0, errors=ErrorModel.off()))
    assert 'feed_plan' not in constant.to_dict()
    assert constant.simulated_s < planned.simulated_s


def test_hexa_sim_feed_auto_streamed_and_its_bad_values(capsys):
    # without --plot hexa sim streams its ticks: the feed report comes from the chunks
    assert main(['sim', 'paper-line', '--feed', 'auto:60', '--errors', 'off', '--json']) == 0
    doc = json.loads(capsys.readouterr().out)
    f = doc['feed_plan']
    assert f['programmed_feed_m_min'] == 60.0
    assert f['simulated_mean_cutting_feed_m_min'] == pytest.approx(f['achieved_mean_feed_m_min'], rel=1e-3)
    for bad in ('auto:0', 'auto:nan', 'auto:1e9', 'autox', 'auto:'):
        assert main(['sim', 'paper-line', f'--feed={bad}']) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith('--feed'), err
    # hexa run takes feed auto now (tests/ros/test_feed_auto_graph.py), and refuses a bad one alike
    assert main(['run', 'paper-line', '--feed', 'auto:0']) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith('--feed auto:0'), err


# -- --controller: the set-points a controller makes, checked at the servo ticks -----------------
CORNER_NC = """%
(an L at 12 m/min with a G64 P0.5 corner)
G21 G90 G17 G94
G64 P0.5
G0 X500 Y20 Z1200
G1 X700 F12000
G1 Y220
M2
%
"""


def _check_json(capsys, *args):
    code = main(['check', *args, '--json'])
    return code, json.loads(capsys.readouterr().out)


def _profile_with_acceleration(tmp_path, accel_mm_s2: float) -> str:
    from importlib import resources

    text = (resources.files('hexa_cnc') / 'profiles' / 'linuxcnc.yaml').read_text()
    assert 'max_acceleration_mm_s2: 10000.0' in text
    path = tmp_path / 'linuxcnc-hard.yaml'
    path.write_text(text.replace('max_acceleration_mm_s2: 10000.0', f'max_acceleration_mm_s2: {accel_mm_s2}'))
    return str(path)


def _finite_differences(q, h):
    """Leg speed, acceleration and jerk at the ticks, computed here on their own: the axes at rest
    before the first tick and held after the last (edge padding), np.gradient's central differences
    for the speed and the jerk, the second difference for the acceleration."""
    n, pad = q.shape[0], 3
    qp = np.pad(q, ((pad, pad), (0, 0)), mode='edge')
    v = np.gradient(qp, h, axis=0)[pad : pad + n]
    a_all = np.zeros_like(qp)
    a_all[1:-1] = (qp[2:] - 2.0 * qp[1:-1] + qp[:-2]) / (h * h)
    a = a_all[pad : pad + n]
    j = np.gradient(a_all, h, axis=0)[pad : pad + n]
    return np.abs(v), np.abs(a), np.abs(j)


def _trajectory(program, profile):
    from hexa_cam.setpoints import setpoint_table
    from hexa_cam.task import load_task
    from hexa_cnc.controller import load_profile, setpoint_source
    from hexa_plant.config import load_machine

    task, machine = load_task(program), load_machine('paper')
    src = setpoint_source(
        load_profile(profile), table=setpoint_table(task, machine, 0.01), task=task, machine=machine,
        T_p_s=0.01, T_s_s=0.001,
    )  # fmt: skip
    t, q, vel = src.trajectory()
    return t, q, vel, machine


@pytest.mark.parametrize('hard', [False, True])
def test_a_corner_the_paper_timing_holds_but_linuxcncs_planner_does_not(tmp_path, capsys, hard):
    program = tmp_path / 'corner.nc'
    program.write_text(CORNER_NC)
    profile = _profile_with_acceleration(tmp_path, 30000.0) if hard else 'linuxcnc'
    code, paper = _check_json(capsys, str(program))
    assert code == 0 and paper['feasible'] and 'controller' not in paper  # quintic ramps, a stop at the corner
    code, doc = _check_json(capsys, str(program), '--controller', profile)
    c = doc['controller']
    assert code == 1 and doc['exit'] == 1 and doc['feasible'] is False and doc['task_timing_feasible'] is True
    assert c['name'] == 'linuxcnc' and c['setpoints'] == 'cartesian_planner' and c['T_s_s'] == 0.001
    assert c['n_violations'] == len(c['violations']) > 0
    measures = {v['measure'] for v in c['violations']}
    assert measures == ({'leg_jerk', 'leg_accel'} if hard else {'leg_jerk'})
    # every violation names the controller and the G-code line it is on (the blend: the line it leaves)
    assert all(v['where'].startswith('linuxcnc: segment ') for v in c['violations'])
    assert {v['where'].split('(')[1].rstrip(')') for v in c['violations']} == {
        f'line, {program}:6',
        f'line, {program}:7',
    }
    # the numbers, against finite differences computed here on the controller's own trajectory
    t, q, vel, machine = _trajectory(str(program), profile)
    h = 1e-3
    assert np.allclose(np.diff(t), h, rtol=0, atol=1e-12)
    v, a, j = _finite_differences(q, h)
    assert float(np.abs(v - np.abs(vel)).max()) < 0.02 * v.max()  # the cubic's own speed, to O(h^2)
    by = {'leg_speed': v, 'leg_accel': a, 'leg_jerk': j}
    for p in c['peaks']:
        if p['measure'] in by:
            leg = int(p['channel'].split()[1]) - 1
            assert p['value'] == pytest.approx(by[p['measure']][:, leg].max(), rel=1e-9, abs=1e-9)
    limits = {
        'leg_speed': machine.leg_speed_max_mm_s,
        'leg_accel': machine.leg_accel_max_mm_s2,
        'leg_jerk': machine.leg_jerk_max_mm_s3,
    }
    for name, values in by.items():
        over = values > limits[name]
        mine = [x for x in c['violations'] if x['measure'] == name]
        covered = np.zeros_like(over)
        for x in mine:
            leg = int(x['channel'].split()[1]) - 1
            k = int(round(x['t_peak_s'] / h))
            assert x['peak'] == pytest.approx(values[k, leg], rel=1e-9)
            assert x['limit'] == limits[name] and x['excess_pct'] == pytest.approx(
                100.0 * (values[k, leg] / limits[name] - 1.0), rel=1e-9
            )
            span = (t >= x['t_start_s'] - 1e-9) & (t <= x['t_end_s'] + 1e-9)
            assert over[span, leg].all()  # a violation spans ticks over the limit only ...
            covered[span, leg] = True
        assert np.array_equal(covered, over), name  # ... and every tick over it is in one
    if hard:  # 30 m/s^2 on the tool: the legs' acceleration peaks over the machine's 10 m/s^2
        assert a.max() > 1.2 * machine.leg_accel_max_mm_s2


def test_controller_paper_is_todays_check_bit_for_bit(capsys, tmp_path):
    code_a, a = _check_json(capsys, 'paper-line', '--feed', '60')
    code_b, b = _check_json(capsys, 'paper-line', '--feed', '60', '--controller', 'paper')
    assert code_a == code_b == 1 and a == b and 'controller' not in a


def test_a_bad_controller_is_one_line(tmp_path):
    for bad in ('nowhere', str(tmp_path / 'missing.yaml')):
        r = hexa('check', 'paper-line', '--controller', bad)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert 'Traceback' not in r.stderr
