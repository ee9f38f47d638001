"""Reports of the studies: Markdown with PNG figures, and the same verdicts as plain text.

The paper study's report (write_paper_report) holds its settings, the surface-finish verdict
of every case, the HSM / UHSM feasibility per path and order, the four tables in the paper's
Table-2 columns and the figures (hexa_eval.studies.paper's docstring defines all of them). Figures are
independent jobs (FigureJob) so an Engine can draw them in parallel; each is drawn on a
matplotlib Figure with the Agg canvas, as hexa_eval.figures does, with no global state.

The other studies (Monte Carlo, feasibility map, error budget) get a figure and a Markdown
page each from the functions at the end.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from hexa_eval.figures import palette
from hexa_eval.report import (
    HEADERS,
    VALUE_COLUMNS,
    Document,
    aggregate,
    format_um,
    markdown_table,
    render_table,
    row_cells,
)
from hexa_eval.studies.paper import (
    CYCLES_MS,
    FEED_GROUP_T_P_MS,
    HSM_FEED_M_MIN,
    HSM_MIN_FEED_M_MIN,
    PATH_FIGURE_FEED_M_MIN,
    PATH_FIGURE_T_P_MS,
    TASK_LABELS,
    UHSM_FEED_M_MIN,
    Case,
    PaperStudy,
    TableSpec,
    order_label,
    path_figure_cases,
    study_cases,
)

DPI = 100
FIGURES_DIR = 'figures'
REPORT_NAME = 'report.md'
STUDY_JSON = 'study.json'
YES, NO, UNKNOWN = 'yes', 'no', 'n/a'


@dataclass
class FigureJob:
    """One PNG to draw: 'time' (‖δ‖ and the ε_z profile against time or path position,
    series label -> hexa_eval.figures.Curve) or 'path' (the path with its transverse error
    exaggerated, in the plane where the error lies)."""

    kind: str
    path: str
    title: str
    series: dict = field(default_factory=dict)
    tolerance_um: float | None = None
    sim_mm: Any = None
    eps_vec_um: Any = None
    x_axis: str = 'time'
    colour: Any = None


def render(job: FigureJob) -> str:
    """Draw one FigureJob; returns its path. Module-level so worker processes can run it."""
    from hexa_eval.figures import plot_errors_vs_time, plot_path_exaggerated

    if job.kind == 'time':
        plot_errors_vs_time(
            None, job.series, job.path, title=job.title, tolerance_um=job.tolerance_um, x_axis=job.x_axis, dpi=DPI
        )
    elif job.kind == 'path':
        nominal = np.asarray(job.sim_mm) - np.asarray(job.eps_vec_um) / 1000.0  # P_th at the ticks
        plot_path_exaggerated(
            nominal, job.sim_mm, job.eps_vec_um, job.path, title=job.title, colour=job.colour, dpi=DPI
        )
    else:
        raise ValueError(f'unknown figure kind {job.kind!r}')
    return job.path


def _slug(case_or_task: str) -> str:
    return TASK_LABELS.get(case_or_task, Path(case_or_task).stem)


def paper_figure_jobs(study: PaperStudy, folder, x_axis: str = 'time') -> list[FigureJob]:
    """The study's figures: one per path, order and group (against time or, with x_axis
    'arc', path position), and the Fig. 21 path per path."""
    from hexa_eval.figures import Curve

    folder = Path(folder)
    jobs = []
    for g in study.groups():
        series = {}
        for c in g.cases:
            r = study.results.get(c)
            if r is not None and r.curves is not None:
                cv = r.curves
                key = ('feed', c.feed_m_min) if g.kind == 'feedrate' else ('tp', c.T_p_ms)
                series[g.curve_label(c)] = Curve(
                    cv['t_s'], cv['dev_um'], cv['ez_um'], cv.get('s_mm'), c.T_p_ms / 1e3, key
                )
        if series:
            name = f'{_slug(g.task)}-order{order_label(g.order)}-{g.kind}.png'
            jobs.append(
                FigureJob('time', str(folder / name), g.title, series, tolerance_um=study.tolerance_um, x_axis=x_axis)
            )
    for c in path_figure_cases(study.orders, study.tasks):
        r = study.results.get(c)
        if r is not None and r.curves is not None and 'position_mm' in r.curves:
            jobs.append(
                FigureJob(
                    'path',
                    str(folder / f'{_slug(c.task)}-order{order_label(c.order)}-path.png'),
                    f'{_slug(c.task)}, order {order_label(c.order)}',
                    sim_mm=r.curves['position_mm'],
                    eps_vec_um=r.curves['eps_vec_um'],
                    colour=('feed', c.feed_m_min),
                )
            )
    return jobs


def draw(jobs: Sequence[FigureJob], engine=None, progress=None) -> list[Path]:
    """Every job, in parallel on engine when given; paths in job order. progress(done, total)
    after each figure (and once with 0 before the first)."""
    total = len(jobs)
    if progress:
        progress(0, total)
    out: list = [None] * total
    calls = enumerate(map(render, jobs)) if engine is None else engine.imap_calls(render, list(jobs))
    for done, (i, p) in enumerate(calls, 1):
        out[i] = Path(p)
        if progress:
            progress(done, total)
    return out


# -- verdicts and tables ------------------------------------------------------------------------
def _yes_no(v: bool | None) -> str:
    return UNKNOWN if v is None else (YES if v else NO)


def _finish_cell(study: PaperStudy, case: Case) -> str:
    r = study.results.get(case)
    f = r.finish_um() if r is not None else None
    if f is None:
        return 'failed' if r is not None else UNKNOWN
    med, worst = f
    return format_um(med) if len(study.seeds) == 1 else f'{format_um(med)} (worst {format_um(worst)})'


def feasibility_rows(study: PaperStudy) -> list[list[str]]:
    """Per path and order: finish at 30 m/min for each T_p, HSM verdicts, finish and UHSM at 60."""
    rows = []
    for f in study.feasibility():
        cells = [TASK_LABELS.get(f.task, f.task), order_label(f.order)]
        cells += [
            f'{_finish_cell(study, Case(f.task, f.order, tp, HSM_FEED_M_MIN))} {_yes_no(f.hsm[tp])}' for tp in CYCLES_MS
        ]
        cells.append(
            f'{_finish_cell(study, Case(f.task, f.order, FEED_GROUP_T_P_MS, UHSM_FEED_M_MIN))} {_yes_no(f.uhsm)}'
        )
        rows.append(cells)
    return rows


def feasibility_headers(study: PaperStudy) -> list[str]:
    return (
        ['path', 'order']
        + [f'HSM {HSM_FEED_M_MIN:g} m/min, T_p {tp:g} ms' for tp in CYCLES_MS]
        + [f'UHSM {UHSM_FEED_M_MIN:g} m/min, T_p {FEED_GROUP_T_P_MS:g} ms']
    )


def feasibility_text(study: PaperStudy) -> str:
    """The feasibility table as plain text (finish in µm, then the verdict)."""
    return render_table(
        feasibility_headers(study),
        feasibility_rows(study),
        title=f'surface finish (µm, max − min of ε_z on the cut) within {study.tolerance_um:g} µm?',
        left=2,
    )


def _md_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    return markdown_table(headers, rows, left=2)


def table_cells(study: PaperStudy, spec: TableSpec) -> tuple[list[str], list[list[str]], str | None, list[str]]:
    """One study table: headers, rows (single values, or `median [min, max]` over the seeds),
    its caption and one line per failed case."""
    done = [c for c in spec.cases if c in study.results and study.results[c].ok]
    caption = None
    if len(study.seeds) == 1:
        rows = [row_cells(c.params, study.results[c].summaries[0]) for c in done]
    else:
        rows = []
        for c in done:
            sums = study.results[c].summaries
            agg = aggregate(sums)
            cells = row_cells(c.params, sums[0])[:3]
            cells += [
                f'{format_um(agg[f][0])} [{format_um(agg[f][1])}, {format_um(agg[f][2])}]' for f, _ in VALUE_COLUMNS
            ]
            rows.append(cells)
        caption = f'median [min, max] over {len(study.seeds)} seeds, µm'
    failed = [
        f'failed: {c.label}: {study.results[c].errors[0]}'
        for c in spec.cases
        if c in study.results and not study.results[c].ok
    ]
    return list(HEADERS), rows, caption, failed


def table_markdown(study: PaperStudy, spec: TableSpec) -> str:
    """One study table in Markdown: single values, or `median [min, max]` over the seeds."""
    headers, rows, caption, failed = table_cells(study, spec)
    text = markdown_table(headers, rows) if rows else ''
    if caption:
        text += f'\n{caption}\n'
    text += ''.join(f'\n- {f}' for f in failed)
    return text + ('\n' if failed else '')


def case_rows(study: PaperStudy) -> list[list[str]]:
    """Every case: path, order, T_p, F_r, finish, verdict; sorted by path, order, T_p, F_r."""
    cases = sorted(
        (c for c in study_cases(study.orders, study.tasks) if c in study.results),
        key=lambda c: (study.tasks.index(c.task), study.orders.index(c.order), c.T_p_ms, c.feed_m_min),
    )
    return [
        [
            TASK_LABELS.get(c.task, c.task),
            order_label(c.order),
            f'{c.T_p_ms:g}',
            f'{c.feed_m_min:g}',
            _finish_cell(study, c),
            _yes_no(study.within(c)),
        ]
        for c in cases
    ]


# -- the conclusion in words ------------------------------------------------------------------------
def _ms_list(values) -> str:
    return ', '.join(f'{v:g}' for v in values)


def hsm_phrase(hsm: dict[float, bool | None]) -> str:
    """'HSM (30 m/min) feasible at every T_p (5, 10, 20 ms)', '... at T_p 5, 10 ms, not at 20 ms', ..."""
    yes = [tp for tp, v in hsm.items() if v is True]
    no = [tp for tp, v in hsm.items() if v is False]
    unknown = [tp for tp, v in hsm.items() if v is None]
    head = f'HSM ({HSM_FEED_M_MIN:g} m/min)'
    if yes and not no and not unknown:
        text = f'{head} feasible at every T_p ({_ms_list(yes)} ms)'
    elif no and not yes and not unknown:
        text = f'{head} not feasible at any T_p ({_ms_list(no)} ms)'
    else:
        parts = []
        if yes:
            parts.append(f'feasible at T_p {_ms_list(yes)} ms')
        if no:
            parts.append(f'not at T_p {_ms_list(no)} ms' if yes else f'not feasible at T_p {_ms_list(no)} ms')
        if unknown:
            parts.append(f'unknown at T_p {_ms_list(unknown)} ms (failed)')
        text = f'{head} ' + ', '.join(parts)
    return text


def uhsm_phrase(uhsm: bool | None) -> str:
    head = f'UHSM ({UHSM_FEED_M_MIN:g} m/min, T_p {FEED_GROUP_T_P_MS:g} ms)'
    return f'{head} ' + ('unknown (failed)' if uhsm is None else 'feasible' if uhsm else 'not feasible')


def conclusion(study: PaperStudy) -> tuple[str, list[str]]:
    """A headline and one sentence per path and order: how many cases meet the tolerance, the
    range of their finish, and the HSM / UHSM verdicts as hexa_eval.studies.paper defines them."""
    tol = study.tolerance_um
    ran = [c for c in study_cases(study.orders, study.tasks) if c in study.results]
    within = [c for c in ran if study.within(c)]
    hsm_all, uhsm_all = [], []
    lines = []
    for f in study.feasibility():
        path = TASK_LABELS.get(f.task, f.task)
        cases = [c for c in ran if c.task == f.task and c.order == f.order]
        ok = [c for c in cases if study.within(c)]
        finishes = [study.results[c].finish_um() for c in cases]
        worst = [x[1] for x in finishes if x is not None]
        what = 'finish' if len(study.seeds) == 1 else 'worst-seed finish'
        lo_hi = sorted({format_um(min(worst)), format_um(max(worst))}, key=float) if worst else []
        spread = f' ({what} {" to ".join(lo_hi)} µm)' if worst else ''
        outside = [c for c in cases if study.within(c) is False]
        unknown = [c for c in cases if study.within(c) is None]
        where = ''
        if outside:
            where += '; outside at ' + ', '.join(f'T_p {c.T_p_ms:g} ms and F_r {c.feed_m_min:g} m/min' for c in outside)
        if unknown:
            where += '; failed at ' + ', '.join(f'T_p {c.T_p_ms:g} ms and F_r {c.feed_m_min:g} m/min' for c in unknown)
        lines.append(
            f'{path}, order {order_label(f.order)}: {len(ok)} of {len(cases)} cases within {tol:g} µm{spread}{where}; '
            f'{hsm_phrase(f.hsm)}; {uhsm_phrase(f.uhsm)}.'
        )
        if f.hsm and all(v is True for v in f.hsm.values()):
            hsm_all.append(f'{path} order {order_label(f.order)}')
        if f.uhsm:
            uhsm_all.append(f'{path} order {order_label(f.order)}')
    failed = [c for c in ran if study.within(c) is None]
    headline = (
        f'{len(within)} of {len(ran)} cases meet the {tol:g} µm tolerance on the surface finish'
        + (f' ({len(failed)} failed: their verdicts are unknown). ' if failed else '. ')
        + f'HSM ({HSM_FEED_M_MIN:g} m/min) at every T_p: {", ".join(hsm_all) or "none"}. '
        f'UHSM ({UHSM_FEED_M_MIN:g} m/min): {", ".join(uhsm_all) or "none"}.'
    )
    return headline, lines


def figure_caption(job: FigureJob, study: PaperStudy) -> str:
    """What a figure of the study shows, in words."""
    if job.kind == 'path':
        return (
            f'Fig. 21 of the paper: the simulated path of the {job.title} at T_p {PATH_FIGURE_T_P_MS:g} ms and '
            f'F_r {PATH_FIGURE_FEED_M_MIN:g} m/min, with its error exaggerated so that it shows, in the plane '
            'where the error lies.'
        )
    curves = ', '.join(job.series)
    return (
        f'{job.title}: the deviation ‖δ‖ from the nominal path and the vertical error ε_z on the cut, one '
        f'curve per case ({curves}). The surface finish is max − min of ε_z; the {study.tolerance_um:g} µm '
        'tolerance is marked where the verdict is taken.'
    )


def paper_document(study: PaperStudy, figures: Sequence[tuple[str, str]] = (), prov: dict | None = None) -> Document:
    """The report as a Document (Markdown and HTML from one content): provenance, conclusion,
    settings, feasibility, every case, the Table-2 tables, the figures with their captions."""
    b = study.base
    errors = ', '.join(b.errors.enabled()) or 'off (kinematics, time and interpolation only)'
    seeds = ', '.join(map(str, study.seeds))
    doc = Document("The paper's study (§6.2)")
    headline, lines = conclusion(study)
    doc.heading('Conclusion').paragraph(headline).bullets(lines)
    doc.heading('Settings').paragraph(
        f'Machine {b.machine}; T_s {b.T_s_s * 1e3:g} ms; servo {b.servo}; error sources: {errors}; '
        f'seed(s) {seeds}; tolerance {study.tolerance_um:g} µm; '
        f'{"ROS graph, lock-step" if study.graph else "in-process runner"} ({study.engine}); '
        f'{study.wall_s:.1f} s.'
    ).paragraph(
        'Surface finish: max − min of the vertical error ε_z on the cut (§6.2). A case is within tolerance '
        'when its finish is at most the tolerance for every seed. HSM means feedrates of '
        f"{HSM_MIN_FEED_M_MIN:g} m/min and more, judged at the paper's HSM feedrate {HSM_FEED_M_MIN:g} m/min; "
        f'UHSM at {UHSM_FEED_M_MIN:g} m/min (studied at T_p {FEED_GROUP_T_P_MS:g} ms only).'
    )
    if prov:
        doc.heading('Provenance').table(['what', 'value'], [[k, v] for k, v in prov.items()], left=2)
    doc.heading('Feasibility').table(
        feasibility_headers(study),
        feasibility_rows(study),
        left=2,
        caption='Finish in µm, then whether it is within tolerance.',
    )
    doc.heading('Every case').table(
        ['path', 'order', 'T_p (ms)', 'F_r (m/min)', 'finish (µm)', f'within {study.tolerance_um:g} µm'],
        case_rows(study),
        left=2,
    )
    doc.heading('Tables').paragraph(
        "In the columns of the paper's Table 2, µm. One table per path and group "
        '(hexa_eval.studies.paper defines the grouping).'
    )
    for spec in study.tables():
        headers, rows, caption, failed = table_cells(study, spec)
        doc.heading(spec.title, 3)
        if rows:
            doc.table(headers, rows, caption=caption)
        doc.bullets(failed)
    if figures:
        doc.heading('Figures')
        for path, caption in figures:
            doc.figure(path, caption)
    if study.notes:
        doc.heading('Notes').bullets(study.notes)
    return doc


def write_paper_report(
    study: PaperStudy,
    folder,
    *,
    engine=None,
    figures: bool = True,
    progress=None,
    prov: dict | None = None,
    x_axis: str = 'time',
) -> Path:
    """report.md, report.html (self-contained), study.json and figures/*.png in folder; returns
    report.md's path. progress(done, total) is called per figure drawn; prov: provenance();
    x_axis: the errors against 'time' or path position ('arc')."""
    folder = Path(folder)
    (folder / FIGURES_DIR).mkdir(parents=True, exist_ok=True)
    jobs = paper_figure_jobs(study, folder / FIGURES_DIR, x_axis) if figures else []
    drawn = draw(jobs, engine, progress=progress)
    (folder / STUDY_JSON).write_text(json.dumps(study.to_dict(), indent=2, allow_nan=False) + '\n')
    captions = [(f'{FIGURES_DIR}/{p.name}', figure_caption(j, study)) for j, p in zip(jobs, drawn)]
    md, _ = paper_document(study, captions, prov).write(folder, Path(REPORT_NAME).stem)
    return md


# -- the other studies ----------------------------------------------------------------------------
TITLE_CHARS = 80  # a study's label (every error source named) wraps rather than runs off the figure


def _wrapped(title: str) -> str:
    import textwrap

    return textwrap.fill(title, TITLE_CHARS)


def _save(fig: Figure, path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(out, dpi=DPI, format='png')
    return out


def montecarlo_figure(mc, path) -> Path:
    """Histogram of the metric over the draws, and its running median / 95th percentile / max."""
    fig = Figure(figsize=(10.0, 4.5), layout='constrained')
    ax_h, ax_r = fig.subplots(1, 2)
    x = mc.values[np.isfinite(mc.values)]
    ax_h.hist(x, bins=max(5, min(50, int(math.sqrt(max(1, x.size))))), color=palette.REFERENCE)
    ax_h.set_xlabel(f'{mc.metric} (µm)')
    ax_h.set_ylabel('draws')
    if mc.tolerance_um is not None:
        ax_h.axvline(
            mc.tolerance_um, color=palette.TOLERANCE, ls='--', lw=0.8, label=f'tolerance {mc.tolerance_um:g} µm'
        )
        ax_h.legend(fontsize='small')
    n = np.arange(1, x.size + 1)
    for name in ('median', 'p95', 'max'):
        ax_r.plot(n, mc.running(name), lw=0.9, label=name)
    ax_r.set_xlabel('draws')
    ax_r.set_ylabel(f'{mc.metric} (µm)')
    ax_r.legend(fontsize='small')
    ax_h.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of draws
    ax_r.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in (ax_h, ax_r):
        ax.grid(True, lw=0.3)
    fig.suptitle(_wrapped(f'Monte Carlo: {mc.label}, {x.size} draws'))
    return _save(fig, path)


def montecarlo_document(mc, figure: str | None = None, prov: dict | None = None) -> Document:
    st = mc.stats()
    doc = Document(f'Monte Carlo: {mc.label}')
    doc.paragraph(
        f'{mc.n_ok} draws (seeds {mc.seeds[0]}..{mc.seeds[-1]}), {len(mc.failed)} failed; metric {mc.metric} (µm).'
    )
    if mc.tolerance_um is not None:
        doc.paragraph(f'Draws within {mc.tolerance_um:g} µm: {mc.share_within() * 100:.1f} %.')
    rows = []
    for name in ('median', 'p95', 'max', 'mean'):
        settle = mc.settled_at(name) if name != 'max' else None
        rows.append([name, format_um(st[name]), str(settle) if settle is not None else 'n/a'])
    doc.table(['statistic', 'value (µm)', 'settles after (draws)'], rows)
    doc.paragraph(
        f'A statistic settles after n draws when, from n draws on, its running value stays within '
        f'±{mc.settle_rel * 100:g} % of its value over all draws (the max never settles by definition).'
    )
    if figure:
        doc.figure(
            figure,
            f'Histogram of {mc.metric} over the {mc.n_ok} draws (left; the tolerance dashed) and the running '
            'median, 95th percentile and max against the number of draws (right).',
            alt='monte carlo',
        )
    _provenance(doc, prov)
    return doc


def montecarlo_markdown(mc, figure: str | None = None, prov: dict | None = None) -> str:
    return montecarlo_document(mc, figure, prov).markdown()


def _provenance(doc: Document, prov: dict | None) -> None:
    if prov:
        doc.heading('Provenance').table(['what', 'value'], [[k, v] for k, v in prov.items()], left=2)


def feasibility_figure(fmap, path) -> Path:
    """Highest feasible feedrate against T_p, one line per order; HSM and UHSM marked. A cell where
    even the lowest feed is out of tolerance is a cross on the T_p axis, one that failed a '?'."""
    fig = Figure(figsize=(7.5, 5.0), layout='constrained')
    ax = fig.subplots()
    tps = list(fmap.cycles_ms)
    lo, hi = fmap.feed_range
    for order in fmap.orders:
        cells = [fmap.cell(order, tp) for tp in tps]
        shown = [np.nan if c.max_feed_m_min is None else c.max_feed_m_min for c in cells]
        (line,) = ax.plot(tps, shown, marker='o', label=f'order {order_label(order)}')
        none = [tp for tp, c in zip(tps, cells) if c.status == 'none']
        if none:
            label = f'order {order_label(order)}: out of tolerance even at {lo:g} m/min'
            ax.plot(none, [0.0] * len(none), ls='none', marker='x', ms=9, mew=2, color=line.get_color(), label=label)
        for tp, c in zip(tps, cells):
            if c.status == 'above':
                ax.annotate('≥', (tp, hi), textcoords='offset points', xytext=(4, 4), fontsize='small')
            elif c.status == 'failed':
                ax.annotate('?', (tp, 0.0), textcoords='offset points', xytext=(0, 6), ha='center', color='tab:red')
    ax.axhline(HSM_MIN_FEED_M_MIN, color='0.3', ls='--', lw=0.8, label=f'HSM from {HSM_MIN_FEED_M_MIN:g} m/min')
    ax.axhline(UHSM_FEED_M_MIN, color='0.3', ls=':', lw=0.8, label=f'UHSM {UHSM_FEED_M_MIN:g} m/min')
    ax.set_xticks(tps)
    pad = 0.1 * ((max(tps) - min(tps)) or 1.0)  # one T_p alone: a 1 ms span
    ax.set_xlim(min(tps) - pad, max(tps) + pad)
    ax.set_xlabel('T_p (ms)')
    ax.set_ylabel(f'highest F_r with {fmap.metric} ≤ {fmap.tolerance_um:g} µm (m/min)')
    ax.set_ylim(-0.04 * hi, hi * 1.08)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize='small')
    ax.set_title(_wrapped(f'Feasibility map: {fmap.label}'))
    return _save(fig, path)


def feasibility_document(fmap, figure: str | None = None, prov: dict | None = None) -> Document:
    headers = ['order'] + [f'T_p {tp:g} ms' for tp in fmap.cycles_ms]
    rows = [[order_label(o)] + [fmap.cell(o, tp).text() for tp in fmap.cycles_ms] for o in fmap.orders]
    lo, hi = fmap.feed_range
    doc = Document(f'Feasibility map: {fmap.label}')
    doc.paragraph(
        f'Highest feedrate (m/min) at which {fmap.metric} stays within {fmap.tolerance_um:g} µm, by '
        f'bisection on [{lo:g}, {hi:g}] m/min to {fmap.resolution_m_min:g} m/min; "≥ {hi:g}" when even the '
        f'top of the range is within, "none" when even {lo:g} m/min is not. HSM from '
        f'{HSM_MIN_FEED_M_MIN:g} m/min, UHSM {UHSM_FEED_M_MIN:g} m/min.'
    )
    doc.table(headers, rows, left=1)
    if figure:
        doc.figure(
            figure,
            f'Highest feedrate with {fmap.metric} ≤ {fmap.tolerance_um:g} µm against T_p, one line per order; '
            f'HSM ({HSM_MIN_FEED_M_MIN:g} m/min) and UHSM ({UHSM_FEED_M_MIN:g} m/min) marked.',
            alt='feasibility map',
        )
    _provenance(doc, prov)
    return doc


def feasibility_markdown(fmap, figure: str | None = None, prov: dict | None = None) -> str:
    return feasibility_document(fmap, figure, prov).markdown()


def budget_figure(budget, path) -> Path:
    fig = Figure(figsize=(7.5, 4.5), layout='constrained')
    ax = fig.subplots()
    names = [r.source for r in budget.rows]
    bars = ax.barh(names, [r.finish_um for r in budget.rows], color=palette.REFERENCE)
    # each bar's value at its end: a source far below the others (1e-6 µm) has no visible bar
    ax.bar_label(bars, labels=[format_um(r.finish_um) for r in budget.rows], padding=3, fontsize='small')
    ax.margins(x=0.12)
    ax.axvline(budget.all_on_um, color='tab:red', lw=1.0, label=f'all together {format_um(budget.all_on_um)} µm')
    ax.axvline(
        budget.all_off_um, color='0.3', ls='--', lw=0.8, label=f'none (kinematics) {format_um(budget.all_off_um)} µm'
    )
    ax.invert_yaxis()
    ax.set_ylabel('error source (on alone)')
    ax.set_xlabel(f'{budget.metric} with the source alone (µm)')
    ax.grid(True, axis='x', lw=0.3)
    ax.legend(fontsize='small')
    ax.set_title(_wrapped(f'Error budget: {budget.label}'))
    return _save(fig, path)


def budget_document(budget, figure: str | None = None, prov: dict | None = None) -> Document:
    rows = [
        [r.source, ', '.join(r.fields), format_um(r.finish_um), format_um(r.excess_um), f'{r.share * 100:.1f} %']
        for r in budget.rows
    ]
    doc = Document(f'Error budget: {budget.label}')
    doc.paragraph(
        f'{budget.metric} (µm) with each error source of §4.9 alone at its magnitude, with none and with all '
        f'({len(budget.seeds)} seed(s), median). Excess: above the kinematic floor (none). Share: the '
        'excess over the sum of the excesses.'
    )
    doc.table(['source', 'magnitudes', 'alone (µm)', 'excess (µm)', 'share'], rows, left=2)
    doc.paragraph(
        f'None (kinematics only): {format_um(budget.all_off_um)} µm; all together: {format_um(budget.all_on_um)} µm; '
        f'sum of the excesses plus the floor: {format_um(budget.all_off_um + budget.excess_sum_um)} µm '
        '(sources do not add: the finish is a max − min).'
    )
    if figure:
        doc.figure(
            figure,
            f'{budget.metric} with each error source alone (bars), with every source together and with none '
            '(the kinematic floor) as vertical lines.',
            alt='error budget',
        )
    _provenance(doc, prov)
    return doc


def budget_markdown(budget, figure: str | None = None, prov: dict | None = None) -> str:
    return budget_document(budget, figure, prov).markdown()
