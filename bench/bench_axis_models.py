"""Plant.move throughput (servo ticks/s) of a velocity command interface: first- and second-order axis
models, over 60,000 ticks, as a stack (hexa sim's servo steps one tick per call; both are timed).

Prints one JSON object. The first-order axis steps in numpy (one tick at a time: today's bits), the
second-order one in a compiled kernel (hexa_plant.kernels.second_order_axes); the sensors and the
timing errors are the same compiled kernel for both.
Usage: python bench/bench_axis_models.py [--ticks N] [--repeats N]
"""

import argparse
import json
import os
import platform
import time

import numpy as np

from hexa_plant.actuator import AxisLimits
from hexa_plant.config import load_machine
from hexa_plant.errors import ErrorModel
from hexa_plant.kinematics import ikp
from hexa_plant.plant_model import Plant

T_S = 0.001


def make_plant(machine, model, l0, start):
    return Plant(
        machine,
        ErrorModel(),
        0,
        T_S,
        start_position_mm=start,
        start_R=np.eye(3),
        initial_lengths_mm=l0,
        command_interface='velocity',
        axis=AxisLimits(axis_model=model),
    )


def best_of(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--ticks', type=int, default=60_000)
    ap.add_argument('--repeats', type=int, default=3)
    args = ap.parse_args()

    machine = load_machine('paper')
    start = np.array([0.0, 0.0, 1000.0])
    l0 = ikp(machine, start[None], np.eye(3)[None])[0]
    n = args.ticks
    t = np.arange(n) * T_S
    u = 50.0 * np.sin(2 * np.pi * 2.0 * t)[:, None] * np.array([1.0, -1.0, 0.5, -0.5, 0.8, -0.8])  # mm/s
    zeros = np.zeros_like(u)
    out = {'ticks': n, 'T_s_s': T_S}
    for model in ('first_order', 'second_order'):
        make_plant(machine, model, l0, start).move(zeros[:10], u[:10])  # kernels loaded
        stack = best_of(lambda m=model: make_plant(machine, m, l0, start).move(zeros, u), args.repeats)

        def ticks(m=model):
            plant = make_plant(machine, m, l0, start)
            for j in range(n):
                plant.move(zeros[j], u[j])

        single = best_of(ticks, 1)
        out[model] = {
            'stack_ticks_per_s': round(n / stack),
            'tick_by_tick_ticks_per_s': round(n / single),
            'stack_s': round(stack, 4),
            'tick_by_tick_s': round(single, 4),
        }
    out['throughput_second_over_first_stack'] = round(out['first_order']['stack_s'] / out['second_order']['stack_s'], 2)
    out['throughput_second_over_first_tick_by_tick'] = round(
        out['first_order']['tick_by_tick_s'] / out['second_order']['tick_by_tick_s'], 2
    )
    out['machine'] = {'cpus': os.cpu_count(), 'python': platform.python_version()}
    print(json.dumps(out))


if __name__ == '__main__':
    main()
