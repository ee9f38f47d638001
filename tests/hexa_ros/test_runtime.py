"""hexa_ros.runtime: the executors nodes spin on, spin slices, the scheduling policy of a node
process; hexa_ros.lockstep's realtime start and timer phase."""

import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy

from hexa_ros import runtime
from hexa_ros.env import fresh_domain_id
from hexa_ros.lockstep import align_timer, realtime_start_ns


@pytest.mark.parametrize('kind', runtime.EXECUTORS)
def test_each_executor_runs_timers_in_slices(ros_context, kind):
    node = rclpy.create_node(f'slice_probe_{kind}', context=ros_context)
    executor = runtime.make_executor(ros_context, kind)
    calls = []
    node.create_timer(0.005, lambda: calls.append(time.monotonic()))
    executor.add_node(node)
    try:
        t0 = time.monotonic()
        runtime.spin_slice(executor, 0.2)
        took = time.monotonic() - t0
        assert 0.19 < took < 0.6
        assert 15 <= len(calls) <= 41  # a 5 ms timer over 0.2 s
    finally:
        runtime.shutdown_executor(executor)
        node.destroy_node()


@pytest.mark.parametrize('kind', runtime.EXECUTORS)
def test_an_executor_shut_down_leaves_nothing_to_print(kind):
    """Rclpy's MultiThreadedExecutor leaves a task whose InvalidHandle is printed when it is
    collected (into a later test's stderr, once on CI); shutdown_executor reads it."""
    code = (
        'import gc, rclpy; from hexa_ros import runtime\n'
        'ctx = rclpy.Context(); rclpy.init(context=ctx)\n'
        'node = rclpy.create_node("p", context=ctx); executor = runtime.make_executor(ctx, %r)\n'
        'node.create_timer(0.005, lambda: None); executor.add_node(node)\n'
        'runtime.spin_slice(executor, 0.2); runtime.shutdown_executor(executor); node.destroy_node()\n'
        'del executor; gc.collect(); rclpy.shutdown(context=ctx); print("ok")\n' % kind
    )
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stdout, done.stderr) == (0, 'ok\n', '')


# A launcher (its pid in HEXA_LAUNCHER_PID) that starts one node process the way hexa run does,
# prints the node's pid and waits; the test SIGKILLs the launcher only.
LAUNCHER = """
import os, subprocess, sys, time
env = {**os.environ, 'HEXA_LAUNCHER_PID': str(os.getpid())}
log = open(os.environ['NODE_LOG'], 'w')
node = subprocess.Popen([sys.executable, '-c', sys.argv[1]], env=env, stderr=log, start_new_session=True)
print(node.pid, flush=True)
time.sleep(600)
"""
NODE = """
import os, rclpy.node
from hexa_ros import runtime
from hexa_ros.env import fresh_domain_id

class Idle(rclpy.node.Node):
    PARAMS = []

    def __init__(self):
        super().__init__('idle')
        self.create_timer(0.01, lambda: None)

    def on_stop(self, executor):
        open(os.environ['STOPPED_FILE'], 'w').write('stopped')

raise SystemExit(runtime.node_main(Idle, ['idle']))
"""


def _pid_alive(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'  # a zombie of init has ended
    except OSError:
        return False


def test_a_node_whose_launcher_is_killed_stops_itself(tmp_path):
    """A `hexa run` SIGKILLed (the OOM killer, a test timeout) cannot stop its nodes; each node sees
    its parent gone and stops as on Ctrl-C (on_stop runs: the recorder closes its bag)."""
    stopped = tmp_path / 'stopped'
    log = tmp_path / 'node.log'
    env = {**os.environ, 'STOPPED_FILE': str(stopped), 'NODE_LOG': str(log), 'ROS_DOMAIN_ID': str(fresh_domain_id())}
    launcher = subprocess.Popen([sys.executable, '-c', LAUNCHER, NODE], env=env, stdout=subprocess.PIPE, text=True)
    node_pid = None
    try:
        node_pid = int(launcher.stdout.readline())
        time.sleep(2.0)  # the node spins (rclpy up)
        assert _pid_alive(node_pid) and not stopped.exists()
        launcher.kill()
        launcher.wait()
        t_end = time.monotonic() + 10.0
        while _pid_alive(node_pid) and time.monotonic() < t_end:
            time.sleep(0.05)
        assert not _pid_alive(node_pid) and stopped.read_text() == 'stopped'
        assert log.read_text() == f'idle: its launcher (pid {launcher.pid}) is gone; stopping\n'
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
        if node_pid is not None and _pid_alive(node_pid):  # ours: never left running
            os.kill(node_pid, signal.SIGKILL)


FAILING_NODE = """
import os, rclpy.node
from hexa_plant.exceptions import FkpError
from hexa_ros import runtime

class Failing(rclpy.node.Node):
    PARAMS = []

    def __init__(self):
        super().__init__('failing')
        self.ticks = 0
        self.create_timer(0.01, self.tick)

    def tick(self):
        self.ticks += 1
        if self.ticks == 5:
            raise FkpError("fkp: msolve: the run's budget of 60 s of exact solves is spent (61 calls)")

    def on_stop(self, executor):
        open(os.environ['STOPPED_FILE'], 'w').write(f'stopped after {self.ticks} ticks')

raise SystemExit(runtime.node_main(Failing, ['failing']))
"""


@pytest.mark.parametrize('kind', runtime.EXECUTORS)
def test_a_hexa_error_during_the_run_is_one_line_naming_the_node(tmp_path, kind):
    """What the plant printed when the CI's run spent its msolve budget was a traceback; it is
    one line naming the node, exit 1, and the node still stops as on Ctrl-C (on_stop runs)."""
    stopped = tmp_path / 'stopped'
    env = {
        **os.environ,
        'STOPPED_FILE': str(stopped),
        'ROS_DOMAIN_ID': str(fresh_domain_id()),
        runtime.EXECUTOR_ENV: kind,
    }
    done = subprocess.run([sys.executable, '-c', FAILING_NODE], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == runtime.EXIT_RUN_FAILED and 'Traceback' not in done.stderr
    lines = done.stderr.splitlines()
    assert lines[-1] == "failing: fkp: msolve: the run's budget of 60 s of exact solves is spent (61 calls)"
    if kind == 'events':  # rclpy's C++ events executor logs the callback's exception itself first
        assert lines[0].startswith('[FATAL]') and "Exception in 'timers' callback: fkp: msolve" in lines[0]
    else:
        assert len(lines) == 1
    ticks = int(stopped.read_text().removeprefix('stopped after ').removesuffix(' ticks'))
    assert ticks >= 5  # the multi-threaded executor may have started the next tick


def test_without_a_launcher_pid_a_node_never_counts_its_parent_gone():
    assert runtime.parent_gone({})() is False
    assert runtime.parent_gone({runtime.PARENT_ENV: 'abc'})() is False
    assert runtime.parent_gone({runtime.PARENT_ENV: str(os.getppid())})() is False
    assert runtime.parent_gone({runtime.PARENT_ENV: str(os.getpid())})() is True  # not our parent


def test_executor_kind_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv(runtime.EXECUTOR_ENV, 'single')
    assert runtime.executor_kind() == 'single'
    assert runtime.executor_kind('events') == 'events'
    monkeypatch.setenv(runtime.EXECUTOR_ENV, 'fast')
    with pytest.raises(ValueError, match=r"^HEXA_EXECUTOR: 'fast' is not one of events, single, multi$"):
        runtime.executor_kind()


def test_realtime_start_is_ahead_and_on_a_block_boundary():
    now = 1_700_000_000_123_456_789
    t0 = realtime_start_ns(now, 10_000_000, lead_ns=500_000_000)
    assert t0 % 10_000_000 == 0 and now + 500_000_000 <= t0 < now + 510_000_000


def test_align_timer_sets_the_phase_of_a_wall_timer(ros_context):
    node = rclpy.create_node('phase_probe', context=ros_context)
    executor = runtime.make_executor(ros_context, 'events')
    period_ns = 20_000_000
    fired = []
    timer = node.create_timer(period_ns / 1e9, lambda: fired.append(time.time_ns()))
    executor.add_node(node)
    try:
        t0 = (time.time_ns() // period_ns) * period_ns
        align_timer(timer, t0, period_ns, 0.25)
        runtime.spin_slice(executor, 0.25)
        phases = sorted(((t - t0) % period_ns) / period_ns for t in fired)
        assert len(phases) >= 8
        assert 0.2 < phases[len(phases) // 2] < 0.45  # median phase: a quarter period (+ latency)
    finally:
        executor.shutdown()
        node.destroy_node()


@pytest.mark.parametrize('policy, expected', [('batch', 'SCHED_BATCH'), ('normal', 'SCHED_OTHER'), ('', 'SCHED_OTHER')])
def test_hexa_sched_sets_the_process_policy(policy, expected):
    code = (
        'import os; from hexa_ros import runtime; print(runtime.apply_scheduling(), '
        'os.sched_getscheduler(0) == getattr(os, %r))' % expected
    )
    out = subprocess.run(
        [sys.executable, '-c', code],
        env={**os.environ, runtime.SCHED_ENV: policy},
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert out == [policy or 'normal', 'True']


def test_an_unknown_hexa_sched_is_refused():
    with pytest.raises(ValueError, match=r"^HEXA_SCHED: 'fifo' is not one of normal, batch$"):
        runtime.apply_scheduling({runtime.SCHED_ENV: 'fifo'})


def test_a_refused_sched_batch_falls_back_to_the_default(monkeypatch, capsys):
    def refuse(*_):
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    assert runtime.apply_scheduling({runtime.SCHED_ENV: 'batch'}) == 'normal'
    assert capsys.readouterr().err == (
        'HEXA_SCHED=batch: not applied (Operation not permitted); running with the default policy\n'
    )
