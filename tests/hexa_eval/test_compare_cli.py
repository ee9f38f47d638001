"""`hexa compare`: one table of several controllers, the same numbers as `hexa sim` of each."""

import dataclasses
import json
import sys
import textwrap

import pytest

from hexa_eval.cli.main import main
from hexa_eval.runner import SimConfig, simulate

PID = 'name: my-pid\nservo: pid\nservo_params: {kp_1_s: 150.0, ki_1_s2: 0.0, kd: 0.0, kff: 1.0}\n'
TRIP = textwrap.dedent(
    """
    from hexa_cnc.exceptions import ControllerAbort
    from hexa_cnc.servo import PidServo


    class Trip(PidServo):
        def step(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None):
            if self.n_steps == 250:
                raise ControllerAbort('following_error', 'joint 4 following error', axis=4, value_mm=2.0, limit_mm=1.0)
            return super().step(setpoint_mm, setpoint_velocity_mm_s, measured_mm)
    """
)


@pytest.fixture
def profiles(tmp_path, monkeypatch):
    (tmp_path / 'pid.yaml').write_text(PID)
    (tmp_path / 'hexa_trip_law.py').write_text(TRIP)
    (tmp_path / 'trip.yaml').write_text(
        'name: trips\nservo: hexa_trip_law:Trip\nservo_params: {kp_1_s: 300, ki_1_s2: 0, kd: 0, kff: 1}\n'
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop('hexa_trip_law', None)


def test_compare_gives_each_controllers_own_numbers(capsys, profiles):
    pid = str(profiles / 'pid.yaml')
    code = main(['compare', 'paper-line', '--feed', '45', '--controllers', f'paper,{pid}', '--json'])
    out = capsys.readouterr().out
    assert code == 0
    doc = json.loads(out)
    rows = {r['controller']: r for r in doc['runs']}
    assert list(rows) == ['paper', 'my-pid']
    base = SimConfig(task='paper-line', feed_m_min=45.0)
    for name, config in (('paper', base), ('my-pid', dataclasses.replace(base, controller=pid))):
        s = simulate(config)
        assert rows[name]['finish_um'] == s.summary.finish_um
        assert rows[name]['dev_max_um'] == s.summary.dev_max_um
        assert rows[name]['cycle_s'] == s.simulated_s and rows[name]['aborted'] is None
    assert rows['my-pid']['following_max_um'] > 100.0  # the PID on the first-order drive lags the legs


def test_an_aborting_controller_is_a_row_and_exit_1(capsys, profiles, tmp_path):
    trip = str(profiles / 'trip.yaml')
    code = main(['compare', 'paper-line', '--controllers', f'paper,{trip}', '--plot', str(tmp_path / 'figs')])
    out = capsys.readouterr().out
    assert code == 1
    row = next(line for line in out.splitlines() if line.strip().startswith('trips'))
    assert 'following_error: joint 4 following error at 0.2500 s' in row
    assert (tmp_path / 'figs' / 'paper-line-controllers.png').stat().st_size > 10_000


@pytest.mark.parametrize('value', ['', ',', 'paper,,jtc', ','.join(['paper'] * 17 + ['x' + str(i) for i in range(17)])])
def test_bad_controller_lists_are_one_line(capsys, value):
    assert main(['compare', 'paper-line', f'--controllers={value}']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('--controllers')
