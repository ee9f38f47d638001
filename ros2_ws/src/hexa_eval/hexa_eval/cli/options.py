"""Options shared by the commands that run a task: the simulation options, ``--set``, output paths.

Each value is checked against its declared limit (hexa_eval.inputs) before any work, and a
refusal names the option as typed: ``--tp inf: must be a finite number from 0.01 to 1000 ms``.
"""

from __future__ import annotations

import argparse
import json

from hexa_eval.exceptions import UsageError


# -- simulations -----------------------------------------------------------------------------
def _parse_set(items) -> dict:
    out = {}
    for item in items or ():
        key, sep, value = item.partition('=')
        if not sep or not key:
            raise UsageError(f'--set {item}: expected key=value')
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


#: The CLI options that set a SimConfig field: option -> (field, factor from the option's unit).
SIM_OPTIONS = {
    'tp': ('--tp', 'T_p_s', 1e-3, 'ms'),
    'ts': ('--ts', 'T_s_s', 1e-3, 'ms'),
    'feed': ('--feed', 'feed_m_min', 1.0, 'm/min'),
    'seed': ('--seed', 'seed', 1, ''),
    'order': ('--order', 'order', 1, ''),
}


def sim_config(args):
    """The SimConfig of sim-like options and --set items, each checked against its declared limit
    (hexa_eval.inputs) and named in the message: ``--tp inf: must be a finite number ...``."""
    from hexa_eval.inputs import SIM_LIMITS, InputError, check_setting, cross_check

    sources, values = {}, {}
    for attr, (option, field_name, factor, unit) in SIM_OPTIONS.items():
        raw = getattr(args, attr, None)
        if raw is None:
            continue
        limit = SIM_LIMITS[field_name]
        shown = limit.scaled(1 / factor, unit) if factor != 1 else limit
        why = _auto_feed_problem(raw) if field_name == 'feed_m_min' and isinstance(raw, str) else shown.problem(raw)
        if why is not None:
            raise UsageError(f'{option} {raw}: {why}')
        values[field_name] = raw * factor if factor != 1 else raw
        sources[field_name] = f'{option} {raw}'
    settings = _parse_set(args.set)
    typed = {item.partition('=')[0]: item for item in args.set or ()}  # the last --set of a key wins
    for key, value in settings.items():
        sources[key] = f'--set {typed[key]}'
        try:
            if key == 'feed_m_min' and isinstance(value, str) and _auto_feed_problem(value) is None:
                continue  # feed auto: checked by the runner (hexa_cam.feed_plan)
            check_setting(key, value)
        except InputError as exc:
            raise UsageError(f'{sources[key]}: {exc.why}') from None
    args.sources = sources  # main() names the option when a later check refuses a field
    from hexa_eval.runner import SimConfig
    from hexa_plant.errors import ErrorModel

    errors = ErrorModel.off() if args.errors == 'off' else ErrorModel()
    try:
        config = SimConfig(
            task=args.task,
            machine=args.machine,
            errors=errors,
            servo=args.servo,
            controller_machine=getattr(args, 'controller_machine', None),
            controller=getattr(args, 'controller', None) or 'paper',
            **interpreter_settings(args),
            **values,
        ).replace(**settings)
        cross_check(config)
    except InputError as exc:
        raise UsageError(f'{option_labels(exc, sources)}: {exc.why}') from None
    except (ValueError, TypeError) as exc:
        raise UsageError(f'--set: {exc}') from None
    return config


def _auto_feed_problem(raw: str):
    """Why an 'auto' / 'auto:F' feed is refused (F within the feed limit), or None."""
    from hexa_cam.feed_plan import auto_feed
    from hexa_cam.task import TaskError
    from hexa_eval.inputs import SIM_LIMITS

    try:
        auto, programmed = auto_feed(raw)
    except TaskError:
        return 'expected a feedrate in m/min, auto or auto:F'
    if not auto:
        return SIM_LIMITS['feed_m_min'].problem(raw)
    return None if programmed is None else SIM_LIMITS['feed_m_min'].problem(programmed)


def _feed_option(text: str):
    """A feedrate in m/min, or auto / auto:F (hexa_cam.feed_plan.auto_feed)."""
    return text.strip() if text.strip().lower().startswith('auto') else float(text)


def option_labels(exc, sources: dict) -> str:
    """The options that gave the refused field and the others of its relation (--ts 2, --tp 1)."""
    names = [exc.name, *getattr(exc, 'related', ())]
    return ', '.join(sources[n] for n in names if n in sources) or exc.name


def add_interpreter_options(p: argparse.ArgumentParser):
    """--interpreter and --ini: which G-code front end reads a program (hexa_cam.task.load_task)."""
    p.add_argument(
        '--interpreter',
        choices=('hexa', 'linuxcnc'),
        default='hexa',
        help="G-code front end: hexa's own (hexa_cam.gcode, default) or LinuxCNC's interpreter",
    )
    p.add_argument('--ini', metavar='FILE', default=None, help='LinuxCNC INI for --interpreter linuxcnc')


def interpreter_settings(args) -> dict:
    """{'interpreter', 'ini'} of --interpreter / --ini, checked before any work (one line, exit 2)."""
    from pathlib import Path

    interpreter = getattr(args, 'interpreter', 'hexa') or 'hexa'
    ini = getattr(args, 'ini', None)
    if ini is not None and interpreter != 'linuxcnc':
        raise UsageError(f"--ini {ini}: an INI is read by LinuxCNC's interpreter only (add --interpreter linuxcnc)")
    if ini is not None and not Path(ini).is_file():
        raise UsageError(f'--ini {ini}: no such INI file')
    if interpreter == 'linuxcnc':
        from hexa_cam.linuxcnc_interpreter import unavailable_reason

        why = unavailable_reason()
        if why is not None:
            raise UsageError(f'--interpreter linuxcnc: {why}')
    return {'interpreter': interpreter, 'ini': ini}


def add_sim_options(p: argparse.ArgumentParser, *, controller: bool = True):
    p.add_argument('task', help='built-in task (paper-line, paper-arc, ...), a task YAML or a G-code file')
    add_interpreter_options(p)
    p.add_argument('--machine', default='paper', help='built-in machine (paper, compact) or a machine YAML')
    p.add_argument(
        '--controller-machine',
        default=None,
        metavar='M',
        help='the machine the CNC computes its '
        'set-points with (an identified machine YAML from hexa calibrate; default: --machine)',
    )
    p.add_argument(
        '--order',
        type=int,
        default=3,
        choices=(1, 2, 21, 3, 5),
        help='set-point interpolation order (21 = second-and-first order); default 3',
    )
    p.add_argument('--tp', type=float, default=10.0, metavar='MS', help='path-following cycle T_p in ms (10)')
    p.add_argument('--ts', type=float, default=1.0, metavar='MS', help='servo cycle T_s in ms (1)')
    p.add_argument(
        '--feed',
        type=_feed_option,
        default=None,
        metavar='M_PER_MIN',
        help='feedrate F_r in m/min '
        "(default: the task's), or auto (auto:F): the highest the legs hold, never above the task's F "
        '(or F)',
    )
    p.add_argument(
        '--errors',
        choices=('on', 'off'),
        default='on',
        help='every error source of paper §4.9 at its default magnitude, or none (on)',
    )
    p.add_argument('--seed', type=int, default=0, help='seed of every random error draw (0)')
    p.add_argument('--servo', choices=('ideal', 'pid'), default='ideal', help='servo model (ideal)')
    if controller:
        add_controller_option(p)
    p.add_argument(
        '--set',
        action='append',
        metavar='KEY=VALUE',
        help='any SimConfig or error field, e.g. --set sensor_max_mm=0.002 --set chord_mm=0.001',
    )
    p.add_argument('--json', action='store_true', help='print one JSON object instead of the table')


def add_controller_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        '--controller',
        default='paper',
        metavar='PROFILE',
        help='controller profile: built-in (paper, linuxcnc, jtc; docs/controllers.md) or a profile YAML '
        "(paper: the run's --order and --servo)",
    )


def add_x_axis_option(p: argparse.ArgumentParser) -> None:
    """--x-axis time|arc for the commands that draw errors along a run (hexa_eval.figures.X_AXES)."""
    p.add_argument(
        '--x-axis',
        choices=('time', 'arc'),
        default='time',
        help='plot the errors against time, or against the path position s (mm: feedrates line up); time',
    )


def check_dir(option: str, path) -> None:
    """An output directory that can be written, checked before any work (one line, exit 2)."""
    from hexa_eval.inputs import InputError, check_output_dir

    try:
        check_output_dir(option, path)
    except InputError as exc:
        raise UsageError(f'{option} {path}: {exc.why}') from None
