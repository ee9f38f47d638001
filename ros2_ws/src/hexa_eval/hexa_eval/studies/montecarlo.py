"""Monte Carlo over the error draws: the distribution of a run's surface finish (or another
metric) when every random error of paper §4.9 is drawn again, and how many draws settle it.

Draw k is the run with seed first_seed + k: the seed picks the configuration error (drawn
once per run), the sensor and timing noise and the axis skews, each from its own stream
(hexa_plant.errors). Statistics are taken over the draws that finished; failed draws are
listed. A statistic *settles after n draws* when, from n draws on, its running value stays
within ±settle_rel of its value over all draws; one that enters the band only at the last
draw has not settled. That is a statement relative to the final estimate: more draws confirm it. The running
statistics are evaluated at every n up to
RUNNING_POINTS draws, beyond that on an even grid of RUNNING_POINTS counts.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from hexa_eval.runner import SimConfig
from hexa_eval.studies.engine import STATUS_OK, Engine
from hexa_eval.studies.keys import run_key
from hexa_eval.studies.spec import Run, case_label
from hexa_eval.studies.sweep import run_table
from hexa_eval.studies.table import COLUMN_TYPES, METRIC_NAMES, TABLE_NAME, read_rows

SETTLE_REL = 0.05
RUNNING_POINTS = 2000
STATISTICS = ('median', 'p95', 'max', 'mean')
#: Metrics a study can take: the float metric columns of a run's row.
FLOAT_METRICS = tuple(m for m in METRIC_NAMES if COLUMN_TYPES[m] == 'float')


def check_metric(metric: str) -> str:
    if metric not in FLOAT_METRICS:
        raise ValueError(f'metric {metric!r}: expected one of {", ".join(FLOAT_METRICS)}')
    return metric


def _statistic(x: np.ndarray, name: str) -> float:
    if name == 'median':
        return float(np.median(x))
    if name == 'p95':
        return float(np.percentile(x, 95.0))
    if name == 'max':
        return float(x.max())
    if name == 'mean':
        return float(x.mean())
    raise ValueError(f'unknown statistic {name!r} (known: {", ".join(STATISTICS)})')


@dataclass
class MonteCarlo:
    config: SimConfig  # the run; its seed is replaced by each draw's
    metric: str
    seeds: tuple[int, ...]
    values: np.ndarray  # per seed, NaN where the draw failed
    failed: list[tuple[int, str]] = field(default_factory=list)
    settle_rel: float = SETTLE_REL
    tolerance_um: float | None = None
    feed_used_m_min: float | None = None  # the draws' feedrate (the task's when the config has none)

    @property
    def label(self) -> str:
        errors = ', '.join(self.config.errors.enabled()) or 'off'
        return f'{case_label(self.config, self.feed_used_m_min)}, errors {errors}'

    @property
    def ok_values(self) -> np.ndarray:
        """Finished draws, in draw order."""
        return self.values[np.isfinite(self.values)]

    @property
    def n_ok(self) -> int:
        return int(np.isfinite(self.values).sum())

    def stats(self) -> dict[str, float]:
        x = self.ok_values
        if not x.size:
            return {name: float('nan') for name in (*STATISTICS, 'min', 'std')}
        out = {name: _statistic(x, name) for name in STATISTICS}
        out.update(min=float(x.min()), std=float(x.std(ddof=1)) if x.size > 1 else 0.0)
        return out

    def running_points(self) -> np.ndarray:
        n = self.n_ok
        return np.arange(1, n + 1) if n <= RUNNING_POINTS else np.unique(np.linspace(1, n, RUNNING_POINTS).astype(int))

    def running(self, name: str) -> np.ndarray:
        """The statistic over the first n finished draws, at every n of running_points()."""
        x = self.ok_values
        return np.array([_statistic(x[:n], name) for n in self.running_points()])

    def settled_at(self, name: str, rel: float | None = None) -> int | None:
        """Smallest n from which the running statistic stays within ±rel of its final value."""
        rel = self.settle_rel if rel is None else rel
        if self.n_ok == 0:
            return None
        r = self.running(name)
        final = r[-1]
        outside = np.abs(r - final) > rel * abs(final)
        if not outside.any():
            return int(self.running_points()[0])
        last_out = int(np.flatnonzero(outside)[-1])
        pts = self.running_points()
        # in the band only at the last draw (where it is its own final value): not settled
        return int(pts[last_out + 1]) if last_out + 2 < len(pts) else None

    def share_within(self) -> float:
        x = self.ok_values
        return float(np.mean(x <= self.tolerance_um)) if x.size and self.tolerance_um is not None else float('nan')

    def to_dict(self) -> dict:
        st = self.stats()
        clean = lambda v: None if v is None or not np.isfinite(v) else float(v)
        return {
            'study': 'monte carlo',
            'label': self.label,
            'metric': self.metric,
            'draws': len(self.seeds),
            'ok': self.n_ok,
            'first_seed': self.seeds[0] if self.seeds else None,
            'stats': {k: clean(v) for k, v in st.items()},
            'settled_at': {name: self.settled_at(name) for name in ('median', 'p95', 'mean')},
            'settle_rel': self.settle_rel,
            'tolerance_um': self.tolerance_um,
            'share_within': clean(self.share_within()),
            'values': [clean(v) for v in self.values],
            'failed': [{'seed': s, 'error': e} for s, e in self.failed],
        }


def monte_carlo(
    config: SimConfig,
    draws: int,
    *,
    engine: Engine,
    first_seed: int = 0,
    metric: str = 'finish_um',
    folder=None,
    progress: Callable[[int, int], None] | None = None,
    settle_rel: float = SETTLE_REL,
) -> MonteCarlo:
    """Draws runs of config with seeds first_seed, first_seed + 1, ... With folder, every run is a
    row of folder/runs.csv (a restart resumes, as a sweep does)."""
    check_metric(metric)
    if draws < 1:
        raise ValueError(f'draws must be >= 1, got {draws}')
    seeds = tuple(range(first_seed, first_seed + draws))
    configs = [dataclasses.replace(config, seed=s) for s in seeds]
    if folder is None:
        records = engine.map(configs, progress=progress)
    else:
        runs = [Run(i, run_key(c), c) for i, c in enumerate(configs)]
        run_table(runs, folder, engine, progress=progress)
        wanted = {r.key: i for i, r in enumerate(runs)}
        records = [None] * len(runs)
        for row in read_rows(Path(folder) / TABLE_NAME):
            if row['key'] in wanted:
                records[wanted[row['key']]] = row
    values = np.full(len(seeds), np.nan)
    failed = []
    for i, rec in enumerate(records):
        if rec is not None and rec['status'] == STATUS_OK and rec.get(metric) is not None:
            values[i] = rec[metric]
        else:
            failed.append((seeds[i], 'not run' if rec is None else (rec.get('error') or f'no {metric}')))
    feed = next((r.get('feed_used_m_min') for r in records if r is not None and r['status'] == STATUS_OK), None)
    return MonteCarlo(config, metric, seeds, values, failed, settle_rel, config.tolerance_um, feed)
