"""Result tables in the paper's format (Table 2: one row per run) as text, Markdown and JSON.

A result is a pair (params, Summary) with params holding at least `order` (1, 2, 21 = 2+1, 3,
5), `T_p_s` and `feed_m_min`. Numbers go through one formatter (format_number): the paper's 3
decimals where they still show 3 significant digits, more decimals below 1, and scientific
notation below 1e-3 (1.23e-5 µm, never 0.000 or -0.000).

Text tables are drawn with rich into a recording console with colour and terminal control off,
so the same plain UTF-8 text comes out in a terminal, a pipe or a log file.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from hexa_eval.exceptions import ReportError
from hexa_eval.metrics import Summary

UM_DECIMALS = 3
#: Significant digits a number keeps at least (format_number).
SIG_DIGITS = 3
#: Below this magnitude (and from FIXED_MAX on) numbers are printed in scientific notation.
FIXED_MIN = 1e-3
FIXED_MAX = 1e6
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


def number_digits(value: float, *, decimals: int = UM_DECIMALS, sig: int = SIG_DIGITS) -> tuple[str, int]:
    """How format_number prints value: ('fixed', decimals after the point) or ('sci', digits
    after the mantissa's point). The printed text parses back to within half a unit of its last digit."""
    a = abs(float(value))
    if a == 0.0:
        return 'fixed', 0
    if FIXED_MIN <= a < FIXED_MAX:
        exp = math.floor(math.log10(a))
        d = max(decimals, sig - 1 - exp)
        # 0.0099996 rounds up to 0.0100: its exponent is then one more, the digits one fewer; keep d.
        return 'fixed', d
    return 'sci', sig - 1


def format_number(value: float | None, *, decimals: int = UM_DECIMALS, sig: int = SIG_DIGITS) -> str:
    """A table's number: `decimals` decimals (the paper's 3 for µm) while that shows at least
    `sig` significant digits, more decimals below 1, scientific notation below 1e-3 and from
    1e6 (1.23e-5, 4.00e+6); exact zero as 0, never a negative zero; None or NaN as n/a."""
    if value is None:
        return MISSING
    x = float(value)
    if math.isnan(x):
        return MISSING
    if math.isinf(x):
        return 'inf' if x > 0 else '-inf'
    kind, d = number_digits(x, decimals=decimals, sig=sig)
    if x == 0.0:
        return '0'
    if kind == 'fixed':
        return f'{x:.{d}f}'
    mantissa, exp = f'{x:.{d}e}'.split('e')
    return f'{mantissa}e{int(exp)}'


def format_um(value: float | None) -> str:
    """Microns as the tables print them (format_number); unknown (None, NaN) as n/a."""
    return format_number(value)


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


def _render(
    title: str | None, rows: list[list[str]], caption: str | None = None, headers=HEADERS, left: int = 1
) -> str:
    # Text objects everywhere: brackets in cells are data, not rich markup. The title and the
    # caption are lines of their own: rich would wrap them to the table's width.
    table = Table(box=box.SIMPLE_HEAD, header_style=None)
    for i, h in enumerate(headers):
        table.add_column(Text(h), justify='left' if i < left else 'right', no_wrap=True)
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
    body = '\n'.join(lines).strip('\n')
    head = '' if title is None else title + '\n'
    foot = '' if caption is None else '\n' + caption
    return head + body + foot + '\n'


def table_rows(results: Sequence[Result], *, title: str | None = None) -> str:
    """Text table, one row per run, columns of the paper's Table 2."""
    rows = [row_cells(p, s, f'results[{i}]') for i, (p, s) in enumerate(_checked(results))]
    return _render(title, rows)


def to_markdown(results: Sequence[Result]) -> str:
    """The same table as GitHub Markdown (header, alignment row, one row per run)."""
    rows = [row_cells(p, s, f'results[{i}]') for i, (p, s) in enumerate(_checked(results))]
    return markdown_table(HEADERS, rows)


def render_table(
    headers: Sequence[str],
    rows: Sequence[Sequence[str]],
    *,
    title: str | None = None,
    caption: str | None = None,
    left: int = 1,
) -> str:
    """Any table a command prints, in the style of the paper's: the first `left` columns
    left-aligned, the others right-aligned; plain text (rich, no colour or control codes)."""
    return _render(title, [list(r) for r in rows], caption=caption, headers=tuple(headers), left=left)


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[str]], *, left: int = 1) -> str:
    """The same table as GitHub Markdown: the first `left` columns left-aligned, the others right.
    A `|` in a cell is escaped so it stays one cell."""
    esc = lambda c: str(c).replace('|', '\\|')
    lines = [
        '| ' + ' | '.join(esc(h) for h in headers) + ' |',
        '|' + '|'.join([':---'] * left + ['---:'] * (len(headers) - left)) + '|',
    ]
    lines += ['| ' + ' | '.join(esc(c) for c in r) + ' |' for r in rows]
    return '\n'.join(lines) + '\n'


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
        for name, _ in VALUE_COLUMNS:
            med, lo, hi = agg[name]
            cells.append(MISSING if math.isnan(med) else f'{format_um(med)} [{format_um(lo)}, {format_um(hi)}]')
        rows.append(cells)
    seeds = '/'.join(str(k) for k in sorted(n_seeds)) or '0'
    what = 'min, max' if spread == 'minmax' else '25th, 75th percentile'
    return _render(title, rows, caption=f'median [{what}] over {seeds} seeds, µm')


# -- provenance of a report ----------------------------------------------------------------------
#: Distributions whose versions a report names (the hexa packages are one version).
PROVENANCE_PACKAGES = (('hexa', 'hexa-eval'), ('numpy', 'numpy'), ('scipy', 'scipy'), ('rclpy', 'rclpy'))


def _version(dist: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return MISSING


def _git_commit(where: Path) -> str | None:
    """HEAD of the repository holding where (with ' (modified)' when the tree differs), or None."""
    import subprocess

    def git(*argv):
        return subprocess.run(['git', '-C', str(where), *argv], capture_output=True, text=True, timeout=10, check=False)

    try:
        head = git('rev-parse', 'HEAD')
        if head.returncode != 0:
            return None
        dirty = git('status', '--porcelain', '--untracked-files=no')
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + (' (modified)' if dirty.returncode == 0 and dirty.stdout.strip() else '')


def _msolve_version() -> str:
    import subprocess

    try:
        from hexa_plant.fkp_exact import find_msolve

        binary = find_msolve()
        out = subprocess.run([binary, '-V'], capture_output=True, text=True, timeout=10, check=False)
    except Exception:  # noqa: BLE001 (no msolve: the report says so, it does not fail)
        return MISSING
    return out.stdout.strip().splitlines()[0] if out.returncode == 0 and out.stdout.strip() else MISSING


def _cpu_model() -> str:
    import platform

    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.lower().startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or MISSING


def provenance(argv: Sequence[str] | None = None, *, when=None) -> dict[str, str]:
    """Where a report's numbers come from: the command line, the git commit of the code (when
    it runs from a repository), the date (UTC), the versions of hexa, numpy, scipy, rclpy and
    msolve, and the machine (CPU, cores, OS). Every value a string; unknown ones n/a."""
    import datetime
    import os
    import platform
    import shlex
    import sys

    argv = list(sys.argv if argv is None else argv)
    if argv:
        argv[0] = Path(argv[0]).name  # `hexa`, not the venv's absolute path
    when = when or datetime.datetime.now(datetime.timezone.utc)
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count() or 0
    out = {
        'command': shlex.join(argv),
        'commit': _git_commit(Path(__file__).resolve().parent) or MISSING,
        'date': when.strftime('%Y-%m-%d %H:%M:%S UTC'),
    }
    out.update({name: _version(dist) for name, dist in PROVENANCE_PACKAGES})
    out['msolve'] = _msolve_version()
    out['python'] = platform.python_version()
    out['cpu'] = _cpu_model()
    out['cores'] = f'{os.cpu_count() or 0} ({usable} usable)'
    out['os'] = platform.platform()
    return out


# -- report documents: one content, Markdown and self-contained HTML -------------------------------
@dataclass
class Document:
    """A report as blocks, written as Markdown (figures linked by relative path) and as one
    self-contained HTML file (figures inline as base64 data URIs, no external link).

    Blocks: ('h', level, text), ('p', text), ('ul', [items]), ('table', headers, rows, left,
    caption), ('figure', path relative to the folder, caption, alt text)."""

    title: str
    blocks: list = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> 'Document':
        self.blocks.append(('h', level, text))
        return self

    def paragraph(self, text: str) -> 'Document':
        self.blocks.append(('p', text))
        return self

    def bullets(self, items: Sequence[str]) -> 'Document':
        if items:
            self.blocks.append(('ul', list(items)))
        return self

    def table(self, headers, rows, *, left: int = 1, caption: str | None = None) -> 'Document':
        self.blocks.append(('table', list(headers), [list(r) for r in rows], left, caption))
        return self

    def figure(self, path: str, caption: str, alt: str | None = None) -> 'Document':
        self.blocks.append(('figure', path, caption, alt or Path(path).stem))
        return self

    def figures(self) -> list[tuple[str, str]]:
        return [(b[1], b[2]) for b in self.blocks if b[0] == 'figure']

    def markdown(self) -> str:
        out = [f'# {self.title}', '']
        for b in self.blocks:
            kind = b[0]
            if kind == 'h':
                out += ['#' * b[1] + ' ' + b[2], '']
            elif kind == 'p':
                out += [b[1], '']
            elif kind == 'ul':
                out += [f'- {item}' for item in b[1]] + ['']
            elif kind == 'table':
                _, headers, rows, left, caption = b
                out += [markdown_table(headers, rows, left=left)]
                if caption:
                    out += [caption, '']
            elif kind == 'figure':
                _, path, caption, alt = b
                out += [f'![{alt}]({path})', '', f'*{caption}*', '']
        return '\n'.join(out).rstrip('\n') + '\n'

    def html(self, folder) -> str:
        """One HTML file, every figure read from folder / its path and inlined."""
        import base64
        import html

        esc = html.escape
        out = [
            '<!DOCTYPE html>',
            '<html lang="en">',
            '<head>',
            '<meta charset="utf-8">',
            f'<title>{esc(self.title)}</title>',
            '<style>',
            'body{font-family:sans-serif;max-width:70em;margin:1em auto;padding:0 1em;line-height:1.4}',
            'table{border-collapse:collapse;margin:0.5em 0}',
            'th,td{border:1px solid #bbb;padding:0.2em 0.6em}',
            'td.r,th.r{text-align:right}td.l,th.l{text-align:left}',
            'figure{margin:1em 0}img{max-width:100%}figcaption{font-style:italic}',
            'caption{caption-side:bottom;text-align:left;font-size:90%}',
            '</style>',
            '</head>',
            '<body>',
            f'<h1>{esc(self.title)}</h1>',
        ]
        for b in self.blocks:
            kind = b[0]
            if kind == 'h':
                out.append(f'<h{b[1]}>{esc(b[2])}</h{b[1]}>')
            elif kind == 'p':
                out.append(f'<p>{esc(b[1])}</p>')
            elif kind == 'ul':
                out.append('<ul>' + ''.join(f'<li>{esc(item)}</li>' for item in b[1]) + '</ul>')
            elif kind == 'table':
                _, headers, rows, left, caption = b
                side = lambda i: 'l' if i < left else 'r'
                out.append('<table>')
                if caption:
                    out.append(f'<caption>{esc(caption)}</caption>')
                out.append(
                    '<tr>' + ''.join(f'<th class="{side(i)}">{esc(h)}</th>' for i, h in enumerate(headers)) + '</tr>'
                )
                for r in rows:
                    out.append(
                        '<tr>' + ''.join(f'<td class="{side(i)}">{esc(str(c))}</td>' for i, c in enumerate(r)) + '</tr>'
                    )
                out.append('</table>')
            elif kind == 'figure':
                _, path, caption, alt = b
                data = base64.b64encode((Path(folder) / path).read_bytes()).decode('ascii')
                out.append(
                    f'<figure><img src="data:image/png;base64,{data}" alt="{esc(alt)}">'
                    f'<figcaption>{esc(caption)}</figcaption></figure>'
                )
        out += ['</body>', '</html>']
        return '\n'.join(out) + '\n'

    def write(self, folder, name: str) -> tuple[Path, Path]:
        """folder/name.md and folder/name.html; returns both paths."""
        folder = Path(folder)
        md, page = folder / f'{name}.md', folder / f'{name}.html'
        md.write_text(self.markdown(), encoding='utf-8')
        page.write_text(self.html(folder), encoding='utf-8')
        return md, page
