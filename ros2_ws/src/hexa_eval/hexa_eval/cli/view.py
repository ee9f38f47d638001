"""`hexa view BAG [--tick K | --t S] --out FILE.png`: the machine at one tick, from a run's bag.

The figure is drawn from the visualizer's markers in the bag (hexa_eval.machine_view), the frame
nearest the tick asked for (markers are kept at the visualizer's rate, 25 per second of sim time by
default); the title says which tick it shows. Bad input is one line and exit 2: an option out of
the run's range, an output that is not a writable .png path, a directory that is no bag, a bag
without markers (a run with --no-viz).
"""

from __future__ import annotations

import math
from pathlib import Path

from hexa_eval.cli.options import check_dir
from hexa_eval.exceptions import UsageError


def check_out(path: str) -> Path:
    """--out: a .png file in a writable directory (checked before the bag is read)."""
    out = Path(path)
    if out.suffix.lower() != '.png':
        raise UsageError(f'--out {path}: expected a .png file name')
    if out.is_dir():
        raise UsageError(f'--out {path}: is a directory (a PNG file is written)')
    check_dir('--out', out.absolute().parent)
    return out


def cmd_view(args) -> int:
    out = check_out(args.out)
    if args.t is not None and not (math.isfinite(args.t) and args.t >= 0.0):
        raise UsageError(f'--t {args.t}: must be a finite time from 0 s')
    if args.tick is not None and args.tick < 0:
        raise UsageError(f'--tick {args.tick}: must be a tick from 0')
    from hexa_eval.machine_view import read_frames, save, view_figure

    frames = read_frames(args.bag)
    last = frames.n_ticks - 1
    if args.tick is not None:
        tick = args.tick
        if tick > last:
            raise UsageError(f'--tick {tick}: the run has ticks 0..{last}')
    elif args.t is not None:
        T_s = frames.T_s_ns / 1e9
        if args.t > last * T_s + T_s / 2:
            raise UsageError(f'--t {args.t:g}: the run lasts {last * T_s:.6g} s (ticks 0..{last})')
        tick = min(last, int(round(args.t / T_s)))
    else:
        tick = last // 2
    fig, frame = view_figure(frames, tick)
    save(fig, out)
    print(f'{out}: tick {frames.tick_of(frame.stamp_ns)} ({frames.time_of(frame.stamp_ns):.3f} s) of {args.bag}')
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        'view',
        help="the machine at one tick, drawn from a run's bag (PNG)",
        description='Draw the hexapod at one tick of a `hexa run --bag` run, from the markers the '
        'visualizer recorded (legs, plates, tool), with the nominal path: a 3-D figure in mm.',
    )
    p.add_argument('bag', help='bag directory written by hexa run --bag')
    when = p.add_mutually_exclusive_group()
    when.add_argument('--tick', type=int, metavar='K', help='the tick to show (default: the middle of the run)')
    when.add_argument('--t', type=float, metavar='S', help='the time to show, in s from tick 0')
    p.add_argument('--out', required=True, metavar='FILE.png', help='the PNG to write')
    p.set_defaults(func=cmd_view)
