"""Controller profiles: the CNC side of a run, by name (docs/controllers.md).

A profile names where set-points are made and at what period (``setpoints``), the joint
interpolator that turns them into one set-point per servo tick (``interpolator``), the servo law
(``servo``) and their parameters. It is a YAML file (one-line ``file:line:col:`` errors, like
machines and tasks) or a built-in name (``hexa_cnc/profiles/*.yaml``: paper, linuxcnc, jtc).

Every caller builds the pieces through the two factories here, ``setpoint_source`` and
``servo_law``; each takes a built-in name or ``module.path:ClassName`` (hexa_common.plugins).
The CNC always computes with the machine it believes (the ``machine`` given to the source),
never the plant's true one.

The default profile ``paper`` is the paper's CNC: the CAM's joint table at T_p, the run's
interpolation order, the run's servo (ideal or PID with the run's gains): today's numbers, bit
for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from hexa_cnc.exceptions import ControllerError
from hexa_common.plugins import load_plugin
from hexa_common.yaml_source import YamlSource, name_problem, number_text, parse_yaml, read_yaml, short_repr

__all__ = [
    'DEFAULT_PROFILE',
    'INTERPOLATORS',
    'SERVO_LAWS',
    'SETPOINT_KINDS',
    'ControllerProfile',
    'builtin_profiles',
    'load_profile',
    'servo_law',
    'setpoint_source',
]

DEFAULT_PROFILE = 'paper'
#: Where set-points are made: the CAM's joint table at T_p (the paper, JTC's JointTrajectory), a
#: Cartesian planner in the CNC with online inverse kinematics (LinuxCNC), or outside hexa (the
#: real LinuxCNC publishes its own joint commands: graph only).
SETPOINT_KINDS = ('cam_table', 'cartesian_planner', 'external')
#: Built-in set-point sources (the interpolator and what feeds it). 'paper' is PathFollower with
#: the run's order (1, 2, 2+1, 3, 5).
INTERPOLATORS = {
    'paper': 'hexa_cnc.follower:PathFollower',
    'jtc': 'hexa_cnc.jtc:JtcSampler',
    'linuxcnc_cubic': 'hexa_cnc.cartesian_follower:CartesianFollower',
}
#: Built-in servo laws. 'paper' is the run's own servo (ideal or pid, with the run's gains).
SERVO_LAWS = {
    'ideal': 'hexa_cnc.servo:IdealServo',
    'pid': 'hexa_cnc.servo:PidServo',
    'linuxcnc_pid': 'hexa_cnc.linuxcnc_pid:LinuxCncPid',
    'jtc_pid': 'hexa_cnc.jtc:JtcPid',
}
RUN_SERVO = 'paper'
RUN_INTERPOLATOR = 'paper'
_KEYS = ('name', 'description', 'setpoints', 'planner', 'interpolator', 'interpolator_params', 'servo', 'servo_params')
_MAPPINGS = ('planner', 'interpolator_params', 'servo_params')


@dataclass(frozen=True)
class ControllerProfile:
    """The CNC side of a run (see the module docstring and docs/controllers.md)."""

    name: str
    description: str = ''
    setpoints: str = 'cam_table'
    planner: dict = field(default_factory=dict)  # cartesian_planner: the planner's parameters
    interpolator: str = RUN_INTERPOLATOR
    interpolator_params: dict = field(default_factory=dict)
    servo: str = RUN_SERVO
    servo_params: dict = field(default_factory=dict)
    source: YamlSource | None = field(default=None, compare=False, repr=False)  # where it was read

    def where(self, *path) -> str:
        """``file:line:col`` of a field (the profile's name for a built-in without marks)."""
        return self.source.where(tuple(path)) if self.source is not None else self.name

    def fail(self, path: tuple, message: str) -> ControllerError:
        if self.source is None:
            return ControllerError(f'controller {self.name}: {".".join(map(str, path))}: {message}')
        return self.source.error(path, message, ControllerError)

    @property
    def uses_run_servo(self) -> bool:
        """The run's --servo and gains choose the law (the paper profile)."""
        return self.servo == RUN_SERVO

    @property
    def uses_run_order(self) -> bool:
        """The run's --order chooses the interpolator (the paper profile)."""
        return self.setpoints == 'cam_table' and self.interpolator == RUN_INTERPOLATOR

    def summary(self) -> dict:
        """What a result records of its controller."""
        return {'name': self.name, 'setpoints': self.setpoints, 'interpolator': self.interpolator, 'servo': self.servo}


# ------------------------------------------------------------------------------------- loading
def builtin_profiles() -> list[str]:
    folder = resources.files('hexa_cnc') / 'profiles'
    return sorted(p.name[: -len('.yaml')] for p in folder.iterdir() if p.name.endswith('.yaml'))


def load_profile(name_or_path) -> ControllerProfile:
    """A built-in profile by name or a profile YAML file; ControllerError (one line) otherwise."""
    if isinstance(name_or_path, ControllerProfile):
        return name_or_path
    text = str(name_or_path)
    if text in builtin_profiles():
        ref = resources.files('hexa_cnc') / 'profiles' / f'{text}.yaml'
        return profile_from_source(parse_yaml(ref.read_text(), f'<built-in profile {text}>', ControllerError))
    problem = name_problem(text)
    if problem:
        raise ControllerError(f'{short_repr(text, 60)}: not a controller profile name: {problem}')
    path = Path(text)
    if not path.is_file():
        raise ControllerError(
            f'{text}: no such controller profile (built-in profiles: {", ".join(builtin_profiles())})'
        )
    return profile_from_source(read_yaml(path, ControllerError))


def profile_from_text(text: str, filename: str = '<string>') -> ControllerProfile:
    return profile_from_source(parse_yaml(text, filename, ControllerError))


def _scalar_or_list(src: YamlSource, value, path):
    """A parameter value: a number (YAML 1.1's '1e3' read as one), a bool, a text, or a list of those."""
    if isinstance(value, list):
        return [_scalar_or_list(src, v, path + (i,)) for i, v in enumerate(value)]
    if isinstance(value, str) and number_text(value) is not None:
        return number_text(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise src.error(path, f'expected a number, a name or a list, got {short_repr(value)}', ControllerError)


def profile_from_source(src: YamlSource) -> ControllerProfile:
    doc = src.value
    if not isinstance(doc, dict):
        raise src.error((), 'expected a mapping with name, setpoints, interpolator and servo', ControllerError)
    for key in doc:
        if key not in _KEYS:
            raise src.unknown_key((), key, _KEYS, ControllerError)
    if 'name' not in doc:
        raise src.error((), 'missing key name', ControllerError)
    fields = {}
    for key in ('name', 'description', 'setpoints', 'interpolator', 'servo'):
        if key in doc:
            if not isinstance(doc[key], str) or not doc[key].strip():
                raise src.error((key,), f'expected a text, got {short_repr(doc[key])}', ControllerError)
            fields[key] = doc[key].strip()
    for key in _MAPPINGS:
        value = doc.get(key, {}) or {}
        if not isinstance(value, dict):
            raise src.error((key,), f'expected a mapping of parameters, got {short_repr(value)}', ControllerError)
        for k in value:
            if not isinstance(k, str) or not k.isidentifier():
                raise src.error((key, k), f'parameter names are identifiers, got {short_repr(k)}', ControllerError)
        fields[key] = {k: _scalar_or_list(src, v, (key, k)) for k, v in value.items()}
    profile = ControllerProfile(**fields, source=src)
    _check(profile)
    return profile


def _check(p: ControllerProfile) -> None:
    """What can be told without a run: the kinds, the names, the combinations."""
    if p.setpoints not in SETPOINT_KINDS:
        raise p.fail(('setpoints',), f'expected one of {", ".join(SETPOINT_KINDS)}, got {p.setpoints!r}')
    if p.planner and p.setpoints == 'cam_table':
        raise p.fail(('planner',), 'planner parameters go with setpoints: cartesian_planner or external')
    if p.setpoints == 'cartesian_planner' and p.interpolator in ('paper', 'jtc'):
        raise p.fail(
            ('interpolator',), f'{p.interpolator!r} interpolates the CAM table: a Cartesian planner needs its own'
        )
    if p.setpoints == 'cam_table' and p.interpolator == 'linuxcnc_cubic':
        raise p.fail(('interpolator',), "'linuxcnc_cubic' goes with setpoints: cartesian_planner")
    if p.uses_run_servo and p.servo_params:
        raise p.fail(('servo_params',), "servo: paper takes the run's gains (--set kp_1_s=...), not servo_params")
    if p.uses_run_order and p.interpolator_params:
        raise p.fail(('interpolator_params',), "interpolator: paper takes the run's --order, not parameters")
    for key, table in (('interpolator', INTERPOLATORS), ('servo', SERVO_LAWS)):
        name = getattr(p, key)
        if p.setpoints == 'external' or name == RUN_SERVO:
            continue
        if name not in table and ':' not in name:
            known = ', '.join(sorted(table) + ([RUN_SERVO] if key == 'servo' else []))
            raise p.fail((key,), f"{name!r} is neither a built-in ({known}) nor 'module.path:ClassName'")


# ----------------------------------------------------------------------------------- factories
def _construct(profile: ControllerProfile, key: str, cls, args: tuple, params: dict, params_key: str):
    """cls(*args, **params), a refused parameter reported at the profile's line."""
    try:
        return cls(*args, **params)
    except TypeError as exc:  # an unknown or missing parameter
        raise profile.fail((params_key,), f'{getattr(profile, key)}: {exc}') from None
    except ControllerError:
        raise
    except ValueError as exc:  # a plug-in's own refusal (ServoError, FollowerError are ValueErrors)
        raise profile.fail((params_key,), str(exc).splitlines()[0]) from None


def servo_law(profile, *, n_axes: int, T_s_s: float, servo: str = 'ideal', gains: dict | None = None):
    """The profile's servo law for n_axes axes: ``servo`` and ``gains`` are the run's (used by the
    paper profile's ``servo: paper``; gains as PidGains fields)."""
    profile = load_profile(profile)
    if profile.setpoints == 'external':
        raise profile.fail(('setpoints',), 'external set-points come with their own servos (graph only)')
    if profile.uses_run_servo:
        name, params = servo, (dict(gains or {}) if servo == 'pid' else {})
    else:
        name, params = profile.servo, dict(profile.servo_params)
    cls = load_plugin('servo law', name, SERVO_LAWS)
    return _construct(profile, 'servo', cls, (n_axes, T_s_s), params, 'servo_params')


def setpoint_source(
    profile,
    *,
    table=None,
    task=None,
    machine=None,
    order: int = 3,
    T_p_s: float,
    T_s_s: float,
    accel_max_mm_s2=None,
    resolution_mm=None,
):
    """The profile's set-point source (hexa_cnc.follower.PathFollower's interface: blocks of the
    servo ticks' joint set-points). ``table`` is the CAM's joint table (a SetpointTable, computed
    with the believed machine); ``task`` and ``machine`` (the believed one) feed a Cartesian
    planner. None for external set-points."""
    profile = load_profile(profile)
    if profile.setpoints == 'external':
        return None
    if profile.setpoints == 'cartesian_planner':
        cls = load_plugin('set-point source', profile.interpolator, INTERPOLATORS)
        return _construct(profile, 'interpolator', cls, (task, machine, T_p_s, T_s_s), dict(profile.planner), 'planner')
    if profile.uses_run_order:
        from hexa_cnc.follower import PathFollower

        return PathFollower(
            table.t_s,
            table.length_mm,
            table.velocity_mm_s,
            table.accel_mm_s2,
            order,
            T_p_s,
            T_s_s,
            accel_max_mm_s2=accel_max_mm_s2,
            resolution_mm=resolution_mm,
        )
    cls = load_plugin('set-point source', profile.interpolator, INTERPOLATORS)
    params = dict(profile.interpolator_params, resolution_mm=resolution_mm)  # the run's set-point digitization
    return _construct(profile, 'interpolator', cls, (table, T_p_s, T_s_s), params, 'interpolator_params')


def command_interface(law) -> str:
    """What the law's output drives: 'position' (the axis is put there) or 'velocity' (a drive)."""
    return getattr(law, 'command_interface', 'velocity')
