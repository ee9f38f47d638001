"""Sweep specs: the YAML format, the parameters a sweep may vary, and the runs a spec expands to.

Spec (docs/studies.md has the full format)::

    name: arc-orders           # optional; names the output folder
    task: paper-arc            # a built-in, a task YAML or G-code file, or a list of them
    machine: paper             # likewise (default paper)
    errors: on                 # starting error model: on (paper §4.9 defaults) or off
    parameters:                # each a value, a list or a range; the runs are every combination
      order: [1, 3, 5]
      T_p_ms: {from: 5, to: 20, step: 5}
      feed_m_min: {from: 30, to: 60, num: 4}
      sensor_max_mm: [0.0005, 0.001]
    seeds: 3                   # 3 = seeds 0, 1, 2; or a list, or {from: 0, to: 9}

Every mistake is one line ``file:line:col: field: what and why``. The parameters and their
ranges are the declared input limits (hexa_eval.inputs), so a sweep field and ``--set`` accept
the same values.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from hexa_common.yaml_source import KEY, NAME_MAX_BYTES, YamlSource, name_problem, parse_yaml, read_yaml, short_repr
from hexa_eval.exceptions import SweepError
from hexa_eval.inputs import setting_limit
from hexa_eval.runner import PidGains, SimConfig
from hexa_eval.studies.keys import run_key
from hexa_plant.actuator import AxisLimits
from hexa_plant.errors import ErrorModel

#: Significant digits kept for range values and unit conversions (10 / 1e3 * 1e3 prints as 10).
SIGNIFICANT_DIGITS = 12
#: At most this many runs in one sweep (the expansion is held in memory).
MAX_RUNS = 1_000_000
ERROR_MODES = ('on', 'off')


# -- parameters ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Param:
    """A sweepable parameter: its type, its allowed values and how it sets a SimConfig."""

    name: str
    kind: type  # int, float or str
    check: Callable[[Any], bool]
    rule: str  # what check accepts, for the error message
    nullable: bool = False  # null means 'the task's own value'


def _param(name: str, field_name: str | None = None, factor: float = 1.0, unit: str = '') -> Param:
    """A sweep parameter checked against its field's declared limit (hexa_eval.inputs), in the
    spec's unit (times in ms)."""
    limit = setting_limit(field_name or name)
    if factor != 1.0:
        limit = limit.scaled(factor, unit)
    kind = limit.kind if limit.choices is None or limit.kind is str else int
    return Param(name, kind, lambda v, lim=limit: lim.problem(v) is None, limit.rule(), limit.nullable)


def _params() -> dict[str, Param]:
    p = [
        _param('order'),
        _param('T_p_ms', 'T_p_s', 1e3, 'ms'),
        _param('T_s_ms', 'T_s_s', 1e3, 'ms'),
        _param('T_c_ms', 'T_c_s', 1e3, 'ms'),
    ]
    names = ('feed_m_min', 'chord_mm', 'accel_max_mm_s2', 'tolerance_um', 'servo', 'controller', 'fkp', 'derivatives')
    p += [_param(n) for n in names]
    for cls in (ErrorModel, PidGains, AxisLimits):
        p += [_param(f.name) for f in dataclasses.fields(cls)]
    return {q.name: q for q in p}


PARAMS = _params()
#: Parameters converted from the spec's milliseconds to SimConfig's seconds.
_MS_FIELDS = {'T_p_ms': 'T_p_s', 'T_s_ms': 'T_s_s', 'T_c_ms': 'T_c_s'}


def _round(x: float) -> float:
    return float(f'{x:.{SIGNIFICANT_DIGITS}g}')


def case_label(c: SimConfig, feed_used_m_min: float | None = None) -> str:
    """The run a study repeats, in words: task, order, T_p and F_r; when the config leaves the
    feedrate to the task, the feed its runs used (their records' feed_used_m_min)."""
    if isinstance(c.feed_m_min, str):  # 'auto', 'auto:F'
        feed = f'F_r {c.feed_m_min}'
    elif c.feed_m_min is not None:
        feed = f'F_r {c.feed_m_min:g} m/min'
    elif feed_used_m_min is not None:
        feed = f"F_r {feed_used_m_min:g} m/min (the task's)"
    else:
        feed = "the task's F_r"
    order = '2+1' if c.order == 21 else str(c.order)
    return f'{Path(c.task).stem}, order {order}, T_p {c.T_p_s * 1e3:g} ms, {feed}'


def configure(base: SimConfig, **params) -> SimConfig:
    """``base`` with spec parameters (names of PARAMS, times in ms) applied."""
    changes = {}
    for name, value in params.items():
        if name in _MS_FIELDS:
            changes[_MS_FIELDS[name]] = None if value is None else value / 1e3
        else:
            changes[name] = value
    return base.replace(**changes)


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else _round(seconds * 1e3)


def config_params(c: SimConfig) -> dict[str, Any]:
    """Every parameter of a run, by its column name (times in ms)."""
    out = {
        'task': c.task,
        'machine': c.machine,
        'order': c.order,
        'T_p_ms': _ms(c.T_p_s),
        'T_s_ms': _ms(c.T_s_s),
        'feed_m_min': c.feed_m_min,
        'seed': c.seed,
        'servo': c.servo,
        'controller': c.controller,
        'fkp': c.fkp,
        'derivatives': c.derivatives,
        'T_c_ms': _ms(c.T_c_s),
        'chord_mm': c.chord_mm,
        'accel_max_mm_s2': c.accel_max_mm_s2,
        'tolerance_um': c.tolerance_um,
    }
    out.update(c.errors.to_dict())
    out.update(dataclasses.asdict(c.gains))
    out.update(dataclasses.asdict(c.axis))
    return out


# -- spec -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Run:
    index: int  # position in the spec's expansion
    key: str
    config: SimConfig


@dataclass(frozen=True)
class SweepSpec:
    name: str
    source: str  # spec file name
    tasks: tuple[str, ...]
    machines: tuple[str, ...]
    errors: str  # 'on' | 'off'
    axes: tuple[tuple[str, tuple[Any, ...]], ...]  # (parameter, values) in spec order
    seeds: tuple[int, ...]

    @property
    def n_combinations(self) -> int:
        return len(self.tasks) * len(self.machines) * math.prod(len(v) for _, v in self.axes) * len(self.seeds)

    @property
    def varied(self) -> list[str]:
        """Columns that take more than one value in this sweep."""
        out = ['task'] if len(self.tasks) > 1 else []
        out += ['machine'] if len(self.machines) > 1 else []
        out += [name for name, values in self.axes if len(values) > 1]
        return out + (['seed'] if len(self.seeds) > 1 else [])

    def base(self) -> SimConfig:
        return SimConfig(errors=ErrorModel() if self.errors == 'on' else ErrorModel.off())

    def runs(self) -> list[Run]:
        """Every combination, task outermost, seeds innermost, parameters in spec order;
        combinations with equal keys (a value listed twice) once."""
        base = self.base()
        names = [n for n, _ in self.axes]
        out, seen = [], set()
        for task, machine, *values, seed in itertools.product(
            self.tasks, self.machines, *(v for _, v in self.axes), self.seeds
        ):
            config = configure(
                dataclasses.replace(base, task=task, machine=machine, seed=seed), **dict(zip(names, values))
            )
            key = run_key(config)
            if key not in seen:
                seen.add(key)
                out.append(Run(len(out), key, config))
        return out


class _SpecReader:
    def __init__(self, src: YamlSource):
        self.src = src

    def fail(self, path, message) -> SweepError:
        return self.src.error(tuple(path), message, SweepError)

    def number(self, value, path, kind: type):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f'expected a number, got {value!r}')
        if kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise self.fail(path, f'expected an integer, got {value!r}')
            return int(value)
        if not math.isfinite(value):
            raise self.fail(path, f'expected a finite number, got {value!r}')
        return _round(float(value))

    def value(self, param: Param, value, path):
        if value is None:
            if param.nullable:
                return None
            raise self.fail(path, f'expected {param.rule}, got null')
        if param.kind is str:
            if not isinstance(value, str):
                raise self.fail(path, f'expected {param.rule}, got {value!r}')
            v = value
        else:
            v = self.number(value, path, param.kind)
        if not param.check(v):
            raise self.fail(path, f'{value!r} is not {param.rule}')
        return v

    def range_values(self, spec: dict, path, kind: type) -> list:
        keys = set(spec)
        allowed = {'from', 'to', 'step', 'num'}
        for k in spec:
            if k not in allowed:
                raise self.src.unknown_key(path, k, allowed, SweepError)
        for k in ('from', 'to'):
            if k not in spec:
                raise self.fail(path, f'a range needs from, to and one of step or num (missing {k})')
        if ('step' in keys) == ('num' in keys):
            raise self.fail(path, 'a range needs exactly one of step or num')
        lo = self.number(spec['from'], tuple(path) + ('from',), kind)
        hi = self.number(spec['to'], tuple(path) + ('to',), kind)
        if hi < lo:
            raise self.fail(tuple(path) + ('to',), f'{hi!r} is below from ({lo!r})')
        if 'num' in spec:
            num = self.number(spec['num'], tuple(path) + ('num',), int)
            if num < 1 or (num == 1 and hi != lo):
                raise self.fail(tuple(path) + ('num',), 'must be >= 2 (or 1 when from equals to)')
            if kind is int:
                raise self.fail(tuple(path) + ('num',), 'integer parameters take a step, not num')
            if num > MAX_RUNS:
                raise self.fail(tuple(path) + ('num',), f'more than {MAX_RUNS} values')
            return [lo] if num == 1 else [_round(lo + (hi - lo) * i / (num - 1)) for i in range(num)]
        step = self.number(spec['step'], tuple(path) + ('step',), kind)
        if not step > 0:
            raise self.fail(tuple(path) + ('step',), f'must be > 0, got {step!r}')
        count = math.floor((hi - lo) / step * (1 + 1e-12) + 1e-9) + 1  # 'to' counts when a step lands on it
        if count > MAX_RUNS:
            raise self.fail(tuple(path) + ('step',), f'more than {MAX_RUNS} values')
        return [lo + i * step if kind is int else _round(lo + i * step) for i in range(count)]

    def values(self, param: Param, raw, path) -> tuple:
        if isinstance(raw, dict):
            if param.kind is str:
                raise self.fail(path, f'{param.name} takes a value or a list, not a range')
            return tuple(self.value(param, v, path) for v in self.range_values(raw, path, param.kind))
        if isinstance(raw, list):
            if not raw:
                raise self.fail(path, 'an empty list gives no runs')
            return tuple(self.value(param, v, tuple(path) + (i,)) for i, v in enumerate(raw))
        return (self.value(param, raw, path),)

    def names(self, raw, path, kind: str) -> tuple[str, ...]:
        items = raw if isinstance(raw, list) else [raw]
        if not items:
            raise self.fail(path, 'an empty list gives no runs')
        out = []
        for i, item in enumerate(items):
            where = tuple(path) + ((i,) if isinstance(raw, list) else ())
            if not isinstance(item, str) or not item:
                raise self.fail(where, f'expected a {kind} name or file, got {short_repr(item)}')
            problem = name_problem(item)  # the OS would refuse it with OSError
            if problem:
                raise self.fail(where, f'{short_repr(item)} cannot be a {kind} file: {problem}')
            out.append(self.resolve(item, where, kind))
        return tuple(out)

    def resolve(self, name: str, path, kind: str) -> str:
        """Built-in names stay; files are found relative to the spec's folder, then checked."""
        from hexa_cam.task import builtin_tasks, load_task
        from hexa_plant.config import builtin_machines, load_machine

        builtins = builtin_tasks() if kind == 'task' else builtin_machines()
        if name in builtins:
            return name
        candidate = Path(name)
        if not candidate.is_absolute() and self.src.filename not in ('<string>', ''):
            near = Path(self.src.filename).parent / candidate
            if near.exists():
                candidate = near
        try:
            (load_task if kind == 'task' else load_machine)(str(candidate))
        except ValueError as exc:
            raise self.fail(path, str(exc).splitlines()[0]) from None
        return str(candidate)

    def seeds(self, raw, path) -> tuple[int, ...]:
        if raw is None:
            return (0,)
        if isinstance(raw, dict):
            values = self.range_values(raw if 'num' in raw else {'step': 1, **raw}, path, int)
        elif isinstance(raw, list):
            if not raw:
                raise self.fail(path, 'an empty list gives no runs')
            values = [self.number(v, tuple(path) + (i,), int) for i, v in enumerate(raw)]
        else:
            n = self.number(raw, path, int)
            if not 1 <= n <= MAX_RUNS:
                raise self.fail(path, f'a seed count must be 1 to {MAX_RUNS}, got {n}')
            values = list(range(n))
        seed = setting_limit('seed')
        for i, v in enumerate(values):
            where = tuple(path) + ((i,) if isinstance(raw, list) else ())
            if v < 0:
                raise self.fail(where, f'seeds are >= 0, got {v}')
            if seed.problem(v) is not None:
                raise self.fail(where, f'{v}: a seed must be {seed.rule()}')
        return tuple(values)


SPEC_KEYS = ('name', 'task', 'machine', 'errors', 'parameters', 'seeds')


def spec_from_source(src: YamlSource) -> SweepSpec:
    r = _SpecReader(src)
    doc = src.value
    if not isinstance(doc, dict):
        raise r.fail((), 'a sweep spec is a mapping with task, parameters and seeds')
    for k in doc:
        if k not in SPEC_KEYS:
            raise src.unknown_key((), k, SPEC_KEYS, SweepError)
    if 'task' not in doc:
        raise r.fail((), 'missing task (a built-in such as paper-arc, or a task file)')
    name = doc.get('name', Path(src.filename).stem if src.filename != '<string>' else 'sweep')
    if not isinstance(name, str) or not name or any(c in name for c in '/\\\0'):
        raise r.fail(('name',), f'expected a plain name (no slashes), got {short_repr(name)}')
    if len(name.encode('utf-8', 'surrogateescape')) > NAME_MAX_BYTES:  # it names the output folder
        raise r.fail(
            ('name',),
            f'a name of at most {NAME_MAX_BYTES} bytes (it names the output folder), '
            f'got {len(name.encode("utf-8", "surrogateescape"))}',
        )
    errors = doc.get('errors', 'on')
    if isinstance(errors, bool):  # YAML 1.1 reads a bare on / off as a boolean
        errors = 'on' if errors else 'off'
    if errors not in ERROR_MODES:
        raise r.fail(('errors',), f'expected on or off, got {errors!r}')
    params = doc.get('parameters') or {}
    if not isinstance(params, dict):
        raise r.fail(('parameters',), 'expected a mapping of parameter: value, list or range')
    axes = []
    for pname, raw in params.items():
        if pname not in PARAMS:
            hint = '; seeds go in the top-level seeds:' if pname == 'seed' else ''
            raise src.error(
                ('parameters', pname, KEY), f'unknown parameter (known: {", ".join(sorted(PARAMS))}){hint}', SweepError
            )
        axes.append((pname, r.values(PARAMS[pname], raw, ('parameters', pname))))
    spec = SweepSpec(
        name=name,
        source=src.filename,
        tasks=r.names(doc['task'], ('task',), 'task'),
        machines=r.names(doc.get('machine', 'paper'), ('machine',), 'machine'),
        errors=errors,
        axes=tuple(axes),
        seeds=r.seeds(doc.get('seeds'), ('seeds',)),
    )
    if spec.n_combinations > MAX_RUNS:
        raise r.fail((), f'{spec.n_combinations} runs; a sweep holds at most {MAX_RUNS}')
    return spec


def _first_line(read):
    # parse_yaml can let a PyYAML message through on several lines (e.g. a bare '=' document)
    try:
        return read()
    except SweepError as exc:
        lines = str(exc).splitlines()
        if len(lines) <= 1:
            raise
        raise SweepError(lines[0]) from None


def parse_spec(text: str, filename: str = '<string>') -> SweepSpec:
    return spec_from_source(_first_line(lambda: parse_yaml(text, filename, SweepError)))


def load_spec(path) -> SweepSpec:
    return spec_from_source(_first_line(lambda: read_yaml(path, SweepError)))
