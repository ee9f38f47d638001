"""`hexa sim/check PROGRAM --interpreter linuxcnc [--ini FILE]` as a user runs it: subprocesses."""

import json
import os
import subprocess
import sys

import pytest

PROGRAM = 'G21 G90 G17\nG0 X500 Y20 Z1200\nG1 X700 F30000\nM2\n'  # 200 mm of the paper's line


def hexa(*args, env=None):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', **(env or {}))
    return subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *args], capture_output=True, text=True, env=env, timeout=300
    )


@pytest.mark.requires_linuxcnc
def test_sim_through_linuxcnc_is_the_sim_through_hexas_front_end(tmp_path):
    prog = tmp_path / 'line.ngc'
    prog.write_text(PROGRAM)
    theirs = hexa('sim', str(prog), '--interpreter', 'linuxcnc', '--json')
    assert theirs.returncode == 0, theirs.stderr
    ours = hexa('sim', str(prog), '--json')
    assert ours.returncode == 0, ours.stderr
    a, b = json.loads(theirs.stdout), json.loads(ours.stdout)
    assert a['feed_m_min'] == b['feed_m_min'] == 30.0 and a['simulated_s'] == b['simulated_s']
    assert a['n_ticks'] == b['n_ticks'] > 0
    for key in ('finish_um', 'eps_max_um', 'dev_max_um', 'ez_max_um'):
        assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-9), key


@pytest.mark.requires_linuxcnc
@pytest.mark.parametrize('command', ['sim', 'check'])
def test_a_program_linuxcnc_refuses_is_its_message_at_file_line(tmp_path, command):
    prog = tmp_path / 'bad.ngc'
    prog.write_text('G21 G90\nG0 X500 Y20 Z1200\nG1 X600 G2 F3000\nM2\n')
    proc = hexa(command, str(prog), '--interpreter', 'linuxcnc')
    assert proc.returncode == 2
    assert proc.stderr == f'{prog}:3: Two g codes used from same modal group\n'
    assert 'Traceback' not in proc.stderr and proc.stdout == ''


@pytest.mark.requires_linuxcnc
def test_check_through_linuxcnc_with_an_ini(tmp_path):
    (tmp_path / 'subs').mkdir()
    (tmp_path / 'subs' / 'cut.ngc').write_text('o<cut> sub\nG1 X[#1 + 500] F30000\no<cut> endsub\nM2\n')
    ini = tmp_path / 'hexa.ini'
    ini.write_text('[RS274NGC]\nPARAMETER_FILE = hexa.var\nSUBROUTINE_PATH = subs\n')
    prog = tmp_path / 'sub.ngc'
    prog.write_text('G21 G90\nG0 X500 Y20 Z1200\no<cut> call [200]\nM2\n')
    proc = hexa('check', str(prog), '--interpreter', 'linuxcnc', '--ini', str(ini), '--json')
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc['programmed_feed_m_min'] == pytest.approx(30.0, rel=1e-12)
    assert doc['feasible'] is True


def test_without_linuxcnc_the_option_says_so_in_one_line(tmp_path):
    prog = tmp_path / 'line.ngc'
    prog.write_text(PROGRAM)
    proc = hexa('sim', str(prog), '--interpreter', 'linuxcnc', env={'HEXA_LINUXCNC_GCODE': str(tmp_path / 'none.so')})
    assert proc.returncode == 2
    assert proc.stderr.startswith("--interpreter linuxcnc: LinuxCNC's interpreter is not installed (")
    assert proc.stderr.count('\n') == 1


@pytest.mark.parametrize(
    'args, message',
    [
        (['--ini', 'x.ini'], "--ini x.ini: an INI is read by LinuxCNC's interpreter only (add --interpreter linuxcnc)"),
        (['--interpreter', 'linuxcnc', '--ini', 'no/such.ini'], '--ini no/such.ini: no such INI file'),
    ],
)
def test_ini_option_is_checked_first(tmp_path, args, message):
    prog = tmp_path / 'line.ngc'
    prog.write_text(PROGRAM)
    proc = hexa('sim', str(prog), *args)
    assert proc.returncode == 2 and proc.stderr == message + '\n'
