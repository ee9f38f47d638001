"""The real LinuxCNC 2.9 in the loop (hexa_cnc.linuxcnc_real): its configuration for the believed
machine, a session that runs the paper line as G-code, what it leaves behind, and its aborts.

The oracle of the joint stream is hexa's own IKP (hexa_plant.kinematics.ikp) of the believed machine
at the program's start and end poses; halsampler prints 6 decimals, so samples agree within 1e-6 mm.
"""

from __future__ import annotations

import math
import os
import signal
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexa_cam.gcode_writer import write_gcode
from hexa_cam.task import load_task
from hexa_cnc.exceptions import ControllerAbort, LinuxcncError
from hexa_cnc.linuxcnc_real import config as lconfig
from hexa_cnc.linuxcnc_real import session as lsession
from hexa_plant.config import load_machine
from hexa_plant.kinematics import ikp, rotation_matrices

STREAM_TOL_MM = 1e-6  # halsampler's 6 decimals
WHY = lsession.linuxcnc_available()
needs_linuxcnc = pytest.mark.skipif(WHY is not None, reason=f'LinuxCNC not installed: {WHY}')
LOCK_WAIT_S = 120.0  # another test process's LinuxCNC may hold the machine's one lock


# -- the configuration (pure) ------------------------------------------------------------------------


def test_config_is_the_believed_machine(tmp_path):
    machine = load_machine('paper')
    written = lconfig.write_config(tmp_path, machine, T_s_s=0.0005, home_position_mm=[500, 20, 1200])
    ini, hal = written.ini_path.read_text(), written.hal_path.read_text()
    assert 'SERVO_PERIOD = 500000' in ini and 'KINEMATICS = genhexkins' in ini
    assert f'DISPLAY = {written.display_path}' in ini
    for i in range(6):
        for frame, pts in (('base', machine.base_mm), ('platform', machine.platform_mm)):
            for k, c in enumerate('xyz'):
                assert f'setp genhexkins.{frame}.{i}.{c} {float(pts[i][k])!r}\n' in hal
        assert f'net J{i}:pos-cmd joint.{i}.pos-cmd => sampler.0.pin.{i}' in hal
        assert f'MAX_VELOCITY = {machine.leg_speed_max_mm_s!r}' in ini
    home = ikp(machine, [500, 20, 1200], np.eye(3))[0]
    np.testing.assert_allclose(written.home_joints_mm, home, rtol=0, atol=1e-12)
    assert f'HOME = {home[3]:.9f}' in ini
    assert 'linuxcncrsh' not in ini and 'PYVCP' not in ini


def test_planner_mapping_is_checked(tmp_path):
    machine = load_machine('paper')
    with pytest.raises(LinuxcncError, match='unknown key'):
        lconfig.write_config(tmp_path, machine, T_s_s=0.001, home_position_mm=[0, 0, 1000], profile={'speed': 1})
    with pytest.raises(LinuxcncError, match='ferror_mm: expected a number > 0'):
        lconfig.planner_settings({'planner': {'ferror_mm': -1}}, machine)
    with pytest.raises(LinuxcncError, match='whole number of ns'):
        lconfig.write_config(tmp_path, machine, T_s_s=0.0010000003, home_position_mm=[0, 0, 1000])


def _rpy(a, b, c):
    ca, sa, cb, sb, cc, sc = (f(x) for x in (a, b, c) for f in (math.cos, math.sin))
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rz @ ry @ rx


@settings(max_examples=200, deadline=None)
@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_genhexkins_angles_rebuild_the_rotation(a, b, c):
    R = _rpy(a, b, c)
    abc = np.radians(lconfig.genhexkins_abc_deg(R))
    np.testing.assert_allclose(_rpy(*abc), R, atol=1e-12)
    np.testing.assert_allclose(rotation_matrices(R)[0], R)


@pytest.mark.parametrize(
    ('text', 'code', 'axis'),
    [
        ('joint 2 following error', 'following_error', 2),
        ('Exceeded POSITIVE soft limit (1700.00000) on joint 4', 'joint_limit', 4),
        ('kinematicsInverse failed', 'kinematics_error', None),
        ('G1 move on line 4 fails kinematicsInverse', 'kinematics_error', None),
        ('Unknown g code used', 'linuxcnc_error', None),
    ],
)
def test_linuxcnc_messages_become_controller_aborts(text, code, axis):
    abort = lsession.abort_from_message(text)
    assert isinstance(abort, ControllerAbort) and not isinstance(abort, LinuxcncError)
    assert (abort.code, abort.axis, abort.message, str(abort)) == (code, axis, text, text)


# -- the real thing ------------------------------------------------------------------------------------


@pytest.fixture(scope='module')
def paper_line_program(tmp_path_factory):
    task = load_task('paper-line')
    path = write_gcode(task, tmp_path_factory.mktemp('programs') / 'paper-line.ngc')
    return task, path


def _session(**kwargs):
    task = load_task('paper-line')
    start = task.evaluate(0.0)
    return lsession.LinuxcncSession(
        load_machine('paper'),
        T_s_s=0.001,
        home_position_mm=start.position_mm[0],
        home_rotation=start.R[0],
        lock_wait_s=LOCK_WAIT_S,
        **kwargs,
    )


def _assert_nothing_left(session):
    assert session.leftovers == {'shm': [], 'sem': [], 'dev_shm': [], 'sockets': [], 'processes': [], 'lock': False}
    for pid, info in session._tracked.items():
        assert not lsession._alive(pid, info), (pid, info)
    assert not lsession.LOCK_FILE.exists()
    assert not session.directory.exists()


@needs_linuxcnc
def test_paper_line_through_the_real_linuxcnc(paper_line_program):
    task, program = paper_line_program
    machine = load_machine('paper')
    with _session() as session:
        session.prepare()
        # no process of the session listens on any port (linuxcncsvr without TCP, no linuxcncrsh)
        held = lsession.socket_inodes(session.processes())
        assert not [s for s in lsession.listening_sockets() if s[3] in held]
        result = session.run_all(program)
    start, end = task.segments[0].start_mm, task.segments[-1].end_mm
    first = ikp(machine, start, np.eye(3))[0]
    last = ikp(machine, end, np.eye(3))[0]
    assert np.abs(result.joints_mm[0] - first).max() <= STREAM_TOL_MM
    assert np.abs(result.joints_mm[-1] - last).max() <= STREAM_TOL_MM
    # one sample per servo period, servo time = index * T_s, long enough for 1100+ mm at <= 30 m/min
    np.testing.assert_array_equal(result.index, np.arange(result.index.size))
    assert result.t_s[-1] >= (task.length_mm / 500.0)
    assert result.t_s[-1] < task.length_mm / 500.0 + 1.0
    # the legs move continuously: no jump between servo periods beyond the legs' speed limit
    assert np.abs(np.diff(result.joints_mm, axis=0)).max() <= machine.leg_speed_max_mm_s * 0.001
    _assert_nothing_left(session)


@needs_linuxcnc
@pytest.mark.parametrize('victim', ['rtapi_app', 'linuxcnc'])
def test_a_linuxcnc_killed_mid_run_leaves_nothing(paper_line_program, victim):
    _, program = paper_line_program
    session = _session()
    killed = []
    with pytest.raises(LinuxcncError, match='linuxcnc-real: '):
        with session:
            session.prepare()
            for index, _ in session.run(program):
                if index[-1] > 300 and not killed:
                    killed = [p for p, info in session.processes().items() if info[0] == victim]
                    for pid in killed:
                        os.kill(pid, signal.SIGKILL)
    assert killed
    _assert_nothing_left(session)


@needs_linuxcnc
def test_a_joint_too_slow_for_the_program_is_linuxcncs_following_error(paper_line_program):
    _, program = paper_line_program
    session = _session(profile={'planner': {'joint_max_velocity_mm_s': 50.0}})
    with pytest.raises(ControllerAbort) as err:
        with session:
            session.prepare()
            session.run_all(program)
    assert err.value.code == 'following_error'
    assert err.value.message == f'joint {err.value.axis} following error'
    assert 0 <= err.value.axis < 6
    _assert_nothing_left(session)


@needs_linuxcnc
def test_a_second_linuxcnc_is_refused_while_one_runs():
    with _session() as session:
        other = lsession.LinuxcncSession(load_machine('paper'), T_s_s=0.001, home_position_mm=[500, 20, 1200])
        t0 = time.monotonic()
        with pytest.raises(LinuxcncError, match='another LinuxCNC is running'):
            other.start()
        assert time.monotonic() - t0 < 1.0
        assert session.processes()  # the first one untouched
    _assert_nothing_left(session)


def test_a_task_tilted_about_a_and_b_at_once_is_refused_for_genhexkins():
    from hexa_cam.task import task_from_yaml

    one_axis = task_from_yaml(
        'name: t\nfeed_m_min: 3\nstart: [0, 0, 1000]\nsegments:\n'
        '  - line: {to: [50, 0, 1000]}\n    orientation: {type: rotary, a_deg: [0, 10]}\n'
        '  - line: {to: [50, 50, 1000]}\n    orientation: {type: rotary, a_deg: [10, 0]}\n'
        '  - line: {to: [0, 50, 1000]}\n    orientation: {type: rotary, b_deg: [0, -8]}\n',
        'one.yaml',
    )
    lconfig.check_orientation_convention(one_axis)  # A, then B: both conventions agree
    both = task_from_yaml(
        'name: t\nfeed_m_min: 3\nstart: [0, 0, 1000]\nsegments:\n'
        '  - line: {to: [50, 0, 1000]}\n    orientation: {type: rotary, a_deg: [0, 10], b_deg: [0, 5]}\n',
        'both.yaml',
    )
    with pytest.raises(LinuxcncError, match=r'^linuxcnc-real: both.yaml: segments\[0\]: A and B both non-zero'):
        lconfig.check_orientation_convention(both)
    # and the conventions really differ there: genhexkins' angles of hexa's Rx(10) Ry(5) are not (10, 5, 0)
    R = rotation_matrices(both.orientations[0].rotation(both.segments[0].duration_s))[0]
    assert np.abs(lconfig.genhexkins_abc_deg(R) - [10.0, 5.0, 0.0]).max() > 0.1


@needs_linuxcnc
def test_ctrl_c_mid_run_closes_the_session(paper_line_program):
    _, program = paper_line_program
    session = _session()
    with pytest.raises(KeyboardInterrupt):
        with session:
            session.prepare()
            for index, _ in session.run(program):
                if index[-1] > 200:
                    raise KeyboardInterrupt  # what Ctrl-C raises in the caller
    _assert_nothing_left(session)
