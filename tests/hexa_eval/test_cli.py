"""The hexa command as a user runs it: real subprocesses, exit codes, one-line errors, JSON."""

import json
import os
import subprocess
import sys

import pytest
from numpy.testing import assert_allclose

from hexa_plant.config import load_machine
from hexa_plant.kinematics import ikp


def hexa(*args, check=True):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *args], capture_output=True, text=True, env=env, timeout=300
    )
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def test_ikp_json_matches_the_core():
    out = json.loads(
        hexa('ikp', '--machine', 'paper', '--pose', '10', '-20', '1000', '0.01', '0', '0.02', '--json').stdout
    )
    expected = ikp(load_machine('paper'), [10, -20, 1000], [0.01, 0, 0.02])[0]
    assert_allclose(out['lengths_mm'], expected, rtol=1e-15)


def test_fkp_lists_every_real_solution_and_the_pose_is_among_them():
    lengths = ikp(load_machine('paper'), [30, 40, 950], [0.0, 0.02, 0.0])[0]
    out = json.loads(
        hexa('fkp', '--machine', 'paper', '--lengths', *map(lambda v: repr(float(v)), lengths), '--json').stdout
    )
    sols = out['solutions']
    assert len(sols) >= 2 and len(sols) % 2 == 0  # real solutions of the 6-6 FKP come in mirror pairs
    first = sols[0]
    assert_allclose(first['position_mm'], [30, 40, 950], atol=1e-9)
    assert_allclose(first['rotvec_rad'], [0.0, 0.02, 0.0], atol=1e-12)
    assert max(s['residual_mm'] for s in sols) < 1e-9
    text = hexa('fkp', '--machine', 'paper', '--lengths', *map(lambda v: repr(float(v)), lengths)).stdout
    assert f'{len(sols)} real assembly modes' in text


def test_sim_json_has_the_summary_keys_and_the_table_prints(tmp_path):
    out = json.loads(
        hexa(
            'sim', 'paper-arc', '--order', '1', '--tp', '10', '--ts', '1', '--feed', '30', '--errors', 'off', '--json'
        ).stdout
    )
    for key in ('eps_max_um', 'eps_min_um', 'ez_max_um', 'ez_min_um', 'dev_max_um', 'dev_min_um', 'finish_um'):
        assert isinstance(out[key], float)
    assert out['order'] == 1 and out['feed_m_min'] == 30.0 and out['errors'] == []
    assert 1.0 < out['dev_max_um'] < 100.0  # linear interpolation on the arc: microns, not nm or mm
    text = hexa('sim', 'paper-arc', '--order', '1', '--errors', 'off', '--plot', str(tmp_path)).stdout
    assert f'{out["dev_max_um"]:.3f}' in text
    pngs = sorted(p.name for p in tmp_path.glob('*.png'))
    assert len(pngs) == 2 and all((tmp_path / p).stat().st_size > 10_000 for p in pngs)


def test_set_changes_an_error_magnitude():
    quiet = json.loads(
        hexa('sim', 'paper-line', '--order', '3', '--errors', 'off', '--set', 'sensor_max_mm=0.002', '--json').stdout
    )
    assert quiet['errors'] == ['sensor']
    assert quiet['dev_max_um'] > 0.5


@pytest.mark.parametrize(
    'args, message',
    [
        (['sim', 'no-such-task'], 'no-such-task: no such task (built-in tasks:'),
        (['sim', 'paper-line', '--machine', 'nowhere.yaml'], 'nowhere.yaml: no such machine file'),
        (['sim', 'paper-line', '--set', 'warp=9'], '--set warp=9: unknown setting (known: T_c_s, '),
        (
            ['sim', 'paper-line', '--set', 'sensor_max_mm=-1'],
            '--set sensor_max_mm=-1: must be a finite number from 0 to 1 mm',
        ),
        (
            ['sim', 'paper-line', '--tp', '1', '--ts', '2'],
            '--ts 2.0, --tp 1.0: the servo cycle must not exceed T_p_s = 0.001 s',
        ),
        (['sim', 'paper-line', '--machine', 'compact'], 'leg'),
        # a ROS namespace, checked before any node starts (hexa_ros.topics.namespace_problem)
        (['run', 'paper-line', '--namespace', '2m'], "--namespace 2m: not a ROS namespace: '2m' starts with a digit"),
        (['run', 'paper-line', '--namespace', 'm-2'], "--namespace m-2: not a ROS namespace: '-' is not a letter"),
        (
            ['run', 'paper-line', '--namespace', '/m2/'],
            "--namespace /m2/: not a ROS namespace: an empty name between two '/' (or a trailing '/')",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message):
    proc = hexa(*args, check=False)
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_gcode_error_reaches_the_user_with_its_position(tmp_path):
    prog = tmp_path / 'bad.nc'
    prog.write_text('G21 G90\nG0 X0 Y0 Z800\nG1 X10 Y0 F3000\nG2 X20 Y0 I5 J0 Q7\n')
    proc = hexa('sim', str(prog), check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith(f'{prog}:4:')


def test_the_hexa_command_is_on_the_venvs_path():
    # the README: `source .venv/bin/activate` puts `hexa` on PATH (setup.cfg sends entry points
    # to lib/<pkg>, for ros2 run; the Makefile links the command into the venv's bin)
    exe = os.path.join(os.path.dirname(sys.executable), 'hexa')
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run(
        [exe, 'ikp', '--machine', 'paper', '--pose', '0', '0', '1000', '0', '0', '0', '--json'],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)['lengths_mm']) == 6
