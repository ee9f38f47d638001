"""Axis servos: the CNC's lower control level, one loop per actuated joint (paper §2.6, §3.8).

Every servo is vectorized over axes (arrays (n_axes,)); a node that owns one axis uses
n_axes = 1.  Each servo tick it receives the set-point and set-point velocity of that
tick and the length measured by the axis sensor, and returns a ``ServoCommand``:

* ``IdealServo`` (the paper's kinematic study): the axis is commanded straight to the
  set-point; ``position_mm`` = set-point, ``velocity_mm_s`` = set-point velocity.
* ``PidServo``: PID on the measured length with velocity feed-forward.  The output is a
  VELOCITY command (mm/s) for an axis whose velocity loop (a first-order lag, modelled
  by the plant, not here) follows it; ``position_mm`` repeats the set-point for
  information only.

Both keep following-error statistics e = set-point - measured over the ticks since the
last ``reset()``: running max |e| and RMS per axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexa_cnc.exceptions import ServoError


def _fail(field: str, what: str) -> ServoError:
    return ServoError(f'{__name__}: {field}: {what}')


def law_parameter(module: str, name, value, *, positive=False, nonnegative=False, allow_none=False):
    """A servo law's numeric parameter: a finite float (None when allowed), or ServoError
    ``module: name: why`` (every law checks its parameters with this: a profile's YAML feeds them)."""
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)):
        raise ServoError(f'{module}: {name}: {value!r} is not a number')
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ServoError(f'{module}: {name}: {value!r} is not a number') from None
    if not math.isfinite(out):
        raise ServoError(f'{module}: {name}: must be finite, got {out!r}')
    if positive and out <= 0.0:
        raise ServoError(f'{module}: {name}: must be > 0, got {out!r}')
    if nonnegative and out < 0.0:
        raise ServoError(f'{module}: {name}: must be >= 0, got {out!r}')
    return out


def _number(name, value, **checks):
    return law_parameter(__name__, name, value, **checks)


def _n_axes(n_axes) -> int:
    if isinstance(n_axes, bool) or not isinstance(n_axes, (int, np.integer)) or n_axes < 1:
        raise _fail('n_axes', f'must be an int >= 1, got {n_axes!r}')
    return int(n_axes)


@dataclass(frozen=True)
class ServoCommand:
    """What a servo sends to its axis for one tick (arrays (n_axes,))."""

    position_mm: np.ndarray
    velocity_mm_s: np.ndarray


class _FollowingErrorStats:
    """Running max |e| and sum of e**2 per axis."""

    def __init__(self, n_axes):
        self.n_axes = n_axes
        self.reset()

    def reset(self):
        self.count = 0
        self.max_abs = np.zeros(self.n_axes)
        self.sum_sq = np.zeros(self.n_axes)
        self.last = np.zeros(self.n_axes)

    def add(self, error):
        self.count += 1
        np.maximum(self.max_abs, np.abs(error), out=self.max_abs)
        self.sum_sq += error * error
        self.last = error

    def add_one(self, error: float):
        """add() for one axis, from a finite float (the same arithmetic)."""
        self.count += 1
        magnitude = abs(error)
        if magnitude > self.max_abs[0]:
            self.max_abs[0] = magnitude
        self.sum_sq[0] += error * error
        self.last = error  # a float; following_error_mm makes it an array

    @property
    def rms(self):
        return np.sqrt(self.sum_sq / self.count) if self.count else np.zeros(self.n_axes)


class _ServoBase:
    """What every servo law shares (hexa_cnc.controller.servo_law builds them): the statistics.

    A law that uses the set-point's acceleration (feed-forward FF2) sets ``uses_acceleration``;
    one that checks something once the path has ended (a goal tolerance) overrides ``finish``."""

    uses_acceleration = False

    def __init__(self, n_axes):
        self.n_axes = _n_axes(n_axes)
        self._stats = _FollowingErrorStats(self.n_axes)

    def _vector(self, name, value):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise _fail(name, 'is not numeric') from None
        if arr.ndim == 0:
            arr = arr.reshape(1)
        if arr.shape != (self.n_axes,):
            raise _fail(name, f'must have shape ({self.n_axes},), got {arr.shape}')
        if not np.isfinite(arr).all():  # the method: a third of np.all's call overhead
            raise _fail(name, 'contains a non-finite value')
        return arr

    def _scalar(self, name, value) -> float:
        """A finite float: _vector for the one-axis path (step_one)."""
        if type(value) is float and math.isfinite(value):
            return value
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise _fail(name, 'is not numeric') from None
        if not math.isfinite(out):
            raise _fail(name, 'contains a non-finite value')
        return out

    def _one_axis(self):
        if self.n_axes != 1:
            raise _fail('n_axes', f'step_one drives one axis, this servo has {self.n_axes}')

    @property
    def n_steps(self) -> int:
        """Ticks with a measurement since the last reset (the statistics' sample count)."""
        return self._stats.count

    @property
    def following_error_mm(self) -> np.ndarray:
        """Following error set-point - measured of the last measured tick (n_axes,)."""
        return np.array(self._stats.last, dtype=float).reshape(self.n_axes)

    @property
    def following_error_max_mm(self) -> np.ndarray:
        """Running max |set-point - measured| per axis (0 before the first tick)."""
        return self._stats.max_abs.copy()

    @property
    def following_error_rms_mm(self) -> np.ndarray:
        """RMS of set-point - measured per axis over the ticks since reset (0 before)."""
        return self._stats.rms

    def reset(self):
        """Forget the statistics (and, for a PID, its integral and derivative state)."""
        self._stats.reset()

    def finish(self, measured_mm) -> None:
        """After the last tick, with the last measurement: may raise ControllerAbort."""


class IdealServo(_ServoBase):
    """Command = set-point: the axis is assumed to reach each set-point exactly."""

    command_interface = 'position'  # the plant puts the axis at the command

    def __init__(self, n_axes, T_s_s=None):
        super().__init__(n_axes)

    def step(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm=None, setpoint_accel_mm_s2=None) -> ServoCommand:
        """Pass the set-point through; a measurement, if given, updates the statistics."""
        sp = self._vector('setpoint_mm', setpoint_mm)
        spv = self._vector('setpoint_velocity_mm_s', setpoint_velocity_mm_s)
        if measured_mm is not None:
            self._stats.add(sp - self._vector('measured_mm', measured_mm))
        return ServoCommand(position_mm=sp.copy(), velocity_mm_s=spv.copy())

    def step_one(
        self, setpoint_mm, setpoint_velocity_mm_s, measured_mm=None, setpoint_accel_mm_s2=None
    ) -> tuple[float, float]:
        """step() for a one-axis servo on floats: (position_mm, velocity_mm_s), the same bits,
        without the arrays (a servo node runs this once per tick)."""
        self._one_axis()
        sp = self._scalar('setpoint_mm', setpoint_mm)
        spv = self._scalar('setpoint_velocity_mm_s', setpoint_velocity_mm_s)
        if measured_mm is not None:
            self._stats.add_one(sp - self._scalar('measured_mm', measured_mm))
        return sp, spv


class PidServo(_ServoBase):
    """PID position loop with velocity feed-forward, velocity command output.

    Discrete-time form, tick k (period T_s), e_k = r_k - y_k (set-point minus measured):

        I_k = I_{k-1} + T_s e_k                       (rectangular, backward)
        D_k = (e_k - e_{k-1}) / T_s,  D_0 = 0         (no derivative kick after reset)
        u_k = kff * rdot_k + kp e_k + ki I_k + kd D_k     [mm/s]

    with rdot_k the set-point velocity.  Units: kp 1/s, ki 1/s^2, kd and kff
    dimensionless, I in mm*s.  kff = 1 makes a ramp followed with zero steady error by
    an axis whose velocity loop has unit gain.

    Anti-windup (both optional, per axis):
    * ``integral_limit`` (mm*s): I_k is clamped to [-integral_limit, +integral_limit].
    * ``output_limit_mm_s``: u_k is saturated to [-limit, +limit]; while saturated, the
      integral is frozen (I_k = I_{k-1}) whenever e_k would drive u further into the
      limit (conditional integration), so the integral cannot wind up during a
      saturated transient.  u_k is then recomputed with the frozen I_k and saturated.
    """

    command_interface = 'velocity'  # the plant's drive follows the command (hexa_plant.actuator)

    def __init__(self, n_axes, T_s_s, kp_1_s, ki_1_s2, kd, kff, *, output_limit_mm_s=None, integral_limit=None):
        super().__init__(n_axes)
        self.T_s_s = _number('T_s_s', T_s_s, positive=True)
        self.kp_1_s = _number('kp_1_s', kp_1_s, nonnegative=True)
        self.ki_1_s2 = _number('ki_1_s2', ki_1_s2, nonnegative=True)
        self.kd = _number('kd', kd, nonnegative=True)
        self.kff = _number('kff', kff)
        self.output_limit_mm_s = _number('output_limit_mm_s', output_limit_mm_s, positive=True, allow_none=True)
        self.integral_limit = _number('integral_limit', integral_limit, positive=True, allow_none=True)
        self.reset()

    def reset(self):
        super().reset()
        self._integral = np.zeros(self.n_axes)
        self._previous_error = None
        self._saturated = np.zeros(self.n_axes, dtype=bool)

    @property
    def integral_mm_s(self) -> np.ndarray:
        """Integral state I (mm*s) per axis."""
        return self._integral.copy()

    @property
    def saturated(self) -> np.ndarray:
        """Axes whose command was saturated at the last tick."""
        return self._saturated.copy()

    def _law(self, e, rdot, integral, derivative):
        return self.kff * rdot + self.kp_1_s * e + self.ki_1_s2 * integral + self.kd * derivative

    def step(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None) -> ServoCommand:
        """One servo tick: velocity command from set-point, its velocity, measurement."""
        r = self._vector('setpoint_mm', setpoint_mm)
        rdot = self._vector('setpoint_velocity_mm_s', setpoint_velocity_mm_s)
        y = self._vector('measured_mm', measured_mm)
        e = r - y
        derivative = np.zeros(self.n_axes) if self._previous_error is None else (e - self._previous_error) / self.T_s_s
        integral = self._integral + self.T_s_s * e
        if self.integral_limit is not None:
            integral = np.clip(integral, -self.integral_limit, self.integral_limit)
        u = self._law(e, rdot, integral, derivative)
        saturated = np.zeros(self.n_axes, dtype=bool)
        if self.output_limit_mm_s is not None:
            lim = self.output_limit_mm_s
            saturated = np.abs(u) > lim
            winding = saturated & (np.sign(e) == np.sign(u))
            if np.any(winding):
                integral = np.where(winding, self._integral, integral)
                u = self._law(e, rdot, integral, derivative)
            u = np.clip(u, -lim, lim)
        self._integral = integral
        self._previous_error = e
        self._saturated = saturated
        self._stats.add(e)
        return ServoCommand(position_mm=r.copy(), velocity_mm_s=u)

    def step_one(
        self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None
    ) -> tuple[float, float]:
        """step() for a one-axis servo on floats: (position_mm, velocity_mm_s), the same
        operations in the same order on the same doubles, so the same bits."""
        self._one_axis()
        r = self._scalar('setpoint_mm', setpoint_mm)
        rdot = self._scalar('setpoint_velocity_mm_s', setpoint_velocity_mm_s)
        e = r - self._scalar('measured_mm', measured_mm)
        previous = self._previous_error
        derivative = 0.0 if previous is None else (e - float(previous[0])) / self.T_s_s
        held = float(self._integral[0])
        integral = held + self.T_s_s * e
        if self.integral_limit is not None:
            integral = min(max(integral, -self.integral_limit), self.integral_limit)
        u = self._law(e, rdot, integral, derivative)
        saturated = False
        if self.output_limit_mm_s is not None:
            lim = self.output_limit_mm_s
            saturated = abs(u) > lim
            if saturated and _sign(e) == _sign(u):
                integral = held
                u = self._law(e, rdot, integral, derivative)
            u = min(max(u, -lim), lim)
        self._integral = np.array([integral])
        self._previous_error = np.array([e])
        self._saturated = np.array([saturated])
        self._stats.add_one(e)
        return r, u


def _sign(x: float) -> int:
    """np.sign on a float (0 for 0)."""
    return (x > 0.0) - (x < 0.0)
