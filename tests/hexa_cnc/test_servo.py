"""Servos: ideal pass-through, PID discrete law, convergence on a first-order axis,
feed-forward on a ramp, anti-windup, following-error statistics."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hexa_cnc.exceptions import ServoError
from hexa_cnc.servo import IdealServo, PidServo, ServoCommand

T_S = 0.001
TAU_V = 0.005  # velocity-loop time constant of the test axis
KP = 50.0  # with TAU_V: closed loop s^2 TAU_V + s + KP, critically damped


class FirstOrderAxis:
    """Test oracle, not the plant's model: velocity follows the command through a
    first-order lag (time constant tau), position integrates velocity; exact
    zero-order-hold discretization over one servo period."""

    def __init__(self, n_axes, tau=TAU_V, T_s=T_S, x0=0.0):
        self.x = np.full(n_axes, x0, dtype=float)
        self.v = np.zeros(n_axes)
        self.a = np.exp(-T_s / tau)
        self.tau, self.T_s = tau, T_s

    def advance(self, u):
        self.x = self.x + u * self.T_s + (self.v - u) * self.tau * (1.0 - self.a)
        self.v = u + (self.v - u) * self.a


def run(servo, r_of_k, rdot_of_k, n_steps, n_axes=1):
    axis = FirstOrderAxis(n_axes)
    errors, commands = [], []
    for k in range(n_steps):
        r, rdot = r_of_k(k), rdot_of_k(k)
        cmd = servo.step(r, rdot, axis.x)
        errors.append(r - axis.x)
        commands.append(cmd.velocity_mm_s)
        axis.advance(cmd.velocity_mm_s)
    return np.array(errors), np.array(commands)


def const(value, n_axes=1):
    return lambda k: np.full(n_axes, value)


def test_ideal_servo_returns_setpoint_exactly():
    rng = np.random.default_rng(0)
    servo = IdealServo(6)
    for _ in range(20):
        sp, spv = rng.uniform(600, 1400, 6), rng.uniform(-500, 500, 6)
        cmd = servo.step(sp, spv, sp + rng.normal(0, 1e-3, 6))
        assert isinstance(cmd, ServoCommand)
        assert_array_equal(cmd.position_mm, sp)
        assert_array_equal(cmd.velocity_mm_s, spv)
    cmd = IdealServo(1).step([1000.0], [3.0])  # measurement is optional in ideal mode
    assert_array_equal(cmd.position_mm, [1000.0])


def test_following_error_statistics():
    rng = np.random.default_rng(1)
    sp = rng.uniform(600, 1400, (50, 6))
    meas = sp + rng.normal(0.0, 0.01, (50, 6))
    for servo in (IdealServo(6), PidServo(6, T_S, KP, 10.0, 0.01, 1.0)):
        for k in range(50):
            servo.step(sp[k], np.zeros(6), meas[k])
        e = sp - meas
        assert servo.n_steps == 50
        assert_allclose(servo.following_error_max_mm, np.abs(e).max(axis=0), rtol=1e-15)
        assert_allclose(servo.following_error_rms_mm, np.sqrt((e**2).mean(axis=0)), rtol=1e-12)
        assert_allclose(servo.following_error_mm, e[-1], rtol=1e-15)
        servo.reset()
        assert servo.n_steps == 0
        assert_array_equal(servo.following_error_max_mm, np.zeros(6))
        assert_array_equal(servo.following_error_rms_mm, np.zeros(6))


def test_pid_discrete_law_by_hand():
    kp, ki, kd, kff = 40.0, 300.0, 0.02, 0.8
    servo = PidServo(1, T_S, kp, ki, kd, kff)
    c1 = servo.step([1.0], [10.0], [0.2])  # e1 = 0.8, I1 = T e1, D1 = 0 (no kick)
    e1 = 0.8
    assert_allclose(c1.velocity_mm_s, [kff * 10 + kp * e1 + ki * T_S * e1], rtol=1e-14)
    assert_array_equal(c1.position_mm, [1.0])
    c2 = servo.step([1.5], [-4.0], [0.9])  # e2 = 0.6, I2 = T (e1 + e2), D2 = (e2-e1)/T
    e2 = 0.6
    expected = kff * -4 + kp * e2 + ki * T_S * (e1 + e2) + kd * (e2 - e1) / T_S
    assert_allclose(c2.velocity_mm_s, [expected], rtol=1e-12)
    assert_allclose(servo.integral_mm_s, [T_S * (e1 + e2)], rtol=1e-14)


@pytest.mark.parametrize('ki', [0.0, 100.0, 200.0])
def test_pid_step_converges_on_first_order_axis(ki):
    servo = PidServo(1, T_S, KP, ki, 0.0, 0.0)
    e, u = run(servo, const(1.0), const(0.0), 4000)
    assert abs(e[-1, 0]) < 2e-5
    assert np.abs(e[-100:, 0]).max() < 2e-5
    if ki == 0.0:  # critically damped P loop: essentially no overshoot, exact settle
        assert e.min() > -1e-5
        assert abs(e[-1, 0]) < 1e-12
    assert e[0, 0] == 1.0


def test_feed_forward_removes_ramp_following_error():
    v = 100.0  # mm/s
    ramp = lambda k: np.array([v * k * T_S])  # noqa: E731
    vel = const(v)
    e_fb, _ = run(PidServo(1, T_S, KP, 0.0, 0.0, 0.0), ramp, vel, 2000)
    e_ff, _ = run(PidServo(1, T_S, KP, 0.0, 0.0, 1.0), ramp, vel, 2000)
    steady_fb = np.abs(e_fb[-500:, 0]).max()
    steady_ff = np.abs(e_ff[-500:, 0]).max()
    # type-1 loop: steady ramp error is exactly v / kp without feed-forward
    assert_allclose(e_fb[-500:, 0], v / KP, rtol=1e-9)
    assert steady_ff < 1e-9
    assert steady_ff < 1e-6 * steady_fb


def naive_saturated_pi(kp, ki, limit):
    """Reference without anti-windup: integrates whatever the saturation does."""
    state = {'I': 0.0}

    class Naive:
        def step(self, r, rdot, y):
            e = r - y
            state['I'] = state['I'] + T_S * e
            u = np.clip(kp * e + ki * state['I'], -limit, limit)
            return ServoCommand(position_mm=r, velocity_mm_s=u)

    return Naive()


def test_anti_windup_limits_overshoot_under_saturation():
    kp, ki, limit = KP, 500.0, 20.0
    servo = PidServo(1, T_S, kp, ki, 0.0, 0.0, output_limit_mm_s=limit)
    e_aw, u_aw = run(servo, const(10.0), const(0.0), 5000)
    e_nv, _ = run(naive_saturated_pi(kp, ki, limit), const(10.0), const(0.0), 5000)
    assert np.abs(u_aw).max() <= limit
    assert np.all(np.abs(u_aw[:400]) == limit)  # 10 mm at 20 mm/s: saturated ~0.5 s
    overshoot_aw, overshoot_nv = -e_aw.min(), -e_nv.min()
    assert overshoot_nv > 5.0  # windup: several mm past the target
    assert overshoot_aw < 0.1
    assert abs(e_aw[-1, 0]) < 1e-6


def test_integral_limit_clamps_state():
    servo = PidServo(2, T_S, 1.0, 1.0, 0.0, 0.0, integral_limit=0.05)
    for _ in range(200):
        servo.step([1.0, -1.0], [0.0, 0.0], [0.0, 0.0])  # e = +-1 forever
    assert_allclose(servo.integral_mm_s, [0.05, -0.05], rtol=0, atol=0)


def test_vectorized_axes_match_independent_servos():
    rng = np.random.default_rng(5)
    r = rng.uniform(0, 5, (300, 3))
    y = r + rng.normal(0, 0.1, (300, 3))
    rd = rng.normal(0, 50, (300, 3))
    many = PidServo(3, T_S, KP, 80.0, 0.01, 1.0, output_limit_mm_s=60.0)
    single = [PidServo(1, T_S, KP, 80.0, 0.01, 1.0, output_limit_mm_s=60.0) for _ in range(3)]
    for k in range(300):
        u = many.step(r[k], rd[k], y[k]).velocity_mm_s
        for i in range(3):
            assert u[i] == single[i].step(r[k, i : i + 1], rd[k, i : i + 1], y[k, i : i + 1]).velocity_mm_s[0]


def test_reset_restores_initial_behaviour():
    servo = PidServo(1, T_S, KP, 100.0, 0.01, 0.5)
    first, _ = run(servo, const(1.0), const(0.0), 300)
    servo.reset()
    assert_array_equal(servo.integral_mm_s, [0.0])
    second, _ = run(servo, const(1.0), const(0.0), 300)
    assert_array_equal(first, second)


@pytest.mark.parametrize(
    'make, field',
    [
        (lambda: PidServo(0, T_S, 1, 0, 0, 0), 'n_axes'),
        (lambda: PidServo(1, 0.0, 1, 0, 0, 0), 'T_s_s'),
        (lambda: PidServo(1, T_S, -1, 0, 0, 0), 'kp_1_s'),
        (lambda: PidServo(1, T_S, 1, float('nan'), 0, 0), 'ki_1_s2'),
        (lambda: PidServo(1, T_S, 1, 0, 0, 0, output_limit_mm_s=0.0), 'output_limit_mm_s'),
        (lambda: PidServo(1, T_S, 1, 0, 0, 0, integral_limit=-1.0), 'integral_limit'),
        (lambda: PidServo(2, T_S, 1, 0, 0, 0).step([1.0], [0.0, 0.0], [0.0, 0.0]), 'setpoint_mm'),
        (lambda: IdealServo(1).step([1.0], [np.inf]), 'setpoint_velocity_mm_s'),
        (lambda: PidServo(1, T_S, 1, 0, 0, 0).step([1.0], [0.0], None), 'measured_mm'),
    ],
)
def test_bad_input_raises_one_line_error(make, field):
    with pytest.raises(ServoError) as info:
        make()
    assert str(info.value).startswith(f'hexa_cnc.servo: {field}: ')
    assert '\n' not in str(info.value)


def _twin_runs(make, n_steps, seed):
    """The same servo twice, one by step() on arrays, one by step_one() on floats, fed the
    same random set-points and measurements (large errors so that limits bind)."""
    rng = np.random.default_rng(seed)
    by_array, by_float = make(), make()
    for _ in range(n_steps):
        r, rdot, y = rng.normal(0.0, 5.0), rng.normal(0.0, 200.0), rng.normal(0.0, 5.0)
        if rng.random() < 0.1:
            y = r  # e == 0: np.sign's zero case
        cmd = by_array.step(np.array([r]), np.array([rdot]), np.array([y]))
        got = by_float.step_one(r, rdot, y)
        assert (got[0], got[1]) == (cmd.position_mm[0], cmd.velocity_mm_s[0])
        assert type(got[0]) is float and type(got[1]) is float
    return by_array, by_float


@pytest.mark.parametrize(
    'limits',
    [{}, {'output_limit_mm_s': 150.0}, {'integral_limit': 0.002}, {'output_limit_mm_s': 80.0, 'integral_limit': 0.01}],
)
def test_pid_step_one_is_step_bit_for_bit(limits):
    a, b = _twin_runs(lambda: PidServo(1, T_S, 40.0, 900.0, 0.02, 1.0, **limits), 400, seed=7)
    assert_array_equal(b.integral_mm_s, a.integral_mm_s)
    assert_array_equal(b.saturated, a.saturated)
    assert (a.saturated.any() or 'output_limit_mm_s' not in limits) and b.n_steps == 400
    assert_array_equal(b.following_error_max_mm, a.following_error_max_mm)
    assert_array_equal(b.following_error_rms_mm, a.following_error_rms_mm)
    assert_array_equal(b.following_error_mm, a.following_error_mm)


def test_ideal_step_one_is_step_bit_for_bit():
    a, b = _twin_runs(lambda: IdealServo(1), 300, seed=11)
    assert_array_equal(b.following_error_rms_mm, a.following_error_rms_mm)
    assert_array_equal(b.following_error_max_mm, a.following_error_max_mm)
    assert IdealServo(1).step_one(2.5, -1.0) == (2.5, -1.0)


@pytest.mark.parametrize('make', [lambda: IdealServo(1), lambda: PidServo(1, T_S, KP, 0.0, 0.0, 1.0)])
def test_step_one_rejects_what_step_rejects(make):
    with pytest.raises(ServoError, match='measured_mm: contains a non-finite value'):
        make().step_one(1.0, 0.0, float('nan'))
    with pytest.raises(ServoError, match='setpoint_mm: is not numeric'):
        make().step_one('x', 0.0, 1.0)
    with pytest.raises(ServoError, match='n_axes: step_one drives one axis, this servo has 2'):
        IdealServo(2).step_one(1.0, 0.0)
