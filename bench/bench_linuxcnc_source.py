"""The `linuxcnc` profile's set-point source (issue 14) against the paper's, on the paper line.

Times building the whole servo-tick trajectory (every block and the end point) of
hexa_cnc.cartesian_follower.CartesianFollower (LinuxCNC's planner every 1 ms trajectory period,
IK of the believed machine, cubic.c to the servo ticks) and of hexa_cnc.follower.PathFollower over
the CAM's set-point table prepared as hexa_eval.runner.prepare does (setpoint_table at T_p, the
run's default order 3), for the same task (`paper-line`, 30 m/min), machine (`paper`), T_p = 10 ms,
T_s = 1 ms. Median of --repeat runs after a warm-up (numba's kernels loaded). This measures the
source alone (the part that differs between the profiles); bench_controllers.py times whole runs
of each profile (the issue's target: a `linuxcnc` run at most 3x slower than `paper`).
"""

import argparse
import json
import os
import platform
import statistics
import time


def _time(fn, repeat):
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--repeat', type=int, default=7)
    parser.add_argument('--task', default='paper-line')
    parser.add_argument('--feed-m-min', type=float, default=None)
    args = parser.parse_args()
    from hexa_cam.setpoints import setpoint_table
    from hexa_cam.task import load_task
    from hexa_cnc.cartesian_follower import CartesianFollower
    from hexa_cnc.follower import PathFollower
    from hexa_eval.runner import SimConfig
    from hexa_plant.config import load_machine

    config = SimConfig()
    T_p, T_s = config.T_p_s, config.T_s_s
    task = load_task(args.task, feed_m_min=args.feed_m_min)
    machine = load_machine('paper')
    load = os.getloadavg()[0]

    def paper():
        table = setpoint_table(task, machine, T_p, derivatives=config.derivatives)
        f = PathFollower(table.t_s, table.length_mm, table.velocity_mm_s, table.accel_mm_s2, config.order, T_p, T_s)
        return f.trajectory()

    def linuxcnc():
        return CartesianFollower(task, machine, T_p, T_s, trajectory_period_s=0.001).trajectory()

    t_paper = _time(paper, args.repeat)
    t_linuxcnc = _time(linuxcnc, args.repeat)
    f = CartesianFollower(task, machine, T_p, T_s, trajectory_period_s=0.001)
    print(
        json.dumps(
            {
                'benchmark': 'linuxcnc set-point source vs paper (PathFollower over the CAM table)',
                'python': platform.python_version(),
                'cpu_count': os.cpu_count(),
                'load_avg_1min_before': round(load, 2),
                'task': args.task,
                'T_p_s': T_p,
                'T_s_s': T_s,
                'trajectory_period_s': 0.001,
                'planner_cycles': f.path.n_cycles,
                'servo_ticks': f.n_blocks * f.n_per_block + 1,
                'paper_s': round(t_paper, 4),
                'linuxcnc_s': round(t_linuxcnc, 4),
                'ratio': round(t_linuxcnc / t_paper, 2),
            },
            indent=2,
        )
    )


if __name__ == '__main__':
    main()
