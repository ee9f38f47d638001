"""`hexa run`: the node graph, one process per node (the executables the ament index names,
exactly what `ros2 run` starts) or all nodes in one process on one executor (composed).

Every node gets a generated standard ROS parameters file. Processes run loopback-only on
the run's own ROS_DOMAIN_ID (hexa_ros.env). The launcher watches them: a process that
exits, or a plant that reports a stall (or stops reporting), ends the run with the node
named. Whatever happens, every process it started is stopped by PID: SIGINT, then SIGKILL
of its process group after a grace period. The result is the evaluator's live summary plus,
for the per-tick arrays, the bag the recorder wrote (a temporary one when no --bag was asked
for); in realtime mode it also carries the missed servo cycles the plant counted.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from hexa_eval.exceptions import GraphError
from hexa_eval.graph.composed import run_composed, serial_executor
from hexa_eval.graph.plan import MODES, START_ORDER, executable_path, node_plan, ros_args, write_params
from hexa_eval.graph.watch import WATCH_SLICE_S, init_context, watch_run
from hexa_eval.runner import SimConfig, prepare
from hexa_ros.topics import DEFAULT_NAMESPACE

GRACE_S = 3.0


class _Processes:
    """Children started by this launcher (each leads its own process group), stopped by PID."""

    def __init__(self):
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}

    def start(self, name, argv, env, log: Path):
        self.logs[name] = log
        with open(log, 'wb') as out:
            self.procs[name] = subprocess.Popen(
                argv, env=env, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True
            )

    def exited(self):
        return [(n, p.returncode) for n, p in self.procs.items() if p.poll() is not None]

    def tail(self, name, n=3) -> str:
        try:
            lines = [ln for ln in self.logs[name].read_text(errors='replace').splitlines() if ln.strip()]
        except OSError:
            return ''
        return ' | '.join(lines[-n:])

    def stop(self, grace_s: float = GRACE_S):
        """SIGINT to every live child; after grace_s, SIGKILL to what is left of its group."""
        live = [p for p in self.procs.values() if p.poll() is None]
        for p in live:
            try:
                p.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass
        t_end = time.monotonic() + grace_s
        for p in self.procs.values():
            try:
                p.wait(max(0.0, t_end - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            try:  # the group the child leads (start_new_session): it and anything it started
                os.killpg(p.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            p.wait()


def run_graph(
    config: SimConfig,
    *,
    mode: str = 'lockstep',
    composed: bool = False,
    bag_dir=None,
    replace: dict[str, str] | None = None,
    progress=None,
    domain_id: int | None = None,
    stop_flag=None,
    on_started=None,
    executor: str | None = None,
    fkp_batch: str = 'block',
    keep_dir=None,
    viz: bool = True,
    namespace: str = DEFAULT_NAMESPACE,
    frame_prefix: str = '',
):
    """Run the node graph for config and return its hexa_eval.bag.RunResult (a SimResult).

    With bag_dir the recorder writes every topic there and the result's per-tick arrays come
    from the bag (`hexa analyze`); without it no recorder runs and the result holds the
    evaluator's summary with tick times only (errors None, other per-tick arrays NaN).
    stop_flag (hexa_ros.runtime.StopFlag) ends the run cleanly when set (Ctrl-C);
    on_started({node: pid}) is called once every process has been started; executor
    ('events' or 'single', see hexa_ros.runtime) is what every node spins on. Every node, and
    the launcher's own monitor, runs in ``namespace`` (its /clock too, in lock-step): two runs in
    two namespaces share one ROS domain; frame_prefix (m2/) keeps their frame trees apart (the
    tool pose, the errors, the markers and /tf name m2/base ...). viz: run the visualizer (the machine as markers,
    hexa_plant.visualizer_node). keep_dir (an existing directory): the generated parameter files
    <node>.yaml and the node logs logs/<node>.log go there and stay (otherwise into a temporary
    directory, removed at the end).
    """
    from hexa_ros.runtime import executor_kind

    if mode not in MODES:
        raise GraphError(f'--mode {mode}: expected one of {", ".join(MODES)}')
    try:
        executor = executor_kind(executor)
    except ValueError as exc:
        raise GraphError(str(exc)) from None
    wall0 = time.perf_counter()
    prep = prepare(config)
    bag = None if bag_dir is None else Path(bag_dir)
    if bag is not None and bag.exists():
        raise GraphError(f'{bag}: bag directory already exists')
    work = Path(tempfile.mkdtemp(prefix='hexa-run-')) if keep_dir is None else Path(keep_dir)
    try:
        specs = node_plan(
            config,
            mode=mode,
            bag_dir=bag,
            replace=replace,
            fkp_batch=fkp_batch,
            shared_servo_input=composed and serial_executor(executor),
            viz=viz,
            namespace=namespace,
            frame_prefix=frame_prefix,
        )
        files = {s.name: write_params(work, s) for s in specs}
        if composed:
            summary_doc = run_composed(
                specs, files, prep, progress, domain_id, stop_flag, executor, mode, bag is not None
            )
        else:
            summary_doc = _run_processes(
                specs, files, work, prep, progress, domain_id, stop_flag, on_started, executor, mode, bag is not None
            )
        return _result(prep, bag, summary_doc, time.perf_counter() - wall0)
    finally:
        if keep_dir is None:
            shutil.rmtree(work, ignore_errors=True)


def _result(prep, bag: Path | None, summary_doc: dict, wall_s: float):
    """The evaluator's summary; per-tick arrays from the bag when there is one."""
    import numpy as np

    from hexa_common.timegrid import tick_time_s
    from hexa_eval.bag import RunResult, analyze_bag
    from hexa_eval.exceptions import BagError
    from hexa_eval.metrics import Summary
    from hexa_eval.runner import SimConfig, Ticks

    summary = None if summary_doc['summary'] is None else Summary.from_dict(summary_doc['summary'])
    if bag is not None:
        try:
            result = analyze_bag(bag)
        except BagError as exc:
            raise GraphError(f'recorder: the bag does not hold the run ({exc})') from None
        result.summary = summary  # the evaluator's live numbers
        result.wall_s = wall_s
        result.abort, result.controller = summary_doc.get('abort'), prep.profile.summary()
        result.feed_plan = summary_doc['result'].get('feed_plan')  # feed auto: the evaluator's report
        return result
    doc = summary_doc['result']
    n = int(summary_doc['n_ticks'])
    config = SimConfig.from_dict(summary_doc['config'])
    k = np.arange(n) if doc.get('mode') != 'realtime' else np.asarray(summary_doc['ticks'], dtype=np.int64)
    N = prep.follower.n_per_block
    nan6 = np.full((n, 6), np.nan)
    ticks = Ticks(
        np.asarray(tick_time_s(k // N, k % N, config.T_p_s, config.T_s_s), dtype=float),
        nan6,
        nan6,
        nan6,
        nan6,
        nan6,
        np.full((n, 3), np.nan),
        np.full((n, 4), np.nan),
    )
    return RunResult(
        config,
        ticks,
        None,
        summary,
        int(doc.get('fkp_fallbacks', 0)),
        wall_s,
        feed_m_min=float(doc['feed_m_min']),
        mode=doc.get('mode', 'lockstep'),
        missed_cycles=dict(doc.get('missed_by_servo') or {}),
        plant_skipped=int(doc.get('plant_skipped', 0)),
        ticks_planned=int(summary_doc.get('ticks_planned', n)),
        reported_following_error_um=doc.get('following_error_max_um'),
        ticks_timed=int(doc.get('ticks_timed', 0)),
        ticking_wall_s=float(doc.get('ticking_wall_s', 0.0)),
        abort=summary_doc.get('abort'),
        controller=prep.profile.summary(),
        feed_plan=doc.get('feed_plan'),
    )


def _run_processes(
    specs, files, work: Path, prep, progress, domain_id, stop_flag, on_started, executor_name, mode, recording: bool
) -> dict:
    import rclpy

    from hexa_ros.env import apply_loopback_defaults, run_environment
    from hexa_ros.monitor import RunMonitor
    from hexa_ros.runtime import EXECUTOR_ENV, PARENT_ENV, SCHED_ENV, make_executor, shutdown_executor, spin_slice

    env = run_environment(domain_id=domain_id)
    env[EXECUTOR_ENV] = executor_name
    # lock-step is a simulation: a woken node must not preempt the one publishing (runtime.apply_scheduling)
    env[SCHED_ENV] = 'batch' if mode == 'lockstep' else 'normal'
    env[PARENT_ENV] = str(os.getpid())  # the nodes stop if this process dies (hexa_ros.runtime)
    argvs = {s.name: [str(executable_path(s.package, s.executable)), *ros_args(s, files[s.name])] for s in specs}
    (work / 'logs').mkdir(exist_ok=True)
    procs = _Processes()
    apply_loopback_defaults()
    ctx = init_context(int(env['ROS_DOMAIN_ID']))
    monitor = RunMonitor(context=ctx, namespace=specs[0].namespace)
    executor = make_executor(ctx, executor_name)
    executor.add_node(monitor)
    try:
        for s in sorted(specs, key=lambda s: START_ORDER.get(s.name, 2)):
            procs.start(s.name, argvs[s.name], env, work / 'logs' / f'{s.name}.log')
        if on_started is not None:
            on_started({n: p.pid for n, p in procs.procs.items()})
        watch_run(
            lambda: spin_slice(executor, WATCH_SLICE_S), monitor, procs, prep.n_ticks, progress, stop_flag, recording
        )
        return monitor.summary
    finally:
        procs.stop()
        shutdown_executor(executor)
        monitor.destroy_node()
        rclpy.shutdown(context=ctx)
