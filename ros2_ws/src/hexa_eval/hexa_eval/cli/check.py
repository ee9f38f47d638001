"""`hexa check TASK --machine M [--feed F | --feed auto] [--controller P] [--json] [--plot DIR]`: can
this machine physically do this task, and at what feed? (hexa_cam.check, hexa_cam.feed_plan, docs/check.md)

Exit 0 feasible, 1 infeasible (the report says why), 2 bad input (one line). Options are read as
text and validated here, so that a bad value is one line like every other input error.
With a controller profile whose set-points are not the CAM's table interpolated as the paper does
(linuxcnc: its own planner), the legs follow that controller's joint set-points: they are checked
too, at the servo ticks (hexa_cam.check.check_ticks), and the verdict on the leg dynamics is theirs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from hexa_eval.cli.options import add_interpreter_options, check_dir, interpreter_settings
from hexa_eval.exceptions import UsageError

EXIT_FEASIBLE, EXIT_INFEASIBLE = 0, 1
DT_MS_RANGE = (1e-3, 100.0)
TP_MS_RANGE = (0.1, 1000.0)


def _number(option: str, text, lo: float, hi: float) -> float:
    """A finite number in [lo, hi] from the command line, or UsageError naming the option."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise UsageError(f'{option} {text}: expected a number') from None
    if not (math.isfinite(value) and lo <= value <= hi):
        raise UsageError(f'{option} {text}: expected a number in [{lo:g}, {hi:g}]')
    return value


def parse_feed(text):
    """(auto, F): F None (the task's) or a feedrate in m/min within the task format's range; auto for
    'auto' (plan under the task's F) and 'auto:F' (plan under F)."""
    from hexa_cam.document import MAX_FEED_M_MIN, MIN_FEED_M_MIN

    if text is None:
        return False, None
    t = str(text).strip()
    if t.lower() == 'auto':
        return True, None
    if t.lower().startswith('auto:'):
        return True, _number('--feed auto:', t[5:], MIN_FEED_M_MIN, MAX_FEED_M_MIN)
    return False, _number('--feed', text, MIN_FEED_M_MIN, MAX_FEED_M_MIN)


def register(sub):
    p = sub.add_parser(
        'check',
        help='can this machine do this task, and at what feed? (limits, auto feed)',
        description='Check a task or G-code program against every limit of the machine (leg '
        'stroke, speed, acceleration, jerk, joint cones, strut interference, clearance, '
        'conditioning); every violation with its segment or G-code line, time span and margin. '
        'Exit 0 feasible, 1 infeasible, 2 bad input. docs/check.md.',
    )
    p.add_argument('task', help='built-in task, a task YAML or a G-code file')
    add_interpreter_options(p)
    p.add_argument('--machine', default='paper', help='built-in machine (paper, compact) or a machine YAML')
    p.add_argument(
        '--feed',
        default=None,
        metavar='M_PER_MIN|auto|auto:F',
        help="feedrate F in m/min (default: the task's), or auto: the highest feed the legs can hold "
        "along the path, never above the task's F (auto:F: never above F)",
    )
    p.add_argument(
        '--dt', default='1', metavar='MS', help='sampling step of the check in ms (1; jerk is measured over +-dt)'
    )
    p.add_argument(
        '--table',
        metavar='FILE',
        help='write the set-point table of the checked timing (CSV: t_s, L1..L6 mm, dL1..dL6 mm/s, ddL1..ddL6 mm/s^2)',
    )
    p.add_argument('--tp', default='10', metavar='MS', help='set-point period of --table in ms (10)')
    p.add_argument(
        '--controller',
        default='paper',
        metavar='PROFILE',
        help='controller profile (paper, linuxcnc, jtc or a profile YAML): one that makes its own set-points '
        "(linuxcnc) has them checked at the servo ticks too (paper: the CAM's timing only)",
    )
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument(
        '--plot',
        metavar='DIR',
        help='leg speed/acceleration/jerk, conditioning and clearances along the task, and a workspace slice',
    )
    p.set_defaults(func=cmd_check)


def cmd_check(args) -> int:
    from hexa_cam.check import check
    from hexa_cam.task import load_task
    from hexa_plant.config import load_machine

    front_end = interpreter_settings(args)
    auto, feed = parse_feed(args.feed)
    dt_s = _number('--dt', args.dt, *DT_MS_RANGE) / 1e3
    tp_s = _number('--tp', args.tp, *TP_MS_RANGE) / 1e3
    if args.plot:
        check_dir('--plot', args.plot)  # output paths before any work (one line, exit 2)
    if args.table:
        if Path(args.table).is_dir():
            raise UsageError(f'--table {args.table}: is a directory (a CSV file is written)')
        check_dir('--table', Path(args.table).absolute().parent)
    from hexa_cnc.controller import load_profile

    profile = load_profile(args.controller)  # a bad profile: one line, before any work
    if profile.setpoints == 'external':
        raise UsageError(f'--controller {args.controller}: its set-points come from outside hexa: nothing to check')
    machine = load_machine(args.machine)
    task = load_task(args.task, feed_m_min=feed, **front_end)
    plan = programmed = None
    from hexa_cam.feed_plan import wants_plan

    if wants_plan(task, auto):  # --feed auto, or the task's own `feed: auto`
        import sys

        from hexa_cam.exceptions import FeedPlanError
        from hexa_cam.feed_plan import plan_feed

        programmed = check(task, machine, dt_s)
        try:
            plan = plan_feed(task, machine, dt_s=dt_s)
        except FeedPlanError as exc:  # no timing at all holds the legs: infeasible, not bad input
            print(f'INFEASIBLE: {exc}', file=sys.stderr)
            return EXIT_INFEASIBLE
        task = plan.task
    report = check(task, machine, dt_s, keep_series=bool(args.plot))
    code = EXIT_FEASIBLE if report.feasible else EXIT_INFEASIBLE
    ticks = None
    if not profile.uses_run_order:  # the legs follow the controller's set-points, not the CAM's timing
        ticks = controller_check(task, machine, profile, args.controller, dt_s, tp_s)
        code = EXIT_FEASIBLE if controlled_feasible(report, ticks) else EXIT_INFEASIBLE
    written = []
    if args.table:
        written.append(_write_table(task, machine, tp_s, Path(args.table)))
    if args.plot:
        written += write_check_plots(report, task, machine, Path(args.plot), plan)
    if args.json:
        doc = report.to_dict()
        doc['feed'] = 'auto' if plan else task.feed_mm_s * 0.06
        doc['programmed_feed_m_min'] = task.feed_mm_s * 0.06
        if plan:
            doc['feed_plan'] = plan.summary()
            doc['programmed'] = {
                'feasible': programmed.feasible,
                'n_violations': len(programmed.violations),
                'violations': [v.to_dict() for v in programmed.violations],
            }
        if ticks is not None:
            doc['task_timing_feasible'] = report.feasible
            doc['feasible'] = code == EXIT_FEASIBLE
            doc['controller'] = {
                'name': profile.name,
                **profile.summary(),
                'checked_at': 'servo ticks',
                'T_s_s': dt_s,
                'T_p_s': tp_s,
                **{k: v for k, v in ticks.to_dict().items() if k not in ('task', 'machine', 'dt_s')},
            }
        doc['files'] = [str(w) for w in written]
        doc['exit'] = code
        print(json.dumps(doc, default=float))
    else:
        print(text_report(report, task, machine, plan, programmed))
        if ticks is not None:
            print(controller_text(ticks, report, profile, dt_s, tp_s))
        if written:
            print('wrote: ' + ', '.join(str(w) for w in written))
    return code


# ============================================================================ a controller's set-points

#: The measures a controller's set-points decide (its timing replaces the CAM's); the rest are the path's.
LEG_DYNAMICS = ('leg_speed', 'leg_accel', 'leg_jerk')


def controller_check(task, machine, profile, option: str, T_s_s: float, T_p_s: float):
    """The controller's joint set-points at the servo ticks (its set-point source's trajectory(),
    built as hexa_eval.runner.prepare builds it, on the nominal machine and without error sources),
    checked against the stroke and leg speed/acceleration/jerk limits (hexa_cam.check.check_ticks)."""
    from hexa_cam.check import check_ticks, segment_label
    from hexa_cam.setpoints import setpoint_table
    from hexa_cnc.controller import setpoint_source
    from hexa_common.exceptions import HexaError

    try:
        table = setpoint_table(task, machine, T_p_s)
        source = setpoint_source(profile, table=table, task=task, machine=machine, T_p_s=T_p_s, T_s_s=T_s_s)
    except HexaError as exc:
        raise UsageError(f'--controller {option}: {" ".join(str(exc).split())}') from None
    t, q, _ = source.trajectory()
    seg = tick_segments(source, task, t)
    n = len(task.segments)

    def label(k: int) -> str:
        return f'{profile.name}: ' + (segment_label(task, k) if 0 <= k < n else 'after the path (end point held)')

    return check_ticks(
        t, q, machine, T_s_s, seg, label, name=f'{task.name} ({profile.name})', length_path_mm=task.length_mm
    )


def tick_segments(source, task, t):
    """The task segment each servo tick belongs to: a Cartesian planner's segment in its trajectory
    period (a blend arc: the segment it leaves), else the task's own at the tick's time."""
    import numpy as np

    planner, path = getattr(source, 'planner', None), getattr(source, 'path', None)
    if planner is not None and path is not None:
        k = np.clip(np.floor(t / path.period_s + 1e-9).astype(int), 0, path.segment.shape[0] - 1)
        origin = np.array([tc.source for tc in planner.tcs] + [-1], dtype=int)
        idx = np.asarray(path.segment, dtype=int)[k]
        return origin[np.where((idx >= 0) & (idx < len(planner.tcs)), idx, -1)]
    return task.locate(np.minimum(t, task.duration_s))[0]


def controlled_feasible(report, ticks) -> bool:
    """Under a controller that makes its own set-points: the path's limits (stroke, joint cones,
    interference, clearance, conditioning) on the task, the legs' dynamics and stroke on its set-points."""
    path_ok = not [v for v in report.violations if v.measure not in LEG_DYNAMICS]
    return path_ok and ticks.feasible


def controller_text(ticks, report, profile, T_s_s: float, T_p_s: float) -> str:
    from hexa_cam.check import MEASURES

    lines = [
        f'controller {profile.name} (set-points: {profile.setpoints}, {profile.interpolator}): the legs follow its '
        f'joint set-points, checked at the {T_s_s * 1e3:g} ms servo ticks (finite differences; T_p '
        f'{T_p_s * 1e3:g} ms): {ticks.duration_s:.3f} s'
    ]
    if ticks.feasible:
        lines.append('  FEASIBLE: its set-points keep every leg within its stroke, speed, acceleration and jerk')
    else:
        lines.append(f'  INFEASIBLE: {len(ticks.violations)} violation(s)')
        lines += ['    ' + v.describe() for v in ticks.violations]
    peaks = []
    for name in ('leg_length_max', 'leg_length_min', 'leg_speed', 'leg_accel', 'leg_jerk'):
        m = MEASURES[name]
        mine = [p for p in ticks.peaks if p.measure == name]
        peaks.append((m, max(mine, key=lambda p: p.value if m.upper else -p.value).to_dict(), ''))
    lines.append(_peak_table(peaks, indent='  ').rstrip('\n'))
    path_bad = [v for v in report.violations if v.measure not in LEG_DYNAMICS]
    verdict = 'FEASIBLE' if controlled_feasible(report, ticks) else 'INFEASIBLE'
    lines.append(
        f'verdict under {profile.name}: {verdict} (leg dynamics from its set-points: '
        f"{len(ticks.violations)} violation(s); the path's other limits on the task: {len(path_bad)}; the "
        "CAM timing's leg dynamics above are not what the legs follow)"
    )
    return '\n'.join(lines)


# ============================================================================ text


def text_report(report, task, machine, plan=None, programmed=None) -> str:
    from hexa_cam.check import MEASURES

    lines = []
    feed = f'F {task.feed_mm_s * 0.06:g} m/min' + (' planned (feed auto)' if plan else '')
    lines.append(
        f'hexa check: {task.name} on {machine.name}, {feed}: {report.duration_s:.3f} s, '
        f'{report.length_mm:.1f} mm, sampled every {report.dt_s * 1e3:g} ms'
    )
    if plan:
        s = plan.summary()
        lines.append(
            f'feed plan: programmed F {s["programmed_feed_m_min"]:g} m/min -> mean cutting feed '
            f'{s["achieved_mean_feed_m_min"]:.2f} m/min '
            f'(least cruise {s["achieved_min_cruise_feed_m_min"]:.2f}); '
            f'cycle {s["programmed_cycle_s"]:.3f} s -> {s["cycle_s"]:.3f} s; {s["plan_rounds"]} round(s), '
            f'{s["plan_s"]:.2f} s'
        )
        lines.append(
            f'  at the programmed feed: {"feasible" if programmed.feasible else "INFEASIBLE"}, '
            f'{len(programmed.violations)} violation(s)'
        )
    unchecked = [m.what for name, m in MEASURES.items() if name not in report.limits]
    if report.feasible:
        lines.append('FEASIBLE: every limit of the machine holds along the whole task')
    else:
        lines.append(f'INFEASIBLE: {len(report.violations)} violation(s)')
        lines += ['  ' + v.describe() for v in report.violations]
    if unchecked:
        lines.append('not checked (no limit in the machine file): ' + ', '.join(sorted(set(unchecked))))
    by_measure = {}
    for p in report.peaks:
        by_measure.setdefault(p.measure, []).append(p)
    rows = []
    for name, peaks in by_measure.items():
        m = MEASURES[name]
        worst = max(peaks, key=lambda p: p.value if m.upper else -p.value)
        per_leg = ''
        if name in ('leg_speed', 'leg_accel', 'leg_jerk') and len(peaks) == 6:
            per_leg = ' '.join(f'{p.to_dict()["value"]:.4g}' for p in peaks)
        rows.append((m, worst.to_dict(), per_leg))
    lines.append(_peak_table(rows, title='peaks along the task:').rstrip('\n'))
    return '\n'.join(lines)


def _peak_table(peaks, *, title: str | None = None, indent: str = '') -> str:
    """The peaks (MEASURES entry, Peak.to_dict(), per-leg values or '') as one table."""
    from hexa_eval.report import render_table

    rows = []
    for m, d, per_leg in peaks:
        rows.append(
            [
                f'{"max" if m.upper else "min"} {m.what}',
                f'{d["value"]:.6g}',
                m.unit or '',
                '' if d['limit'] is None else f'{d["limit"]:.6g}',
                '' if d['limit'] is None else f'{d["use_pct"]:.1f} %',
                d['channel'],
                f'{d["t_s"]:.4f}',
                d['where'],
                per_leg,
            ]
        )
    headers = ['peak', 'value', 'unit', 'limit', 'use', 'where', 't (s)', 'segment', 'per leg']
    if not any(r[-1] for r in rows):
        headers, rows = headers[:-1], [r[:-1] for r in rows]
    text = render_table(headers, rows, title=title)
    return ''.join(indent + line + '\n' for line in text.splitlines())


# ============================================================================ files


def _write_table(task, machine, tp_s, path: Path) -> Path:
    import numpy as np

    from hexa_cam.setpoints import setpoint_table

    table = setpoint_table(task, machine, tp_s)
    path.parent.mkdir(parents=True, exist_ok=True)
    head = (
        ['t_s']
        + [f'L{i}_mm' for i in range(1, 7)]
        + [f'dL{i}_mm_s' for i in range(1, 7)]
        + [f'ddL{i}_mm_s2' for i in range(1, 7)]
    )
    data = np.column_stack([table.t_s, table.length_mm, table.velocity_mm_s, table.accel_mm_s2])
    np.savetxt(path, data, delimiter=',', header=','.join(head), comments='', fmt='%.10g')
    return path


def workspace_slice(machine, z_mm: float, R, center_xy, half_mm: float, n: int = 121):
    """Reachable region of the plane z = z_mm at orientation R (every geometric limit the machine has:
    stroke, joint cones, strut interference, clearance, conditioning margin), coloured by the inverse
    condition number: (xs, ys, cond with NaN where unreachable)."""
    import numpy as np

    from hexa_plant import jacobian, kinematics

    xs = np.linspace(center_xy[0] - half_mm, center_xy[0] + half_mm, n)
    ys = np.linspace(center_xy[1] - half_mm, center_xy[1] + half_mm, n)
    X, Y = np.meshgrid(xs, ys)
    P = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z_mm)])
    Rs = np.broadcast_to(R, (P.shape[0], 3, 3))
    ok = np.ones(P.shape[0], bool)
    L = kinematics.ikp(machine, P, Rs)
    if machine.leg_min_mm is not None:
        ok &= (L >= machine.leg_min_mm).all(axis=1) & (L <= machine.leg_max_mm).all(axis=1)
    base, plat = kinematics.joint_angles(machine, P, Rs)
    if machine.base_joint_max_rad is not None:
        ok &= (base <= machine.base_joint_max_rad).all(axis=1)
    if machine.platform_joint_max_rad is not None:
        ok &= (plat <= machine.platform_joint_max_rad).all(axis=1)
    if machine.strut_diameter_mm is not None:
        ok &= jacobian.leg_distances(machine, P, Rs).min(axis=1) >= machine.strut_diameter_mm
    if machine.clearance_min_mm is not None:
        ok &= jacobian.platform_clearance(machine, P, Rs) >= machine.clearance_min_mm
    cond = jacobian.inverse_condition(machine, P, Rs)
    if machine.conditioning_min is not None:
        ok &= cond >= machine.conditioning_min
    return xs, ys, np.where(ok, cond, np.nan).reshape(X.shape)


def write_check_plots(report, task, machine, folder: Path, plan=None) -> list:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    from hexa_plant.jacobian import LEG_PAIRS

    folder.mkdir(parents=True, exist_ok=True)
    stem = Path(str(task.name)).stem
    s = report.series
    t = s['t_s']
    lim = report.limits
    out = []

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, name, label in zip(
        axes,
        ('leg_speed', 'leg_accel', 'leg_jerk'),
        ('|leg speed| (mm/s)', '|leg acceleration| (mm/s²)', '|leg jerk| (mm/s³)'),
    ):
        for i in range(6):
            ax.plot(t, s[name][:, i], lw=0.8, label=f'leg {i + 1}')
        if name in lim:
            ax.axhline(lim[name], color='r', ls='--', lw=1.2, label='limit')
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=7, fontsize=7, loc='upper right')
    axes[-1].set_xlabel('t (s)')
    title = f'{task.name} on {machine.name}' + (' (feed auto)' if plan else f', F {task.feed_mm_s * 0.06:g} m/min')
    axes[0].set_title(title)
    fig.tight_layout()
    out.append(folder / f'{stem}-legs.png')
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(3 if plan else 2, 1, figsize=(9, 8 if plan else 6), sharex=not plan)
    axes[0].plot(t, s['conditioning'][:, 0], lw=1)
    if 'conditioning' in lim:
        axes[0].axhline(lim['conditioning'], color='r', ls='--', label='margin')
        axes[0].legend(fontsize=8)
    axes[0].set_ylabel('1 / cond(J_h)')
    axes[0].set_title(f'{title}: singularity measure and clearances')
    dist = s['leg_distance']
    worst = int(np.argmin(dist.min(axis=0)))
    axes[1].plot(t, dist.min(axis=1), lw=1, label='closest leg pair')
    axes[1].plot(t, s['clearance'][:, 0], lw=1, label='platform/base clearance')
    if 'leg_distance' in lim:
        axes[1].axhline(lim['leg_distance'], color='r', ls='--', label='strut diameter')
    if 'clearance' in lim:
        axes[1].axhline(lim['clearance'], color='m', ls=':', label='clearance limit')
    axes[1].set_ylabel('mm')
    axes[1].set_yscale('log')
    axes[1].set_xlabel('t (s)')
    axes[1].legend(fontsize=8, title=f'worst pair: legs {LEG_PAIRS[worst][0] + 1}-{LEG_PAIRS[worst][1] + 1}')
    for ax in axes[:2]:
        ax.grid(alpha=0.3)
    if plan:
        axes[2].plot(plan.position_mm, plan.feed_mm_s * 0.06, lw=1, label='planned tool speed')
        axes[2].axhline(plan.programmed_feed_mm_s * 0.06, color='k', ls='--', lw=1, label='programmed F')
        axes[2].set_xlabel('path position (mm)')
        axes[2].set_ylabel('m/min')
        axes[2].legend(fontsize=8)
        axes[2].grid(alpha=0.3)
    fig.tight_layout()
    out.append(folder / f'{stem}-margins.png')
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)

    smp = task.evaluate(np.linspace(0.0, task.duration_s, 2000))
    P = smp.position_mm
    mid = P.shape[0] // 2
    z = float(np.median(P[:, 2]))
    center = (P[:, 0].min() + P[:, 0].max()) / 2.0, (P[:, 1].min() + P[:, 1].max()) / 2.0
    half = max(float(np.ptp(P[:, 0])), float(np.ptp(P[:, 1])), 200.0) * 0.5 + 300.0
    xs, ys, cond = workspace_slice(machine, z, smp.R[mid], center, half)
    fig, ax = plt.subplots(figsize=(7, 6))
    mesh = ax.pcolormesh(xs, ys, cond, shading='auto', cmap='viridis')
    fig.colorbar(mesh, ax=ax, label='1 / cond(J_h) (blank: outside a limit)')
    ax.plot(P[:, 0], P[:, 1], 'r-', lw=1.5, label='task path')
    ax.set_aspect('equal')
    ax.set_xlabel('x (mm)')
    ax.set_ylabel('y (mm)')
    ax.set_title(f"{machine.name}: reachable slice at z = {z:.0f} mm, the task's mid orientation")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.append(folder / f'{stem}-workspace.png')
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    return out
