"""`hexa paper`, `hexa sweep`, `hexa montecarlo`, `hexa feasibility`, `hexa budget`.

hexa_eval.cli.main.build_parser calls register(subparsers). Long work shows a rich progress bar
on a terminal (stderr) and nothing otherwise; --json prints one JSON object for scripts.
Bad input is one line and exit code 2 (UsageError or a SourceError subclass, printed by
hexa_eval.cli.main).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from pathlib import Path

from hexa_eval.cli.options import add_controller_option, add_sim_options, add_x_axis_option, check_dir, sim_config
from hexa_eval.cli.progress import counted, progress_bar
from hexa_eval.exceptions import UsageError

#: Exit code of a study whose runs did not all succeed (each failure's reason is on stderr).
EXIT_FAILED = 1


#: Counts (--seeds, --draws, --workers, --max-runs) at most this: a sweep's MAX_RUNS.
MAX_COUNT = 1_000_000
#: Local worker processes at most this (each is a forked simulator of a few hundred MB).
MAX_WORKERS = 64
#: The tolerance field's upper limit (hexa_eval.inputs.SIM_LIMITS['tolerance_um']).
MAX_TOLERANCE_UM = 1e6


# -- shared options ------------------------------------------------------------------------------
def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a whole number, got {text!r}') from None
    if not 1 <= v <= MAX_COUNT:
        raise argparse.ArgumentTypeError(f'expected a number from 1 to {MAX_COUNT}, got {v}')
    return v


def _workers(text: str) -> int:
    v = _positive_int(text)
    if v > MAX_WORKERS:
        raise argparse.ArgumentTypeError(f'expected at most {MAX_WORKERS} local worker processes, got {v}')
    return v


def _non_negative_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
    if not (math.isfinite(v) and 0 <= v <= MAX_TOLERANCE_UM):
        raise argparse.ArgumentTypeError(f'expected a finite number from 0 to {MAX_TOLERANCE_UM:g}, got {text}')
    return v


def _add_engine_options(p: argparse.ArgumentParser):
    p.add_argument(
        '--workers',
        type=_workers,
        default=None,
        metavar='N',
        help='local worker processes (default: the CPUs available; 1 = in this process)',
    )
    p.add_argument(
        '--scheduler',
        metavar='ADDRESS',
        default=None,
        help='run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786 (its workers need hexa '
        'installed and the same task files)',
    )


def _check_engine(args):
    """--workers / --scheduler before any work: the address's syntax and that it answers at all."""
    from hexa_eval.inputs import InputError, check_scheduler

    if args.scheduler and args.workers:
        raise UsageError('--workers and --scheduler exclude each other (the cluster has its own workers)')
    if args.scheduler is not None:
        try:
            check_scheduler(args.scheduler)
        except InputError as exc:
            raise UsageError(f'--scheduler {args.scheduler}: {exc.why}') from None


def _engine(args):
    from hexa_eval.studies.engine import Engine

    _check_engine(args)
    return Engine(workers=args.workers, scheduler=args.scheduler)


def _seeds(option: str, first: int, count: int) -> tuple[int, ...]:
    """Seeds first .. first + count - 1, each within the seed field's limit."""
    from hexa_eval.inputs import SIM_LIMITS

    limit = SIM_LIMITS['seed']
    for v in (first, first + count - 1):
        why = limit.problem(v)
        if why is not None:
            raise UsageError(f'{option} {first}: seeds {first}..{first + count - 1}: {why}')
    return tuple(range(first, first + count))


def _out(args):
    """--out checked (a writable directory, created if missing) before any work."""
    if getattr(args, 'out', None) is not None:
        check_dir('--out', args.out)


def _report_failures(what: str, failures) -> int:
    """Each failure's reason on stderr (one line each); the exit code of the study."""
    failures = list(failures)
    for line in failures:
        print(f'hexa {what}: failed: {line}', file=sys.stderr)
    return EXIT_FAILED if failures else 0


def _metric(name: str) -> str:
    from hexa_eval.studies.montecarlo import FLOAT_METRICS

    if name not in FLOAT_METRICS:
        raise UsageError(f'--metric {name}: expected one of {", ".join(FLOAT_METRICS)}')
    return name


def _check_run(config):
    """Fail on a bad task, machine or setting before starting N runs that would all fail alike.
    Seconds (the CAM and the first exact FKP): counted on stderr, before any engine forks."""
    from hexa_eval.runner import prepare

    with counted('checking the task and machine', 1) as step:
        prepare(config)
        step()


def _print_json(doc):
    print(json.dumps(doc, allow_nan=False, ensure_ascii=False))


# -- paper ---------------------------------------------------------------------------------------
def _paper_base(args):
    ns = argparse.Namespace(
        task='paper-line',
        machine=args.machine,
        order=3,
        tp=10.0,
        ts=args.ts,
        feed=None,
        errors=args.errors,
        seed=0,
        servo=args.servo,
        controller=args.controller,
        set=args.set,
    )
    base = sim_config(ns)
    if base.T_s_s > 0.005:
        raise UsageError(f"--ts {args.ts} ms must not exceed the study's shortest T_p, 5 ms")
    base = base.replace(tolerance_um=args.tolerance)
    _check_run(base)  # the machine (and --set) before N cases that would all fail alike
    return base


def cmd_paper(args) -> int:
    from hexa_eval.studies.paper import ALL_ORDERS, run_paper
    from hexa_eval.studies.paper_report import feasibility_text, write_paper_report

    base = _paper_base(args)
    orders = tuple(dict.fromkeys(args.orders or ALL_ORDERS))
    seeds = _seeds('--first-seed', args.first_seed, args.seeds)
    if args.graph and (args.workers or args.scheduler):
        raise UsageError('--graph runs the cases one after the other in this process; drop --workers/--scheduler')
    _out(args)
    if args.out:
        import hexa_eval.figures  # noqa: F401  (before the pool forks: workers then draw without importing matplotlib)
    with contextlib.ExitStack() as stack:
        engine = None if args.graph else stack.enter_context(_engine(args))
        with progress_bar('paper study') as progress:
            study = run_paper(
                base,
                seeds=seeds,
                orders=orders,
                engine=engine,
                graph=args.graph,
                curves=args.out is not None,
                progress=progress,
            )
        report = None
        if args.out:
            from hexa_eval.report import provenance

            with progress_bar('paper figures') as progress:
                report = write_paper_report(
                    study, Path(args.out), engine=engine, progress=progress, prov=provenance(), x_axis=args.x_axis
                )
    failures = [f'{r.case.label}: {e}' for r in study.results.values() for e in r.errors]
    if args.json:
        doc = study.to_dict()
        doc['report'] = None if report is None else str(report)
        _print_json(doc)
        return _report_failures('paper', failures)
    for spec in study.tables():
        print(study.table_text(spec))
    print(feasibility_text(study))
    n_runs = len(study.results) * len(seeds)
    print(
        f'{n_runs} runs ({", ".join(base.errors.enabled()) or "errors off"}; seeds {seeds[0]}..{seeds[-1]}) '
        f'in {study.wall_s:.1f} s on {study.engine}'
    )
    if report:
        print(f'report: {report}, {report.with_suffix(".html")}')
    return _report_failures('paper', failures)


# -- sweep ---------------------------------------------------------------------------------------
def cmd_sweep(args) -> int:
    from hexa_eval.studies.spec import load_spec
    from hexa_eval.studies.summary import summary_text
    from hexa_eval.studies.sweep import run_sweep

    spec = load_spec(args.spec)
    out = Path(args.out) if args.out else Path(f'sweep-{spec.name}')
    check_dir('--out', out)
    with _engine(args) as engine, progress_bar(f'sweep {spec.name}') as progress:
        outcome = run_sweep(
            spec, out, engine, progress=progress, max_runs=args.max_runs, retry_failed=args.retry_failed
        )
    doc = {
        'name': outcome.name,
        'folder': str(outcome.folder),
        'runs': outcome.n_runs,
        'skipped': outcome.n_skipped,
        'executed': outcome.n_executed,
        'failed': outcome.n_failed,
        'complete': outcome.complete,
        'table': str(outcome.table),
        'parquet': None if outcome.parquet is None else str(outcome.parquet),
        'summary': outcome.summary,
    }
    failures = [f'{f["runs"]} run(s): {f["error"]}' for f in outcome.summary['failures']]
    if args.json:
        _print_json(doc)
        return _report_failures('sweep', failures)
    print(summary_text(outcome.summary), end='')
    print(
        f'\n{outcome.n_executed} run(s) now ({outcome.n_failed} failed), {outcome.n_skipped} already in the table; '
        f'{"complete" if outcome.complete else "incomplete: run the same command again to resume"}.'
    )
    print(f'table: {outcome.table}' + (f', {outcome.parquet}' if outcome.parquet else ''))
    return _report_failures('sweep', failures)


# -- montecarlo ----------------------------------------------------------------------------------
def cmd_montecarlo(args) -> int:
    from hexa_eval.report import provenance
    from hexa_eval.studies.montecarlo import monte_carlo
    from hexa_eval.studies.paper_report import montecarlo_document, montecarlo_figure

    config = sim_config(args).replace(tolerance_um=args.tolerance)
    metric = _metric(args.metric)
    _seeds('--seed', args.seed, args.draws)
    _check_run(config)
    _out(args)
    with _engine(args) as engine, progress_bar('monte carlo') as progress:
        mc = monte_carlo(
            config, args.draws, engine=engine, first_seed=args.seed, metric=metric, folder=args.out, progress=progress
        )
    figure = None
    if args.out:
        with counted('monte carlo figure and report', 2) as step:
            figure = montecarlo_figure(mc, Path(args.out) / 'montecarlo.png')
            step()
            montecarlo_document(mc, figure.name, provenance()).write(args.out, 'montecarlo')
            step()
        (Path(args.out) / 'montecarlo.json').write_text(json.dumps(mc.to_dict(), indent=2) + '\n')
    if args.json:
        _print_json(mc.to_dict())
        return 0
    from hexa_eval.report import format_um, render_table

    st = mc.stats()
    rows = []
    for name in ('median', 'p95', 'max', 'mean', 'min', 'std'):
        settle = mc.settled_at(name) if name in ('median', 'p95', 'mean') else None
        rows.append([name, format_um(st[name]), '' if settle is None else str(settle)])
    print(
        render_table(
            ['statistic', f'{metric} (µm)', f'settles after (draws, ±{mc.settle_rel * 100:g} %)'],
            rows,
            title=f'monte carlo of {metric}: {mc.label}; {mc.n_ok} draws ok, {len(mc.failed)} failed '
            f'(seeds {mc.seeds[0]}..{mc.seeds[-1]})',
        ),
        end='',
    )
    print(f'within {config.tolerance_um:g} µm: {mc.share_within() * 100:.1f} % of the draws')
    for seed, err in mc.failed[:5]:
        print(f'failed: seed {seed}: {err}')
    if figure:
        print(f'report: {Path(args.out) / "montecarlo.md"}, {Path(args.out) / "montecarlo.html"}')
    return 0


#: Feed range over resolution at most this (2^40: 40 bisection steps per order and T_p).
MAX_BISECTION_STEPS_SPAN = 2.0**40


# -- feasibility ---------------------------------------------------------------------------------
def cmd_feasibility(args) -> int:
    from hexa_eval.inputs import SIM_LIMITS
    from hexa_eval.report import provenance
    from hexa_eval.studies.feasibility import feasibility_map
    from hexa_eval.studies.paper_report import feasibility_document, feasibility_figure

    tp_ms = SIM_LIMITS['T_p_s'].scaled(1e3, 'ms')
    for tp in args.tps:
        if tp_ms.problem(tp) is not None:
            raise UsageError(f'--tps {" ".join(f"{t:g}" for t in args.tps)}: {tp:g}: {tp_ms.problem(tp)}')
    if args.ts > min(args.tps):
        raise UsageError(f'--ts {args.ts} ms must not exceed the shortest --tps, {min(args.tps):g} ms')
    ns = argparse.Namespace(
        task=args.task,
        machine=args.machine,
        order=3,
        tp=min(args.tps),
        ts=args.ts,
        feed=None,
        errors=args.errors,
        seed=0,
        servo=args.servo,
        controller=args.controller,
        set=args.set,
    )
    base = sim_config(ns).replace(tolerance_um=args.tolerance)
    _check_run(base)
    lo, hi = args.feed_range
    feed = SIM_LIMITS['feed_m_min']
    if not (feed.problem(lo) is None and feed.problem(hi) is None and lo < hi):
        raise UsageError(f'--feed-range {lo:g} {hi:g}: need {feed.low:g} <= LO < HI <= {feed.high:g} m/min')
    if not (math.isfinite(args.resolution) and 0 < args.resolution <= hi - lo):
        raise UsageError(f'--resolution {args.resolution:g}: must be > 0 and at most HI - LO = {hi - lo:g} m/min')
    if (hi - lo) / args.resolution > MAX_BISECTION_STEPS_SPAN:
        raise UsageError(f'--resolution {args.resolution:g}: finer than (HI - LO) / {MAX_BISECTION_STEPS_SPAN:g}')
    seeds = _seeds('--first-seed', args.first_seed, args.seeds)
    _out(args)
    with _engine(args) as engine, progress_bar('feasibility') as progress:
        fmap = feasibility_map(
            base,
            tuple(dict.fromkeys(args.orders)),
            tuple(dict.fromkeys(args.tps)),
            engine=engine,
            feed_range=(lo, hi),
            resolution_m_min=args.resolution,
            metric=_metric(args.metric),
            seeds=seeds,
            progress=progress,
        )
    if args.out:
        out = Path(args.out)
        with counted('feasibility figure and report', 2) as step:
            fig = feasibility_figure(fmap, out / 'feasibility.png')
            step()
            feasibility_document(fmap, fig.name, provenance()).write(out, 'feasibility')
            step()
        (out / 'feasibility.json').write_text(json.dumps(fmap.to_dict(), indent=2) + '\n')
    if args.json:
        _print_json(fmap.to_dict())
        return 0
    print(fmap.table_text(), end='')
    print(f'{fmap.runs} runs')
    if args.out:
        print(f'report: {Path(args.out) / "feasibility.md"}, {Path(args.out) / "feasibility.html"}')
    return 0


# -- budget --------------------------------------------------------------------------------------
def cmd_budget(args) -> int:
    from hexa_eval.report import provenance
    from hexa_eval.studies.budget import error_budget
    from hexa_eval.studies.paper_report import budget_document, budget_figure

    config = sim_config(args)
    if not config.errors.enabled():
        raise UsageError('budget: --errors off leaves no error source to budget')
    _check_run(config)
    seeds = _seeds('--seed', args.seed, args.seeds)
    _out(args)
    with _engine(args) as engine, progress_bar('error budget') as progress:
        budget = error_budget(config, engine=engine, seeds=seeds, metric=_metric(args.metric), progress=progress)
    if args.out:
        out = Path(args.out)
        with counted('budget figure and report', 2) as step:
            fig = budget_figure(budget, out / 'budget.png')
            step()
            budget_document(budget, fig.name, provenance()).write(out, 'budget')
            step()
        (out / 'budget.json').write_text(json.dumps(budget.to_dict(), indent=2) + '\n')
    if args.json:
        _print_json(budget.to_dict())
        return 0
    print(budget.table_text(), end='')
    for n in budget.notes:
        print(n)
    if args.out:
        print(f'report: {Path(args.out) / "budget.md"}, {Path(args.out) / "budget.html"}')
    return 0


# -- registration --------------------------------------------------------------------------------
def _add_common_sim(p, *, errors_help=None):
    p.add_argument('--machine', default='paper', help='built-in machine (paper, compact) or a machine YAML')
    p.add_argument('--ts', type=float, default=1.0, metavar='MS', help='servo cycle T_s in ms (1)')
    p.add_argument(
        '--errors',
        choices=('on', 'off'),
        default='on',
        help=errors_help or 'every error source of paper §4.9 at its default magnitude, or none (on)',
    )
    p.add_argument('--servo', choices=('ideal', 'pid'), default='ideal', help='servo model (ideal)')
    add_controller_option(p)
    p.add_argument(
        '--set',
        action='append',
        metavar='KEY=VALUE',
        help='any SimConfig or error field, e.g. --set sensor_max_mm=0.002',
    )


def register(sub):
    # Constants only: every command line builds this parser, and hexa_eval.studies.paper / .feasibility
    # import the runner and the sweep engine (commands import them when they run).
    from hexa_cnc.interpolation import ORDERS
    from hexa_eval.studies.defaults import (
        ALL_ORDERS,
        CYCLES_MS,
        DEFAULT_FEED_RANGE_M_MIN,
        DEFAULT_RESOLUTION_M_MIN,
        PAPER_ORDERS,
    )

    p = sub.add_parser(
        'paper',
        help="every experiment of the paper's §6 (tables, figures, report)",
        description="The paper's study: line and arc; orders 1, 3, 5 (2 and 2+1 as extra rows); "
        'F_r 30, 45, 60 m/min at T_p 10 ms and T_p 5, 10, 20 ms at F_r 30 m/min. Prints the tables '
        "in the columns of the paper's Table 2 and the HSM/UHSM verdicts; --out also writes the "
        'figures and a Markdown report.',
    )
    _add_common_sim(p)
    p.add_argument(
        '--seeds',
        type=_positive_int,
        default=1,
        metavar='N',
        help='seeds per case; with N > 1 each cell is the median over the seeds [min, max]',
    )
    p.add_argument('--first-seed', type=int, default=0, metavar='S', help='seeds are S, S+1, ... (0)')
    p.add_argument(
        '--orders',
        type=int,
        nargs='+',
        choices=ORDERS,
        metavar='ORDER',
        help=f'orders to study (default {" ".join(map(str, ALL_ORDERS))})',
    )
    p.add_argument(
        '--tolerance', type=_non_negative_float, default=10.0, metavar='UM', help='surface-finish tolerance in µm (10)'
    )
    p.add_argument(
        '--graph',
        action='store_true',
        help='run every case through the ROS node graph in lock-step '
        '(composed, one case at a time; same numbers, much slower)',
    )
    p.add_argument('--out', metavar='DIR', help='write figures, study.json and report.md here')
    add_x_axis_option(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    _add_engine_options(p)
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser(
        'sweep',
        help='run a parameter sweep file (locally or on a Dask cluster), resumable',
        description='Every combination of a sweep file (docs/studies.md), one row per run in '
        'DIR/runs.csv (appended as runs finish; rerun the same command to resume), then '
        'runs.parquet and summary.md / summary.json.',
    )
    p.add_argument('spec', help='sweep YAML file')
    p.add_argument('--out', metavar='DIR', help='results folder (default sweep-<name>)')
    p.add_argument(
        '--max-runs',
        type=_positive_int,
        default=None,
        metavar='N',
        help='run at most N new runs this time, then stop (resume later)',
    )
    p.add_argument('--retry-failed', action='store_true', help='run failed runs again (the new row wins)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    _add_engine_options(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        'montecarlo',
        help='distribution of the surface finish over error draws',
        description='The run with seeds --seed, --seed + 1, ...: median, 95th percentile and max '
        'of the metric and the number of draws after which they settle.',
    )
    add_sim_options(p)
    p.add_argument('--draws', type=_positive_int, default=100, metavar='N', help='number of draws (100)')
    p.add_argument('--metric', default='finish_um', help='metric column (finish_um)')
    p.add_argument('--tolerance', type=_non_negative_float, default=10.0, metavar='UM', help='tolerance in µm (10)')
    p.add_argument('--out', metavar='DIR', help='runs.csv (resumable), montecarlo.md/.png/.json here')
    _add_engine_options(p)
    p.set_defaults(func=cmd_montecarlo)

    p = sub.add_parser(
        'feasibility',
        help='highest feedrate within tolerance per order and T_p (bisection)',
        description='For each order and T_p, the highest F_r at which the metric stays within '
        'the tolerance, by bisection over the feed range.',
    )
    p.add_argument('task', help='built-in task (paper-line, paper-arc, ...), a task YAML or a G-code file')
    _add_common_sim(p)
    p.add_argument(
        '--orders',
        type=int,
        nargs='+',
        choices=ORDERS,
        default=list(PAPER_ORDERS),
        metavar='ORDER',
        help='orders (1 3 5)',
    )
    p.add_argument(
        '--tps', type=float, nargs='+', default=list(CYCLES_MS), metavar='MS', help='T_p values in ms (5 10 20)'
    )
    p.add_argument(
        '--feed-range',
        type=float,
        nargs=2,
        default=list(DEFAULT_FEED_RANGE_M_MIN),
        metavar=('LO', 'HI'),
        help='feedrates searched, m/min (%(default)s)',
    )
    p.add_argument(
        '--resolution',
        type=float,
        default=DEFAULT_RESOLUTION_M_MIN,
        metavar='M_PER_MIN',
        help='bisection step, m/min (%(default)s)',
    )
    p.add_argument('--tolerance', type=_non_negative_float, default=10.0, metavar='UM', help='tolerance in µm (10)')
    p.add_argument('--metric', default='finish_um', help='metric column (finish_um)')
    p.add_argument('--seeds', type=_positive_int, default=1, metavar='N', help='seeds; the worst decides (1)')
    p.add_argument('--first-seed', type=int, default=0, metavar='S')
    p.add_argument('--out', metavar='DIR', help='feasibility.md/.png/.json here')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    _add_engine_options(p)
    p.set_defaults(func=cmd_feasibility)

    p = sub.add_parser(
        'budget',
        help='share of the surface finish due to each error source (§4.9)',
        description='The run with every error source off, each alone at its magnitude (--set '
        'changes magnitudes) and all together.',
    )
    add_sim_options(p)
    p.add_argument('--seeds', type=_positive_int, default=1, metavar='N', help='seeds from --seed; medians (1)')
    p.add_argument('--metric', default='finish_um', help='metric column (finish_um)')
    p.add_argument('--out', metavar='DIR', help='budget.md/.png/.json here')
    _add_engine_options(p)
    p.set_defaults(func=cmd_budget)
