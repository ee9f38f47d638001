"""Loading a task: a built-in task by name, YAML text or file, or a G-code program (docs/task-format.md).

The dispatch over the front ends, above them both: YAML goes through the document layer
(hexa_cam.document: validation and normal form) into hexa_cam.motion, which builds the Task;
G-code goes through hexa_cam.gcode, which translates the program into the same document.
This module also names the public task API, so callers need one import.
"""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

from hexa_cam.document import Reader, apply_feed
from hexa_cam.exceptions import TaskError
from hexa_cam.gcode import load_gcode
from hexa_cam.motion import Task, TaskSample, build, from_source, task_from_document
from hexa_common.yaml_source import YamlSource, name_problem, parse_yaml, read_yaml, short_repr

__all__ = [
    'Task',
    'TaskError',
    'TaskSample',
    'builtin_task_text',
    'builtin_tasks',
    'load_task',
    'task_from_document',
    'task_from_yaml',
]

_GCODE_SUFFIXES = ('.nc', '.ngc', '.gcode', '.tap')
_YAML_SUFFIXES = ('.yaml', '.yml')


def task_from_yaml(text: str, source: str = '<string>', *, feed_m_min=None) -> Task:
    """A task from YAML text; errors carry ``source:line:col``."""
    if not isinstance(text, str):
        raise TaskError(f'{source}: expected YAML text, got {type(text).__name__}')
    return from_source(_parsed(lambda: parse_yaml(text, source, TaskError), source), source, feed_m_min)


def _parsed(parse, source: str) -> YamlSource:
    try:
        return parse()
    except TaskError as exc:
        # some PyYAML errors (reader errors: bad characters) span lines: keep the one-line rule
        raise TaskError(' '.join(str(exc).split())) from None
    except RecursionError:
        raise TaskError(f'{source}: invalid YAML: nested too deeply (or a recursive alias)') from None


def builtin_tasks() -> list[str]:
    """Names of the built-in tasks (hexa_cam/tasks/*.yaml)."""
    folder = resources.files('hexa_cam') / 'tasks'
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith('.yaml'))


def builtin_task_text(name: str) -> str:
    """The YAML text of a built-in task."""
    if name not in builtin_tasks():
        raise TaskError(f'{name}: no such built-in task (built-in tasks: {", ".join(builtin_tasks())})')
    return (resources.files('hexa_cam') / 'tasks' / f'{name}.yaml').read_text(encoding='utf-8')


@functools.lru_cache(maxsize=64)
def _builtin_task(name: str, feed_m_min) -> Task:
    # Studies load the same built-in task hundreds of times; a Task is never modified after it
    # is built, so one per (name, feed) and process serves them all.
    return task_from_yaml(builtin_task_text(name), f'{name}.yaml', feed_m_min=feed_m_min)


INTERPRETERS = ('hexa', 'linuxcnc')


def load_task(name_or_path, *, feed_m_min=None, interpreter: str = 'hexa', ini=None) -> Task:
    """A built-in task by name, a YAML task file, or a G-code file (.nc .ngc .gcode .tap).

    ``feed_m_min`` replaces the feedrate of every cutting (non-rapid) segment. ``interpreter``
    chooses the G-code front end: 'hexa' (hexa_cam.gcode) or 'linuxcnc' (LinuxCNC's own
    interpreter, hexa_cam.linuxcnc_interpreter, with the [RS274NGC] settings of ``ini``).
    """
    if interpreter not in INTERPRETERS:
        raise TaskError(f'interpreter {interpreter!r}: expected one of {", ".join(INTERPRETERS)}')
    text = str(name_or_path)
    if not isinstance(name_or_path, Path) and text in builtin_tasks():
        return _builtin_task(text, feed_m_min)
    problem = name_problem(text)
    if problem:
        raise TaskError(f'{short_repr(text, 60)}: not a task file name: {problem}')
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix in _GCODE_SUFFIXES:
        if interpreter == 'linuxcnc':
            from hexa_cam.linuxcnc_interpreter import load_linuxcnc

            task = load_linuxcnc(path, ini=ini)
        else:
            task = load_gcode(path)
        if feed_m_min is None:
            return task
        return build(Reader(YamlSource(None, str(path), {})), apply_feed(task.to_document(), feed_m_min), str(path))
    if suffix not in _YAML_SUFFIXES:
        if not path.exists():
            raise TaskError(
                f'{text}: no such task (built-in tasks: {", ".join(builtin_tasks())}; '
                f'or a {"/".join(_YAML_SUFFIXES + _GCODE_SUFFIXES)} file)'
            )
        raise TaskError(
            f'{text}: unknown task file type {suffix or "(none)"!r} '
            f'(expected {", ".join(_YAML_SUFFIXES + _GCODE_SUFFIXES)})'
        )
    if not path.exists():
        raise TaskError(f'{text}: no such task file')
    src = _parsed(lambda: read_yaml(path, TaskError), text)
    if isinstance(src.value, dict) and 'program' in src.value:
        return _program_task(src, path, feed_m_min, interpreter, ini)
    return from_source(src, str(path), feed_m_min)


_PROGRAM_KEYS = ('program', 'interpreter', 'ini')


def _program_task(src: YamlSource, path: Path, feed_m_min, interpreter, ini) -> Task:
    """A YAML task that names a G-code program: ``program: part.ngc``, with ``interpreter: linuxcnc``
    and ``ini: machine.ini`` if wanted (paths relative to the YAML file; its keys win over the caller's)."""
    doc = src.value
    for key in doc:
        if key not in _PROGRAM_KEYS:
            raise src.unknown_key((), key, _PROGRAM_KEYS, TaskError)
    for key in _PROGRAM_KEYS:
        if key in doc and not (isinstance(doc[key], str) and doc[key].strip()):
            raise src.error((key,), f'expected a file name, got {short_repr(doc[key])}', TaskError)
    program = path.parent / doc['program']
    if program.suffix.lower() not in _GCODE_SUFFIXES:
        raise src.error(('program',), f'expected a G-code file ({", ".join(_GCODE_SUFFIXES)})', TaskError)
    interpreter = doc.get('interpreter', interpreter)
    if interpreter not in INTERPRETERS:
        raise src.error(('interpreter',), f'expected one of {", ".join(INTERPRETERS)}', TaskError)
    if 'ini' in doc:
        ini = str(path.parent / doc['ini'])
    if ini is not None and interpreter != 'linuxcnc':
        raise src.error(('ini',), "an INI is read by LinuxCNC's interpreter only (interpreter: linuxcnc)", TaskError)
    return load_task(program, feed_m_min=feed_m_min, interpreter=interpreter, ini=ini)
