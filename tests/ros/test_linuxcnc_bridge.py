"""The real LinuxCNC as the graph's controller (controller linuxcnc-real): node_plan's branch, and a
realtime run of the paper line whose bag holds LinuxCNC's whole joint stream, from which
`hexa analyze` gives the evaluator's numbers again, and after which nothing of LinuxCNC is left."""

from __future__ import annotations

import dataclasses
import os
import pwd
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hexa_cnc.linuxcnc_real import session as lsession
from hexa_eval.exceptions import GraphError
from hexa_eval.graph.plan import node_plan
from hexa_eval.runner import SimConfig
from hexa_ros.env import fresh_domain_id

WHY = lsession.linuxcnc_available()
STREAM_TOL_MM = 1e-6  # halsampler's 6 decimals


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_node_plan_puts_the_bridge_in_place_of_the_follower_and_the_servos(tmp_path):
    base = SimConfig(task='paper-line', machine='paper', controller_machine='compact', servo='pid')
    real = dataclasses.replace(base, controller='linuxcnc-real')
    specs = {s.name: s for s in node_plan(real, mode='realtime', bag_dir=tmp_path / 'bag')}
    assert list(specs) == ['cam', 'linuxcnc_bridge', 'plant', 'evaluator', 'visualizer', 'recorder']
    bridge = specs['linuxcnc_bridge']
    assert (bridge.package, bridge.executable) == ('hexa_cnc', 'linuxcnc_bridge')
    assert bridge.params['machine'] == 'compact'  # the believed machine
    assert bridge.params['ts_s'] == base.T_s_s and bridge.params['mode'] == 'realtime'
    assert specs['plant'].params['servo'] == 'ideal' and specs['plant'].params['machine'] == 'paper'
    assert specs['plant'].params['expected_readers'] == 2  # the evaluator and the recorder
    assert not [t for t in specs['recorder'].params['required'] if t.endswith('/setpoint')]
    with pytest.raises(GraphError, match='run with --mode realtime'):
        node_plan(real, mode='lockstep', bag_dir=None)
    # every other controller: the plan as before, node for node
    paper = node_plan(base, mode='realtime', bag_dir=tmp_path / 'bag')
    assert [s.name for s in paper][:3] == ['cam', 'path_follower', 'servo_1']
    plant = next(s for s in paper if s.name == 'plant')
    assert plant.params['servo'] == 'pid' and plant.params['expected_readers'] == 6 + 1 + 1


@pytest.mark.skipif(WHY is not None, reason=f'LinuxCNC not installed: {WHY}')
def test_paper_line_through_the_real_linuxcnc_in_the_graph(tmp_path):
    from hexa_cam.task import load_task
    from hexa_common.units import m_to_mm
    from hexa_eval.bag import analyze_bag, read_messages
    from hexa_eval.graph.launcher import run_graph
    from hexa_plant.config import load_machine
    from hexa_plant.kinematics import ikp

    before = lsession.Snapshot.take()
    config = SimConfig(task='paper-line', T_p_s=0.010, T_s_s=0.001, order=3, controller='linuxcnc-real')
    for attempt in (1, 2):
        bag = tmp_path / f'bag{attempt}'
        try:
            result = run_graph(config, mode='realtime', bag_dir=bag, domain_id=fresh_domain_id())
            break
        except GraphError as exc:
            # Seen under load (any controller): the plant's 'running' status recorded after its 'done'
            # (reception order), so the bag reads as unfinished. Not the bridge's; one more run.
            if attempt == 2 or 'the run did not finish (last /hexa/status state: running)' not in str(exc):
                raise
    # hexa analyze: the metrics again, from the bag alone
    assert analyze_bag(bag).summary.to_dict() == result.summary.to_dict()
    # the bag holds LinuxCNC's whole joint stream: the set-point blocks of every axis, one sample per
    # servo period over the run, from the start pose to the end pose (IKP of the believed machine)
    task, machine = load_task('paper-line'), load_machine('paper')
    first = ikp(machine, task.segments[0].start_mm, np.eye(3))[0]
    last = ikp(machine, task.segments[-1].end_mm, np.eye(3))[0]
    n_ticks = None
    for i in range(1, 7):
        # in stamp order (a burst of blocks may reach the recorder out of order)
        blocks = sorted((m for _, _, m in read_messages(bag, {f'/hexa/axis_{i}/setpoint'})), key=_stamp_ns)
        block_ticks = (np.array([_stamp_ns(b) for b in blocks]) - _stamp_ns(blocks[0])) // 10**6
        np.testing.assert_array_equal(block_ticks, np.arange(len(blocks)) * 10)  # one per T_p, none twice
        assert len(blocks[-1].points) == 0  # the end-of-path marker
        stream = np.array([p.positions[0] for b in blocks for p in b.points])
        n_ticks = n_ticks or stream.size
        assert stream.size == n_ticks > 2000
        stream_mm = m_to_mm(stream)  # the messages carry metres (REP 103)
        assert abs(stream_mm[0] - first[i - 1]) <= STREAM_TOL_MM
        assert abs(stream_mm[-1] - last[i - 1]) <= STREAM_TOL_MM
        # every command the plant got is that stream's sample for its tick
        t0 = _stamp_ns(blocks[0])
        commands = sorted((m for _, _, m in read_messages(bag, {f'/hexa/axis_{i}/command'})), key=_stamp_ns)
        assert len(commands[-1].position) == 0  # the end of the path
        ticks = [(_stamp_ns(c) - t0) // 10**6 for c in commands[:-1]]
        assert len(commands) > 100 and np.all(np.diff(ticks) > 0)
        np.testing.assert_array_equal([c.position[0] for c in commands[:-1]], stream[ticks])
    left = before.left_by(lsession.Snapshot.take(), pwd.getpwnam(lsession.RTAPI_USER).pw_uid)
    assert left == {'shm': [], 'sem': [], 'dev_shm': [], 'sockets': [], 'processes': [], 'lock': False}


def _session_up(timeout_s: float = 90.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        names = {info[0] for info in lsession.session_processes().values()}
        if {'milltask', 'halsampler'} <= names:
            return True
        time.sleep(0.2)
    return False


@pytest.mark.skipif(WHY is not None, reason=f'LinuxCNC not installed: {WHY}')
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGKILL])
def test_the_bridge_stopped_or_killed_leaves_nothing_of_linuxcnc(sig):
    """The node alone (no plant: LinuxCNC homed, waiting for t0). Ctrl-C closes the session; SIGKILL
    leaves LinuxCNC to shut itself down (its display sees the owner gone) and the next session's start
    removes the dead one's directory and what that shutdown left of its IPC."""
    uid = pwd.getpwnam(lsession.RTAPI_USER).pw_uid
    before = lsession.Snapshot.take()
    env = {**os.environ, 'ROS_DOMAIN_ID': str(fresh_domain_id()), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    node = subprocess.Popen(
        [sys.executable, '-m', 'hexa_cnc.linuxcnc_bridge_node', '--ros-args', '-p', 'task:=paper-line'],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        assert _session_up(), 'LinuxCNC did not come up'
        dirs = set(Path(lsession.SESSION_PARENT).glob(lsession.SESSION_PREFIX + '*'))
        node.send_signal(sig)
        rc = node.wait(timeout=60)
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
    assert rc == (0 if sig == signal.SIGINT else -signal.SIGKILL), node.stderr.read().decode()[-500:]
    nothing = {'shm': [], 'sem': [], 'dev_shm': [], 'sockets': [], 'processes': [], 'lock': False}
    # Ctrl-C: the node closed its session itself, nothing is left. SIGKILL: LinuxCNC shuts itself
    # down, no process, lock or socket is left; its shutdown may leave IPC of the session account
    # (seen: NML's semaphore), which the next start sweeps with the directory.
    judged = nothing.keys() if sig == signal.SIGINT else nothing.keys() - {'shm', 'sem', 'dev_shm'}
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        left = before.left_by(lsession.Snapshot.take(), uid)
        if not any(left[k] for k in judged):
            break
        time.sleep(0.3)
    assert {k: left[k] for k in judged} == {k: nothing[k] for k in judged}
    if sig == signal.SIGKILL:  # the sweep, as the next start runs it, once the shutdown has let go
        swept = set()
        while time.monotonic() < deadline:
            swept |= set(lsession.sweep_stale_sessions())
            if before.left_by(lsession.Snapshot.take(), uid) == nothing:
                break
            time.sleep(0.3)
        assert swept & dirs
        assert before.left_by(lsession.Snapshot.take(), uid) == nothing
    assert not set(Path(lsession.SESSION_PARENT).glob(lsession.SESSION_PREFIX + '*')) & dirs
