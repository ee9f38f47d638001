"""`hexa calibrate`: measure the true machine, identify its geometry, compensate, show the gain.

hexa_eval.cli.main.build_parser calls register(subparsers). Bad input is one line and exit code 2
(UsageError, or a SourceError subclass such as CampaignError, printed by hexa_eval.cli.main);
a campaign that cannot see every parameter exits 1 and says which combinations it misses.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

from hexa_eval.exceptions import UsageError

#: Largest seed and count an option takes (numpy seeds are unsigned 64-bit; a count bounds work).
MAX_SEED = 2**63 - 1
MAX_DRAWS = 100_000
EXIT_UNOBSERVABLE = 1


def _int(name: str, text, low: int, high: int):
    """A whole-number option, checked here so that a mistake is one line (argparse's are two)."""
    if text is None:
        return None
    try:
        v = int(str(text).strip())
    except ValueError:
        raise UsageError(f'{name} {text}: expected a whole number') from None
    if not low <= v <= high:
        raise UsageError(f'{name} {text}: expected a whole number in [{low}, {high}]')
    return v


def _float(name: str, text, low: float, high: float):
    if text is None:
        return None
    try:
        v = float(str(text).strip())
    except ValueError:
        raise UsageError(f'{name} {text}: expected a number') from None
    if not (math.isfinite(v) and low <= v <= high):
        raise UsageError(f'{name} {text}: expected a finite number in [{low:g}, {high:g}]')
    return v


def register(sub):
    p = sub.add_parser(
        'calibrate',
        help='measure the true machine, identify its geometry, compensate',
        description='Simulate a calibration campaign (tracker poses, ISO 9283 style; ball-bar '
        'circles, ISO 230-4 style) on the true machine of --true-seed (what `hexa sim --seed` '
        'builds), identify the 36 joint coordinates and 6 leg offsets by least squares, report '
        'identifiability and the errors against the truth, write the identified machine. '
        'Method: docs/calibration.md.',
    )
    p.add_argument(
        'campaign', help='built-in campaign (paper, paper-ballbar, compact, compact-ballbar) or a campaign YAML'
    )
    p.add_argument('--machine', default=None, help="nominal machine, built-in or YAML (default: the campaign's)")
    p.add_argument(
        '--true-seed',
        default=None,
        metavar='S',
        help="seed of the configuration errors of the true machine (the plant's --seed) (0)",
    )
    p.add_argument(
        '--noise-seed', default=None, metavar='S', help="seed of the instruments' noise (default: the campaign's)"
    )
    p.add_argument(
        '--prior-mm',
        default=None,
        metavar='MM',
        help="builder's tolerance as a prior on every correction, 1 sigma (default: the campaign's; 0 = none)",
    )
    p.add_argument(
        '--select',
        default=None,
        metavar='N',
        help="measure only N of the campaign's poses/circles, chosen to maximise the observability "
        'index O1 (Borm & Menq)',
    )
    p.add_argument(
        '--evaluate',
        default=None,
        metavar='TASK',
        help='run TASK with the CNC believing in the nominal, identified and true machine',
    )
    p.add_argument(
        '--monte-carlo',
        default=None,
        metavar='N',
        help='N calibrations over true seeds S, S+1, ... and noise seeds; distributions (and the gain '
        'on --evaluate TASK)',
    )
    p.add_argument(
        '--out',
        default=None,
        metavar='DIR',
        help='write identified.yaml, true.yaml, calibration.json, report.md and figures',
    )
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_calibrate)

    def one_line_error(message):  # argparse prints usage and the message: two lines
        print(f'hexa calibrate: {message}', file=sys.stderr)
        raise SystemExit(2)

    p.error = one_line_error


def _check_task(task: str, machine: str) -> None:
    """Fail on a bad task before identifying anything."""
    from hexa_cam.setpoints import check_task
    from hexa_cam.task import load_task
    from hexa_plant.config import load_machine

    check_task(load_task(task), load_machine(machine))


def cmd_calibrate(args) -> int:
    from hexa_eval.calibration.campaign import load_campaign
    from hexa_eval.calibration.run import calibrate, evaluate_task, monte_carlo, write_outputs
    from hexa_eval.cli.progress import counted, progress_bar
    from hexa_plant.config import load_machine

    true_seed = _int('--true-seed', args.true_seed, 0, MAX_SEED) or 0
    noise_seed = _int('--noise-seed', args.noise_seed, 0, MAX_SEED)
    prior_mm = _float('--prior-mm', args.prior_mm, 0.0, 10.0)
    select = _int('--select', args.select, 1, MAX_DRAWS)
    draws = _int('--monte-carlo', args.monte_carlo, 1, MAX_DRAWS)
    campaign = load_campaign(args.campaign)
    machine_ref = args.machine or campaign.machine
    nominal = load_machine(machine_ref)
    if select is not None and select > campaign.n_units:
        raise UsageError(f'--select {select}: the campaign has {campaign.n_units} poses and circles')
    if args.evaluate:
        _check_task(args.evaluate, machine_ref)
    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not out.is_dir():
        raise UsageError(f'--out {args.out}: exists and is not a folder')

    if draws:
        if select is not None:
            raise UsageError('--monte-carlo and --select exclude each other (select once, then run the campaign)')
        with progress_bar('calibrations', total=draws) as progress:
            mc = monte_carlo(
                campaign,
                nominal,
                machine_ref,
                draws,
                true_seed,
                task=args.evaluate,
                progress=progress,
                prior_mm=prior_mm,
            )
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            (out / 'montecarlo.json').write_text(json.dumps(mc, indent=1), encoding='utf-8')
        if args.json:
            print(json.dumps(mc))
        else:
            print(
                f'{mc["draws"]} calibrations of campaign {mc["campaign"]} on {mc["machine"]} '
                f'(true seeds {true_seed}..{true_seed + mc["draws"] - 1}): {mc["observable"]} observable, '
                f'{mc["wall_s"]:.1f} s'
            )
            from hexa_eval.report import format_number, render_table

            rows = [
                [key, *(format_number(st[q], decimals=4) for q in ('median', 'p05', 'p95'))]
                for key, st in mc['stats'].items()
                if st
            ]
            print(render_table(['quantity', 'median', '5 %', '95 %'], rows), end='')
        return 0

    # the steps: identify; cut the task with each machine model (--evaluate); write the outputs (--out)
    with counted('calibrate', 1 + bool(args.evaluate) + (out is not None)) as step:
        cal = calibrate(campaign, nominal, true_seed, select=select, noise_seed=noise_seed, prior_mm=prior_mm)
        step()
        if cal.observable and args.evaluate:
            if out is not None:
                evaluate_task(cal, args.evaluate, out, machine_ref)
            else:
                with tempfile.TemporaryDirectory(prefix='hexa-calib-') as tmp:
                    evaluate_task(cal, args.evaluate, Path(tmp), machine_ref)
            step()
        if out is not None:
            write_outputs(cal, out)
            step()
    s = cal.summary()
    if args.json:
        print(json.dumps(s))
    else:
        _print_summary(s)
    if not cal.observable:
        print(
            f'{campaign.name}: not observable: rank {s["rank"]} of {s["unknowns"]} unknowns; no machine identified '
            f'({len(s["blind_combinations"])} blind combinations, e.g. '
            + ', '.join(f'{c:+.2f} {n}' for n, c in s['blind_combinations'][0][:4])
            + ')',
            file=sys.stderr,
        )
        return EXIT_UNOBSERVABLE
    return 0


def _print_summary(s: dict) -> None:
    print(
        f'campaign {s["campaign"]} on {s["machine"]}, true seed {s["true_seed"]}: {s["poses"]} poses, '
        f'{s["circles"]} circles, {s["residuals"]} readings, {s["unknowns"]} unknowns '
        f'({s["frame_freedoms"]} frame freedoms removed)'
    )
    print(
        f'  identifiability: rank {s["rank"]}/{s["unknowns"]}, condition number {s["condition_number"]:.4g}, '
        f'O1 {s["observability_o1"]:.4g}'
    )
    if s.get('selected') is not None:
        print(f'  selected units {s["selected"]}')
    if not s['observable']:
        return
    print(
        f'  joint coordinates vs truth: nominal RMS {s["joint_error_before_rms_um"]:.3f} um '
        f'(max {s["joint_error_before_max_um"]:.3f}), identified RMS {s["joint_error_rms_um"]:.3f} um '
        f'(max {s["joint_error_max_um"]:.3f})'
    )
    print(
        f'  residual RMS {s["residual_rms_whitened"]:.4f} x noise, {s["iterations"]} evaluations, '
        f'{s["identify_s"]:.2f} s'
    )
    evaluation = s.get('evaluation') or {}
    if evaluation:
        from hexa_eval.report import format_um, render_table

        rows = [
            [f'{name} machine', format_um(v['finish_um']), format_um(v['dev_max_um'])] for name, v in evaluation.items()
        ]
        print(
            render_table(
                ['the CNC computes with the', 'surface finish (µm)', '‖δ‖ max (µm)'],
                rows,
                title='the task cut by the true machine',
            ),
            end='',
        )
    for name, path in (s.get('files') or {}).items():
        print(f'  {name}: {path}')
