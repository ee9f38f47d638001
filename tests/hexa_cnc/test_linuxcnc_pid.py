"""LinuxCncPid: LinuxCNC's pid component (src/hal/components/pid.c calc_pid) and motion's
following-error abort (src/emc/motion/control.c), against a re-implementation of calc_pid written
here from the C source, hand-computed steps, and a first-order axis too slow to follow."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexa_cnc.exceptions import ControllerAbort, ServoError
from hexa_cnc.linuxcnc_pid import LinuxCncPid

T_S = 0.001


class PidC:
    """Oracle: one pid.N loop, line by line as calc_pid() in pid.c (enable = 1, no index, no
    auto-tune), on Python floats; prev_cmd / prev_fb start at the first command and feedback
    (the loop ran disabled at rest before), every other state at 0 as hal_malloc leaves it."""

    def __init__(self, period_ns, **pins):
        self.periodfp = period_ns * 0.000000001
        self.periodrecip = 1.0 / self.periodfp
        self.pin = dict(
            pgain=0.0,
            igain=0.0,
            dgain=0.0,
            bias=0.0,
            ff0gain=0.0,
            ff1gain=0.0,
            ff2gain=0.0,
            ff3gain=0.0,
            deadband=0.0,
            maxerror=0.0,
            maxerror_i=0.0,
            maxerror_d=0.0,
            maxcmd_d=0.0,
            maxcmd_dd=0.0,
            maxcmd_ddd=0.0,
            maxoutput=0.0,
            error_previous_target=False,
            commandv_connected=False,
        )
        self.pin.update(pins)
        self.error_i = self.error_d = self.cmd_d = self.cmd_dd = self.cmd_ddd = self.limit_state = 0.0
        self.prev_cmd = self.prev_fb = None

    def calc(self, command, feedback, commandv_pin=0.0):
        g = self.pin
        if self.prev_cmd is None:
            self.prev_cmd, self.prev_fb = command, feedback
        tmp1 = (self.prev_cmd - feedback) if g['error_previous_target'] else (command - feedback)
        if g['maxerror'] != 0.0:
            if tmp1 > g['maxerror']:
                tmp1 = g['maxerror']
            elif tmp1 < -g['maxerror']:
                tmp1 = -g['maxerror']
        if tmp1 > g['deadband']:
            tmp1 -= g['deadband']
        elif tmp1 < -g['deadband']:
            tmp1 += g['deadband']
        else:
            tmp1 = 0
        if (tmp1 * self.limit_state) <= 0.0:
            self.error_i = self.error_i + tmp1 * self.periodfp
        if g['maxerror_i'] != 0.0:
            if self.error_i > g['maxerror_i']:
                self.error_i = g['maxerror_i']
            elif self.error_i < -g['maxerror_i']:
                self.error_i = -g['maxerror_i']
        commandvds = (command - self.prev_cmd) * self.periodrecip
        feedbackvds = (feedback - self.prev_fb) * self.periodrecip
        commandv = commandv_pin if g['commandv_connected'] else commandvds
        feedbackv = feedbackvds
        self.error_d = commandv - feedbackv
        if g['maxerror_d'] != 0.0:
            if self.error_d > g['maxerror_d']:
                self.error_d = g['maxerror_d']
            elif self.error_d < -g['maxerror_d']:
                self.error_d = -g['maxerror_d']
        tmp2 = self.cmd_d
        self.cmd_d = commandv
        self.prev_cmd, self.prev_fb = command, feedback
        if g['maxcmd_d'] != 0.0:
            if self.cmd_d > g['maxcmd_d']:
                self.cmd_d = g['maxcmd_d']
            elif self.cmd_d < -g['maxcmd_d']:
                self.cmd_d = -g['maxcmd_d']
        tmp3 = self.cmd_dd
        self.cmd_dd = (self.cmd_d - tmp2) * self.periodrecip
        if g['maxcmd_dd'] != 0.0:
            if self.cmd_dd > g['maxcmd_dd']:
                self.cmd_dd = g['maxcmd_dd']
            elif self.cmd_dd < -g['maxcmd_dd']:
                self.cmd_dd = -g['maxcmd_dd']
        self.cmd_ddd = (self.cmd_dd - tmp3) * self.periodrecip
        if g['maxcmd_ddd'] != 0.0:
            if self.cmd_ddd > g['maxcmd_ddd']:
                self.cmd_ddd = g['maxcmd_ddd']
            elif self.cmd_ddd < -g['maxcmd_ddd']:
                self.cmd_ddd = -g['maxcmd_ddd']
        tmp1 = g['bias'] + g['pgain'] * tmp1 + g['igain'] * self.error_i + g['dgain'] * self.error_d
        tmp1 += (
            command * g['ff0gain']
            + self.cmd_d * g['ff1gain']
            + self.cmd_dd * g['ff2gain']
            + self.cmd_ddd * g['ff3gain']
        )
        if g['maxoutput'] != 0.0:
            if tmp1 > g['maxoutput']:
                tmp1 = g['maxoutput']
                self.limit_state = 1.0
            elif tmp1 < -g['maxoutput']:
                tmp1 = -g['maxoutput']
                self.limit_state = -1.0
            else:
                self.limit_state = 0.0
        return tmp1


# the law's parameter -> the oracle's pin
PIN = {
    'p': 'pgain',
    'i': 'igain',
    'd': 'dgain',
    'bias': 'bias',
    'ff0': 'ff0gain',
    'ff1': 'ff1gain',
    'ff2': 'ff2gain',
    'ff3': 'ff3gain',
    'deadband_mm': 'deadband',
    'max_error_mm': 'maxerror',
    'max_error_i_mm_s': 'maxerror_i',
    'max_error_d_mm_s': 'maxerror_d',
    'max_cmd_d_mm_s': 'maxcmd_d',
    'max_cmd_dd_mm_s2': 'maxcmd_dd',
    'max_cmd_ddd_mm_s3': 'maxcmd_ddd',
    'max_output_mm_s': 'maxoutput',
    'error_previous_target': 'error_previous_target',
}
NO_FERROR = dict(ferror_mm=1e9)  # these tests exercise the PID alone


def oracle_for(params, command_deriv='difference'):
    pins = {PIN[k]: v for k, v in params.items() if k in PIN}
    return PidC(round(T_S * 1e9), commandv_connected=command_deriv == 'setpoint', **pins)


def signals(n, n_axes, seed):
    """Commands with ramps and bends, feedback lagging with noise, velocities: (n, n_axes) each."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T_S
    cmd = np.stack([a * np.sin(w * t) + b * t for a, w, b in rng.uniform([1, 5, -20], [10, 40, 20], (n_axes, 3))], 1)
    fb = np.vstack([cmd[:1], cmd[:-1]]) + rng.normal(0.0, 0.02, cmd.shape)
    vel = np.gradient(cmd, T_S, axis=0)
    return cmd, vel, fb


FULL = dict(
    p=120.0,
    i=900.0,
    d=0.4,
    bias=0.3,
    ff0=0.05,
    ff1=1.0,
    ff2=0.002,
    ff3=1e-6,
    deadband_mm=0.003,
    max_error_mm=0.05,
    max_error_i_mm_s=0.01,
    max_error_d_mm_s=200.0,
    max_cmd_d_mm_s=150.0,
    max_cmd_dd_mm_s2=5e4,
    max_cmd_ddd_mm_s3=1e7,
    max_output_mm_s=160.0,
)


@pytest.mark.parametrize('command_deriv', ['difference', 'setpoint'])
@pytest.mark.parametrize('error_previous_target', [False, True])
def test_step_matches_calc_pid_with_every_pin(command_deriv, error_previous_target):
    params = dict(FULL, error_previous_target=error_previous_target)
    cmd, vel, fb = signals(600, 3, seed=1)
    law = LinuxCncPid(3, T_S, command_deriv=command_deriv, **params, **NO_FERROR)
    oracles = [oracle_for(params, command_deriv) for _ in range(3)]
    saturated = 0
    for k in range(cmd.shape[0]):
        out = law.step(cmd[k], vel[k], fb[k]).velocity_mm_s
        want = [o.calc(cmd[k, j], fb[k, j], vel[k, j]) for j, o in enumerate(oracles)]
        np.testing.assert_allclose(out, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))
        saturated += int(law.saturated.any())
    assert saturated > 0  # the output limit was exercised


@settings(max_examples=40, deadline=None)
@given(
    gains=st.fixed_dictionaries(
        {k: st.floats(0.0, hi) for k, hi in (('p', 500.0), ('i', 5e3), ('d', 2.0), ('ff1', 1.5), ('ff2', 0.01))}
    ),
    limits=st.fixed_dictionaries(
        {
            'deadband_mm': st.sampled_from([0.0, 0.001, 0.01]),
            'max_output_mm_s': st.sampled_from([0.0, 50.0, 400.0]),
            'max_error_i_mm_s': st.sampled_from([0.0, 0.001]),
        }
    ),
    seed=st.integers(0, 1000),
)
def test_step_one_and_step_give_calc_pid_bits(gains, limits, seed):
    params = dict(gains, **limits)
    cmd, vel, fb = signals(200, 1, seed)
    vector, one = LinuxCncPid(1, T_S, **params, **NO_FERROR), LinuxCncPid(1, T_S, **params, **NO_FERROR)
    oracle = oracle_for(params)
    for k in range(cmd.shape[0]):
        a = vector.step(cmd[k], vel[k], fb[k]).velocity_mm_s[0]
        pos, b = one.step_one(float(cmd[k, 0]), float(vel[k, 0]), float(fb[k, 0]))
        assert a == b and pos == cmd[k, 0]  # the same bits
        want = oracle.calc(float(cmd[k, 0]), float(fb[k, 0]))
        assert abs(a - want) <= 1e-12 * max(1.0, abs(want))


def test_deadband_by_hand():
    law = LinuxCncPid(3, T_S, p=10.0, deadband_mm=0.1, **NO_FERROR)
    # errors 0.3, 0.05, -0.25 at rest (no command change): P (e -+ deadband), 0 inside it
    out = law.step([0.3, 0.05, -0.25], [0, 0, 0], [0.0, 0.0, 0.0]).velocity_mm_s
    np.testing.assert_allclose(out, [2.0, 0.0, -1.5], rtol=0, atol=1e-12)


def test_output_limit_and_no_windup_by_hand():
    # I only: errorI grows by e*T while the output is inside maxoutput, not while clamped
    law = LinuxCncPid(1, T_S, p=1000.0, i=1000.0, max_output_mm_s=5.0, **NO_FERROR)
    out = law.step([0.01], [0.0], [0.0]).velocity_mm_s[0]  # 1000*0.01 + 1000*1e-5 = 10.01 -> 5
    assert out == 5.0 and law.saturated[0]
    assert law.error_i[0] == pytest.approx(1e-5, abs=1e-18)
    law.step([0.01], [0.0], [0.0])  # still clamped, error the same sign: errorI frozen
    assert law.error_i[0] == pytest.approx(1e-5, abs=1e-18)
    out = law.step([0.0], [0.0], [0.002]).velocity_mm_s[0]  # error -0.002 opposes the limit: integrates
    assert law.error_i[0] == pytest.approx(1e-5 - 2e-6, abs=1e-18)
    # -0.002*1000 + 8e-6*1000 + D 0 (commandv - feedbackv = (-0.01 - 0.002)/T = -12 times d = 0)
    assert out == pytest.approx(-2.0 + 0.008, abs=1e-12) and not law.saturated[0]


def test_ff2_is_the_second_difference_of_the_command():
    # x = a t^2 / 2: from the third tick on cmd_dd = a exactly (to rounding), so output = FF2 a
    a, ff2 = 2000.0, 0.003
    law = LinuxCncPid(1, T_S, ff2=ff2, **NO_FERROR)
    outs = []
    for k in range(10):
        x = 0.5 * a * (k * T_S) ** 2
        outs.append(law.step([x], [a * k * T_S], [x]).velocity_mm_s[0])
    assert outs[0] == 0.0
    np.testing.assert_allclose(outs[2:], ff2 * a, rtol=1e-9)
    # FF1 alone on the same parabola: the backward difference a (k - 1/2) T
    law = LinuxCncPid(1, T_S, ff1=1.0, **NO_FERROR)
    for k in range(6):
        x = 0.5 * a * (k * T_S) ** 2
        out = law.step([x], [0.0], [x]).velocity_mm_s[0]
    assert out == pytest.approx(a * (5 - 0.5) * T_S, rel=1e-9)


def test_ff0_bias_and_setpoint_command_deriv():
    law = LinuxCncPid(1, T_S, ff0=0.5, bias=0.25, ff1=1.0, command_deriv='setpoint', **NO_FERROR)
    out = law.step([4.0], [7.0], [4.0]).velocity_mm_s[0]
    assert out == pytest.approx(0.25 + 0.5 * 4.0 + 7.0, abs=1e-12)


# ---------------------------------------------------------------------- following error
class SlowAxis:
    """Oracle axis: the velocity follows the command with a first-order lag tau, saturated at
    v_max (a drive too weak for the program); position integrates it (explicit Euler)."""

    def __init__(self, x0, tau, v_max):
        self.x, self.v = np.array(x0, dtype=float), np.zeros(len(x0))
        self.tau, self.v_max = tau, np.asarray(v_max, dtype=float)

    def advance(self, u):
        self.v = self.v + (np.clip(u, -self.v_max, self.v_max) - self.v) * (T_S / self.tau)
        self.x = self.x + self.v * T_S


def test_following_error_aborts_on_the_axis_too_slow():
    n = 6
    speed = 100.0  # mm/s ramp on every joint
    axis = SlowAxis(np.zeros(n), tau=0.01, v_max=[500, 500, 60, 500, 500, 500])  # joint 2 tops at 60 mm/s
    ferror, min_ferror, v_limit = 1.0, 0.05, 200.0
    law = LinuxCncPid(n, T_S, p=200.0, ff1=1.0, ferror_mm=ferror, min_ferror_mm=min_ferror, max_velocity_mm_s=v_limit)
    prev_cmd, prev_v = np.zeros(n), np.zeros(n)
    with pytest.raises(ControllerAbort) as info:
        for k in range(5000):
            v = speed * min(1.0, k * T_S / 0.05)  # a 50 ms acceleration, then cruise
            cmd = prev_cmd + v * T_S
            # the test's own LinuxCNC rule, on the previous period's command and velocity
            limit = max(ferror * abs(prev_v[2]) / v_limit, min_ferror)
            tick_error = prev_cmd[2] - axis.x[2]
            u = law.step(cmd, np.full(n, v), axis.x).velocity_mm_s
            assert abs(tick_error) <= limit  # no abort before the limit is crossed
            axis.advance(u)
            prev_cmd, prev_v = cmd, np.full(n, v)
    abort = info.value
    assert abort.code == 'following_error'
    assert abort.message == 'joint 2 following error' and abort.axis == 2
    limit = max(ferror * abs(prev_v[2]) / v_limit, min_ferror)
    assert abort.limit_mm == pytest.approx(limit, rel=1e-12)
    assert abs(abort.value_mm) > abort.limit_mm
    assert abort.value_mm == pytest.approx(prev_cmd[2] - axis.x[2], rel=1e-12)
    # the limit scaled by the velocity command (FERROR |v| / MAX_VELOCITY), above MIN_FERROR, at
    # most 1.0 * 100 / 200 = 0.5 mm; joint 2 falls behind at ~ (v - 60) mm/s once v passes 60 mm/s
    assert min_ferror < abort.limit_mm <= 0.5 and abort.limit_mm == pytest.approx(ferror * prev_v[2] / v_limit)
    assert 30 < k < 100
    # the other joints follow within their limit all along
    assert np.all(law.joint_ferror_high_mark_mm[[0, 1, 3, 4, 5]] < 0.5)


def test_following_error_limit_without_max_velocity_is_min_ferror():
    law = LinuxCncPid(1, T_S, ff1=1.0, ferror_mm=2.0, min_ferror_mm=0.2)
    law.step([0.0], [0.0], [0.0])
    law.step([0.1], [100.0], [0.0])  # ferror of the previous command 0 - 0
    assert law.joint_ferror_limit_mm[0] == 0.2
    law.step([0.2], [100.0], [-0.1])  # 0.1 - (-0.1) = 0.2: not above the limit
    with pytest.raises(ControllerAbort, match='joint 0 following error'):
        law.step([0.3], [100.0], [-0.1000001])  # 0.2000001 > 0.2


def test_min_ferror_defaults_to_ferror_as_linuxcnc_ini():
    law = LinuxCncPid(2, T_S, ferror_mm=0.7)
    assert law.min_ferror_mm == 0.7 and law.max_velocity_mm_s is None


@pytest.mark.parametrize(
    'kwargs, field',
    [
        (dict(p=math.nan), 'p'),
        (dict(deadband_mm=-1.0), 'deadband_mm'),
        (dict(max_output_mm_s=-3.0), 'max_output_mm_s'),
        (dict(command_deriv='encoder'), 'command_deriv'),
        (dict(ferror_mm=0.0), 'ferror_mm'),
        (dict(min_ferror_mm=-0.1), 'min_ferror_mm'),
        (dict(error_previous_target='yes'), 'error_previous_target'),
    ],
)
def test_bad_parameters_are_one_line_servo_errors(kwargs, field):
    with pytest.raises(ServoError, match=f'linuxcnc_pid: {field}:'):
        LinuxCncPid(1, T_S, **kwargs)


def test_reset_starts_over():
    law = LinuxCncPid(1, T_S, p=10.0, i=100.0, ff1=1.0, **NO_FERROR)
    first = [law.step([x], [0.0], [0.0]).velocity_mm_s[0] for x in (0.0, 0.1, 0.3)]
    law.reset()
    again = [law.step([x], [0.0], [0.0]).velocity_mm_s[0] for x in (0.0, 0.1, 0.3)]
    assert first == again and law.n_steps == 3
