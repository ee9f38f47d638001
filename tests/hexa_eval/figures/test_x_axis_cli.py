"""--x-axis time|arc where figures are made: validated in one line, and arc plots against s."""

import os
import subprocess
import sys

import pytest


def hexa(*args):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *args], capture_output=True, text=True, env=env, timeout=300
    )


@pytest.mark.parametrize('command', [['sim', 'paper-line'], ['paper'], ['compare', 'paper-line']])
def test_a_bad_x_axis_is_one_line_and_exit_2(command):
    proc = hexa(*command, '--x-axis', 'distance')
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert "argument --x-axis: invalid choice: 'distance' (choose from 'time', 'arc')" in line


def test_sim_plots_against_path_position(tmp_path):
    from matplotlib.image import imread

    proc = hexa('sim', 'paper-line', '--order', '1', '--errors', 'off', '--x-axis', 'arc', '--plot', str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    errors = tmp_path / 'paper-line-o1-tp10-f30-errors.png'
    path = tmp_path / 'paper-line-o1-tp10-f30-path.png'
    assert imread(errors).shape[:2] == (792, 1260)  # the zoom column: 10.5 × 6.6 in at 120 dpi
    assert imread(path)[..., :3].std() > 0.01
