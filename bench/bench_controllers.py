"""Each controller profile's `hexa sim` speed on the paper line, and the node graph with each (issue 14).

In process: hexa_eval.runner.simulate of the paper line (30 m/min, T_p 10 ms, T_s 1 ms, the default
errors, seed 0) with each built-in profile, the median of --repeat runs after a warm-up run (numba's
kernels and the msolve cache loaded); the ratio to `paper` is the figure the issue sets a target on
(the `linuxcnc` profile plans and inverts the kinematics every 1 ms trajectory period: at most 3x
`paper`). `paper` with its default ideal servo moves whole stacks of ticks at once; a profile with a
servo in the loop (linuxcnc, jtc, paper with --servo pid: `paper-pid`) steps tick by tick, so the
ratios are given against both. With --graph, one lock-step run of the composed graph per profile on the same task (wall
time, ticks per second while ticking). The machine is shared: compare the ratios of one run.
"""

import argparse
import json
import os
import platform
import statistics
import time

PROFILES = ('paper', 'linuxcnc', 'jtc')


def _median_s(fn, repeat: int) -> float:
    fn()  # warm-up: kernels, caches
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--repeat', type=int, default=5)
    parser.add_argument('--task', default='paper-line')
    parser.add_argument('--graph', action='store_true', help='also one composed graph run per profile')
    args = parser.parse_args()
    from hexa_eval.runner import SimConfig, simulate

    load = os.getloadavg()[0]
    sim = {}
    finish = {}
    for name in PROFILES + ('paper-pid',):
        config = SimConfig(
            task=args.task, controller=name.removesuffix('-pid'), servo='pid' if '-pid' in name else 'ideal'
        )
        sim[name] = _median_s(lambda c=config: simulate(c, keep_ticks=False), args.repeat)
        finish[name] = simulate(config, keep_ticks=False).summary.finish_um
    out = {
        'benchmark': 'controller profiles: hexa sim per profile (and the graph with --graph)',
        'python': platform.python_version(),
        'cpu_count': os.cpu_count(),
        'load_avg_1min_before': round(load, 2),
        'task': args.task,
        'repeat': args.repeat,
        'sim_s': {k: round(v, 3) for k, v in sim.items()},
        'ratio_to_paper': {k: round(v / sim['paper'], 2) for k, v in sim.items()},
        'ratio_to_paper_pid': {k: round(v / sim['paper-pid'], 2) for k, v in sim.items()},
        'finish_um': {k: round(v, 3) for k, v in finish.items()},
        'target_linuxcnc_ratio_max': 3.0,
    }
    if args.graph:
        from hexa_eval.graph.launcher import run_graph

        graph = {}
        for name in PROFILES:
            t0 = time.perf_counter()
            r = run_graph(SimConfig(task=args.task, controller=name), composed=True)
            graph[name] = {
                'wall_s': round(time.perf_counter() - t0, 2),
                'ticks_per_s': round(r.ticks_per_s, 1),
                'same_finish_as_sim': r.summary.finish_um == finish[name],
            }
        out['graph_composed'] = graph
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
