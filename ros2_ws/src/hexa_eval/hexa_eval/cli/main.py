"""The ``hexa`` command's parser and the one place that turns an error into its exit code.

Every group of subcommands registers itself (kinematics, simulate, demo, graph, studies, ...):
the list below is explicit, so a module that fails to import fails the command, it does not
silently remove its subcommands. Bad input (a HexaError: a machine or task file, a G-code
program, an option) prints one line, ``file:line:col: what and why`` where there is a file,
and exits with code 2; anything else is a bug: one line, exit 1, the traceback on request.
"""

from __future__ import annotations

import argparse
import os
import sys

from hexa_common.exceptions import EXIT_USAGE, HexaError
from hexa_eval.cli import calibration, check, compare, demo, graph, kinematics, simulate, studies, view
from hexa_eval.cli.options import option_labels


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (``hexa sim: error: ...``) and exit 2, not the usage."""

    def error(self, message):
        print(
            f'{self.prog}: {message.splitlines()[0] if message else "bad arguments"} (see {self.prog} --help)',
            file=sys.stderr,
        )
        raise SystemExit(EXIT_USAGE)


#: Every group of subcommands, in the order `hexa --help` lists them.
COMMAND_GROUPS = (kinematics, simulate, compare, demo, graph, view, studies, calibration, check)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog='hexa',
        description='Can this task be milled on this hexapod, with this CNC, at this feedrate, within this tolerance?',
    )
    sub = parser.add_subparsers(dest='command', required=True)
    for group in COMMAND_GROUPS:
        group.register(sub)
    return parser


def main(argv=None) -> int:
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except HexaError as exc:
        name = getattr(exc, 'name', None)
        sources = getattr(args, 'sources', {})
        if hasattr(exc, 'why') and name in sources:
            text = f'{option_labels(exc, sources)}: {exc.why}'  # e.g. the allocation guard on --ts
        else:
            text = exc.one_line()
        print(text, file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('hexa: interrupted', file=sys.stderr)
        return 130
    except MemoryError:
        print(f'hexa {args.command}: out of memory (a smaller run: longer cycles, a shorter task)', file=sys.stderr)
        return 1
    except Exception as exc:
        # Every bad input has its own one-line message above; anything else is a bug: one line,
        # and the traceback on request.
        if os.environ.get('HEXA_TRACEBACK'):
            raise
        text = str(exc).splitlines()[0] if str(exc) else ''
        print(
            f'hexa {args.command}: internal error: {type(exc).__name__}: {text} (HEXA_TRACEBACK=1 shows the traceback)',
            file=sys.stderr,
        )
        return 1
