"""The evaluator node's CPU per tick in a lock-step run, one process per node.

The evaluator's process CPU time (utime + stime from /proc, 10 ms resolution) is sampled every
20 ms from the plant's first tick to the last sample before the launcher stops it: it covers
taking the streams, the live evaluation, the errors topic, the diagnostics and the final
summary, not the start-up (imports, the task's tables). Divided by the run's ticks. Also the
in-process evaluation alone (hexa_eval.runner.evaluate on the whole run), for scale.
Prints one JSON object. Usage: python bench/bench_evaluator.py [--task paper-line] [--repeat 3]
"""

import argparse
import json
import os
import threading
import time

from bench_graph import ament_index  # the colcon install prefixes, as bench_graph sets them

CLK_TCK = os.sysconf('SC_CLK_TCK')
SAMPLE_S = 0.02


def cpu_s(pid: int) -> float | None:
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime, stime


def one_run(config) -> dict:
    from hexa_eval.graph.launcher import run_graph

    pid = {}
    first = {}
    last = {}
    done = threading.Event()

    def started(pids):
        pid['evaluator'] = pids['evaluator']

    def progress(tick, total):
        if tick >= 1 and 'cpu' not in first and 'evaluator' in pid:
            first['cpu'] = cpu_s(pid['evaluator'])

    def sample():
        while not done.is_set():
            if 'evaluator' in pid and 'cpu' in first:
                c = cpu_s(pid['evaluator'])
                if c is not None:
                    last['cpu'] = c
            time.sleep(SAMPLE_S)

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    try:
        result = run_graph(config, on_started=started, progress=progress)
    finally:
        done.set()
        thread.join()
    n = len(result.ticks.t_s)
    spent = last['cpu'] - first['cpu']
    return {'ticks': n, 'evaluator_cpu_s': round(spent, 3), 'us_per_tick': round(spent / n * 1e6, 1)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--task', default='paper-line')
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args()
    ament_index()
    from hexa_eval.runner import SimConfig, evaluate, prepare, simulate

    config = SimConfig(task=args.task)
    sim = simulate(config)
    prep = prepare(config)
    evaluate(prep, sim.ticks)  # numba kernels loaded
    t0 = time.perf_counter()
    evaluate(prep, sim.ticks)
    whole_us = (time.perf_counter() - t0) / len(sim.ticks.t_s) * 1e6
    runs = [one_run(config) for _ in range(args.repeat)]
    out = {
        'task': args.task,
        'load_average': os.getloadavg(),
        'evaluate_whole_run_us_per_tick': round(whole_us, 1),
        'runs': runs,
        'median_us_per_tick': sorted(r['us_per_tick'] for r in runs)[len(runs) // 2],
    }
    print(json.dumps(out))


if __name__ == '__main__':
    main()
