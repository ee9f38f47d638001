"""`hexa compare TASK --controllers paper,linuxcnc,jtc`: one task under several CNCs.

Every controller runs in process (``hexa sim``) or, with ``--graph``, through the node graph
(``hexa run``, the same bits); one table (finish, deviation, following error, cycle time,
aborts), ``--json`` for scripts, and ``--plot DIR`` for the deviation of each against time.
Exit 1 when a controller aborted its run (the table says why), 2 for bad input.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from hexa_eval.cli.options import add_sim_options, add_x_axis_option, check_dir, sim_config
from hexa_eval.cli.progress import progress_bar
from hexa_eval.cli.simulate import EXIT_ABORTED
from hexa_eval.exceptions import UsageError

#: At most this many controllers in one comparison (each is a whole run).
MAX_CONTROLLERS = 16


def _controllers(text: str) -> list[str]:
    names = [n.strip() for n in text.split(',')]
    if not text.strip() or any(not n for n in names):
        raise UsageError(f'--controllers {text}: expected comma-separated profiles, e.g. paper,linuxcnc,jtc')
    if len(names) > MAX_CONTROLLERS:
        raise UsageError(f'--controllers {text}: at most {MAX_CONTROLLERS} controllers')
    return list(dict.fromkeys(names))


def cmd_compare(args) -> int:
    from hexa_cnc.controller import load_profile
    from hexa_eval.comparison import ComparisonRow, comparison_table

    base = sim_config(args)
    names = _controllers(args.controllers)
    for name in names:
        load_profile(name)  # every profile before the first run
    if args.plot:
        check_dir('--plot', args.plot)
    results = {}
    for name in names:
        config = dataclasses.replace(base, controller=name)
        with progress_bar(f'{config.task}, controller {name}') as progress:
            results[name] = _run(config, args, progress)
    labels = [r.controller['name'] for r in results.values()]
    if len(set(labels)) < len(labels):  # two files with one name: tell them by their paths
        labels = list(results)
    rows = [ComparisonRow.of(label, r) for label, r in zip(labels, results.values())]
    aborted = any(r.abort is not None for r in rows)
    plots = _plots(dict(zip(labels, results.values())), base, Path(args.plot), args.x_axis) if args.plot else []
    if args.json:
        doc = {
            'task': base.task,
            'machine': base.machine,
            'graph': bool(args.graph),
            'runs': [r.to_dict() for r in rows],
        }
        doc['plots'] = [str(p) for p in plots]
        print(json.dumps(doc, allow_nan=False))
        return EXIT_ABORTED if aborted else 0
    where = 'node graph' if args.graph else 'in process'
    print(comparison_table(rows, title=f'{base.task} on {base.machine}, {where}'), end='')
    for p in plots:
        print(f'plot: {p}')
    return EXIT_ABORTED if aborted else 0


def _run(config, args, progress):
    if args.graph:
        from hexa_eval.graph.launcher import run_graph

        return run_graph(config, mode='lockstep', progress=progress)
    from hexa_eval.runner import simulate

    return simulate(config, progress=progress, keep_ticks=bool(args.plot))


def _plots(results: dict, base, folder: Path, x_axis: str = 'time') -> list[Path]:
    """Deviation ‖δ‖ and the ε_z profile against time or path position on the cutting ticks
    (where the table's finish is taken), one curve per controller (each on its own ticks: an
    aborted run's curve stops at the abort), both tolerances drawn."""
    from hexa_eval.figures import Curve, arc_length_mm, plot_errors_vs_time
    from hexa_eval.studies.engine import cut_mask

    series = {}
    for name, r in results.items():
        e = r.errors
        if e is None or not len(e.t_s):
            continue
        cut = cut_mask(r.config, e.t_s)
        if not cut.any():
            continue
        s_mm = None if r.ticks is None else arc_length_mm(r.ticks.position_mm[cut] - e.eps_vec_um[cut] / 1000.0)
        key = ('controller', r.controller['name'] if r.controller else 'paper')
        series[name] = Curve(e.t_s[cut], e.dev_um[cut], e.ez_um[cut], s_mm, r.config.T_p_s, key)
    if not series:
        return []
    path = folder / f'{Path(base.task).stem}-controllers.png'
    title = f'{base.task} on {base.machine}: deviation and surface profile by controller'
    return [
        plot_errors_vs_time(
            None, series, path, title=title, tolerance_um=base.tolerance_um, tube_um=base.tolerance_um, x_axis=x_axis
        )
    ]


def register(sub) -> None:
    p = sub.add_parser(
        'compare',
        help='one task under several controller profiles: finish, deviation, following error, cycle time, aborts',
    )
    add_sim_options(p, controller=False)
    p.add_argument(
        '--controllers',
        default='paper,linuxcnc,jtc',
        metavar='P1,P2,...',
        help='controller profiles, built-in or YAML files, comma-separated (paper,linuxcnc,jtc)',
    )
    p.add_argument('--graph', action='store_true', help='run each through the node graph (lock-step), not in process')
    p.add_argument('--plot', metavar='DIR', help='write the deviation of every controller against time')
    add_x_axis_option(p)
    p.set_defaults(func=cmd_compare)
