"""Feasibility map: for each interpolation order and T_p, the highest feedrate at which the
surface finish (or another metric) stays within the tolerance, found by bisection.

The search runs on the grid lo + k·resolution of the feed range, so every cell evaluates
the same feedrates while their brackets agree: the runs of one feedrate share the plant's
first-tick exact FKP (the lead-in, hence the start pose, depends on the feedrate). Every
cell is first evaluated at both ends of the range: within at the top means "≥ top", outside
at the bottom means "none". Otherwise the bracket [within, outside] is halved until it is
one grid step wide; the answer is its within end. All cells advance together, one batch of
runs per round, on the engine.

With several seeds a feedrate is within when every seed is (the worst seed decides). A run
that fails (e.g. the lead-in leaves the workspace at a high feed) counts as outside, and the
cell notes the error. Bisection assumes the metric grows with the feedrate; where it does
not, the answer is a feedrate that is within with the next grid step above it outside.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from hexa_eval.runner import SimConfig
from hexa_eval.studies.defaults import DEFAULT_FEED_RANGE_M_MIN, DEFAULT_RESOLUTION_M_MIN  # noqa: F401
from hexa_eval.studies.engine import STATUS_OK, Engine
from hexa_eval.studies.montecarlo import check_metric
from hexa_eval.studies.paper import order_label
from hexa_eval.studies.spec import configure

STATUSES = ('limit', 'above', 'none', 'failed')


@dataclass
class Cell:
    order: int
    T_p_ms: float
    status: str = 'pending'  # one of STATUSES once done
    max_feed_m_min: float | None = None  # highest feedrate verified within
    first_outside_m_min: float | None = None
    evaluations: list[tuple[float, float | None]] = field(default_factory=list)  # (feed, worst metric)
    note: str = ''  # first error met

    def text(self) -> str:
        if self.status == 'limit':
            return f'{self.max_feed_m_min:g}'
        if self.status == 'above':
            return f'≥ {self.max_feed_m_min:g}'
        if self.status == 'none':
            return 'none'
        return f'failed ({self.note})' if self.note else self.status


@dataclass
class FeasibilityMap:
    base: SimConfig
    orders: tuple[int, ...]
    cycles_ms: tuple[float, ...]
    feed_range: tuple[float, float]
    resolution_m_min: float
    metric: str
    seeds: tuple[int, ...]
    cells: dict[tuple[int, float], Cell]
    runs: int = 0

    @property
    def tolerance_um(self) -> float:
        return self.base.tolerance_um

    @property
    def label(self) -> str:
        return (
            f'{Path(self.base.task).stem}, errors {", ".join(self.base.errors.enabled()) or "off"}, '
            f'tolerance {self.tolerance_um:g} µm'
        )

    def cell(self, order: int, T_p_ms: float) -> Cell:
        return self.cells[(order, T_p_ms)]

    def table_text(self) -> str:
        from hexa_eval.report import render_table

        head = ['order'] + [f'T_p {tp:g} ms' for tp in self.cycles_ms]
        rows = [[order_label(o)] + [self.cell(o, tp).text() for tp in self.cycles_ms] for o in self.orders]
        lo, hi = self.feed_range
        return render_table(
            head,
            rows,
            title=f'highest F_r (m/min) with {self.metric} ≤ {self.tolerance_um:g} µm: {self.label}',
            caption=f'bisection on {lo:g}-{hi:g} m/min, step {self.resolution_m_min:g} m/min',
        )

    def to_dict(self) -> dict:
        return {
            'study': 'feasibility',
            'label': self.label,
            'metric': self.metric,
            'tolerance_um': self.tolerance_um,
            'feed_range_m_min': list(self.feed_range),
            'resolution_m_min': self.resolution_m_min,
            'seeds': list(self.seeds),
            'runs': self.runs,
            'cells': [
                {
                    'order': c.order,
                    'T_p_ms': c.T_p_ms,
                    'status': c.status,
                    'max_feed_m_min': c.max_feed_m_min,
                    'first_outside_m_min': c.first_outside_m_min,
                    'evaluations': [{'feed_m_min': f, 'worst': v} for f, v in c.evaluations],
                    'note': c.note,
                }
                for c in self.cells.values()
            ],
        }


def feasibility_map(
    base: SimConfig,
    orders: Sequence[int],
    cycles_ms: Sequence[float],
    *,
    engine: Engine,
    feed_range: tuple[float, float] = DEFAULT_FEED_RANGE_M_MIN,
    resolution_m_min: float = DEFAULT_RESOLUTION_M_MIN,
    metric: str = 'finish_um',
    seeds: Sequence[int] = (0,),
    progress: Callable[[int, int], None] | None = None,
) -> FeasibilityMap:
    check_metric(metric)
    lo, hi = (float(x) for x in feed_range)
    if not (0 < lo < hi and resolution_m_min > 0):
        raise ValueError(f'feed range {lo:g}-{hi:g} m/min and step {resolution_m_min:g}: need 0 < lo < hi, step > 0')
    n_steps = math.ceil((hi - lo) / resolution_m_min - 1e-9)
    feed = lambda k: min(hi, round(lo + k * resolution_m_min, 9))
    seeds = tuple(seeds)
    cells = {(o, float(tp)): Cell(o, float(tp)) for o in orders for tp in cycles_ms}
    brackets = {key: (0, n_steps) for key in cells}  # grid indices: (within candidate, outside candidate)
    estimate = len(cells) * len(seeds) * (2 + max(1, math.ceil(math.log2(max(n_steps, 1)))))
    done_runs = 0

    def evaluate(points: list[tuple[tuple[int, float], int]]) -> dict:
        nonlocal done_runs
        configs = [
            configure(dataclasses.replace(base, seed=s), order=key[0], T_p_ms=key[1], feed_m_min=feed(k))
            for key, k in points
            for s in seeds
        ]
        step = lambda d, t: progress(done_runs + d, max(estimate, done_runs + t)) if progress else None
        records = engine.map(configs, progress=step)
        done_runs += len(configs)
        out = {}
        for j, (key, k) in enumerate(points):
            recs = records[j * len(seeds) : (j + 1) * len(seeds)]
            bad = [r['error'] for r in recs if r['status'] != STATUS_OK]
            worst = None if bad else max(r[metric] for r in recs)
            if bad and not cells[key].note:
                cells[key].note = bad[0]
            cells[key].evaluations.append((feed(k), worst))
            out[key, k] = worst is not None and worst <= base.tolerance_um
        return out

    ends = evaluate([(key, 0) for key in cells] + [(key, n_steps) for key in cells])
    active = []
    for key, c in cells.items():
        if not ends[key, 0]:
            c.status = 'failed' if c.evaluations[0][1] is None else 'none'
            c.first_outside_m_min = feed(0)
        elif ends[key, n_steps]:
            c.status, c.max_feed_m_min = 'above', feed(n_steps)
        else:
            active.append(key)
    while active:
        mids = [(key, (brackets[key][0] + brackets[key][1]) // 2) for key in active]
        within = evaluate(mids)
        for key, mid in mids:
            a, b = brackets[key]
            brackets[key] = (mid, b) if within[key, mid] else (a, mid)
        active = [key for key in active if brackets[key][1] - brackets[key][0] > 1]
    for key, c in cells.items():
        if c.status == 'pending':
            a, b = brackets[key]
            c.status, c.max_feed_m_min, c.first_outside_m_min = 'limit', feed(a), feed(b)
    if progress:
        progress(done_runs, done_runs)
    return FeasibilityMap(
        base,
        tuple(orders),
        tuple(float(t) for t in cycles_ms),
        (lo, hi),
        float(resolution_m_min),
        metric,
        seeds,
        cells,
        done_runs,
    )
