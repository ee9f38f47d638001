"""Error budget: the share of the surface finish due to each error source of paper §4.9.

For a run and its error model (the magnitudes the user set), the run is made with every
source off (the kinematic floor: time digitization and interpolation only), with each source
alone at its magnitude, and with all of them. A source's excess is its finish alone minus the
floor (its own contribution), its share the excess over the sum of the excesses (a source
that lowers the finish has a negative excess and counts as 0 in the shares). Sources do
not add: the finish is a max − min of a sum of error signals, so 'all together' is reported
beside the sum. With several seeds each figure is the median over the seeds.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from hexa_eval.exceptions import BudgetError
from hexa_eval.runner import SimConfig
from hexa_eval.studies.engine import STATUS_OK, Engine
from hexa_eval.studies.montecarlo import check_metric
from hexa_eval.studies.spec import case_label
from hexa_plant.errors import SOURCES, ErrorModel


def source_alone(full: ErrorModel, source: str) -> ErrorModel:
    """Every source off except source, at its magnitude in full."""
    return ErrorModel.off().replace(**{f: getattr(full, f) for f in SOURCES[source]})


@dataclass
class BudgetRow:
    source: str
    fields: list[str]  # 'sensor_max_mm=0.001', ...
    finish_um: float  # metric with the source alone (median over seeds)
    excess_um: float  # finish_um - the floor
    share: float = 0.0


@dataclass
class Budget:
    config: SimConfig
    metric: str
    seeds: tuple[int, ...]
    rows: list[BudgetRow]
    all_off_um: float
    all_on_um: float
    notes: list[str] = field(default_factory=list)
    feed_used_m_min: float | None = None  # the runs' feedrate (the task's when the config has none)

    @property
    def excess_sum_um(self) -> float:
        return float(sum(r.excess_um for r in self.rows))

    @property
    def label(self) -> str:
        return case_label(self.config, self.feed_used_m_min)

    def table_text(self) -> str:
        from hexa_eval.report import format_um, render_table

        rows = [
            [r.source, format_um(r.finish_um), format_um(r.excess_um), f'{r.share * 100:.1f} %', ', '.join(r.fields)]
            for r in self.rows
        ]
        rows.append(['none', format_um(self.all_off_um), '', '', 'every source off (the kinematic floor)'])
        rows.append(['all together', format_um(self.all_on_um), '', '', ''])
        return render_table(
            ['source', f'{self.metric} alone (µm)', 'excess (µm)', 'share', 'magnitudes'],
            rows,
            title=f'error budget of {self.metric} (µm): {self.label}, {len(self.seeds)} seed(s)',
            caption=f'floor + sum of the excesses: {format_um(self.all_off_um + self.excess_sum_um)} µm '
            '(sources do not add: the finish is a max − min)',
        )

    def to_dict(self) -> dict:
        return {
            'study': 'error budget',
            'label': self.label,
            'metric': self.metric,
            'seeds': list(self.seeds),
            'all_off_um': self.all_off_um,
            'all_on_um': self.all_on_um,
            'excess_sum_um': self.excess_sum_um,
            'sources': [dataclasses.asdict(r) for r in self.rows],
            'notes': self.notes,
        }


def error_budget(
    config: SimConfig,
    *,
    engine: Engine,
    seeds: Sequence[int] = (0,),
    metric: str = 'finish_um',
    progress: Callable[[int, int], None] | None = None,
) -> Budget:
    """The budget of config's error model (see the module docstring)."""
    check_metric(metric)
    full = config.errors
    sources = [s for s in SOURCES if any(getattr(full, f) for f in SOURCES[s])]
    if not sources:
        raise BudgetError('budget: every error source is off: nothing to budget (use --errors on)')
    models = [('none', ErrorModel.off())] + [(s, source_alone(full, s)) for s in sources] + [('all', full)]
    seeds = tuple(seeds)
    configs = [dataclasses.replace(config, errors=m, seed=s) for _, m in models for s in seeds]
    records = engine.map(configs, progress=progress)
    medians = {}
    for j, (name, _) in enumerate(models):
        recs = records[j * len(seeds) : (j + 1) * len(seeds)]
        bad = [r for r in recs if r['status'] != STATUS_OK]
        if bad:
            raise BudgetError(f'budget: the run with {name} failed: {bad[0]["error"]}')
        medians[name] = float(np.median([r[metric] for r in recs]))
    floor = medians['none']
    rows = [
        BudgetRow(
            s, [f'{f}={getattr(full, f):g}' for f in SOURCES[s] if getattr(full, f)], medians[s], medians[s] - floor
        )
        for s in sources
    ]
    total = sum(max(r.excess_um, 0.0) for r in rows)
    for r in rows:
        r.share = max(r.excess_um, 0.0) / total if total > 0 else 0.0
    notes = (
        [f'sources off in this error model, not budgeted: {", ".join(s for s in SOURCES if s not in sources)}']
        if len(sources) < len(SOURCES)
        else []
    )
    return Budget(config, metric, seeds, rows, floor, medians['all'], notes, records[0].get('feed_used_m_min'))
