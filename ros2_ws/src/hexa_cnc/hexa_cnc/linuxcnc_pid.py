"""LinuxCNC's joint servo: the HAL ``pid`` component and motion's following-error check.

``LinuxCncPid`` is one ``pid.N`` loop per joint (vectorized over axes), updated once per servo
period in the order of ``calc_pid()`` in LinuxCNC's ``src/hal/components/pid.c``:

    error     = command - feedback             (prev_cmd - feedback with error-previous-target)
    error     = clamp(error, maxerror)          (0 = no limit, as for every max* below)
    error     = deadband(error)                 (|error| <= deadband -> 0, else shrunk by it)
    errorI   += error * period                  (only while error * limit_state <= 0: anti-windup)
    errorI    = clamp(errorI, maxerrorI)
    commandv  = (command - prev_cmd) / period   (the command-deriv pin's default dummy signal)
    feedbackv = (feedback - prev_fb) / period
    errorD    = clamp(commandv - feedbackv, maxerrorD)
    cmd_d     = clamp(commandv, maxcmdD)
    cmd_dd    = clamp((cmd_d - cmd_d_prev) / period, maxcmdDD)
    cmd_ddd   = clamp((cmd_dd - cmd_dd_prev) / period, maxcmdDDD)
    output    = bias + Pgain error + Igain errorI + Dgain errorD
                + (FF0 command + FF1 cmd_d + FF2 cmd_dd + FF3 cmd_ddd)
    output    = clamp(output, maxoutput)        (limit_state = +1 / -1 when clamped, else 0)

with period = period_ns * 1e-9 from the servo thread's integer nanoseconds, as pid.c computes it.
The output is a velocity (mm/s) for the joint's drive: ``command_interface = 'velocity'``.

Before the PID, motion's ``process_inputs()`` (``src/emc/motion/control.c``) checks each joint's
following error: ``ferror = pos_cmd - pos_fb`` where pos_cmd is still the command of the previous
servo period (the new one is computed later in the same cycle), against

    ferror_limit = max(FERROR * |vel_cmd| / MAX_VELOCITY, MIN_FERROR)

(``vel_cmd`` the previous period's joint velocity command; ``ferror_limit = MIN_FERROR`` when
MAX_VELOCITY is not given, as control.c does for vel_limit <= 0). ``|ferror| > ferror_limit``
stops the run: ``ControllerAbort('following_error', 'joint N following error')`` in LinuxCNC's own
words, joints numbered from 0 (the lowest such joint, as control.c's joint loop reports it first).

What is not mimicked (docs/controllers.md, "linuxcnc profile: servo"): the enable pin (the loop
is enabled for the whole run), index-enable, auto-tuning and the saturated-time pins; the
command-deriv pin is either its default (differences of the command) or wired to the set-point
velocity (``command_deriv='setpoint'``, as configurations that net ``joint.N.vel-cmd`` to it); the
feedback-deriv pin is always its default. The loop starts as if it had been running disabled
with the machine at rest at its first command (prev_cmd = command, prev_fb = feedback, cmd_d =
cmd_dd = 0), where pid.c's zeros would kick FF1 and D on the first period.

``step_one`` performs the same operations as ``step`` in the same order on Python floats, so it
returns the same bits for one axis.
"""

from __future__ import annotations

import numpy as np

from hexa_cnc.exceptions import ControllerAbort, ServoError
from hexa_cnc.servo import ServoCommand, _ServoBase, law_parameter


def _fail(field: str, what: str) -> ServoError:
    return ServoError(f'{__name__}: {field}: {what}')


def _number(name, value, **checks):
    """A finite float (None when allowed), or ServoError naming the parameter."""
    return law_parameter(__name__, name, value, **checks)


#: What ``command_deriv`` may be: pid.c's default dummy signal, or the set-point velocity wired in.
COMMAND_DERIVS = ('difference', 'setpoint')

# The max* pins: 0 (or None) means no limit, as in pid.c.
_LIMIT_PINS = (
    'max_error_mm',
    'max_error_i_mm_s',
    'max_error_d_mm_s',
    'max_cmd_d_mm_s',
    'max_cmd_dd_mm_s2',
    'max_cmd_ddd_mm_s3',
    'max_output_mm_s',
)


def _limit(x, lim: float):
    """pid.c's ``if (x > lim) x = lim; else if (x < -lim) x = -lim;`` (lim 0: untouched), arrays."""
    if lim == 0.0:
        return x
    return np.where(x > lim, lim, np.where(x < -lim, -lim, x))


def _limit_one(x: float, lim: float) -> float:
    """_limit on a float: the same comparisons."""
    if lim == 0.0:
        return x
    if x > lim:
        return lim
    if x < -lim:
        return -lim
    return x


class LinuxCncPid(_ServoBase):
    """LinuxCNC's ``pid`` HAL component per joint, with motion's following-error abort.

    Parameters (the pid component's pins, in mm and s; every max* 0 or None = no limit):
      p (Pgain, 1/s), i (Igain, 1/s^2), d (Dgain), bias (mm/s), ff0 (1/s), ff1, ff2 (s), ff3 (s^2),
      deadband_mm, max_error_mm (maxerror), max_error_i_mm_s (maxerrorI, mm*s),
      max_error_d_mm_s (maxerrorD), max_cmd_d_mm_s (maxcmdD), max_cmd_dd_mm_s2 (maxcmdDD),
      max_cmd_ddd_mm_s3 (maxcmdDDD), max_output_mm_s (maxoutput),
      error_previous_target (the pin: error against the previous command),
      command_deriv: 'difference' (the pin's default) or 'setpoint' (the set-point velocity).
    Following error (the [JOINT_N] INI keys): ferror_mm (FERROR, LinuxCNC's default 1),
      min_ferror_mm (MIN_FERROR, default FERROR), max_velocity_mm_s (MAX_VELOCITY; None: the limit
      is MIN_FERROR at every speed).
    """

    command_interface = 'velocity'
    uses_acceleration = False  # FF2 differentiates the command, as pid.c does

    def __init__(
        self,
        n_axes,
        T_s_s,
        *,
        p=0.0,
        i=0.0,
        d=0.0,
        bias=0.0,
        ff0=0.0,
        ff1=0.0,
        ff2=0.0,
        ff3=0.0,
        deadband_mm=0.0,
        max_error_mm=0.0,
        max_error_i_mm_s=0.0,
        max_error_d_mm_s=0.0,
        max_cmd_d_mm_s=0.0,
        max_cmd_dd_mm_s2=0.0,
        max_cmd_ddd_mm_s3=0.0,
        max_output_mm_s=0.0,
        error_previous_target=False,
        command_deriv='difference',
        ferror_mm=1.0,
        min_ferror_mm=None,
        max_velocity_mm_s=None,
    ):
        super().__init__(n_axes)
        self.T_s_s = _number('T_s_s', T_s_s, positive=True)
        # pid.c: periodfp = period * 0.000000001 from the thread's period in integer ns
        self.period_ns = int(round(self.T_s_s * 1e9))
        if self.period_ns < 1:
            raise _fail('T_s_s', f'{self.T_s_s!r} s is below one nanosecond')
        self.periodfp = self.period_ns * 0.000000001
        self.periodrecip = 1.0 / self.periodfp
        for name, value in (('p', p), ('i', i), ('d', d), ('bias', bias)):
            setattr(self, name, _number(name, value))
        for name, value in (('ff0', ff0), ('ff1', ff1), ('ff2', ff2), ('ff3', ff3)):
            setattr(self, name, _number(name, value))
        self.deadband_mm = _number('deadband_mm', deadband_mm, nonnegative=True)
        limits = (max_error_mm, max_error_i_mm_s, max_error_d_mm_s, max_cmd_d_mm_s, max_cmd_dd_mm_s2)
        limits += (max_cmd_ddd_mm_s3, max_output_mm_s)
        for name, value in zip(_LIMIT_PINS, limits):
            setattr(self, name, 0.0 if value is None else _number(name, value, nonnegative=True))
        if not isinstance(error_previous_target, (bool, np.bool_)):
            raise _fail('error_previous_target', f'must be true or false, got {error_previous_target!r}')
        self.error_previous_target = bool(error_previous_target)
        if command_deriv not in COMMAND_DERIVS:
            raise _fail('command_deriv', f'{command_deriv!r} is not one of {", ".join(COMMAND_DERIVS)}')
        self.command_deriv = command_deriv
        self.ferror_mm = _number('ferror_mm', ferror_mm, positive=True)
        self.min_ferror_mm = self.ferror_mm if min_ferror_mm is None else _number('min_ferror_mm', min_ferror_mm)
        if self.min_ferror_mm <= 0.0:
            raise _fail('min_ferror_mm', f'must be > 0, got {self.min_ferror_mm!r}')
        self.max_velocity_mm_s = _number('max_velocity_mm_s', max_velocity_mm_s, positive=True, allow_none=True)
        self.reset()

    def reset(self):
        super().reset()
        n = self.n_axes
        self._started = False
        self._error_i = np.zeros(n)
        self._prev_cmd = np.zeros(n)
        self._prev_fb = np.zeros(n)
        self._cmd_d = np.zeros(n)
        self._cmd_dd = np.zeros(n)
        self._cmd_ddd = np.zeros(n)
        self._error_d = np.zeros(n)
        self._limit_state = np.zeros(n)
        self._vel_cmd = np.zeros(n)  # motion's joint vel_cmd of the previous period
        self._ferror = np.zeros(n)
        self._ferror_limit = np.zeros(n)
        self._ferror_high_mark = np.zeros(n)

    # ------------------------------------------------------------------ state, as pid.c's pins
    @property
    def error_i(self) -> np.ndarray:
        """The errorI pin (mm*s)."""
        return self._error_i.copy()

    @property
    def error_d(self) -> np.ndarray:
        """The errorD pin (mm/s)."""
        return self._error_d.copy()

    @property
    def saturated(self) -> np.ndarray:
        """The saturated pin: the output was clamped to maxoutput at the last tick."""
        return self._limit_state != 0.0

    @property
    def joint_ferror_mm(self) -> np.ndarray:
        """The joint.N.f-error (motion) of the last tick: previous command - feedback (mm)."""
        return self._ferror.copy()

    @property
    def joint_ferror_limit_mm(self) -> np.ndarray:
        """The joint.N.f-error-lim (motion) of the last tick (mm)."""
        return self._ferror_limit.copy()

    @property
    def joint_ferror_high_mark_mm(self) -> np.ndarray:
        """The largest |f-error| seen since reset (motion's ferror_high_mark, mm)."""
        return self._ferror_high_mark.copy()

    # ------------------------------------------------------------------ one tick
    def _abort(self, joint: int, value: float, limit: float) -> ControllerAbort:
        return ControllerAbort(
            'following_error', f'joint {joint} following error', axis=joint, value_mm=value, limit_mm=limit
        )

    def step(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None) -> ServoCommand:
        """One servo period: motion's following-error check, then pid.c's update. The velocity
        command (mm/s) in ``velocity_mm_s``; ``position_mm`` repeats the set-point. The
        acceleration is accepted for the seam and not used (FF2 differentiates the command)."""
        command = self._vector('setpoint_mm', setpoint_mm)
        command_v = self._vector('setpoint_velocity_mm_s', setpoint_velocity_mm_s)
        feedback = self._vector('measured_mm', measured_mm)
        if not self._started:  # as if the loop had run disabled with the machine at rest here
            self._prev_cmd, self._prev_fb, self._vel_cmd = command.copy(), feedback.copy(), command_v.copy()
            self._started = True
        # control.c process_inputs(): ferror of the previous period's command
        ferror = self._prev_cmd - feedback
        abs_ferror = np.abs(ferror)
        np.maximum(self._ferror_high_mark, abs_ferror, out=self._ferror_high_mark)
        if self.max_velocity_mm_s is not None:
            limit = self.ferror_mm * np.abs(self._vel_cmd) / self.max_velocity_mm_s
        else:
            limit = np.zeros(self.n_axes)
        limit = np.where(limit < self.min_ferror_mm, self.min_ferror_mm, limit)
        self._ferror, self._ferror_limit = ferror, limit
        raw = command - feedback
        self._stats.add(raw)
        over = abs_ferror > limit
        if over.any():
            j = int(np.argmax(over))
            raise self._abort(j, float(ferror[j]), float(limit[j]))
        # pid.c calc_pid()
        tmp1 = (self._prev_cmd - feedback) if self.error_previous_target else raw
        tmp1 = _limit(tmp1, self.max_error_mm)
        db = self.deadband_mm
        tmp1 = np.where(tmp1 > db, tmp1 - db, np.where(tmp1 < -db, tmp1 + db, 0.0))
        error_i = np.where(tmp1 * self._limit_state <= 0.0, self._error_i + tmp1 * self.periodfp, self._error_i)
        error_i = _limit(error_i, self.max_error_i_mm_s)
        commandvds = (command - self._prev_cmd) * self.periodrecip
        feedbackv = (feedback - self._prev_fb) * self.periodrecip
        commandv = command_v if self.command_deriv == 'setpoint' else commandvds
        error_d = _limit(commandv - feedbackv, self.max_error_d_mm_s)
        tmp2 = self._cmd_d
        cmd_d = _limit(commandv, self.max_cmd_d_mm_s)
        tmp3 = self._cmd_dd
        cmd_dd = _limit((cmd_d - tmp2) * self.periodrecip, self.max_cmd_dd_mm_s2)
        cmd_ddd = _limit((cmd_dd - tmp3) * self.periodrecip, self.max_cmd_ddd_mm_s3)
        out = self.bias + self.p * tmp1 + self.i * error_i + self.d * error_d
        out = out + (command * self.ff0 + cmd_d * self.ff1 + cmd_dd * self.ff2 + cmd_ddd * self.ff3)
        lim = self.max_output_mm_s
        if lim != 0.0:
            self._limit_state = np.where(out > lim, 1.0, np.where(out < -lim, -1.0, 0.0))
            out = np.where(out > lim, lim, np.where(out < -lim, -lim, out))
        self._error_i, self._error_d = error_i, error_d
        self._cmd_d, self._cmd_dd, self._cmd_ddd = cmd_d, cmd_dd, cmd_ddd
        self._prev_cmd, self._prev_fb, self._vel_cmd = command, feedback, command_v
        return ServoCommand(position_mm=command.copy(), velocity_mm_s=out)

    def step_one(
        self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None
    ) -> tuple[float, float]:
        """step() for one axis on floats: (position_mm, velocity_mm_s), the same bits."""
        self._one_axis()
        command = self._scalar('setpoint_mm', setpoint_mm)
        command_v = self._scalar('setpoint_velocity_mm_s', setpoint_velocity_mm_s)
        feedback = self._scalar('measured_mm', measured_mm)
        if not self._started:
            self._prev_cmd, self._prev_fb, self._vel_cmd = (
                np.array([command]),
                np.array([feedback]),
                np.array([command_v]),
            )
            self._started = True
        prev_cmd, prev_fb = float(self._prev_cmd[0]), float(self._prev_fb[0])
        ferror = prev_cmd - feedback
        abs_ferror = abs(ferror)
        if abs_ferror > self._ferror_high_mark[0]:
            self._ferror_high_mark[0] = abs_ferror
        if self.max_velocity_mm_s is not None:
            limit = self.ferror_mm * abs(float(self._vel_cmd[0])) / self.max_velocity_mm_s
        else:
            limit = 0.0
        if limit < self.min_ferror_mm:
            limit = self.min_ferror_mm
        self._ferror, self._ferror_limit = np.array([ferror]), np.array([limit])
        raw = command - feedback
        self._stats.add_one(raw)
        if abs_ferror > limit:
            raise self._abort(0, ferror, limit)
        tmp1 = (prev_cmd - feedback) if self.error_previous_target else raw
        tmp1 = _limit_one(tmp1, self.max_error_mm)
        db = self.deadband_mm
        if tmp1 > db:
            tmp1 = tmp1 - db
        elif tmp1 < -db:
            tmp1 = tmp1 + db
        else:
            tmp1 = 0.0
        limit_state = float(self._limit_state[0])
        error_i = float(self._error_i[0])
        if tmp1 * limit_state <= 0.0:
            error_i = error_i + tmp1 * self.periodfp
        error_i = _limit_one(error_i, self.max_error_i_mm_s)
        commandvds = (command - prev_cmd) * self.periodrecip
        feedbackv = (feedback - prev_fb) * self.periodrecip
        commandv = command_v if self.command_deriv == 'setpoint' else commandvds
        error_d = _limit_one(commandv - feedbackv, self.max_error_d_mm_s)
        tmp2 = float(self._cmd_d[0])
        cmd_d = _limit_one(commandv, self.max_cmd_d_mm_s)
        tmp3 = float(self._cmd_dd[0])
        cmd_dd = _limit_one((cmd_d - tmp2) * self.periodrecip, self.max_cmd_dd_mm_s2)
        cmd_ddd = _limit_one((cmd_dd - tmp3) * self.periodrecip, self.max_cmd_ddd_mm_s3)
        out = self.bias + self.p * tmp1 + self.i * error_i + self.d * error_d
        out = out + (command * self.ff0 + cmd_d * self.ff1 + cmd_dd * self.ff2 + cmd_ddd * self.ff3)
        lim = self.max_output_mm_s
        if lim != 0.0:
            if out > lim:
                out, limit_state = lim, 1.0
            elif out < -lim:
                out, limit_state = -lim, -1.0
            else:
                limit_state = 0.0
            self._limit_state = np.array([limit_state])
        self._error_i, self._error_d = np.array([error_i]), np.array([error_d])
        self._cmd_d, self._cmd_dd, self._cmd_ddd = np.array([cmd_d]), np.array([cmd_dd]), np.array([cmd_ddd])
        self._prev_cmd, self._prev_fb, self._vel_cmd = np.array([command]), np.array([feedback]), np.array([command_v])
        return command, out
