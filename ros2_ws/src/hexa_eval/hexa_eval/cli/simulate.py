"""`hexa sim`: a task in process (offline mode), its table or JSON, and its figures."""

from __future__ import annotations

import json
from pathlib import Path

from hexa_eval.cli.options import add_sim_options, add_x_axis_option, check_dir, sim_config
from hexa_eval.cli.progress import counted, progress_bar

#: Exit code of a run the controller aborted (a following error, a tolerance): a result, reported.
EXIT_ABORTED = 1


def abort_line(abort: dict) -> str:
    """One line for a controller's abort: what the CNC said, and when."""
    where = f' at t = {abort["t_s"]:.4f} s (tick {abort["tick"]})' if abort.get('t_s') is not None else ''
    value = ''
    if abort.get('value_mm') is not None and abort.get('limit_mm') is not None:
        value = f': {abort["value_mm"] * 1e3:.1f} µm against the {abort["limit_mm"] * 1e3:.1f} µm limit'
    return f'ABORTED by the controller ({abort["code"]}): {abort["message"]}{where}{value}'


def print_result(result, args, title=None):
    params = {'order': result.config.order, 'T_p_s': result.config.T_p_s, 'feed_m_min': result.feed_m_min}
    if args.json:
        print(json.dumps(result.to_dict()))
        return
    from hexa_eval.report import format_um, table_rows

    if result.abort is not None:
        print(abort_line(result.abort))
    if result.summary is None:
        print('no cutting tick ran before the abort: no surface to evaluate')
        return
    if result.controller and result.controller['name'] != 'paper':
        title = title or f'{result.config.task} on {result.config.machine}, controller {result.controller["name"]}'
    print(table_rows([(params, result.summary)], title=title or f'{result.config.task} on {result.config.machine}'))
    s = result.summary
    verdict = 'within' if s.within_tolerance else 'OUTSIDE'
    print(
        f'surface finish (max - min of ε_z): {format_um(s.finish_um)} µm; deviation {verdict} the '
        f'{s.tolerance_um:g} µm tolerance tube; errors: {", ".join(result.config.errors.enabled()) or "off"}; '
        f'{result.simulated_s:.3f} s simulated in {result.wall_s:.2f} s'
    )
    if result.feed_plan:
        f = result.feed_plan
        print(
            f'feed auto: programmed F {f["programmed_feed_m_min"]:g} m/min, mean cutting feed planned '
            f'{f["achieved_mean_feed_m_min"]:.2f}, simulated {f["simulated_mean_cutting_feed_m_min"]:.2f} m/min; '
            f'cycle {f["programmed_cycle_s"]:.3f} s at F -> {f["cycle_s"]:.3f} s'
        )
    if result.config.servo == 'pid' or (result.controller and result.controller['servo'] != 'paper'):
        print('servo following error max per axis (µm): ' + ' '.join(map(format_um, result.following_error_max_um)))


def cmd_sim(args) -> int:
    from hexa_eval.runner import simulate

    config = sim_config(args)
    if args.plot:
        check_dir('--plot', args.plot)
    with progress_bar('simulating') as progress:
        result = simulate(config, progress=progress, keep_ticks=bool(args.plot))  # the plots need the ticks
    print_result(result, args)
    if args.plot and result.errors is not None:
        with counted('plots', 2) as step:
            written = write_plots(result, Path(args.plot), step, x_axis=args.x_axis)
        if not args.json:
            print('plots: ' + ', '.join(str(p) for p in written))
    return EXIT_ABORTED if result.aborted else 0


def write_plots(result, folder: Path, step=lambda: None, x_axis: str = 'time') -> list:
    """‖δ‖ and the ε_z profile with both tolerances (the surface finish's, the deviation tube's),
    and the exaggerated path: on the cutting ticks, where the summary is taken. step() per figure."""
    from hexa_eval.figures import Curve, arc_length_mm, plot_errors_vs_time, plot_path_exaggerated
    from hexa_eval.studies.engine import cut_mask

    folder.mkdir(parents=True, exist_ok=True)
    c = result.config
    stem = f'{Path(c.task).stem}-o{c.order}-tp{c.T_p_s * 1e3:g}-f{result.feed_m_min:g}'
    e = result.errors
    cut = cut_mask(c, e.t_s)
    position = result.ticks.position_mm[cut]
    eps = e.eps_vec_um[cut]
    p_th = position - eps / 1000.0
    label = f'order {c.order}, T_p {c.T_p_s * 1e3:g} ms, F_r {result.feed_m_min:g} m/min'
    curve = Curve(e.t_s[cut], e.dev_um[cut], e.ez_um[cut], arc_length_mm(p_th), c.T_p_s, ('feed', result.feed_m_min))
    first = plot_errors_vs_time(
        None,
        {label: curve},
        folder / f'{stem}-errors.png',
        tolerance_um=c.tolerance_um,
        tube_um=c.tolerance_um,
        x_axis=x_axis,
    )
    step()
    second = plot_path_exaggerated(
        p_th, position, eps, folder / f'{stem}-path.png', title=label, colour=('feed', result.feed_m_min)
    )
    step()
    return [first, second]


def register(sub) -> None:
    p = sub.add_parser('sim', help='simulate a task in process (offline mode)')
    add_sim_options(p)
    p.add_argument('--plot', metavar='DIR', help='write deviation / vertical error plots and the exaggerated path')
    add_x_axis_option(p)
    p.set_defaults(func=cmd_sim)
