"""The axis models of a velocity command interface (hexa_plant.actuator), each against an oracle
that shares none of its code: the second order against scipy's ODE solver and the closed loop
against scipy.signal.dlsim, the first order against the old AxisModel formulas written out here."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import solve_ivp
from scipy.signal import dlsim

from hexa_cnc.servo import PidServo
from hexa_plant.actuator import (
    AxisLimits,
    AxisModel,
    SecondOrderAxisModel,
    make_axis_model,
    second_order_matrices,
    velocity_loop_radius,
)
from hexa_plant.config import load_machine
from hexa_plant.errors import ErrorDraws, ErrorModel
from hexa_plant.kinematics import ikp
from hexa_plant.plant_model import Plant

T_S = 0.001
SECOND = AxisLimits(axis_model='second_order')


@pytest.fixture(scope='module')
def machine():
    return load_machine('paper')


def _oracle(limits: AxisLimits, T_s, u, x0):
    """The two-mass ODE in its own coordinates (x_m, v_m, x_l, v_l) (mm, mm/s), integrated tick by
    tick by DOP853 with the velocity loop's force held over each tick: (load (m,), motor (m,))."""
    m_m, m_l = limits.motor_mass_kg, limits.load_mass_kg
    k, c = limits.stiffness_N_per_um * 1e6, limits.damping_Ns_per_m  # kg/s², kg/s: SI and mm alike
    f_max = (m_m + m_l) * limits.a_max_mm_s2

    def rhs(_t, z, f):
        x_m, v_m, x_l, v_l = z
        spring = k * (x_m - x_l) + c * (v_m - v_l)
        return [v_m, (f - spring) / m_m, v_l, spring / m_l]

    z = np.array([x0, 0.0, x0, 0.0])
    load, motor = [], []
    for uk in u:
        command = np.clip(uk, -limits.v_max_mm_s, limits.v_max_mm_s)
        f = np.clip(limits.velocity_gain_Ns_per_m * (command - z[1]), -f_max, f_max)
        sol = solve_ivp(rhs, (0.0, T_s), z, method='DOP853', args=(f,), rtol=1e-12, atol=1e-13)
        z = sol.y[:, -1]
        load.append(z[2])
        motor.append(z[0])
    return np.array(load), np.array(motor)


def _commands(n):
    """Per axis: a step inside the force limit, a step that saturates it, a ramp, a step beyond the
    velocity limit, a negative step, a command that reverses."""
    k = np.arange(n)
    return np.column_stack(
        [
            np.full(n, 20.0),
            np.full(n, 400.0),
            0.5 * k,
            np.full(n, 3000.0),
            np.full(n, -150.0),
            np.where(k < n // 2, 100.0, -100.0),
        ]
    )


def test_second_order_matches_the_ode_solver_on_steps_and_ramps():
    n = 300
    u = _commands(n)
    x0 = np.array([1469.55, 1469.54, 1469.60, 1469.54, 1469.55, 1469.54])
    axes = SecondOrderAxisModel(SECOND, T_S, x0)
    load, motor = axes.move(u)
    for i in range(6):
        ref_load, ref_motor = _oracle(SECOND, T_S, u[:, i], x0[i])
        # the exact discretisation against a 12-digit ODE solution: 1e-9 mm is ~1e-12 of the legs
        assert_allclose(load[:, i], ref_load, rtol=0, atol=1e-9, err_msg=f'axis {i} load')
        assert_allclose(motor[:, i], ref_motor, rtol=0, atol=1e-9, err_msg=f'axis {i} motor')
    # the screw deflects (what a first-order model cannot show): µm under the saturated force
    deflection = motor - load
    assert 5e-3 < np.abs(deflection[:, 1]).max() < 2e-2
    # velocity limit: axis 3 ends at v_max, not at its 3000 mm/s command
    assert_allclose(axes.velocity_mm_s[3], SECOND.v_max_mm_s, rtol=1e-9)


def test_second_order_stack_equals_tick_by_tick():
    u = _commands(50)
    a = SecondOrderAxisModel(SECOND, T_S, np.zeros(6))
    b = SecondOrderAxisModel(SECOND, T_S, np.zeros(6))
    load, motor = a.move(u)
    for j in range(len(u)):
        lj, mj = b.move(u[j])
        assert_array_equal(lj[0], load[j])
        assert_array_equal(mj[0], motor[j])


def test_second_order_steady_state_gain_is_one_and_the_screw_unloads():
    """No friction and no external force: at constant command the motor force is zero, so the
    velocity is the command (unit DC gain) and the spring holds no deflection."""
    axes = SecondOrderAxisModel(SECOND, T_S, np.zeros(6))
    u = np.array([1.0, 10.0, 50.0, -75.0, 250.0, 1999.0])
    axes.move(np.tile(u, (3000, 1)))
    assert_allclose(axes.velocity_mm_s, u, rtol=1e-9)
    assert_allclose(axes.motor_velocity_mm_s, u, rtol=1e-9)
    assert_allclose(axes.motor_mm - axes.length_mm, 0.0, atol=1e-12)
    before = axes.length_mm
    axes.move(u)
    assert_allclose(axes.length_mm - before, u * T_S, rtol=1e-9)
    # the same gain from the matrices: (I - Phi_cl)^-1 Gamma K_v on the velocity states
    Phi, Gamma = second_order_matrices(SECOND, T_S)
    K = SECOND.velocity_gain_Ns_per_m
    closed = Phi[1:, 1:] - np.outer(Gamma[1:], [0.0, K, 0.0])
    gain = np.linalg.solve(np.eye(3) - closed, Gamma[1:] * K)
    assert_allclose(gain, [0.0, 1.0, 1.0], atol=1e-9)


def test_second_order_matrices_are_the_exponential_of_the_model():
    """Phi = expm(A T), checked against its defining series property: Phi(2T) = Phi(T)^2, and the
    Gamma of 2T from two held ticks."""
    Phi, Gamma = second_order_matrices(SECOND, T_S)
    Phi2, Gamma2 = second_order_matrices(SECOND, 2 * T_S)
    assert_allclose(Phi @ Phi, Phi2, rtol=1e-10, atol=1e-12)
    assert_allclose(Phi @ Gamma + Gamma, Gamma2, rtol=1e-10, atol=1e-18)
    assert_array_equal(Phi[:, 0], [1.0, 0.0, 0.0, 0.0])


def _critical_gain():
    """The velocity-loop gain at which the sampled loop's spectral radius reaches 1 (bisection)."""
    lo, hi = 1e3, 1e7
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if velocity_loop_radius(AxisLimits(axis_model='second_order', velocity_gain_Ns_per_m=mid), T_S) < 1.0:
            lo = mid
        else:
            hi = mid
    return lo


def test_the_stability_check_is_where_the_sampled_loop_diverges():
    critical = _critical_gain()
    # the rigid-mass bound 2 m_m / T_s, moved by the coupled load
    assert 2e5 < critical < 4e5
    assert velocity_loop_radius(SECOND, T_S) < 0.9  # the defaults have margin
    stable = AxisLimits(axis_model='second_order', velocity_gain_Ns_per_m=0.97 * critical, a_max_mm_s2=1e9)
    unstable = AxisLimits(axis_model='second_order', velocity_gain_Ns_per_m=1.03 * critical, a_max_mm_s2=1e9)
    axes = SecondOrderAxisModel(stable, T_S, np.zeros(6))
    axes.move(np.tile(np.full(6, 10.0), (3000, 1)))
    assert_allclose(axes.velocity_mm_s, 10.0, rtol=1e-6)
    with pytest.raises(ValueError) as err:
        SecondOrderAxisModel(unstable, T_S, np.zeros(6))
    msg = str(err.value)
    assert '\n' not in msg and 'unstable' in msg and 'spectral radius' in msg and 'T_s = 0.001 s' in msg
    # the refused gain does diverge: the same matrices stepped by hand (no force limit reached)
    Phi, Gamma = second_order_matrices(unstable, T_S)
    s = np.zeros(4)
    for _ in range(400):
        s = Phi @ s + Gamma * (unstable.velocity_gain_Ns_per_m * (10.0 - s[2]))
    assert abs(s[2]) > 1e3
    # a longer servo period makes the defaults unstable too
    with pytest.raises(ValueError, match='unstable'):
        make_axis_model(SECOND, 0.004, np.zeros(6))


@pytest.mark.parametrize(
    'field, value',
    [
        ('motor_mass_kg', 0.0),
        ('load_mass_kg', -1.0),
        ('stiffness_N_per_um', float('inf')),
        ('damping_Ns_per_m', float('nan')),
        ('velocity_gain_Ns_per_m', 0.0),
        ('axis_model', 'third_order'),
    ],
)
def test_second_order_parameters_are_checked_by_their_rows(field, value):
    with pytest.raises(ValueError, match=f'^{field}='):
        AxisLimits(**{field: value})


def _old_axis_model(tau, v_max, a_max, T_s, l0, u):
    """The first-order formulas of the module docstring, as AxisModel had them before the second
    order came (hexa_plant.actuator, issue 14)."""
    length = np.array(l0, dtype=float)
    velocity = np.zeros(6)
    out = []
    for uk in u:
        accel = np.clip((uk - velocity) / tau, -a_max, a_max)
        velocity = np.clip(velocity + accel * T_s, -v_max, v_max)
        length = length + velocity * T_s
        out.append(length)
    return np.array(out)


def test_first_order_is_the_old_formulas_bit_for_bit(machine):
    """Through the plant's velocity interface (first order, the default model), with every error on:
    the legs are the old formulas' lengths and the encoders read them, with the plant's own noise."""
    rng = np.random.default_rng(4)
    u = rng.uniform(-300, 300, (400, 6))
    pos = np.array([200.0, 20.0, 1000.0])
    l0 = ikp(machine, pos[None], np.eye(3)[None])[0]
    lim = AxisLimits(tau_s=0.003, v_max_mm_s=250.0, a_max_mm_s2=5e4)
    errors = ErrorModel().replace(clock_jitter_s=0.0, time_resolution_s=0.0, axis_skew_max_s=0.0)
    for kw in ({'command_interface': 'velocity'}, {'servo_mode': 'pid'}):
        plant = Plant(
            machine, errors, 7, T_S, start_position_mm=pos, start_R=np.eye(3), initial_lengths_mm=l0, axis=lim, **kw
        )
        motion = plant.move(np.zeros_like(u), u)
        expected = _old_axis_model(0.003, 250.0, 5e4, T_S, l0, u)
        assert_array_equal(motion.actual_mm, expected)
        noise = ErrorDraws.from_seed(7).sensor.uniform(-errors.sensor_max_mm, errors.sensor_max_mm, (len(u), 6))
        res = errors.encoder_resolution_mm
        assert_array_equal(motion.measured_mm, np.rint((expected + noise) / res) * res)
        assert_array_equal(motion.sampled_mm, expected)  # timing errors off
    # the class itself, step by step
    axis = AxisModel(lim, T_S, l0)
    assert_array_equal(np.array([axis.step(uk) for uk in u]), expected)


def test_second_order_in_the_plant_legs_are_the_load_encoders_the_motor(machine):
    pos = np.array([200.0, 20.0, 1000.0])
    l0 = ikp(machine, pos[None], np.eye(3)[None])[0]
    u = _commands(200)
    errors = ErrorModel.only('sensor')
    plant = Plant(
        machine,
        errors,
        5,
        T_S,
        start_position_mm=pos,
        start_R=np.eye(3),
        initial_lengths_mm=l0,
        command_interface='velocity',
        axis=SECOND,
    )
    motion = plant.move(np.zeros_like(u), u)
    load, motor = SecondOrderAxisModel(SECOND, T_S, l0).move(u)
    assert_array_equal(motion.actual_mm, load)
    noise = ErrorDraws.from_seed(5).sensor.uniform(-errors.sensor_max_mm, errors.sensor_max_mm, (len(u), 6))
    assert_array_equal(motion.measured_mm, motor + noise)  # encoder resolution off in only('sensor')
    assert np.abs(motion.measured_mm - (load + noise)).max() > 1e-3  # the screw's deflection is unseen


def test_command_interface_and_the_old_servo_names():
    from hexa_plant.plant_model import command_interface_of

    assert command_interface_of(None, None) == 'position'
    assert command_interface_of(None, 'ideal') == 'position' and command_interface_of(None, 'pid') == 'velocity'
    assert command_interface_of('velocity', 'pid') == 'velocity'
    with pytest.raises(ValueError, match='disagree'):
        command_interface_of('position', 'pid')
    with pytest.raises(ValueError, match='command_interface must be one of position, velocity'):
        command_interface_of('torque')


def _ramp_run(limits, kp, kff, V, n, l0=100.0):
    """The runner's loop (hexa_eval.runner._servo_and_plant): the servo of tick k reads the
    measurement of tick k - 1. Following error r_k - y_k per tick, axis 0."""
    servo = PidServo(1, T_S, kp, 0.0, 0.0, kff)
    axes = make_axis_model(limits, T_S, np.full(6, l0))
    r = l0 + V * T_S * np.arange(1, n + 1)
    last, fe = l0, np.empty(n)
    for k in range(n):
        cmd = servo.step(np.array([r[k]]), np.array([V]), np.array([last]))
        _, motor = axes.move(np.full(6, cmd.velocity_mm_s[0]))
        last = motor[0, 0]
        fe[k] = r[k] - last
    return r, fe


@pytest.mark.parametrize('kff', [1.0, 0.5, 0.0])
def test_pid_with_the_second_order_plant_follows_a_ramp(kff):
    """Steady state: the axis moves at V, so its command is V: kff V + kp (r_k - y_{k-1}) = V, and
    r_k - y_k = V (1 - kff) / kp - V T_s. The whole run: the linear closed loop by scipy's dlsim."""
    kp, V, n = 300.0, 20.0, 3000  # 20 mm/s: the force stays below its limit, the loop is linear
    _, fe = _ramp_run(SECOND, kp, kff, V, n)
    expected = V * (1.0 - kff) / kp - V * T_S
    assert_allclose(fe[-100:], expected, rtol=0, atol=1e-9)
    # closed loop, state s = (x_l, x_m - x_l, v_m, v_l) of the tick before, input (r_k, V):
    # F_k = K_v (kff V + kp (r_k - C s) - v_m),  s_k = Phi s + Gamma F_k,  y_k = C s_k
    Phi, Gamma = second_order_matrices(SECOND, T_S)
    K = SECOND.velocity_gain_Ns_per_m
    C = np.array([[1.0, 1.0, 0.0, 0.0]])
    A = Phi - K * np.outer(Gamma, kp * C[0] + np.array([0.0, 0.0, 1.0, 0.0]))
    B = K * np.outer(Gamma, [kp, kff])
    l0 = 100.0
    r = l0 + V * T_S * np.arange(1, n + 1)
    w = np.column_stack([r, np.full(n, V)])
    _, y, _ = dlsim((A, B, C @ A, C @ B, T_S), w, x0=np.array([l0, 0.0, 0.0, 0.0]))
    assert_allclose(fe, r - y[:, 0], rtol=0, atol=1e-8)
    assert np.abs(fe[:20] - expected).max() > 1e-3  # there is a transient to follow


def test_pid_following_error_steady_state_is_the_same_for_the_first_order():
    kp, kff, V = 300.0, 0.5, 20.0
    _, fe = _ramp_run(AxisLimits(), kp, kff, V, 3000)
    assert_allclose(fe[-100:], V * (1.0 - kff) / kp - V * T_S, rtol=0, atol=1e-9)
