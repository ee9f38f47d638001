"""Parameter declaration with descriptors and ranges, validated at start and refused on every set.

Each node lists its parameters as ParamSpec rows; declare_all() declares them with a
ParameterDescriptor (description, FloatingPointRange/IntegerRange, read-only) so that a
standard ROS parameters YAML file (--ros-args --params-file f.yaml) sets them at start and
`ros2 param describe` shows the ranges.

Names and units at the ROS boundary are ROS': lower case, SI (REP 103). The core keeps its fields
in mm, mm/s, m/min, µm (T_p_s, chord_mm, feed_m_min, ...); SI_PARAMETERS, the one table of the
boundary, maps each such core field to its parameter name and SI factor (tp_s, chord_m = chord_mm
/ 1000, feed_m_s = feed_m_min / 60). The launcher writes SI values (to_si), the node converts them
back (from_si) and computes on the core value: exactly the launcher's for every value of up to 15
significant digits (DBL_DIG): a power-of-ten factor is a decimal shift of the value's repr, the
1/60 of a feedrate a division rounded back to 15 digits.

A parameter that is a configuration field (T_p_s, errors.fkp_iterations, kp_1_s, ...) is made
with ParamSpec.of(field, row): its name, type, SI range, choices and check are the core's declared
limit row (hexa_common.limits.Limit, the one --set, the CLI options and sweep fields check), so
each limit has one source. declare_all() returns the core values under the core field names.

A refused value is one line naming the node, the parameter, the value and the range: at start-up
ParameterError (hexa_ros.runtime.node_main prints it and exits 2); at set time (a SetParameters
request, `ros2 param set`) the same line is the refusal's reason. Run-shaping parameters are
read-only once the node has started, and the reason says so.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from decimal import Decimal, localcontext
from fractions import Fraction
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hexa_ros.exceptions import ParameterError

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}

# -- the SI boundary ---------------------------------------------------------------------------
#: Significant digits every value keeps exactly through to_si and from_si (DBL_DIG).
SI_DIGITS = 15
_MM = Fraction(1, 1000)
_UM = Fraction(1, 10**6)


@dataclass(frozen=True)
class SIName:
    """A core field's ROS parameter: its name, SI value = core value * factor, the SI unit."""

    name: str
    factor: Fraction
    unit: str


#: Every core field whose ROS parameter is renamed or rescaled, by field name (a group's field,
#: errors.sensor_max_mm, takes its field's row: errors.sensor_max_m). Fields not listed (kp_1_s,
#: ki_1_s2, kd, kff, seed, order, tau_s, clock_jitter_s, motor_mass_kg, ...) are lower case SI already.
SI_PARAMETERS: dict[str, SIName] = {
    'T_p_s': SIName('tp_s', Fraction(1), 's'),
    'T_s_s': SIName('ts_s', Fraction(1), 's'),
    'T_c_s': SIName('tc_s', Fraction(1), 's'),
    'feed_m_min': SIName('feed_m_s', Fraction(1, 60), 'm/s'),
    'chord_mm': SIName('chord_m', _MM, 'm'),
    'accel_max_mm_s2': SIName('accel_max_m_s2', _MM, 'm/s²'),
    'tolerance_um': SIName('tolerance_m', _UM, 'm'),
    'cad_resolution_mm': SIName('cad_resolution_m', _MM, 'm'),
    'sensor_max_mm': SIName('sensor_max_m', _MM, 'm'),
    'oa_max_mm': SIName('oa_max_m', _MM, 'm'),
    'cb_max_mm': SIName('cb_max_m', _MM, 'm'),
    'setpoint_resolution_mm': SIName('setpoint_resolution_m', _MM, 'm'),
    'encoder_resolution_mm': SIName('encoder_resolution_m', _MM, 'm'),
    'v_max_mm_s': SIName('v_max_m_s', _MM, 'm/s'),
    'a_max_mm_s2': SIName('a_max_m_s2', _MM, 'm/s²'),
    'stiffness_N_per_um': SIName('stiffness_n_per_m', Fraction(10**6), 'N/m'),
    'damping_Ns_per_m': SIName('damping_ns_per_m', Fraction(1), 'N s/m'),
    'velocity_gain_Ns_per_m': SIName('velocity_gain_ns_per_m', Fraction(1), 'N s/m'),
}
_BY_PARAMETER = {v.name: k for k, v in SI_PARAMETERS.items()}


def _si(field: str) -> SIName | None:
    return SI_PARAMETERS.get(field.rpartition('.')[2])


def parameter_name(field: str) -> str:
    """The ROS parameter of a core field ('errors.sensor_max_mm' -> 'errors.sensor_max_m')."""
    group, dot, leaf = field.rpartition('.')
    si = SI_PARAMETERS.get(leaf)
    return field if si is None else f'{group}{dot}{si.name}'


def field_name(parameter: str) -> str:
    """The core field of a ROS parameter (parameter_name's inverse)."""
    group, dot, leaf = parameter.rpartition('.')
    field = _BY_PARAMETER.get(leaf)
    return parameter if field is None else f'{group}{dot}{field}'


def si_factor(field: str) -> Fraction:
    """SI value / core value of a core field (1 for a field that is SI already)."""
    si = _si(field)
    return Fraction(1) if si is None else si.factor


def _power_of_ten(factor: Fraction) -> int | None:
    """K with factor == 10**k, or None."""
    for k in range(-12, 13):
        if factor == Fraction(10) ** k:
            return k
    return None


def _scaled(x, factor: Fraction, inverse: bool):
    if factor == 1 or isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        return x
    if isinstance(x, int):  # no integer field has a unit factor; keep it exact
        x = float(x)
    k = _power_of_ten(factor)
    if k is not None:  # a decimal shift of the shortest repr: exact in decimal, then one rounding
        return float(Decimal(repr(x)).scaleb(-k if inverse else k))
    if not inverse:  # the decimal value / 60, correctly rounded
        return float(Fraction(repr(x)) * factor)
    # back: the exact binary value * 60 is the launcher's decimal within 2^-53 relative; rounding
    # it to SI_DIGITS significant digits recovers that decimal (15-digit spacing > 5e-16 relative)
    q = Fraction(x) / factor
    with localcontext() as ctx:
        ctx.prec = SI_DIGITS
        return float(Decimal(q.numerator) / Decimal(q.denominator))


def to_si(field: str, value):
    """The ROS parameter value of a core field's value (what the launcher writes)."""
    return _scaled(value, si_factor(field), inverse=False)


def from_si(field: str, value):
    """The core value of a core field's ROS parameter value (what the node computes with):
    from_si(f, to_si(f, x)) == x for every x of up to SI_DIGITS significant digits."""
    return _scaled(value, si_factor(field), inverse=True)


def si_limit(field: str, limit):
    """The core limit row in the parameter's SI units (for ranges and messages)."""
    si = _si(field)
    if si is None or limit.kind not in (int, float) or si.factor == 1:
        return limit if si is None else dataclasses.replace(limit, unit=si.unit)
    return dataclasses.replace(
        limit,
        low=None if limit.low is None else to_si(field, float(limit.low)),
        high=None if limit.high is None else to_si(field, float(limit.high)),
        unit=si.unit,
    )


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: ROS name, default (its Python type is the parameter type; SI), meaning."""

    name: str
    default: Any
    description: str
    low: float | int | None = None  # inclusive range (numbers only; SI)
    high: float | int | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = True  # run-shaping parameters must not change mid-run
    #: The core limit row this parameter is (hexa_common.limits.Limit; duck-typed: hexa_ros does not
    #: import the core): its rule is the check. Set by ParamSpec.of, with low/high/choices from it.
    limit: Any = None
    #: A nullable row's "not set" (ROS parameters cannot be None): a value the row itself refuses,
    #: so it cannot be mistaken for a setting (0 for a feedrate, -1 for a chord error). The same
    #: number in SI and core units: it is never scaled.
    unset: float | int | None = None
    #: The core field the parameter carries (SI_PARAMETERS); '' when it is the name itself.
    field: str = ''
    #: A string parameter's form: a regular expression the whole value must match, and the rule
    #: the refusal states
    pattern: str | None = None
    pattern_rule: str = ''

    @classmethod
    def of(
        cls,
        field: str,
        limit,
        default: Any,
        description: str = '',
        *,
        unset: float | int | None = None,
        read_only: bool = True,
    ) -> 'ParamSpec':
        """The parameter of a core field and its limit row: name (parameter_name), type (the row's
        kind), SI range [low, high], choices and check from ``limit``; ``default`` in core units.
        ``default`` None (a nullable row's "the task's own") becomes ``unset``.

        The ROS range is closed: a row open at its low end (tau_s > 0) declares [0, high] and
        refuses 0 in problem(). A nullable row's range is widened to take in ``unset``.
        """
        name = parameter_name(field)
        if limit.nullable != (unset is not None):
            raise ValueError(f'{name}: a nullable row needs its unset value, and only a nullable row has one')
        if unset is not None and limit.problem(unset) is None:
            raise ValueError(f'{name}: unset value {unset!r} is a valid setting of the row')
        value = unset if default is None else default
        if limit.kind in (int, float) and not isinstance(value, bool):
            value = limit.kind(value)
        if default is not None:
            value = to_si(field, value)
        si = si_limit(field, limit)
        low = high = None
        if si.choices is None and si.kind in (int, float) and si.low is not None and si.high is not None:
            low, high = si.kind(si.low), si.kind(si.high)
            if unset is not None:
                low, high = min(low, si.kind(unset)), max(high, si.kind(unset))
        if not description:
            description = si.help + (f' [{si.unit}]' if si.unit else '')
        return cls(
            name,
            value,
            description,
            low=low,
            high=high,
            choices=limit.choices,
            read_only=read_only,
            limit=limit,
            unset=unset,
            field=field if field != name else '',
        )

    @property
    def key(self) -> str:
        """The core field name declare_all() returns the value under."""
        return self.field or self.name

    def core(self, value: Any) -> Any:
        """The core value of a parameter value (unset stays unset)."""
        if self.unset is not None and value == self.unset and not isinstance(value, bool):
            return value
        return from_si(self.key, value) if self.field else value

    def ros(self, value: Any) -> Any:
        """The parameter value of a core value (what the launcher writes; unset stays unset)."""
        if self.unset is not None and value == self.unset and not isinstance(value, bool):
            return value
        return to_si(self.key, value) if self.field else value

    @property
    def ptype(self) -> int:
        if isinstance(self.default, list):
            if self.default and isinstance(self.default[0], float):
                return ParameterType.PARAMETER_DOUBLE_ARRAY
            if self.default and isinstance(self.default[0], int):
                return ParameterType.PARAMETER_INTEGER_ARRAY
            return ParameterType.PARAMETER_STRING_ARRAY
        return _TYPES[type(self.default)]

    def descriptor(self) -> ParameterDescriptor:
        desc = ParameterDescriptor(name=self.name, type=self.ptype, read_only=self.read_only)
        desc.description = self.meaning()
        if self.low is not None and self.high is not None:
            if isinstance(self.default, float):
                desc.floating_point_range = [
                    FloatingPointRange(from_value=float(self.low), to_value=float(self.high), step=0.0)
                ]
            elif isinstance(self.default, int) and not isinstance(self.default, bool):
                desc.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
        return desc

    def meaning(self) -> str:
        """The description, with the choices when there are any."""
        text = self.description
        if self.choices:
            text += f' (one of: {", ".join(map(str, self.choices))})'
        return text

    def rule(self) -> str:
        """What the parameter accepts, after 'must be' (SI units)."""
        if self.limit is not None:
            si = si_limit(self.key, self.limit)
            if self.unset is None:
                return si.rule()
            return f'{dataclasses.replace(si, nullable=False).rule()}, or {self.unset!r} (not set)'
        if self.choices is not None:
            return 'one of ' + ', '.join(map(str, self.choices))
        if self.pattern is not None:
            return self.pattern_rule
        if self.low is not None and self.high is not None:
            return f'from {self.low} to {self.high}'
        return f'{_TYPE_NAMES.get(self.ptype, "of the declared type")}'

    def problem(self, value: Any) -> str | None:
        """Why value (a parameter value, SI) is not acceptable, or None."""
        if self.limit is not None:
            if self.unset is None:
                why = self.limit.problem(self.core(value))
            elif value == self.unset and not isinstance(value, bool):
                return None
            else:  # the row's rule, with the node's "not set" where the row says null
                why = dataclasses.replace(self.limit, nullable=False).problem(self.core(value))
            return None if why is None else f'{self.name}={value!r}: must be {self.rule()}'
        if (
            self.low is not None
            and self.high is not None
            and isinstance(value, (int, float))
            and not isinstance(value, bool)
        ):
            if not (self.low <= value <= self.high):
                return f'{self.name}={value!r}: must be {self.rule()}'
        if self.choices is not None and value not in self.choices:
            return f'{self.name}={value!r}: must be {self.rule()}'
        if self.pattern is not None and not (isinstance(value, str) and re.fullmatch(self.pattern, value)):
            return f'{self.name}={value!r}: must be {self.rule()}'
        return None


#: The prefix of a machine's frame ids (base, platform, tool), as robot_state_publisher's
#: frame_prefix: '' for one machine; m2/ for a second one in the same ROS domain, whose /tf would
#: otherwise name the same frames. The nodes that stamp a frame id (cam, plant, evaluator,
#: visualizer) take it; `hexa run --frame-prefix` sets it on all of them.
FRAME_PREFIX_MAX = 200  # as a namespace (hexa_ros.topics.NAMESPACE_MAX): a frame id stays a short name
FRAME_PREFIX = ParamSpec(
    'frame_prefix',
    '',
    "prefix of this machine's frame ids base, platform, tool ('' for one machine; m2/ for a second one in the domain)",
    pattern=rf'(?=.{{0,{FRAME_PREFIX_MAX}}}$)(?:[A-Za-z_][A-Za-z0-9_]*/)*',
    pattern_rule="'' or names (letters, digits, _; not starting with a digit) each followed by /, e.g. m2/, "
    f'at most {FRAME_PREFIX_MAX} characters',
)


_TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: 'a boolean',
    ParameterType.PARAMETER_INTEGER: 'an integer',
    ParameterType.PARAMETER_DOUBLE: 'a double',
    ParameterType.PARAMETER_STRING: 'a string',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'a list of doubles',
    ParameterType.PARAMETER_INTEGER_ARRAY: 'a list of integers',
    ParameterType.PARAMETER_STRING_ARRAY: 'a list of strings',
}


def _type_problem(spec: ParamSpec, value: Any, ptype: int) -> str | None:
    """Why a value of ROS type ptype is not the parameter's type, or None."""
    if ptype == spec.ptype:
        return None
    hint = (
        ' (write 1.0, not 1)'
        if spec.ptype == ParameterType.PARAMETER_DOUBLE and isinstance(value, int) and not isinstance(value, bool)
        else ''
    )
    return f'{spec.name}={value!r}: must be {_TYPE_NAMES.get(spec.ptype, "of the declared type")}{hint}'


def _refusal(node: Node, spec: ParamSpec, exc: Exception) -> str:
    """Why rclpy refused spec's start value, in one line that names the value and the rule."""
    # rclpy keeps the start values (command line, parameters file) in _parameter_overrides and
    # has no public getter; without it the line still names the parameter and the rule.
    override = getattr(node, '_parameter_overrides', {}).get(spec.name)
    value = None if override is None else override.value
    shown = f'{spec.name}={value!r}' if override is not None else spec.name
    if isinstance(exc, InvalidParameterTypeException):
        if override is not None:
            why = _type_problem(spec, value, override.type_.value)
            if why is not None:
                return why
        return f'{shown}: must be {_TYPE_NAMES.get(spec.ptype, "of the declared type")}'
    why = spec.problem(value) if override is not None else None
    if why is not None:
        return why
    return f'{shown}: must be {spec.rule()}'  # no value to name: the rule alone


#: What a refusal at set time adds: the run's parameters are fixed once the node has started.
READ_ONLY = 'read-only once set (give it at start-up: --ros-args -p NAME:=VALUE or --params-file)'


def set_refusal(node: Node, spec: ParamSpec, param: Parameter) -> str | None:
    """Why a SetParameters request for spec is refused (one line naming the node), or None."""
    value = param.value
    why = _type_problem(spec, value, param.type_.value) or spec.problem(value)
    if spec.read_only:
        what = why or f'{spec.name}={value!r}'
        return f'{node.get_name()}: {what}: {READ_ONLY.replace("NAME", spec.name)}'
    return None if why is None else f'{node.get_name()}: {why}'


def declare_all(node: Node, specs: list[ParamSpec]) -> dict[str, Any]:
    """Declare every spec on node, validate start values, refuse what a later set would break.

    Returns {core field: core value} after overrides from the command line / parameters file
    (ParamSpec.key, ParamSpec.core: tp_s=0.01 comes back as T_p_s=0.01, chord_m as chord_mm).
    """
    by_name = {s.name: s for s in specs}
    # rclpy ignores a start value for an undeclared name: one under a core field's old name
    # (-p T_p_s:=0.02, contract 1) would silently change nothing, so it is refused, naming the new one
    renamed = {s.field: s for s in specs if s.field}
    for name, override in getattr(node, '_parameter_overrides', {}).items():
        spec = renamed.get(name)
        if spec is not None and name not in by_name:
            factor = si_factor(spec.field)
            unit = _si(spec.field).unit
            scale = '' if factor == 1 else f', in {unit}: {spec.field} * {factor}'
            raise ParameterError(
                f'{node.get_name()}: {name}={override.value!r}: no such parameter: it is {spec.name}{scale} '
                f'(contract 2: lower-case SI names)'
            )
    values = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            # the descriptor refused the start value (parameters file or -p): rclpy's message is
            # a tuple repr without the rule, so ours names the value and what the parameter takes
            raise ParameterError(f'{node.get_name()}: {_refusal(node, spec, exc)}') from None
        why = spec.problem(param.value)
        if why is not None:
            raise ParameterError(f'{node.get_name()}: {why}')
        values[spec.key] = spec.core(param.value)

    # Every set (the SetParameters services, node.set_parameters) goes through this method, and
    # rclpy checks read-only and ranges there before any on-set callback, with reasons that name
    # neither the node nor the rule: hexa's refusal comes first (the one rclpy method it wraps).
    inner = node._set_parameters_atomically

    def guarded(parameter_list: list[Parameter]) -> SetParametersResult:
        for p in parameter_list:
            spec = by_name.get(p.name)
            why = None if spec is None else set_refusal(node, spec, p)
            if why is not None:
                return SetParametersResult(successful=False, reason=why)
        return inner(parameter_list)

    node._set_parameters_atomically = guarded
    return values


def ros_parameters(values: dict[str, Any], specs: list[ParamSpec] = ()) -> dict[str, Any]:
    """{ROS parameter: SI value} of {core field: core value} (what the launcher writes): each value
    through its node's spec (ParamSpec.ros: a "not set" stays), a field no spec names through the
    SI table alone, anything else (use_sim_time) as it is."""
    by_key = {s.key: s for s in specs}
    out = {}
    for key, value in values.items():
        spec = by_key.get(key)
        if spec is not None:
            out[spec.name] = spec.ros(value)
        else:
            out[parameter_name(key)] = to_si(key, value)
    return out


_ROS_TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: 'bool',
    ParameterType.PARAMETER_INTEGER: 'integer',
    ParameterType.PARAMETER_DOUBLE: 'double',
    ParameterType.PARAMETER_STRING: 'string',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'double[]',
    ParameterType.PARAMETER_INTEGER_ARRAY: 'integer[]',
    ParameterType.PARAMETER_STRING_ARRAY: 'string[]',
}


def type_name(spec: ParamSpec) -> str:
    """The ROS type of a parameter, as `ros2 param describe` names it."""
    return _ROS_TYPE_NAMES[spec.ptype]


def range_text(spec: ParamSpec) -> str:
    """What a parameter accepts, short: 'one of a, b', '[low, high]' or ''."""
    if spec.choices is not None:
        return 'one of ' + ', '.join(map(str, spec.choices))
    if spec.low is not None and spec.high is not None:
        return f'[{spec.low!r}, {spec.high!r}]'
    if spec.pattern is not None:
        return spec.pattern_rule
    return ''


def help_text(prog: str, specs: list[ParamSpec], what: str = '') -> str:
    """A node executable's --help: how it is started and every parameter (name, type, default,
    range, meaning)."""
    lines = [f'usage: {prog} [--help] [--ros-args [-p NAME:=VALUE]... [--params-file FILE]... [-r FROM:=TO]...]', '']
    if what:
        lines += [what, '']
    lines.append('parameters (ROS names, SI units; read-only once the node has started):')
    for s in specs:
        rng = range_text(s)
        lines.append(f'  {s.name} ({type_name(s)}, default {s.default!r}{", " + rng if rng else ""})')
        lines.append(f'      {s.description}')
    return '\n'.join(lines)


def start_value(name: str, args: list[str]) -> str | None:
    """The text a command line's --ros-args give parameter ``name`` at start (-p/--param NAME:=V, or a
    --params-file whose wildcard section /** sets it; the last one wins), or None. For what must be
    known before the node exists: an axis node's default name is servo_<axis>."""
    found = None
    ros = False
    it = iter(args)
    for a in it:
        if a == '--ros-args':
            ros = True
        elif a == '--':
            ros = False
        elif ros and a in ('-p', '--param'):
            item = next(it, '')
            key, sep, value = item.partition(':=')
            if sep and key == name:
                found = value
        elif ros and a == '--params-file':
            path = next(it, '')
            try:
                import yaml

                with open(path) as f:
                    doc = yaml.safe_load(f) or {}
            except (OSError, ValueError):
                continue
            for key in ('/**', '**'):
                section = doc.get(key) if isinstance(doc, dict) else None
                params = section.get('ros__parameters') if isinstance(section, dict) else None
                if isinstance(params, dict) and name in params:
                    found = str(params[name])
    return found


def refusal_of(field: str, value: Any, why: str) -> str:
    """A core check's refusal of a field's core value, as the parameter's: 'name=SI value: why'."""
    return f'{parameter_name(field)}={to_si(field, value)!r}: {why}'
