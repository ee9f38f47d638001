"""The paper line through the real LinuxCNC 2.9 and through the `linuxcnc` profile's mimic (issue 15).

One run of each with the same settings (tests/hexa_cnc/test_linuxcnc_mimic.py: the believed machine
`paper`, T_s = 1 ms, the linuxcnc profile's planner; its helpers are used here): wall time of each
(the real one: LinuxCNC's start, homing, the program in real time and its shutdown; the mimic: the
planner, IK and cubic of every tick, numba's kernels warmed up first), and the same metrics table for
both joint traces (hexa's evaluation of each trace through the same plant, ideal servo, errors off
and on: finish, max deviation), with the max joint difference and the cycle times. Prints JSON.
Needs linuxcnc-uspace (exit 2 with one line otherwise).
"""

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests' / 'hexa_cnc'))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--task', default='paper-line')
    args = parser.parse_args()
    from hexa_cnc.linuxcnc_real.session import linuxcnc_available

    why = linuxcnc_available()
    if why:
        print(f'bench_linuxcnc_mimic: LinuxCNC not installed: {why}', file=sys.stderr)
        sys.exit(2)
    import tempfile

    import test_linuxcnc_mimic as cmp

    from hexa_cam.gcode_writer import write_gcode
    from hexa_cam.task import load_task
    from hexa_cnc.cartesian_follower import CartesianFollower
    from hexa_plant.config import load_machine

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        program = write_gcode(load_task(args.task), Path(tmp) / f'{args.task}.ngc')
        planner = cmp.planner_settings()
        task, machine = load_task(program), load_machine('paper')
        CartesianFollower(task, machine, cmp.T_P_S, cmp.T_S_S, **planner).trajectory()  # numba warm-up
        c = cmp.compare(args.task, program)
        real_cycle, mimic_cycle = c.cycle_s
        table = {}
        for errors in (False, True):
            real, mimic = c.finishes(errors)
            key = 'errors_on' if errors else 'errors_off'
            table[key] = {
                'real': {k: round(v, 4) for k, v in real.items() if k != 'eps_max_um'},
                'mimic': {k: round(v, 4) for k, v in mimic.items() if k != 'eps_max_um'},
            }
    print(
        json.dumps(
            {
                'benchmark': 'paper line: the real LinuxCNC 2.9 vs the linuxcnc mimic',
                'python': platform.python_version(),
                'cpu_count': os.cpu_count(),
                'load_avg_1min_before': round(load, 2),
                'task': args.task,
                'T_s_s': cmp.T_S_S,
                'planner': planner,
                'real_wall_s': round(c.real_wall_s, 3),
                'mimic_wall_s': round(c.mimic_wall_s, 4),
                'servo_periods_real': int(c.real.shape[0]),
                'cycle_s': {'real': round(real_cycle, 4), 'mimic': round(mimic_cycle, 4)},
                'max_joint_difference_mm': c.max_joint_difference_mm,
                'metrics_um': table,
                'measured': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
            },
            indent=2,
        )
    )


if __name__ == '__main__':
    main()
