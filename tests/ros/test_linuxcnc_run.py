"""`hexa run PROGRAM --interpreter linuxcnc`: the cam node reads the program through LinuxCNC's
interpreter, and the node graph gives hexa sim's numbers."""

import json
import os
import subprocess
import sys

import pytest

# Parameters and an expression: hexa's own front end refuses the program, LinuxCNC computes it.
PROGRAM = 'G21 G90 G17\n#<len> = 100\nG0 X500 Y20 Z1200\nG1 X[500 + #<len>] F30000\nM2\n'


def hexa(*args):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *args], capture_output=True, text=True, env=env, timeout=600
    )


@pytest.mark.requires_linuxcnc
def test_the_node_graph_runs_a_program_through_linuxcnc(tmp_path):
    prog = tmp_path / 'param.ngc'
    prog.write_text(PROGRAM)
    refused = hexa('run', str(prog), '--composed')
    assert refused.returncode == 2 and refused.stderr == f"{prog}:2:1: parameters ('#') are not supported\n"
    run = hexa('run', str(prog), '--interpreter', 'linuxcnc', '--composed', '--json')
    assert run.returncode == 0, run.stderr
    sim = hexa('sim', str(prog), '--interpreter', 'linuxcnc', '--json')
    assert sim.returncode == 0, sim.stderr
    a, b = json.loads(run.stdout), json.loads(sim.stdout)
    assert a['feed_m_min'] == b['feed_m_min'] == 30.0 and a['n_ticks'] == b['n_ticks'] == 300
    for key in ('finish_um', 'eps_max_um', 'dev_max_um'):
        assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-9), key
