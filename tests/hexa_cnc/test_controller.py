"""Controller profiles (hexa_cnc.controller): loading, the factories, plug-ins, and an abort as a result."""

import dataclasses
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from hexa_cnc.controller import builtin_profiles, load_profile, profile_from_text, servo_law, setpoint_source
from hexa_cnc.exceptions import ControllerError
from hexa_cnc.follower import PathFollower
from hexa_cnc.servo import IdealServo, PidServo
from hexa_common.plugins import PluginError
from hexa_eval.runner import SimConfig, simulate

T_S = 0.001
GAINS = dict(kp_1_s=300.0, ki_1_s2=0.0, kd=0.0, kff=1.0)

# A law that trips after a set number of ticks, and one that copies the PID: plug-ins by module:Class.
PLUGIN = textwrap.dedent(
    """
    from hexa_cnc.exceptions import ControllerAbort
    from hexa_cnc.servo import PidServo


    class TripAfter(PidServo):
        def __init__(self, n_axes, T_s_s, trip_tick, **gains):
            super().__init__(n_axes, T_s_s, **gains)
            self.trip_tick, self.k = int(trip_tick), 0

        def step(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None):
            if self.k == self.trip_tick:
                raise ControllerAbort('following_error', 'joint 2 following error', axis=2, value_mm=0.5, limit_mm=0.1)
            self.k += 1
            return super().step(setpoint_mm, setpoint_velocity_mm_s, measured_mm)


    class GoalCheck(PidServo):
        def finish(self, measured_mm):
            raise ControllerAbort('GOAL_TOLERANCE_VIOLATED', 'goal tolerance violated', axis=0)
    """
)


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    (tmp_path / 'hexa_test_laws.py').write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield 'hexa_test_laws'
    sys.modules.pop('hexa_test_laws', None)


def profile_file(tmp_path, text: str):
    path = tmp_path / 'profile.yaml'
    path.write_text(textwrap.dedent(text))
    return str(path)


def test_builtin_paper_profile_takes_the_runs_order_and_servo():
    p = load_profile('paper')
    assert 'paper' in builtin_profiles()
    assert p.uses_run_servo and p.uses_run_order and p.setpoints == 'cam_table'
    assert isinstance(servo_law(p, n_axes=6, T_s_s=T_S, servo='ideal'), IdealServo)
    law = servo_law(p, n_axes=6, T_s_s=T_S, servo='pid', gains=GAINS)
    assert isinstance(law, PidServo) and law.kp_1_s == 300.0


def test_a_profile_naming_pid_gives_the_same_bits_as_the_paper_profile_with_servo_pid(tmp_path):
    path = profile_file(
        tmp_path,
        """
        name: my-pid
        setpoints: cam_table
        servo: pid
        servo_params: {kp_1_s: 300.0, ki_1_s2: 0.0, kd: 0.0, kff: 1.0}
        """,
    )
    base = SimConfig(task='paper-line', servo='pid', feed_m_min=60.0)
    a = simulate(base)
    b = simulate(dataclasses.replace(base, servo='ideal', controller=path))
    assert_array_equal(a.ticks.measured_mm, b.ticks.measured_mm)
    assert a.summary == b.summary
    assert b.controller == {'name': 'my-pid', 'setpoints': 'cam_table', 'interpolator': 'paper', 'servo': 'pid'}


def test_setpoint_source_of_the_paper_profile_is_the_path_follower():
    from hexa_cam.setpoints import setpoint_table
    from hexa_cam.task import load_task
    from hexa_plant.config import load_machine

    task, machine = load_task('paper-line'), load_machine('paper')
    table = setpoint_table(task, machine, 0.01)
    src = setpoint_source('paper', table=table, order=5, T_p_s=0.01, T_s_s=T_S)
    ref = PathFollower(table.t_s, table.length_mm, table.velocity_mm_s, table.accel_mm_s2, 5, 0.01, T_S)
    for a, b in zip(src.trajectory(), ref.trajectory()):
        assert_array_equal(a, b)


@pytest.mark.parametrize(
    'text, where, what',
    [
        ('name: x\nservo: pidd\n', ':2:8:', "'pidd' is neither a built-in"),
        ('name: x\nsetpoints: joint\n', ':2:12:', 'expected one of cam_table, cartesian_planner, external'),
        ('name: x\ncolour: red\n', ':2:1:', 'unknown key'),
        ('servo: pid\n', ':1:1:', 'missing key name'),
        ('name: x\nservo: paper\nservo_params: {kp_1_s: 3}\n', ':3:15:', "takes the run's gains"),
        ('name: x\nplanner: {a: 1}\n', ':2:10:', 'go with setpoints: cartesian_planner or external'),
        ('name: x\nsetpoints: cartesian_planner\ninterpolator: paper\n', ':3:15:', 'a Cartesian planner needs'),
        ('name: x\nservo_params: [1, 2]\n', ':2:15:', 'expected a mapping of parameters'),
        ('name: x\nservo: pid\nservo_params: {kp_1_s: {a: 1}}\n', ':3:24:', 'expected a number, a name or a list'),
    ],
)
def test_a_bad_profile_is_one_line_at_its_place(text, where, what):
    with pytest.raises(ControllerError) as info:
        profile_from_text(text, 'p.yaml')
    line = str(info.value)
    assert line.startswith('p.yaml' + where), line
    assert what in line and '\n' not in line


def test_a_refused_servo_parameter_names_the_profiles_line(tmp_path):
    path = profile_file(tmp_path, 'name: x\nservo: pid\nservo_params: {kp_1_s: 1, ki_1_s2: 0, kd: 0, kff: 1, kq: 3}\n')
    with pytest.raises(ControllerError, match=r'profile.yaml:3:15: servo_params: pid: .*kq'):
        simulate(SimConfig(task='paper-line', controller=path))
    path = profile_file(tmp_path, 'name: x\nservo: pid\nservo_params: {kp_1_s: -1, ki_1_s2: 0, kd: 0, kff: 1}\n')
    with pytest.raises(ControllerError, match=r'profile.yaml:3:15: servo_params: .*kp_1_s: must be >= 0'):
        simulate(SimConfig(task='paper-line', controller=path))


def test_plugins_by_module_and_class(plugin_module):
    law = servo_law(
        profile_from_text(
            f'name: x\nservo: {plugin_module}:TripAfter\nservo_params: {{trip_tick: 3, kp_1_s: 1, '
            'ki_1_s2: 0, kd: 0, kff: 1}\n'
        ),
        n_axes=1,
        T_s_s=T_S,
    )
    assert law.trip_tick == 3
    with pytest.raises(PluginError, match="servo law: 'hexa_test_laws:Nope': module 'hexa_test_laws' has no 'Nope'"):
        servo_law(profile_from_text(f'name: x\nservo: {plugin_module}:Nope\n'), n_axes=1, T_s_s=T_S)
    with pytest.raises(PluginError, match="cannot import 'no_such_module_here'"):
        servo_law(profile_from_text('name: x\nservo: no_such_module_here:X\n'), n_axes=1, T_s_s=T_S)


@pytest.mark.parametrize('keep_ticks', [True, False])
def test_an_abort_is_a_result_with_every_tick_before_it(tmp_path, plugin_module, keep_ticks):
    trip = 400
    path = profile_file(
        tmp_path,
        f"""
        name: trips
        servo: {plugin_module}:TripAfter
        servo_params: {{trip_tick: {trip}, kp_1_s: 300, ki_1_s2: 0, kd: 0, kff: 1}}
        """,
    )
    config = SimConfig(task='paper-line', controller=path, feed_m_min=60.0)
    result = simulate(config, keep_ticks=keep_ticks)
    assert result.aborted
    a = result.abort
    assert (a['code'], a['message'], a['axis'], a['tick']) == ('following_error', 'joint 2 following error', 2, trip)
    assert a['t_s'] == pytest.approx(trip * T_S, abs=1e-12)
    assert result.simulated_s == pytest.approx(trip * T_S, abs=1e-12)
    # The ticks before the abort are those of the run that did not abort.
    whole = simulate(dataclasses.replace(config, controller='paper', servo='pid'))
    if keep_ticks:
        assert len(result.ticks.t_s) == trip
        assert_array_equal(result.ticks.measured_mm, whole.ticks.measured_mm[:trip])
    doc = result.to_dict()
    assert doc['aborted']['code'] == 'following_error' and doc['controller']['name'] == 'trips'


def test_an_abort_before_any_tick_has_no_summary(tmp_path, plugin_module):
    path = profile_file(
        tmp_path,
        f'name: t\nservo: {plugin_module}:TripAfter\nservo_params: {{trip_tick: 0, kp_1_s: 3, ki_1_s2: 0, '
        'kd: 0, kff: 1}\n',
    )
    result = simulate(SimConfig(task='paper-line', controller=path))
    assert result.summary is None and result.abort['tick'] == 0 and result.simulated_s == 0.0
    assert 'eps_max_um' not in result.to_dict()


def test_a_goal_check_after_the_last_tick(tmp_path, plugin_module):
    path = profile_file(tmp_path, f'name: g\nservo: {plugin_module}:GoalCheck\nservo_params: {GAINS}\n')
    result = simulate(SimConfig(task='paper-line', controller=path, feed_m_min=60.0), keep_ticks=False)
    n = round(result.simulated_s / T_S)
    assert result.abort['code'] == 'GOAL_TOLERANCE_VIOLATED' and result.abort['tick'] == n
    assert result.summary is not None and np.isfinite(result.summary.finish_um)


def test_hexa_sim_exits_1_on_an_abort_and_says_why(tmp_path, plugin_module):
    path = profile_file(
        tmp_path,
        f'name: t\nservo: {plugin_module}:TripAfter\nservo_params: {{trip_tick: 300, kp_1_s: 300, '
        'ki_1_s2: 0, kd: 0, kff: 1}\n',
    )
    env_path = str(tmp_path)
    import os

    env = dict(os.environ, PYTHONPATH=env_path + os.pathsep + os.environ.get('PYTHONPATH', ''))
    cmd = [sys.executable, '-m', 'hexa_eval.cli', 'sim', 'paper-line', '--feed', '60', '--controller', path]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 1, out.stderr
    assert 'ABORTED by the controller (following_error): joint 2 following error at t = 0.3000 s' in out.stdout
    out = subprocess.run(cmd + ['--json'], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 1 and json.loads(out.stdout)['aborted']['tick'] == 300


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.dictionaries(
        st.sampled_from(['name', 'setpoints', 'interpolator', 'servo', 'servo_params', 'planner', 'bogus']),
        st.one_of(st.text(max_size=8), st.integers(), st.none(), st.dictionaries(st.text(max_size=4), st.integers())),
        max_size=5,
    )
)
def test_any_profile_document_loads_or_is_refused_in_one_line(doc):
    import yaml

    try:
        profile_from_text(yaml.safe_dump(doc), 'h.yaml')
    except ControllerError as exc:
        assert str(exc).startswith('h.yaml') and '\n' not in str(exc)


SHORT_LINE = str(__import__('pathlib').Path(__file__).parents[1] / 'ros' / 'short_line.yaml')


@pytest.mark.parametrize('name', ['paper', 'linuxcnc', 'jtc'])
def test_every_builtin_profile_runs_the_paper_line_to_its_end(name):
    assert name in builtin_profiles()
    result = simulate(SimConfig(task=SHORT_LINE, controller=name), keep_ticks=False)
    assert result.abort is None and result.controller['name'] == name
    s = result.summary
    assert 0.0 < s.finish_um < 100.0 and 0.0 < s.dev_max_um < 200.0  # µm: a real surface, no blow-up
    if name == 'linuxcnc':
        # LinuxCNC plans its own trapezoid: 20 mm at a = 10 m/s² never reaches 500 mm/s, a triangle of
        # 2 sqrt(L/a) = 89.4 ms; cubic.c lags one trajectory period and the run ends on a T_p block.
        assert 0.0894 <= result.simulated_s <= 0.0894 + 0.001 + 0.010 + 1e-9
    else:  # the CAM's table: the task's own timing, to its last block
        from hexa_cam.task import load_task

        assert result.simulated_s == pytest.approx(load_task(SHORT_LINE).duration_s, abs=0.010)


def test_linuxcnc_aborts_with_a_following_error_on_an_axis_too_slow_to_follow():
    from hexa_plant.actuator import AxisLimits

    # The legs of the paper line need ~200-500 mm/s; a drive limited to 100 mm/s falls behind until
    # the error passes LinuxCNC's limit (MIN_FERROR 0.5 mm at rest up to FERROR 1 mm at speed).
    slow = AxisLimits(v_max_mm_s=100.0)
    result = simulate(SimConfig(task='paper-line', controller='linuxcnc', axis=slow))
    a = result.abort
    assert a is not None and a['code'] == 'following_error'
    assert a['message'] == f'joint {a["axis"]} following error'
    assert 0.5 <= a['limit_mm'] <= 1.0 and a['value_mm'] > a['limit_mm']
    # it tripped when the error first passed the limit, not earlier: the tick before was within it
    ticks = result.ticks
    assert len(ticks.t_s) == a['tick'] > 10
    lag = np.abs(ticks.setpoint_mm - ticks.measured_mm)[:, a['axis']]
    assert lag[-1] <= 1.0 + 1e-9
    fast = simulate(SimConfig(task='paper-line', controller='linuxcnc'), keep_ticks=False)
    assert fast.abort is None  # the default drive follows
