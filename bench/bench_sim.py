"""Simulated seconds per wall second of the in-process simulator (issue 4's benchmark).

The paper's line at T_s = 1 ms, T_p = 10 ms, order 3, every error source on. The first run
of a process pays the exact FKP at the first tick (msolve, ~1 s) and imports; the figure that
matters for studies is the warm one (same machine and seed: the exact solution is cached;
everything else — CAM tables, theoretical path, servo, plant, FKP, evaluation — is recomputed).
The process tunes glibc's allocator as `hexa sim` does (hexa_ros.allocator); a child process
measures the same with glibc's defaults, for the ratio. Prints one JSON object.
"""
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

from hexa_eval.runner import SimConfig, simulate
from hexa_plant.errors import ErrorModel
from hexa_ros.allocator import tune_allocator

REPEATS = 15
DEFAULT_ALLOCATOR_FLAG = '--default-allocator'


def measure() -> dict:
    config = SimConfig(task='paper-line', order=3, T_p_s=0.010, T_s_s=0.001, errors=ErrorModel(), seed=0)
    t0 = time.perf_counter()
    first = simulate(config)
    cold_s = time.perf_counter() - t0
    walls = []
    for _ in range(REPEATS):
        r = simulate(config)
        walls.append(r.wall_s)
    warm = float(np.median(walls))
    return {'simulated_s': r.simulated_s, 'servo_ticks': len(r.ticks.t_s), 'cold_wall_s': round(cold_s, 4),
            'warm_wall_s_median': round(warm, 5), 'warm_wall_s_min': round(min(walls), 5),
            'realtime_factor_cold': round(first.simulated_s / cold_s, 2),
            'realtime_factor_warm': round(r.simulated_s / warm, 1),
            'us_per_servo_tick_warm': round(warm / len(r.ticks.t_s) * 1e6, 2),
            'dev_max_um': r.summary.dev_max_um}


def main(argv) -> None:
    if DEFAULT_ALLOCATOR_FLAG in argv:
        print(json.dumps(measure()))
        return
    tuned = tune_allocator()
    out = {'benchmark': 'hexa sim paper-line, order 3, T_p 10 ms, T_s 1 ms, all errors on',
           'python': platform.python_version(), 'cpu_count': os.cpu_count(), 'allocator_tuned': tuned}
    out.update(measure())
    child = subprocess.run([sys.executable, __file__, DEFAULT_ALLOCATOR_FLAG], check=True,
                           capture_output=True, text=True)
    default = json.loads(child.stdout)
    out['default_allocator'] = {k: default[k] for k in ('warm_wall_s_median', 'realtime_factor_warm')}
    out['target_realtime_factor'] = 200
    print(json.dumps(out))


if __name__ == '__main__':
    main(sys.argv[1:])
