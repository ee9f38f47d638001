"""A finished sweep in a few lines: per metric the spread over the runs, the failures, as Markdown."""

from __future__ import annotations

from hexa_eval.studies.engine import STATUS_OK
from hexa_eval.studies.spec import SweepSpec
from hexa_eval.studies.table import read_rows

#: Distinct failure messages listed in a sweep summary.
SUMMARY_FAILURES = 10
#: Metrics a sweep summary ranges over.
SUMMARY_METRICS = ('finish_um', 'dev_max_um', 'eps_max_um')


def _stats(values: list[float]) -> dict:
    import numpy as np

    x = np.array([v for v in values if v is not None], dtype=float)
    if not x.size:
        return {'n': 0, 'min': None, 'median': None, 'max': None}
    return {'n': int(x.size), 'min': float(x.min()), 'median': float(np.median(x)), 'max': float(x.max())}


def summarize_sweep(spec: SweepSpec, table_path, keys: set[str] | None = None) -> dict:
    """Counts, metric ranges over the ok runs, the median finish per value of each varied
    parameter, and the distinct failure messages; streams the table (the spec's keys only)."""
    varied = spec.varied
    metrics = {m: [] for m in SUMMARY_METRICS}
    by_value: dict[str, dict] = {v: {} for v in varied}
    failures: dict[str, int] = {}
    worst = None
    n_ok = n_failed = 0
    last = {}
    for row in read_rows(table_path):
        if keys is None or row['key'] in keys:
            last[row['key']] = {c: row[c] for c in ('status', 'error', *SUMMARY_METRICS, *varied)}
    for row in last.values():
        if row['status'] != STATUS_OK:
            n_failed += 1
            failures[row['error']] = failures.get(row['error'], 0) + 1
            continue
        n_ok += 1
        for m in SUMMARY_METRICS:
            metrics[m].append(row[m])
        for v in varied:
            by_value[v].setdefault(row[v], []).append(row['finish_um'])
        if row['finish_um'] is not None and (worst is None or row['finish_um'] > worst['finish_um']):
            worst = {k: row[k] for k in ('finish_um', *varied)}
    top = sorted(failures.items(), key=lambda kv: -kv[1])[:SUMMARY_FAILURES]
    return {
        'name': spec.name,
        'spec': spec.source,
        'runs': len(keys) if keys is not None else len(last),
        'ok': n_ok,
        'failed': n_failed,
        'missing': (len(keys) - len(last)) if keys is not None else 0,
        'varied': varied,
        'metrics': {m: _stats(v) for m, v in metrics.items()},
        'finish_by_value': {
            v: [
                {'value': k, **_stats(vals)}
                for k, vals in sorted(by_value[v].items(), key=lambda kv: (str(type(kv[0])), kv[0]))
            ]
            for v in varied
        },
        'worst_finish': worst,
        'failures': [{'error': e, 'runs': n} for e, n in top],
    }


def _fmt(x) -> str:
    from hexa_eval.report import format_number

    return format_number(x) if isinstance(x, float) or x is None else str(x)


def _fmt_param(x) -> str:
    return 'n/a' if x is None else (f'{x:g}' if isinstance(x, float) else str(x))


def summary_markdown(s: dict) -> str:
    lines = [
        f'# Sweep {s["name"]}',
        '',
        f'{s["runs"]} runs: {s["ok"]} ok, {s["failed"]} failed, {s["missing"]} not run yet (spec {s["spec"]}).',
        '',
        '| metric (µm) | runs | min | median | max |',
        '|:---|---:|---:|---:|---:|',
    ]
    for m, st in s['metrics'].items():
        lines.append(f'| {m} | {st["n"]} | {_fmt(st["min"])} | {_fmt(st["median"])} | {_fmt(st["max"])} |')
    for name, rows in s['finish_by_value'].items():
        lines += [
            '',
            f'Surface finish (µm) by {name}:',
            '',
            f'| {name} | runs | min | median | max |',
            '|:---|---:|---:|---:|---:|',
        ]
        lines += [
            f'| {_fmt_param(r["value"])} | {r["n"]} | {_fmt(r["min"])} | {_fmt(r["median"])} | {_fmt(r["max"])} |'
            for r in rows
        ]
    if s['worst_finish']:
        lines += [
            '',
            'Worst finish: '
            + ', '.join(
                f'{k} = {_fmt(v) if k == "finish_um" else _fmt_param(v)}' for k, v in s['worst_finish'].items()
            ),
        ]
    if s['failures']:
        lines += ['', 'Failures:', ''] + [f'- {f["runs"]} × {f["error"]}' for f in s['failures']]
    return '\n'.join(lines) + '\n'


def summary_text(s: dict) -> str:
    """The same summary as the terminal prints it: plain-text tables (hexa_eval.report.render_table)."""
    from hexa_eval.report import render_table

    out = [
        f'Sweep {s["name"]}: {s["runs"]} runs: {s["ok"]} ok, {s["failed"]} failed, {s["missing"]} not run yet '
        f'(spec {s["spec"]}).\n'
    ]
    cols = ['runs', 'min', 'median', 'max']
    rows = [[m, str(st['n']), _fmt(st['min']), _fmt(st['median']), _fmt(st['max'])] for m, st in s['metrics'].items()]
    out.append(render_table(['metric (µm)', *cols], rows))
    for name, by in s['finish_by_value'].items():
        rows = [[_fmt_param(r['value']), str(r['n']), _fmt(r['min']), _fmt(r['median']), _fmt(r['max'])] for r in by]
        out.append(render_table([name, *cols], rows, title=f'surface finish (µm) by {name}'))
    if s['worst_finish']:
        out.append(
            'worst finish: '
            + ', '.join(f'{k} = {_fmt(v) if k == "finish_um" else _fmt_param(v)}' for k, v in s['worst_finish'].items())
            + '\n'
        )
    if s['failures']:
        out.append('failures:\n' + ''.join(f'  {f["runs"]} × {f["error"]}\n' for f in s['failures']))
    return '\n'.join(out)
