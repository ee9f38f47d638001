"""The realtime plant's FKP on a machine its late axes have left off the CAM's path (Plant.track).

The paper line's nominal leg lengths with each leg lagging by its own number of ticks (--lags,
in ticks of T_s 1 ms at 30 m/min: 0.5 mm per tick), as an overloaded realtime graph's axes are
(tests/ros/test_graph.py::test_an_overloaded_realtime_graph_loses_no_sample). Two ways to find
each row's pose with the default errors (the FKP error source: one Newton step):

- track: continuation from the rest pose (what the realtime plant does), timed per row;
- path-seeded: one Newton step from the CAM's pose at the mean lag (what it did before).

Both are compared with msolve's root closest to the track's pose at --checks rows (the oracle).
Prints one JSON object. Usage: python bench/bench_track.py [--lags 0,40,80,120,160,200] [--repeat 5]
"""

import argparse
import json
import platform
import statistics
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--lags', default='0,40,80,120,160,200', help='ticks each leg lags, six integers')
    parser.add_argument('--repeat', type=int, default=5)
    parser.add_argument('--checks', type=int, default=4, help='rows compared with the exact solver')
    args = parser.parse_args()
    lags = np.array([int(v) for v in args.lags.split(',')])
    if lags.shape != (6,) or (lags < 0).any():
        parser.error('--lags: six integers >= 0')

    from hexa_eval.runner import SimConfig, make_plant, path_seeds, prepare
    from hexa_plant.fkp import exact_fkp, newton_fkp
    from hexa_plant.kinematics import ikp
    from hexa_plant.plant_model import METHOD_TRACK

    prep = prepare(SimConfig(task='paper-line', T_p_s=0.010, T_s_s=0.001))
    seeds = path_seeds(prep)
    t_s = np.arange(int(seeds.t_ns[-1] // 1_000_000)) * 1e-3  # one row per servo tick
    pos, R = seeds.at(np.round(t_s * 1e9).astype(np.int64))
    nominal = ikp(prep.machine, pos, R)
    k = np.arange(t_s.shape[0])
    lengths = nominal[np.maximum(k[:, None] - lags[None, :], 0), np.arange(6)]

    def tracked():
        plant = make_plant(prep, seeds)
        plant.locate(lengths[:1], pos[:1], R[:1])  # the rest pose (exact, cached)
        t0 = time.perf_counter()
        got = plant.track(lengths[1:])
        return time.perf_counter() - t0, got, plant

    tracked()  # warm-up: kernels, the rest pose's msolve answer
    runs = [tracked() for _ in range(args.repeat)]
    elapsed, got, plant = runs[-1]
    mean_tick = np.maximum(k[1:] - int(round(lags.mean())), 0)
    old = newton_fkp(
        plant.true_machine,
        lengths[1:],
        pos[mean_tick],
        R[mean_tick],
        tol_mm=-1.0,
        max_iter=plant.errors.fkp_iterations or 4,
    )
    rows = np.linspace(1, lengths.shape[0] - 2, args.checks).astype(int)
    track_off, old_off = [], []
    for j in rows:
        root = exact_fkp(plant.true_machine, lengths[j + 1], got.position_mm[j - 1], got.R[j - 1])[0]
        track_off.append(float(np.linalg.norm(got.position_mm[j] - root.position_mm)))
        old_off.append(float(np.linalg.norm(old.position_mm[j] - root.position_mm)))
    print(
        json.dumps(
            {
                'bench': 'track',
                'rows': int(lengths.shape[0] - 1),
                'lags_ticks': lags.tolist(),
                'track_us_per_row_median': round(
                    statistics.median(r[0] for r in runs) / (lengths.shape[0] - 1) * 1e6, 1
                ),
                'track_fallbacks': int(plant.fallbacks),
                'track_all_newton': bool((got.method == METHOD_TRACK).all()),
                'track_leg_residual_max_mm': float(got.residual_mm.max()),
                'off_the_exact_root_mm': {
                    'track_max': max(track_off),
                    'path_seeded_max': max(old_off),
                    'rows': rows.tolist(),
                },
                'repeat': args.repeat,
                'python': platform.python_version(),
            }
        )
    )


if __name__ == '__main__':
    main()
