"""`hexa run`: the node graph, one process per node (the executables the ament index names,
exactly what `ros2 run` starts) or all nodes in one process on one executor (composed).

Every node gets a generated standard ROS parameters file. Processes run loopback-only on
the run's own ROS_DOMAIN_ID (hexa_ros.env). The launcher watches them: a process that
exits, or a plant that reports a stall (or stops reporting), ends the run with the node
named. Whatever happens, every process it started is stopped by PID: SIGINT, then SIGKILL
after a grace period. The result is the evaluator's live summary plus, for the per-tick
arrays, the bag the recorder wrote (a temporary one when no --bag was asked for).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from hexa_eval.runner import SimConfig, SimResult, prepare

MODES = ('lockstep', 'realtime')
GRACE_S = 3.0
STATUS_SILENCE_S = 10.0   # the plant reports every 0.25 s; silence this long means it is gone
STARTUP_S = 60.0          # time for every node to start and the plant to begin ticking
DRAIN_S = 60.0


class GraphError(RuntimeError):
    """A run of the graph failed; the message names the node and why (one line)."""


@dataclass
class NodeSpec:
    name: str               # node name (also the parameters file key)
    package: str
    executable: str
    params: dict = field(default_factory=dict)

    def factory(self):
        """The node class for composed mode."""
        from hexa_cam.cam_node import Cam
        from hexa_cnc.path_follower_node import Follower
        from hexa_cnc.servo_node import Servo
        from hexa_eval.evaluator_node import Evaluator
        from hexa_eval.recorder_node import Recorder
        from hexa_plant.plant_node import PlantNode
        table = {('hexa_cam', 'cam'): Cam, ('hexa_cnc', 'path_follower'): Follower,
                 ('hexa_cnc', 'servo'): Servo, ('hexa_plant', 'plant'): PlantNode,
                 ('hexa_eval', 'evaluator'): Evaluator, ('hexa_eval', 'recorder'): Recorder}
        try:
            return table[(self.package, self.executable)]
        except KeyError:
            raise GraphError(f'{self.name}: {self.package}/{self.executable} cannot run composed '
                             '(only the hexa nodes can); run without --composed') from None


def node_plan(config: SimConfig, *, mode: str, bag_dir: Path, replace: dict[str, str] | None = None) -> list[NodeSpec]:
    """The run's nodes with their parameters (what the generated YAML files hold)."""
    from hexa_eval.evaluator_node import flatten_config
    c = config
    sim = {'use_sim_time': mode == 'lockstep'}
    e = c.errors
    specs = [
        NodeSpec('cam', 'hexa_cam', 'cam', {**sim, 'task': c.task, 'machine': c.machine,
                 'feed_m_min': float(c.feed_m_min or 0.0), 'T_p_s': c.T_p_s, 'T_c_s': float(c.T_c_s or 0.0),
                 'chord_mm': -1.0 if c.chord_mm is None else float(c.chord_mm), 'derivatives': c.derivatives,
                 'cad_resolution_mm': float(e.cad_resolution_mm)}),
        NodeSpec('path_follower', 'hexa_cnc', 'path_follower', {**sim, 'order': c.order, 'T_p_s': c.T_p_s,
                 'T_s_s': c.T_s_s, 'accel_max_mm_s2': float(c.accel_max_mm_s2 or 0.0),
                 'setpoint_resolution_mm': float(e.setpoint_resolution_mm), 'mode': mode}),
    ]
    g = c.gains
    for i in range(1, 7):
        specs.append(NodeSpec(f'servo_{i}', 'hexa_cnc', 'servo', {**sim, 'axis': i, 'servo': c.servo,
                     'T_p_s': c.T_p_s, 'T_s_s': c.T_s_s, 'kp_1_s': float(g.kp_1_s), 'ki_1_s2': float(g.ki_1_s2),
                     'kd': float(g.kd), 'kff': float(g.kff), 'mode': mode}))
    plant = {**sim, 'machine': c.machine, 'seed': c.seed, 'T_p_s': c.T_p_s, 'T_s_s': c.T_s_s, 'servo': c.servo,
             'expected_readers': 8, 'mode': mode}
    plant.update({f'errors.{k}': (float(v) if isinstance(v, float) else v) for k, v in e.to_dict().items()})
    plant.update({f'axis.{k}': float(v) for k, v in vars(c.axis).items()})
    specs.append(NodeSpec('plant', 'hexa_plant', 'plant', plant))
    specs.append(NodeSpec('evaluator', 'hexa_eval', 'evaluator', {**sim, **flatten_config(c)}))
    specs.append(NodeSpec('recorder', 'hexa_eval', 'recorder', {'bag_dir': str(bag_dir)}))
    for key, target in (replace or {}).items():
        pkg, _, exe = target.partition('/')
        if not pkg or not exe:
            raise GraphError(f'--replace {key}={target}: expected NODE=PACKAGE/EXECUTABLE')
        hits = [s for s in specs if s.name == key or s.name.rsplit('_', 1)[0] == key]
        if not hits:
            raise GraphError(f'--replace {key}: no such node (nodes: {", ".join(s.name for s in specs)})')
        for s in hits:
            s.package, s.executable = pkg, exe
    return specs


def executable_path(package: str, executable: str) -> Path:
    """lib/<package>/<executable> under the package's ament prefix (what `ros2 run` starts)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise GraphError(f'{package}: not in the ament index (AMENT_PREFIX_PATH); run `make build` and '
                         'source ros2_ws/install/setup.bash') from None
    path = Path(prefix) / 'lib' / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise GraphError(f'{package}/{executable}: no executable {path}')
    return path


def write_params(directory: Path, spec: NodeSpec) -> Path:
    path = directory / f'{spec.name}.yaml'
    path.write_text(yaml.safe_dump({spec.name: {'ros__parameters': spec.params}}, sort_keys=True))
    return path


def ros_args(spec: NodeSpec, params_file: Path) -> list[str]:
    return ['--ros-args', '--params-file', str(params_file), '-r', f'__node:={spec.name}']


class _Processes:
    """Children started by this launcher, stopped by PID only."""

    def __init__(self):
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}

    def start(self, name, argv, env, log: Path):
        self.logs[name] = log
        with open(log, 'wb') as out:
            self.procs[name] = subprocess.Popen(argv, env=env, stdout=out, stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL, start_new_session=True)

    def exited(self):
        return [(n, p.returncode) for n, p in self.procs.items() if p.poll() is not None]

    def tail(self, name, n=3) -> str:
        try:
            lines = [ln for ln in self.logs[name].read_text(errors='replace').splitlines() if ln.strip()]
        except OSError:
            return ''
        return ' | '.join(lines[-n:])

    def stop(self, grace_s: float = GRACE_S):
        live = [p for p in self.procs.values() if p.poll() is None]
        for p in live:
            try:
                p.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass
        t_end = time.monotonic() + grace_s
        for p in live:
            try:
                p.wait(max(0.0, t_end - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _watch(monitor_spin, monitor, procs: _Processes | None, n_ticks: int, progress, stop_flag) -> None:
    """Spin the launcher's monitor until summary + closed bag, or raise GraphError naming the node."""
    t0 = time.monotonic()
    last_tick = -1
    while True:
        monitor_spin()
        if stop_flag is not None and stop_flag.requested:
            raise KeyboardInterrupt
        if procs is not None:
            for name, code in procs.exited():
                raise GraphError(f'{name}: exited with code {code} during the run'
                                 + (f' ({procs.tail(name)})' if procs.tail(name) else ''))
        st = monitor.status
        if st is not None:
            tick = st.get('n_ticks') if st.get('state') == 'done' else st.get('tick', 0)
            if progress and tick != last_tick:
                progress(min(int(tick or 0), n_ticks), n_ticks)
                last_tick = tick
            if st.get('state') == 'stalled':
                who = ', '.join(st.get('waiting_for') or []) or 'unknown'
                raise GraphError(f'stalled at tick {st.get("tick")}: no progress for {st.get("idle_s")} s, '
                                 f'waiting for {who}')
            if st.get('state') != 'done' and monitor.status_age_s() > STATUS_SILENCE_S:
                raise GraphError(f'plant: no status for {monitor.status_age_s():.1f} s (hung or gone)')
        elif time.monotonic() - t0 > STARTUP_S:
            raise GraphError(f'plant: no status within {STARTUP_S:.0f} s of the start')
        if monitor.summary is not None and monitor.recorder is not None:
            return
        if st is not None and st.get('state') == 'done' and time.monotonic() - monitor.status_at > DRAIN_S:
            missing = 'evaluator summary' if monitor.summary is None else 'recorder closing the bag'
            raise GraphError(f'run done but no {missing} within {DRAIN_S:.0f} s')


def run_graph(config: SimConfig, *, mode: str = 'lockstep', composed: bool = False, bag_dir=None,
              replace: dict[str, str] | None = None, progress=None, domain_id: int | None = None,
              stop_flag=None, on_started=None) -> SimResult:
    """Run the node graph for config and return the result (see module docstring).

    stop_flag (hexa_ros.runtime.StopFlag) ends the run cleanly when set (Ctrl-C);
    on_started({node: pid}) is called once every process has been started.
    """
    if mode not in MODES:
        raise GraphError(f'--mode {mode}: expected one of {", ".join(MODES)}')
    if mode == 'realtime':
        raise GraphError('--mode realtime: not implemented by this graph yet (use lockstep)')
    if composed and replace:
        raise GraphError('--replace needs separate processes; drop --composed')
    wall0 = time.perf_counter()
    prep = prepare(config)
    work = Path(tempfile.mkdtemp(prefix='hexa-run-'))
    keep_bag = bag_dir is not None
    bag = Path(bag_dir) if keep_bag else work / 'bag'
    if bag.exists():
        raise GraphError(f'{bag}: bag directory already exists')
    try:
        specs = node_plan(config, mode=mode, bag_dir=bag, replace=replace)
        files = {s.name: write_params(work, s) for s in specs}
        if composed:
            summary_doc = _run_composed(specs, files, prep.n_ticks, progress, domain_id, stop_flag)
        else:
            summary_doc = _run_processes(specs, files, work, prep.n_ticks, progress, domain_id, stop_flag,
                                         on_started)
        return _result(config, bag, summary_doc, time.perf_counter() - wall0)
    finally:
        shutil.rmtree(work, ignore_errors=True) if not keep_bag else shutil.rmtree(work / 'logs', ignore_errors=True)


def _result(config: SimConfig, bag: Path, summary_doc: dict, wall_s: float) -> SimResult:
    from hexa_eval.bag import analyze_bag
    from hexa_eval.metrics import Summary
    from_bag = analyze_bag(bag)
    from_bag.summary = Summary.from_dict(summary_doc['summary'])   # the evaluator's live numbers
    from_bag.fkp_fallbacks = int(summary_doc['result'].get('fkp_fallbacks', 0))
    from_bag.wall_s = wall_s
    return from_bag


def _run_processes(specs, files, work: Path, n_ticks, progress, domain_id, stop_flag, on_started) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from hexa_ros.env import apply_loopback_defaults, run_environment
    from hexa_ros.monitor import RunMonitor
    env = run_environment(domain_id=domain_id)
    argvs = {s.name: [str(executable_path(s.package, s.executable)), *ros_args(s, files[s.name])] for s in specs}
    (work / 'logs').mkdir(exist_ok=True)
    procs = _Processes()
    apply_loopback_defaults()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env['ROS_DOMAIN_ID']),
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    monitor = RunMonitor(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(monitor)
    try:
        # observers first so they match every stream from its start
        order = sorted(specs, key=lambda s: {'recorder': 0, 'evaluator': 1, 'plant': 3}.get(s.name, 2))
        for s in order:
            procs.start(s.name, argvs[s.name], env, work / 'logs' / f'{s.name}.log')
        if on_started is not None:
            on_started({n: p.pid for n, p in procs.procs.items()})
        _watch(lambda: executor.spin_once(timeout_sec=0.1), monitor, procs, n_ticks, progress, stop_flag)
        return monitor.summary
    finally:
        procs.stop()
        executor.shutdown()
        monitor.destroy_node()
        rclpy.shutdown(context=ctx)


def _run_composed(specs, files, n_ticks, progress, domain_id, stop_flag) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from hexa_ros.env import apply_loopback_defaults, fresh_domain_id
    from hexa_ros.monitor import RunMonitor
    from hexa_ros.runtime import stop_nodes
    apply_loopback_defaults()
    if domain_id is None:
        domain_id = int(os.environ['ROS_DOMAIN_ID']) if os.environ.get('ROS_DOMAIN_ID') else fresh_domain_id()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=ctx)
    nodes = []
    try:
        monitor = RunMonitor(context=ctx)
        executor.add_node(monitor)
        for s in sorted(specs, key=lambda s: {'recorder': 0, 'evaluator': 1, 'plant': 3}.get(s.name, 2)):
            try:
                node = s.factory()(context=ctx, cli_args=ros_args(s, files[s.name]))
            except Exception as exc:
                raise GraphError(f'{s.name}: {exc}') from None
            nodes.append(node)
            executor.add_node(node)
        _watch(lambda: executor.spin_once(timeout_sec=0.1), monitor, None, n_ticks, progress, stop_flag)
        return monitor.summary
    finally:
        stop_nodes(executor, nodes)
        executor.shutdown()
        rclpy.shutdown(context=ctx)
