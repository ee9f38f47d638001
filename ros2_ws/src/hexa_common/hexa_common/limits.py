"""Declared limits of every configuration field: type, finiteness, range, unit, meaning.

One table per config dataclass (ErrorModel's in hexa_plant.errors.LIMITS; SimConfig's, PidGains'
and AxisLimits' here, where the nodes of every package may import them) is the single source that
``--set``, the CLI options, sweep fields and node parameters (hexa_ros.params.ParamSpec.of) check
against. A check returns *why* a value is refused, in words that follow the option or field name:
``--set sensor_max_mm=1e308: must be a finite number from 0 to 1 mm``. Pure Python (no numpy): the CLI
imports it before anything heavy.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from hexa_common.exceptions import InputError


def _fmt(x: float) -> str:
    return f'{x:g}'


@dataclass(frozen=True)
class Limit:
    """What one field accepts. Numbers are finite and within [low, high] (low excluded when
    ``low_open``); ``choices`` lists the only values of a choice; ``nullable`` admits None
    (meaning: the task's own value)."""

    kind: type  # int, float or str
    low: float | None = None
    high: float | None = None
    unit: str = ''
    help: str = ''
    low_open: bool = False
    choices: tuple | None = None
    nullable: bool = False

    def scaled(self, factor: float, unit: str) -> 'Limit':
        """The same limit in another unit (seconds -> milliseconds: factor 1e3)."""
        return Limit(
            self.kind,
            None if self.low is None else self.low * factor,
            None if self.high is None else self.high * factor,
            unit,
            self.help,
            self.low_open,
            self.choices,
            self.nullable,
        )

    def rule(self) -> str:
        """What the field accepts, after 'must be'."""
        if self.choices is not None:
            text = 'one of ' + ', '.join(map(str, self.choices))
        elif self.kind is str:
            text = 'a name or a file path'
        else:
            what = 'a whole number' if self.kind is int else 'a finite number'
            unit = f' {self.unit}' if self.unit else ''
            num = str if self.kind is int else _fmt  # 2147483647, not 2.14748e+09
            if self.low is not None and self.high is not None:
                lo = f'greater than {num(self.low)}' if self.low_open else f'from {num(self.low)}'
                sep = ' and at most ' if self.low_open else ' to '
                text = f'{what} {lo}{sep}{num(self.high)}{unit}'
            elif self.low is not None:
                text = f'{what} {">" if self.low_open else ">="} {num(self.low)}{unit}'
            else:
                text = what
        return text + (", or null for the task's own" if self.nullable else '')

    def problem(self, value) -> str | None:
        """Why ``value`` is refused, or None."""
        if value is None:
            return None if self.nullable else f'must be {self.rule()}, not null'
        if self.choices is not None:
            if isinstance(value, bool) or value not in self.choices:
                return f'must be {self.rule()}'
            return None
        if self.kind is str:
            if not isinstance(value, str) or not value.strip():
                return f'must be {self.rule()}'
            return None
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return f'must be {self.rule()}'
        if isinstance(value, float) and not math.isfinite(value):
            return f'must be {self.rule()}'
        if self.kind is int and value != int(value):
            return f'must be {self.rule()}'
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return f'must be {self.rule()}'
        if self.high is not None and value > self.high:
            return f'must be {self.rule()}'
        return None

    def coerce(self, name: str, value):
        """``value`` in the field's declared type (an int 0 given for a float field becomes 0.0);
        raises InputError when it is refused."""
        why = self.problem(value)
        if why is not None:
            raise InputError(name, value, why)
        if value is None or self.kind is str:
            return value
        return int(value) if self.kind is int else float(value)  # an order given as 3.0 is the int 3


def check_fields(obj, limits: dict[str, Limit]) -> None:
    """Coerce and check every field of the frozen dataclass ``obj`` named in ``limits``."""
    for name, limit in limits.items():
        object.__setattr__(obj, name, limit.coerce(name, getattr(obj, name)))


# -- the tables of SimConfig, PidGains and AxisLimits ------------------------------------------
ORDERS = (1, 2, 21, 3, 5)  # hexa_cnc.interpolation.ORDERS (tests check they agree)
SERVO_MODES = ('ideal', 'pid')
#: How the plant's drive takes its command (ros2_control's names): 'position', the axis is put at
#: the command (the ``ideal`` servo); 'velocity', the command goes through an axis model (``pid``).
COMMAND_INTERFACES = ('position', 'velocity')
#: The old servo names and the command interface each meant.
SERVO_COMMAND_INTERFACE = {'ideal': 'position', 'pid': 'velocity'}
#: hexa_plant.actuator's axis models of a velocity command interface.
AXIS_MODELS = ('first_order', 'second_order')
#: The plant's built-in FKP solvers (hexa_plant.fkp.make_fkp_solver; or 'module.path:ClassName').
FKP_SOLVERS = ('tracking', 'newton', 'exact')
DERIVATIVES = ('analytic', 'finite', 'positions_only', 'zero_accelerations')  # hexa_cam.setpoints.DERIVATIVES
INTERPRETERS = ('hexa', 'linuxcnc')  # hexa_cam.task.INTERPRETERS: the G-code front ends

#: SimConfig's own fields (seconds, m/min, mm, µm as in SimConfig; hexa_eval.runner.SimConfig checks
#: them). The nodes (hexa_cam / hexa_cnc / hexa_plant / hexa_eval *_node.py) declare their
#: parameter ranges from these rows.
SIM_LIMITS: dict[str, Limit] = {
    'task': Limit(str, help='built-in task, task YAML or G-code file'),
    'machine': Limit(str, help='built-in machine or machine YAML'),
    'controller_machine': Limit(str, nullable=True, help='the machine the CNC computes with (default: machine)'),
    'controller': Limit(str, help='controller profile: built-in (paper, linuxcnc, jtc) or a profile YAML'),
    'order': Limit(int, choices=ORDERS, help='set-point interpolation order'),
    'T_p_s': Limit(float, 1e-5, 1.0, 's', 'path-following cycle T_p'),
    'T_s_s': Limit(float, 1e-6, 1.0, 's', 'servo cycle T_s'),
    'feed_m_min': Limit(float, 1e-3, 1000.0, 'm/min', 'feedrate F_r', nullable=True),  # the task loader's
    'seed': Limit(int, 0, 2**31 - 1, '', 'seed of every random error draw'),
    'servo': Limit(str, choices=SERVO_MODES, help='servo model'),
    'T_c_s': Limit(float, 1e-5, 1.0, 's', 'CAM sampling period T_c', nullable=True),
    'chord_mm': Limit(float, 1e-6, 1000.0, 'mm', 'chord error E_c', nullable=True),
    'derivatives': Limit(str, choices=DERIVATIVES, help='set-point rates'),
    'accel_max_mm_s2': Limit(float, 0.0, 1e9, 'mm/s²', 'order 21 fixed acceleration', low_open=True, nullable=True),
    'tolerance_um': Limit(float, 0.0, 1e6, 'µm', 'surface-finish tolerance'),
    'interpreter': Limit(str, choices=INTERPRETERS, help='G-code front end (hexa_cam.gcode or LinuxCNC)'),
    'ini': Limit(str, nullable=True, help='LinuxCNC INI whose [RS274NGC] settings the interpreter uses'),
}
#: The PID gains (hexa_cnc servo_node's parameter ranges).
GAIN_LIMITS: dict[str, Limit] = {
    'kp_1_s': Limit(float, 0.0, 1e6, '1/s', 'proportional gain'),
    'ki_1_s2': Limit(float, 0.0, 1e9, '1/s²', 'integral gain'),
    'kd': Limit(float, 0.0, 1e3, '', 'derivative gain'),
    'kff': Limit(float, 0.0, 10.0, '', 'velocity feed-forward gain'),
}
#: The velocity-interface drive (hexa_plant.actuator.AxisLimits). tau_s is the first-order model's;
#: the masses, stiffness, damping and velocity-loop gain the second-order model's (v_max and a_max
#: bound both). Ranges: from a gram to 100 t, from a soft belt to a solid steel bar.
AXIS_LIMITS: dict[str, Limit] = {
    'tau_s': Limit(float, 0.0, 1.0, 's', 'axis time constant', low_open=True),
    'v_max_mm_s': Limit(float, 0.0, 1e6, 'mm/s', 'axis velocity limit', low_open=True),
    'a_max_mm_s2': Limit(float, 0.0, 1e9, 'mm/s²', 'axis acceleration limit', low_open=True),
    'axis_model': Limit(str, choices=AXIS_MODELS, help='axis model of a velocity command'),
    'motor_mass_kg': Limit(float, 0.0, 1e5, 'kg', 'motor and screw inertia on the nut travel', low_open=True),
    'load_mass_kg': Limit(float, 0.0, 1e5, 'kg', 'nut, strut and platform share', low_open=True),
    'stiffness_N_per_um': Limit(float, 0.0, 1e5, 'N/µm', 'ball-screw axial stiffness', low_open=True),
    'damping_Ns_per_m': Limit(float, 0.0, 1e9, 'N s/m', 'ball-screw axial damping', low_open=True),
    'velocity_gain_Ns_per_m': Limit(float, 0.0, 1e9, 'N s/m', 'drive velocity-loop gain', low_open=True),
}
#: The plant's own choices that are no SimConfig field (yet): its drive's command interface and its
#: FKP solver (hexa_plant.plant_model.Plant, the plant node's parameters of the same names).
PLANT_LIMITS: dict[str, Limit] = {
    'command_interface': Limit(
        str, choices=COMMAND_INTERFACES, nullable=True, help="the drive's command (default: the servo's)"
    ),
    'fkp': Limit(str, help="FKP solver: tracking, newton, exact or 'module.path:ClassName'"),
}
SIM_LIMITS['fkp'] = PLANT_LIMITS['fkp']  # a run's field too (SimConfig.fkp), the same row
