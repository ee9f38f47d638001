"""Node-graph speed: lock-step real-time factor and realtime missed servo cycles.

Prints one JSON object:
- lockstep: the paper's line (T_p 10 ms, T_s 1 ms, order 3, errors on, the whole line: 2290
  ticks) composed and one process per node, without and with the recorder; the plant's own
  wall clock over the ticks after the first block (start-up and the first exact FKP excluded)
  gives ticks/s and the real-time factor (simulated s per wall s). Targets: >= 1.0 composed,
  >= 0.5 multi-process.
- realtime: the same line in realtime mode at T_s 1 ms; share of the servo cycles missed
  (command late or absent when the plant applied its tick, or tick skipped). Target < 1 %
  composed. Also composed at T_s 2, 5, 10 ms: where the graph keeps up.
- executors: composed lock-step on the 20 mm test line with each rclpy executor.
- profile: where the time of one composed lock-step tick goes, per callback (wall inside
  each callback, summed per role) and outside them (executor and middleware).
The machine's load average is recorded: every figure depends on what else runs on it.
Usage: python bench/bench_graph.py [--quick]   (needs `make build`: the ament index)
"""

import argparse
import collections
import inspect
import json
import os
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('hexa_common', 'hexa_ros', 'hexa_plant', 'hexa_cam', 'hexa_cnc', 'hexa_eval')
SHORT_LINE = ROOT / 'tests' / 'ros' / 'short_line.yaml'
PROFILE_SKIP_TICKS = 20  # the first two blocks: start-up and the exact first pose


def ament_index():
    prefixes = [str(ROOT / 'ros2_ws' / 'install' / p) for p in PACKAGES]
    if not all(Path(p).is_dir() for p in prefixes):
        sys.exit(f'{Path(sys.argv[0]).stem}: ros2_ws is not built; run `make build`')  # bench_evaluator's too
    os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(prefixes + [os.environ.get('AMENT_PREFIX_PATH', '')])
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def timed_run(config, tmp: Path, **kw):
    from hexa_eval.exceptions import GraphError
    from hexa_eval.graph.launcher import run_graph

    t0 = time.perf_counter()
    try:
        r = run_graph(config, **kw)
    except GraphError as exc:  # recorded, not hidden: the other figures still count
        return {'error': str(exc), 'run_wall_s': round(time.perf_counter() - t0, 2)}
    d = r.to_dict()
    return {
        'ticks': d['ticks_timed'] + 1,
        'ticks_per_s': round(d['ticks_per_s'], 1),
        'real_time_factor': round(d['real_time_factor'], 4),
        'run_wall_s': round(time.perf_counter() - t0, 2),
        'missed_cycles': d['missed_cycles'],
        'missed_cycle_share': round(d['missed_cycle_share'], 5),
        'plant_skipped': d['plant_skipped'],
    }


def profile_composed(config):
    """Wall time inside each callback of a composed lock-step run, per tick, grouped by role."""
    from rclpy.node import Node

    from hexa_eval.graph import launcher as graph
    from hexa_plant import plant_node

    inside = collections.defaultdict(lambda: [0, 0.0])
    on = {'v': False}
    marks = {}

    def wrap(key, cb):
        def timed(*a):
            t = time.perf_counter()
            try:
                return cb(*a)
            finally:
                if on['v']:
                    e = inside[key]
                    e[0] += 1
                    e[1] += time.perf_counter() - t

        try:
            sig = inspect.signature(cb)
        except (TypeError, ValueError):
            return timed
        if sig.parameters:
            return timed

        # keep the callback cheap for rclpy to inspect (hexa_ros.timers), or the profile
        # would add 10-20 us per timer call that a real run does not have
        def no_args():
            timed()

        no_args.__signature__ = sig
        return no_args

    def role(name):
        return re.sub(r'_\d+$', '_i', name)

    subscribe, timer, step = Node.create_subscription, Node.create_timer, plant_node.PlantNode._step
    Node.create_subscription = lambda self, t, topic, cb, *a, **k: subscribe(
        self, t, topic, wrap((role(self.get_name()), re.sub(r'axis_\d', 'axis_i', topic)), cb), *a, **k
    )
    Node.create_timer = lambda self, period, cb, *a, **k: timer(
        self, period, wrap((role(self.get_name()), f'timer {period:g} s'), cb), *a, **k
    )

    def counting_step(self, k):
        if k == PROFILE_SKIP_TICKS:
            on['v'], marks['t0'] = True, time.perf_counter()
        step(self, k)
        marks['t1'], marks['k'] = time.perf_counter(), k

    plant_node.PlantNode._step = counting_step
    try:
        graph.run_graph(config, composed=True)
    finally:
        Node.create_subscription, Node.create_timer, plant_node.PlantNode._step = subscribe, timer, step
    n = marks['k'] - PROFILE_SKIP_TICKS
    wall = marks['t1'] - marks['t0']
    rows = sorted(
        ((f'{who} {what}', c / n, t / n * 1e6) for (who, what), (c, t) in inside.items()), key=lambda r: -r[2]
    )
    in_cb = sum(r[2] for r in rows)
    return {
        'ticks': n,
        'us_per_tick': round(wall / n * 1e6, 1),
        'inside_callbacks_us_per_tick': round(in_cb, 1),
        'outside_callbacks_us_per_tick': round(wall / n * 1e6 - in_cb, 1),
        'callbacks_per_tick': round(sum(r[1] for r in rows), 1),
        'by_callback_us_per_tick': {name: round(us, 1) for name, _, us in rows if us >= 5.0},
        'calls_per_tick': {name: round(c, 2) for name, c, us in rows if us >= 5.0},
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        '--quick', action='store_true', help='only the target figures (no recorder, executor, profile runs)'
    )
    args = ap.parse_args()
    ament_index()
    import tempfile

    from hexa_eval.runner import SimConfig, prepare

    paper = SimConfig(task='paper-line', T_p_s=0.010, T_s_s=0.001, order=3)
    short = SimConfig(task=str(SHORT_LINE))
    tmp = Path(tempfile.mkdtemp(prefix='bench-graph-'))
    out = {
        'machine': {'cpus': os.cpu_count(), 'load_average_before': [round(x, 2) for x in os.getloadavg()]},
        'task': {'name': 'paper-line', 'T_p_ms': 10, 'T_s_ms': 1, 'ticks': prepare(paper).n_ticks, 'full_line': True},
    }
    lock = {}
    for composed in (True, False):
        kind = 'composed' if composed else 'multi_process'
        lock[kind] = timed_run(paper, tmp, composed=composed)
        if not args.quick:
            lock[f'{kind}_with_recorder'] = timed_run(paper, tmp, composed=composed, bag_dir=tmp / f'{kind}-bag')
    out['lockstep'] = lock
    out['lockstep_targets'] = {
        'composed_rtf_min': 1.0,
        'multi_process_rtf_min': 0.5,
        'composed_met': lock['composed'].get('real_time_factor', 0) >= 1.0,
        'multi_process_met': lock['multi_process'].get('real_time_factor', 0) >= 0.5,
    }
    rt = {}
    for composed in (True, False):
        rt['composed' if composed else 'multi_process'] = timed_run(paper, tmp, composed=composed, mode='realtime')
    out['realtime_T_s_1ms'] = rt
    out['realtime_target'] = {
        'composed_missed_share_max': 0.01,
        'composed_met': rt['composed'].get('missed_cycle_share', 1.0) < 0.01,
    }
    if not args.quick:  # where the composed graph keeps up with the wall clock
        out['realtime_composed_by_T_s_ms'] = {
            f'{ts * 1e3:g}': timed_run(paper.replace(T_s_s=ts), tmp, composed=True, mode='realtime')
            for ts in (0.002, 0.005, 0.010)
        }
    if not args.quick:
        out['executors_composed_short_line'] = {
            kind: timed_run(short, tmp, composed=True, executor=kind) for kind in ('events', 'single', 'multi')
        }
        out['profile_composed_short_line'] = profile_composed(short)
    out['machine']['load_average_after'] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(out, indent=1))


if __name__ == '__main__':
    main()
