"""The real LinuxCNC 2.9 in the loop (issue 15, deliverable 2): the session's start-up time and a
paper-line run's wall time through it.

Start-up: from LinuxcncSession.start() to ready-to-run (LinuxCNC up, the joint stream flowing,
estop off, machine on, homed, auto mode), split into its two parts; median over --repeat sessions.
Run: the paper line written as G-code (hexa_cam.gcode_writer) from the run command to the last
joint sample read (LinuxCNC keeps wall-clock time: about the program's own duration), with the
stream's length in servo periods and the first/last samples' distance from hexa's IKP of the
believed machine. Close: from close() to nothing of the session left. Prints one JSON object;
on a machine without LinuxCNC, {"skipped": why}.
"""

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--task', default='paper-line')
    parser.add_argument(
        '--graph', action='store_true', help='also the run through the node graph (realtime, controller linuxcnc-real)'
    )
    args = parser.parse_args()
    from hexa_cnc.linuxcnc_real.session import LinuxcncSession, linuxcnc_available

    why = linuxcnc_available()
    if why:
        print(json.dumps({'benchmark': 'linuxcnc-real', 'skipped': why}))
        return
    import numpy as np

    from hexa_cam.gcode_writer import write_gcode
    from hexa_cam.task import load_task
    from hexa_plant.config import load_machine
    from hexa_plant.kinematics import ikp

    machine = load_machine('paper')
    task = load_task(args.task)
    start = task.evaluate(0.0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        program = write_gcode(task, Path(tmp) / f'{args.task}.ngc')
        for _ in range(args.repeat):
            session = LinuxcncSession(
                machine, T_s_s=0.001, home_position_mm=start.position_mm[0], home_rotation=start.R[0], lock_wait_s=120
            )
            t0 = time.monotonic()
            with session:
                session.prepare()
                result = session.run_all(program)
                t_close = time.monotonic()
            t = session.timings
            first = ikp(machine, task.segments[0].start_mm, np.eye(3))[0]
            last = ikp(machine, task.segments[-1].end_mm, np.eye(3))[0]
            rows.append(
                {
                    'startup_s': t.prepared_s - t0,
                    'linuxcnc_up_s': t.ready_s - t0,
                    'home_auto_s': t.prepared_s - t.ready_s,
                    'run_wall_s': t.run_ended_s - t.run_started_s,
                    'stream_servo_periods': int(result.index.size),
                    'stream_s': float(result.t_s[-1]),
                    'first_sample_vs_ikp_mm': float(np.abs(result.joints_mm[0] - first).max()),
                    'last_sample_vs_ikp_mm': float(np.abs(result.joints_mm[-1] - last).max()),
                    'close_s': t.closed_s - t_close,
                    'leftovers': {k: v for k, v in session.leftovers.items() if v},
                }
            )
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0] if isinstance(rows[0][k], float)}
    graph = _graph(args.task) if args.graph else None
    print(
        json.dumps(
            {
                'benchmark': 'linuxcnc-real: session start-up and a paper-line run through the real LinuxCNC',
                'python': platform.python_version(),
                'cpu_count': os.cpu_count(),
                'load_1min': os.getloadavg()[0],
                'task': args.task,
                'task_duration_s': task.duration_s,
                'repeat': args.repeat,
                'median': med,
                'runs': rows,
                'graph': graph,
            },
            indent=1,
        )
    )


def _graph(task: str) -> dict:
    """One realtime graph run with the bridge in place of the follower and the servos: its wall time,
    the plant's ticks and missed cycles, and the metrics (the same table as any run)."""
    import dataclasses

    from hexa_eval.graph.launcher import run_graph
    from hexa_eval.runner import SimConfig

    @dataclasses.dataclass(frozen=True)
    class RealConfig(SimConfig):  # the controller field the integrator adds (issue 14)
        controller: str = 'linuxcnc-real'

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_graph(RealConfig(task=task), mode='realtime', bag_dir=Path(tmp) / 'bag', domain_id=225)
        wall = time.perf_counter() - t0
    doc = result.to_dict()
    return {
        'wall_s': wall,
        'summary': result.summary.to_dict(),
        'missed_cycles': doc.get('missed_cycles'),
        'ticks': int(len(result.ticks.t_s)),
    }


if __name__ == '__main__':
    main()
