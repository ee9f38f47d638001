"""The evaluator node in real runs: its errors topic carries `hexa sim`'s per-tick errors in metres,
bit for bit, one message per cutting tick; its diagnostics tell the truth: OK within tolerance,
WARN out of it or when the controller aborted, ERROR when a node of the run dies (and the plant
then stalls), the running metrics live and the summary at the end. A probe node in its own
context reads both topics as any ROS 2 tool would (standard message types, no hexa decoder)."""

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hexa_eval.graph.launcher import run_graph
from hexa_eval.graph.plan import START_ORDER, executable_path, node_plan, ros_args, write_params
from hexa_eval.live import ERROR_FIELDS, ERROR_NAMES
from hexa_eval.runner import SimConfig, simulate
from hexa_ros import conversions, qos, topics
from hexa_ros.env import apply_loopback_defaults, fresh_domain_id, run_environment

SHORT_LINE = str(Path(__file__).with_name('short_line.yaml'))
OK, WARN, ERROR = 0, 1, 2
WAIT_S = 60.0


def run_namespace() -> str:
    """The namespace a run's nodes start in: the one the plan's --ros-args give them (none: '/')."""
    plan = node_plan(SimConfig(task=SHORT_LINE), mode='lockstep', bag_dir=None)
    args = ros_args(next(s for s in plan if s.name == 'evaluator'), Path('evaluator.yaml'))
    return next((a.split(':=', 1)[1] for a in args if a.startswith('__ns:=')), '/')


class Probe:
    """A node on the run's domain, in its own context and thread, that keeps every errors message
    and every diagnostics status, subscribed before the run starts where the evaluator publishes
    (a relative topic in the run's namespace)."""

    def __init__(self, domain_id: int):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.node import Node
        from sensor_msgs.msg import JointState

        apply_loopback_defaults()  # before the context: the graph's loopback-only DDS profile, as run_graph's
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = Node('evaluator_probe', context=self.ctx)
        self.errors = []  # (stamp_ns, frame_id, names, positions)
        self.diagnostics = []  # (stamp_ns, level, message, {key: value})
        self.lock = threading.Lock()
        ns = run_namespace()
        self.node.create_subscription(JointState, self._full(topics.ERRORS, ns), self._on_errors, qos.OBSERVER)
        self.node.create_subscription(
            DiagnosticArray, self._full(topics.DIAGNOSTICS, ns), self._on_diagnostics, qos.DIAGNOSTICS
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    @staticmethod
    def _full(name: str, namespace: str) -> str:
        return name if name.startswith('/') else f'{namespace.rstrip("/")}/{name}'

    def _on_errors(self, msg) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self.lock:
            self.errors.append((stamp, msg.header.frame_id, list(msg.name), list(msg.position)))

    def _on_diagnostics(self, msg) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for s in msg.status:
            values = {kv.key: json.loads(kv.value) for kv in s.values}
            level = s.level[0] if isinstance(s.level, bytes) else s.level  # a ROS byte: bytes of one
            with self.lock:
                self.diagnostics.append((stamp, level, s.message, values))

    def _spin(self) -> None:
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=self.ctx)
        executor.add_node(self.node)
        while not self._stop.is_set():
            executor.spin_once(timeout_sec=0.02)
        executor.shutdown()

    def wait(self, what, timeout_s: float = WAIT_S):
        """Until what(self) is true (checked under the lock); what's last value."""
        t_end = time.monotonic() + timeout_s
        while True:
            with self.lock:
                got = what(self)
            if got or time.monotonic() > t_end:
                return got
            time.sleep(0.02)

    def final(self):
        got = self.wait(lambda p: next((d for d in p.diagnostics if d[2].startswith('run summary')), None))
        assert got is not None, f'no final diagnostics: {len(self.diagnostics)} live, {len(self.errors)} errors'
        return got

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self._thread.join()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


@pytest.fixture
def probe_domain():
    domain = fresh_domain_id()
    probe = Probe(domain)
    yield probe, domain
    probe.close()


def test_the_errors_topic_is_hexa_sims_errors_in_metres_and_an_ok_run_says_ok(probe_domain):
    """One process per node, lock-step: every cutting tick's errors (the short line cuts all of
    its ticks) equal simulate(..., keep_ticks=True).errors / 1e6 to the last bit; the diagnostics
    are OK live and at the end (tolerance 50 µm: the line's max ‖δ‖ is 33 µm), carry the running
    metrics with units in their keys, and the final one the run's summary."""
    probe, domain = probe_domain
    # 1 m/min: ~1,200 ticks, so that the live diagnostics (2 Hz of wall time) have a run to report
    # on even on an idle machine (at the task's own feed its 130 ticks took less than one period)
    config = SimConfig(task=SHORT_LINE, tolerance_um=50.0, feed_m_min=1.0)
    sim = simulate(config, keep_ticks=True)
    graph = run_graph(config, domain_id=domain)
    assert graph.summary == sim.summary and sim.summary.within_tolerance
    final = probe.final()
    n = len(sim.ticks.t_s)
    assert probe.wait(lambda p: len(p.errors) >= n, 5.0) and len(probe.errors) == n
    stamps = np.array([e[0] for e in probe.errors], dtype=np.int64)
    T_s_ns = round(config.T_s_s * 1e9)
    assert (np.diff(stamps) == T_s_ns).all()  # every tick once, in order
    assert {e[1] for e in probe.errors} == {conversions.BASE_FRAME}
    assert all(e[2] == list(ERROR_NAMES) for e in probe.errors)
    got = np.array([e[3] for e in probe.errors])
    want = np.stack([getattr(sim.errors, f) for f in ERROR_FIELDS], axis=1) / 1e6
    np.testing.assert_array_equal(got, want)  # bit for bit
    assert 1e-7 < np.abs(got[:, 1]).max() < 1e-4  # ε_z: microns, in metres

    stamp, level, message, values = final
    assert level == OK and message.startswith('run summary: within the 50 µm tolerance')
    assert stamp == stamps[-1]  # stamped with the last tick evaluated
    assert {k: values[k] for k in sim.summary.to_dict()} == sim.summary.to_dict()
    live = [d for d in probe.diagnostics if d[2].startswith('live')]
    assert live and all(d[1] == OK for d in live)
    keys = {'ticks_evaluated', 'finish_um', 'dev_max_um', 'ez_abs_max_um', 'within_tolerance', 'tolerance_um'}
    assert all(keys <= set(d[3]) for d in live) and live[-1][3]['tolerance_um'] == 50.0


def test_a_run_out_of_tolerance_warns_live_and_at_the_end(probe_domain, tmp_path):
    """--set tolerance_um=0.5 (with a bag): the deviation leaves the tube early, the live
    diagnostics turn WARN with it and the final one says by how much. (One process per node: a
    probe in the process of a composed run at times matched none of its publishers.)"""
    probe, domain = probe_domain
    config = SimConfig(task=SHORT_LINE, tolerance_um=0.5)
    sim = simulate(config, keep_ticks=False)
    graph = run_graph(config, domain_id=domain, bag_dir=tmp_path / 'bag')
    assert graph.summary == sim.summary and not sim.summary.within_tolerance
    stamp, level, message, values = probe.final()
    assert level == WARN
    assert message == f'run summary: out of tolerance: max ‖δ‖ {sim.summary.dev_max_um:.3f} µm > 0.5 µm'
    assert values['within_tolerance'] is False and values['dev_max_um'] == sim.summary.dev_max_um
    from hexa_eval.bag import read_messages

    recorded = [m for _, _, m in read_messages(tmp_path / 'bag', {'/hexa/diagnostics'})]
    assert recorded and recorded[-1].status[0].message == message  # the bag has it too
    live = [d for d in probe.diagnostics if d[2].startswith('live') and d[3]['cutting_ticks_evaluated']]
    assert all(d[1] == WARN for d in live if d[3]['within_tolerance'] is False)
    assert all(d[1] == OK for d in live if d[3]['within_tolerance'] is True)


def test_an_aborting_controller_warns_with_the_abort(probe_domain, trip_profile):
    probe, domain = probe_domain
    config = SimConfig(task=SHORT_LINE, tolerance_um=50.0, controller=str(trip_profile.path))
    sim = simulate(config)
    graph = run_graph(config, domain_id=domain)
    assert graph.abort == sim.abort and graph.abort['tick'] == trip_profile.tick
    stamp, level, message, values = probe.final()
    assert level == WARN
    assert message == (
        'run summary: aborted by the controller (following_error): joint 3 following error '
        f'at tick {trip_profile.tick} '
        f'(t = {sim.abort["t_s"]:.4f} s)'
    )
    assert values['aborted'] == sim.abort and values['finish_um'] == sim.summary.finish_um
    n = trip_profile.tick  # every tick before it
    assert probe.wait(lambda p: len(p.errors) >= n, 5.0) and len(probe.errors) == n


def _start(specs, files, env, logs: Path) -> dict:
    procs = {}
    for s in sorted(specs, key=lambda s: START_ORDER.get(s.name, 2)):
        argv = [str(executable_path(s.package, s.executable)), *ros_args(s, files[s.name])]
        with open(logs / f'{s.name}.log', 'wb') as out:
            procs[s.name] = subprocess.Popen(
                argv, env=env, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True
            )
    return procs


def _stop(procs: dict) -> None:
    """SIGINT to each, then SIGKILL to the group of any left after 5 s (by PID: ours only)."""
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    t_end = time.monotonic() + 5.0
    for p in procs.values():
        try:
            p.wait(max(0.0, t_end - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


# a participant whose goodbye was lost is dropped when its lease ends (Fast DDS' default 20 s), + margin
LEASE_S = 40.0


def test_a_servo_that_dies_mid_run_is_an_error_and_so_is_the_stall_it_causes(probe_domain, tmp_path):
    """The graph started as `ros2 launch` would (the plan's nodes and parameter files, no hexa
    launcher to end the run): servo_3 is stopped by PID mid-run; the evaluator says ERROR, that
    it left the graph, and, once the plant's watchdog (1 s here) calls it, the stall. Which comes
    first is the machine's: loaded, the watchdog fired before DDS had told the evaluator that the
    servo's participant was gone. That takes ~1 s (the servo exits in 0.3 s and says goodbye);
    when the goodbye is lost, the participant's lease (Fast DDS: 20 s) ends it: once in a loaded
    suite the evaluator had not heard 20 s after the stall."""
    probe, domain = probe_domain
    # ~4,800 ticks, ~10 s of run: the probe hears 200 errors ~8 s after start-up, and at 1 m/min
    # (~2.6 s of run) a loaded machine's late discovery put that after the end
    config = SimConfig(task=SHORT_LINE, feed_m_min=0.25)
    specs = node_plan(config, mode='lockstep', bag_dir=None)
    plant = next(s for s in specs if s.name == 'plant')
    plant.params['watchdog_s'] = 1.0
    files = {s.name: write_params(tmp_path, s) for s in specs}
    (tmp_path / 'logs').mkdir()
    procs = _start(specs, files, run_environment(domain_id=domain), tmp_path / 'logs')
    try:
        assert probe.wait(lambda p: len(p.errors) >= 200, 180.0), 'the run did not get going'
        with probe.lock:
            before = list(probe.diagnostics)
        assert not any(d[2].startswith('run summary') for d in before), 'the probe heard the run after it'
        procs['servo_3'].send_signal(signal.SIGTERM)
        left, stall = 'servo_3 left the graph during the run', 'waiting for servo_3'

        def since_kill(match):  # the first diagnostic after the kill that matches
            return lambda p: next((d for d in p.diagnostics[len(before) :] if match(d)), None)

        dead = probe.wait(since_kill(lambda d: d[1] == ERROR), 20.0)
        assert dead is not None, [d[2] for d in probe.diagnostics[-3:]]
        assert left in dead[2] or ('stalled at tick' in dead[2] and stall in dead[2]), dead[2]
        stalled = probe.wait(since_kill(lambda d: left in d[2] and stall in d[2]), LEASE_S)
        assert stalled is not None and stalled[1] == ERROR, [d[2] for d in probe.diagnostics[-3:]]
        assert stalled[3]['ticks_evaluated'] >= 200  # the running metrics go on
        # before the kill no node was called gone (a stall at tick 0 is the 1 s watchdog's, on start-up)
        assert before and not any('left the graph' in d[2] for d in before)
        assert all(d[1] == OK or 'out of tolerance' in d[2] or 'stalled at tick 0:' in d[2] for d in before)
    finally:
        _stop(procs)
    assert not any(p.poll() is None for p in procs.values())


def test_the_errors_bytes_are_a_standard_joint_state():
    """The evaluator's raw errors message decodes with rclpy's own deserializer (and hexa's) to the
    stamp, frame, names and positions it was written from, bit for bit."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from hexa_common.units import m_to_mm
    from hexa_eval.nodes.evaluator_node import ErrorsWriter
    from hexa_ros import wire

    values = [3.3e-5, -1.25e-6, float('nan'), 7.0e-7, 2.0 / 3.0 * 1e-5]
    data = ErrorsWriter('base').write(12_345_678_901_234, values)
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12345, 678_901_234)
    assert msg.header.frame_id == 'base' and list(msg.name) == list(ERROR_NAMES)
    np.testing.assert_array_equal(np.array(msg.position), values)
    assert len(msg.velocity) == 0 and len(msg.effort) == 0
    stamp, names, pos, vel, eff = wire.read_joint_state(data)  # hexa's decoder: metres -> core mm
    assert stamp == 12_345_678_901_234 and tuple(names) == ERROR_NAMES
    np.testing.assert_array_equal(pos, m_to_mm(np.array(values)))
    # and rosbags', which refuses a buffer longer than the message (rclpy's runs 8 bytes past it)
    from rosbags.typesys import Stores, get_typestore

    theirs = get_typestore(Stores.ROS2_KILTED).deserialize_cdr(data, 'sensor_msgs/msg/JointState')
    np.testing.assert_array_equal(theirs.position, values)
    assert ErrorsWriter('m2/base').write(0, values) != data  # the frame is the caller's
