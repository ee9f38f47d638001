"""Result tables in the paper's format (Table 2: one row per run) as text, Markdown and JSON.

A result is a pair (params, Summary) with params holding at least `order` (1, 2, 21 = 2+1, 3,
5), `T_p_s` and `feed_m_min`. Microns are printed with 3 decimals, as in the paper.

Text tables are drawn with rich into a recording console with colour and terminal control off,
so the same plain UTF-8 text comes out in a terminal, a pipe or a log file.
"""

from __future__ import annotations

import io
import json
import math
from typing import Any, Mapping, Sequence

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from hexa_eval.exceptions import ReportError
from hexa_eval.metrics import Summary

UM_DECIMALS = 3
MISSING = 'n/a'
PARAM_KEYS = ('order', 'T_p_s', 'feed_m_min')
PARAM_HEADERS = ('order', 'T_p (ms)', 'F_r (m/min)')
# (Summary field, column header) of the paper's Table 2 numbers, all in µm.
VALUE_COLUMNS = (
    ('eps_max_um', 'ε max'),
    ('eps_min_um', 'ε min'),
    ('ez_max_um', 'ε_z max'),
    ('ez_min_um', 'ε_z min'),
    ('dev_max_um', '‖δ‖ max'),
    ('dev_min_um', '‖δ‖ min'),
)
HEADERS = PARAM_HEADERS + tuple(f'{h} (µm)' for _, h in VALUE_COLUMNS)
SPREADS = ('minmax', 'iqr')
# Wide enough that rich never wraps a cell of a 9-column table; lines are stripped after.
CONSOLE_WIDTH = 400

Result = tuple[Mapping[str, Any], Summary]


def _param_cells(params: Mapping[str, Any], where: str) -> list[str]:
    missing = [k for k in PARAM_KEYS if k not in params]
    if missing:
        raise ReportError(f'report: {where}: params miss {", ".join(missing)} (need {", ".join(PARAM_KEYS)})')
    order = int(params['order'])
    return [
        '2+1' if order == 21 else str(order),  # order 21 is linear with an acceleration phase
        f'{float(params["T_p_s"]) * 1e3:g}',
        f'{float(params["feed_m_min"]):g}',
    ]


def format_um(value: float) -> str:
    """3 decimals, as the paper prints microns; unknown (NaN) as n/a."""
    return MISSING if value is None or math.isnan(value) else f'{value:.{UM_DECIMALS}f}'


def row_cells(params: Mapping[str, Any], summary: Summary, where: str = 'results[0]') -> list[str]:
    """The nine cells of one Table 2 row."""
    if not isinstance(summary, Summary):
        raise ReportError(f'report: {where}: expected a Summary, got {type(summary).__name__}')
    return _param_cells(params, where) + [format_um(getattr(summary, f)) for f, _ in VALUE_COLUMNS]


def _checked(results: Sequence[Result]) -> list[Result]:
    out = []
    for i, item in enumerate(results):
        if not (isinstance(item, (tuple, list)) and len(item) == 2):
            raise ReportError(f'report: results[{i}]: expected a (params, Summary) pair')
        out.append((item[0], item[1]))
    return out


def _render(title: str | None, rows: list[list[str]], caption: str | None = None, headers=HEADERS) -> str:
    # Text objects everywhere: brackets in cells and captions are data, not rich markup.
    table = Table(
        title=None if title is None else Text(title),
        caption=None if caption is None else Text(caption),
        box=box.SIMPLE_HEAD,
        header_style=None,
        title_style=None,
        caption_style=None,
    )
    for i, h in enumerate(headers):
        table.add_column(Text(h), justify='left' if i == 0 else 'right', no_wrap=True)
    for r in rows:
        table.add_row(*(Text(c) for c in r))
    console = Console(
        file=io.StringIO(),
        record=True,
        width=CONSOLE_WIDTH,
        color_system=None,
        force_terminal=False,
        force_jupyter=False,
        highlight=False,
        emoji=False,
    )
    console.print(table)
    lines = [line.rstrip() for line in console.export_text(styles=False).splitlines()]
    return '\n'.join(lines).strip('\n') + '\n'


def table_rows(results: Sequence[Result], *, title: str | None = None) -> str:
    """Text table, one row per run, columns of the paper's Table 2."""
    rows = [row_cells(p, s, f'results[{i}]') for i, (p, s) in enumerate(_checked(results))]
    return _render(title, rows)


def to_markdown(results: Sequence[Result]) -> str:
    """The same table as GitHub Markdown (header, alignment row, one row per run)."""
    rows = [row_cells(p, s, f'results[{i}]') for i, (p, s) in enumerate(_checked(results))]
    lines = ['| ' + ' | '.join(HEADERS) + ' |', '|' + '|'.join([':---'] + ['---:'] * (len(HEADERS) - 1)) + '|']
    lines += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(lines) + '\n'


def render_table(headers: Sequence[str], rows: Sequence[Sequence[str]], *, title: str | None = None) -> str:
    """Any table in the style of the paper's: first column left, the others right-aligned."""
    return _render(title, [list(r) for r in rows], headers=tuple(headers))


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f'{type(x).__name__} is not JSON-able')


def _clean(x: Any) -> Any:
    """NaN → None recursively (JSON has no NaN)."""
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, Mapping):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def to_json(results: Sequence[Result], *, indent: int | None = 2) -> str:
    """[{"params": {...}, "summary": Summary.to_dict()}, ...] as strict JSON (no NaN)."""
    pairs = _checked(results)
    for i, (p, s) in enumerate(pairs):
        row_cells(p, s, f'results[{i}]')  # same validation as the tables
    doc = [{'params': _clean(dict(p)), 'summary': s.to_dict()} for p, s in pairs]
    return json.dumps(doc, indent=indent, allow_nan=False, default=_json_default, ensure_ascii=False)


def aggregate(summaries: Sequence[Summary], *, spread: str = 'minmax') -> dict[str, tuple[float, float, float]]:
    """Per numeric Summary field: (median, low, high) over seeds.

    spread 'minmax': low, high = min, max (the default: with a handful of seeds every run
    counts); 'iqr': the 25th and 75th percentiles (linear interpolation). Fields unknown
    (NaN) in any seed stay NaN.
    """
    if spread not in SPREADS:
        raise ReportError(f'report: spread: must be one of {", ".join(SPREADS)}, got {spread!r}')
    if not summaries:
        raise ReportError('report: summaries: no seeds to aggregate')
    out: dict[str, tuple[float, float, float]] = {}
    for name, value in summaries[0].to_dict().items():
        if isinstance(value, (bool, str, list)) or name == 'n_ticks':
            continue
        x = np.array([math.nan if (v := getattr(s, name)) is None else float(v) for s in summaries])
        if np.isnan(x).any():
            out[name] = (math.nan, math.nan, math.nan)
        elif spread == 'minmax':
            out[name] = (float(np.median(x)), float(x.min()), float(x.max()))
        else:
            q1, q3 = np.percentile(x, [25.0, 75.0])
            out[name] = (float(np.median(x)), float(q1), float(q3))
    return out


def median_table(
    results_by_seed: Sequence[tuple[Mapping[str, Any], Sequence[Summary]]],
    *,
    spread: str = 'minmax',
    title: str | None = None,
) -> str:
    """Table 2 with each cell `median [low, high]` over the seeds of a run's parameters.

    results_by_seed: one (params, [Summary per seed]) pair per row. See aggregate for spread.
    """
    rows = []
    n_seeds = set()
    for i, item in enumerate(results_by_seed):
        if not (isinstance(item, (tuple, list)) and len(item) == 2):
            raise ReportError(f'report: results_by_seed[{i}]: expected a (params, [Summary, ...]) pair')
        params, summaries = item
        for j, s in enumerate(summaries):
            if not isinstance(s, Summary):
                raise ReportError(f'report: results_by_seed[{i}][{j}]: expected a Summary, got {type(s).__name__}')
        agg = aggregate(list(summaries), spread=spread)
        n_seeds.add(len(summaries))
        cells = _param_cells(params, f'results_by_seed[{i}]')
        for field, _ in VALUE_COLUMNS:
            med, lo, hi = agg[field]
            cells.append(MISSING if math.isnan(med) else f'{format_um(med)} [{format_um(lo)}, {format_um(hi)}]')
        rows.append(cells)
    seeds = '/'.join(str(k) for k in sorted(n_seeds)) or '0'
    what = 'min, max' if spread == 'minmax' else '25th, 75th percentile'
    return _render(title, rows, caption=f'median [{what}] over {seeds} seeds, µm')
