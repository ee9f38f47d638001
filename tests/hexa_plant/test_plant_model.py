"""The plant: stacks and ticks agree bit for bit; each error source does what it says."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from hexa_plant.actuator import AxisLimits, AxisModel
from hexa_plant.config import load_machine
from hexa_plant.errors import SOURCES, ErrorModel
from hexa_plant.fkp import newton_fkp
from hexa_plant.kinematics import ikp
from hexa_plant.plant_model import METHOD_EXACT, METHOD_RECOVERED, METHOD_TRACK, Plant

T_S = 0.001


@pytest.fixture(scope='module')
def machine():
    return load_machine('paper')


def trajectory(n=120):
    """A line at 60 m/min (1 mm per tick) with a slow tilt: poses and nominal leg lengths."""
    t = np.arange(n) * T_S
    pos = np.column_stack([200 + 1000.0 * t, 20 + 0 * t, 1000 + 0 * t])
    R = Rotation.from_rotvec(np.column_stack([0.2 * t, 0 * t, 0 * t])).as_matrix()
    return pos, R


def make(machine, errors, seed=3, lengths=None, **kw):
    pos, R = trajectory()
    l0 = ikp(machine, pos[:1], R[:1])[0] if lengths is None else lengths
    return Plant(machine, errors, seed, T_S, start_position_mm=pos[0], start_R=R[0], initial_lengths_mm=l0, **kw)


def test_errors_off_reproduces_the_pose(machine):
    pos, R = trajectory()
    lengths = ikp(machine, pos, R)
    plant = make(machine, ErrorModel.off())
    motion = plant.move(lengths, np.zeros_like(lengths))
    assert_array_equal(motion.sampled_mm, lengths)
    assert_array_equal(motion.measured_mm, lengths)
    located = plant.locate(motion.sampled_mm, pos, R)
    assert located.method[0] == METHOD_EXACT and (located.method[1:] == METHOD_TRACK).all()
    assert_allclose(located.position_mm, pos, atol=1e-9)
    assert_allclose(located.R, R, atol=1e-12)


@pytest.mark.parametrize(
    'errors', [ErrorModel(), ErrorModel.off(), ErrorModel.only('fkp')], ids=['all-on', 'off', 'fkp-budget']
)
def test_stack_equals_tick_by_tick_bit_for_bit(machine, errors):
    pos, R = trajectory()
    lengths = ikp(machine, pos, R)
    stacked = make(machine, errors)
    motion = stacked.move(lengths, np.zeros_like(lengths))
    located = stacked.locate(motion.sampled_mm, pos, R)
    ticked = make(machine, errors)
    for j in range(len(lengths)):
        m, loc = ticked.step(lengths[j], np.zeros(6), pos[j], R[j])
        assert_array_equal(m.sampled_mm[0], motion.sampled_mm[j])
        assert_array_equal(m.measured_mm[0], motion.measured_mm[j])
        assert_array_equal(loc.position_mm[0], located.position_mm[j])
        assert_array_equal(loc.R[0], located.R[j])


def _numpy_motion(plant_seed, errors, skew_s, previous, cmd):
    """Oracle: Plant.move's documented formulas in numpy (as the plant computed them before
    they were compiled), with the plant's own random streams drawn in the same order."""
    from hexa_plant.errors import ErrorDraws, quantize

    draws = ErrorDraws.from_seed(plant_seed)
    m = cmd.shape[0]
    noise = (
        draws.sensor.uniform(-errors.sensor_max_mm, errors.sensor_max_mm, (m, 6))
        if errors.sensor_max_mm
        else np.zeros((m, 6))
    )
    actual = quantize(cmd, errors.encoder_resolution_mm) - noise
    measured = quantize(actual + noise, errors.encoder_resolution_mm)
    nominal = np.arange(m) * T_S
    jitter = draws.timing.uniform(-errors.clock_jitter_s, errors.clock_jitter_s, m) if errors.clock_jitter_s else 0.0
    offsets = quantize(nominal + jitter, errors.time_resolution_s) - nominal
    before = np.vstack([previous[None, :], actual[:-1]])
    sampled = actual + (actual - before) * (offsets[:, None] - skew_s) / T_S
    return actual, measured, sampled


@pytest.mark.parametrize(
    'errors',
    [ErrorModel(), ErrorModel(encoder_resolution_mm=0.5, time_resolution_s=5e-4), ErrorModel.only('sensor')],
    ids=['defaults', 'coarse', 'sensor-only'],
)
def test_move_is_its_numpy_formulas_bit_for_bit(machine, errors):
    # coarse resolutions put many values on a rounding tie (half to even, as np.round)
    pos, R = trajectory()
    lengths = ikp(machine, pos, R)
    lengths[::7] = np.round(lengths[::7] / 0.25) * 0.25  # ties for the 0.5 mm encoder
    plant = make(machine, errors)
    previous = plant._previous_mm.copy()
    motion = plant.move(lengths, np.zeros_like(lengths))
    actual, measured, sampled = _numpy_motion(3, errors, plant.skew_s, previous, lengths)
    assert_array_equal(motion.actual_mm, actual)
    assert_array_equal(motion.measured_mm, measured)
    if errors.clock_jitter_s or errors.time_resolution_s or errors.axis_skew_max_s:
        assert_array_equal(motion.sampled_mm, sampled)
        assert not np.array_equal(motion.sampled_mm, motion.actual_mm)
    else:
        assert_array_equal(motion.sampled_mm, motion.actual_mm)


def test_each_source_changes_sampled_or_pose_and_seed_reproduces(machine):
    pos, R = trajectory(40)
    lengths = ikp(machine, pos, R)

    seeds = pos + 0.5  # the CAM's pose is off the true one by what the CNC gets wrong

    def run(errors, seed=3):
        plant = make(machine, errors, seed)
        motion = plant.move(lengths, np.zeros_like(lengths))
        return motion, plant.locate(motion.sampled_mm, seeds, R), plant

    base_m, base_l, _ = run(ErrorModel.off())
    assert_allclose(base_l.position_mm, pos, atol=1e-9)  # four steps from 0.5 mm off: converged
    for source in SOURCES:
        if source == 'cad':
            continue  # the CAM's error: it never reaches the plant (see hexa_cam.setpoints)
        m, l, plant = run(ErrorModel.only(source))
        changed = np.abs(l.position_mm - base_l.position_mm).max()
        assert changed > 1e-9, source
        m2, l2, _ = run(ErrorModel.only(source))
        assert_array_equal(l2.position_mm, l.position_mm)
    # configuration errors move the true machine by at most the drawn magnitude
    _, _, plant = run(ErrorModel.only('configuration'))
    assert 0 < np.abs(plant.true_machine.base_mm - machine.base_mm).max() <= 0.01


def test_sensor_error_is_bounded_and_ideal_axis_reads_the_command(machine):
    pos, R = trajectory(200)
    lengths = ikp(machine, pos, R)
    e = ErrorModel.only('sensor')
    plant = make(machine, e)
    motion = plant.move(lengths, np.zeros_like(lengths))
    delta = lengths - motion.actual_mm
    assert np.abs(delta).max() <= e.sensor_max_mm
    assert np.abs(delta).max() > 0.9 * e.sensor_max_mm  # uniform over ±max: the extremes are reached
    assert_allclose(motion.measured_mm, lengths, rtol=0, atol=1e-12)


def test_axis_model_tracks_velocity_with_limits():
    axis = AxisModel(AxisLimits(tau_s=0.002, v_max_mm_s=100.0, a_max_mm_s2=1e5), 0.001, np.zeros(6))
    for _ in range(100):
        axis.step(np.full(6, 50.0))
    assert_allclose(axis.velocity_mm_s, 50.0, rtol=1e-9)
    for _ in range(100):
        axis.step(np.full(6, 500.0))
    assert_allclose(axis.velocity_mm_s, 100.0)  # saturated
    with pytest.raises(ValueError, match='unstable'):
        AxisModel(AxisLimits(tau_s=0.0005), 0.001, np.zeros(6))


def test_error_model_switches():
    assert ErrorModel.off().enabled() == []
    # every field keeps its type when off: the graph declares them as typed node parameters
    assert {k: type(v) for k, v in ErrorModel.off().to_dict().items()} == {
        k: type(v) for k, v in ErrorModel().to_dict().items()
    }
    assert type(ErrorModel.only('sensor').fkp_iterations) is int
    given = ErrorModel().replace(sensor_max_mm=0, fkp_iterations=np.int64(2), oa_max_mm=np.float32(0.5))
    assert (type(given.sensor_max_mm), type(given.fkp_iterations), type(given.oa_max_mm)) == (float, int, float)
    assert given.fkp_iterations == 2 and given.oa_max_mm == 0.5
    with pytest.raises(ValueError, match=r'fkp_iterations=1.5: must be a whole number from 0 to 30'):
        ErrorModel(fkp_iterations=1.5)
    with pytest.raises(ValueError, match=r"sensor_max_mm='x': must be a finite number from 0 to 1 mm"):
        ErrorModel(sensor_max_mm='x')
    assert ErrorModel().enabled() == list(SOURCES)
    assert ErrorModel.only('sensor', 'async').enabled() == ['sensor', 'async']
    with pytest.raises(ValueError, match='unknown error source'):
        ErrorModel.only('gravity')
    with pytest.raises(ValueError, match='sensor_max_mm=-1: must be a finite number from 0 to 1 mm'):
        ErrorModel().replace(sensor_max_mm=-1)


def test_solve_start_leaves_the_first_tick_no_exact_solve_and_the_same_bits(machine, monkeypatch):
    from hexa_plant import plant_model

    pos, R = trajectory()
    lengths = ikp(machine, pos[:20], R[:20])
    monkeypatch.setattr(plant_model, '_EXACT_CACHE', {})
    plain = make(machine, ErrorModel())
    motion = plain.move(lengths, np.zeros_like(lengths))
    expected = plain.locate(motion.sampled_mm, pos[:20], R[:20])  # solves the first tick exactly
    assert expected.method[0] == METHOD_EXACT

    monkeypatch.setattr(plant_model, '_EXACT_CACHE', {})
    ahead = make(machine, ErrorModel())
    ahead.solve_start()  # what the node does before tick 0
    calls = []
    monkeypatch.setattr(plant_model, 'exact_fkp', lambda *a, **k: calls.append(a) or [])
    got = ahead.locate(ahead.move(lengths, np.zeros_like(lengths)).sampled_mm, pos[:20], R[:20])
    assert calls == []
    for name in ('position_mm', 'R', 'method', 'residual_mm'):
        assert_array_equal(getattr(got, name), getattr(expected, name), err_msg=name)


def desynchronized(machine, lags=(0, 40, 80, 120, 160, 200), n=300):
    """Leg lengths of a realtime plant whose axes lag by different numbers of ticks (1 mm per
    tick): leg i at the trajectory's tick k - lags[i]. The poses they give are not on the
    trajectory; the trajectory at the mean lag is 25 mm and more away."""
    pos, R = trajectory(n)
    nominal = ikp(machine, pos, R)
    k = np.arange(n)
    return nominal[np.maximum(k[:, None] - np.array(lags)[None, :], 0), np.arange(6)], pos, R


@pytest.mark.parametrize(
    'errors, tol_mm', [(ErrorModel.only('configuration'), 1e-9), (ErrorModel(), 1e-3)], ids=['newton', 'fkp-budget']
)
def test_track_follows_a_machine_off_the_path_as_the_exact_solver_does(machine, errors, tol_mm):
    """Continuation from the rest pose: every row's pose is the exact solver's root (closest to
    the pose before), with no exact solve along the way; with the FKP error source (one Newton
    step per tick) within its quadratic remainder. Newton seeded from the path instead (what the
    realtime plant did) lands millimetres off with that one step, or needs an exact recovery."""
    from hexa_plant.fkp import exact_fkp

    lengths, pos, R = desynchronized(machine)
    plant = make(machine, errors)
    plant.locate(lengths[:1], pos[:1], R[:1])  # the rest pose
    got = plant.track(lengths[1:])
    assert plant.fallbacks == 0 and (got.method == METHOD_TRACK).all()
    path_seeded = newton_fkp(
        plant.true_machine,
        lengths[1:],
        pos[np.maximum(np.arange(1, 300) - 100, 0)],
        R[np.maximum(np.arange(1, 300) - 100, 0)],
        tol_mm=-1.0,
        max_iter=errors.fkp_iterations or 4,
    )
    for row in (99, 298):
        root = exact_fkp(plant.true_machine, lengths[row + 1], got.position_mm[row - 1], got.R[row - 1])[0]
        assert np.linalg.norm(got.position_mm[row] - root.position_mm) < tol_mm
        assert np.abs(got.R[row] - root.R).max() < tol_mm / 100  # radians over the platform's ~0.1 m
    if errors.fkp_iterations:
        assert np.linalg.norm(path_seeded.position_mm[298] - root.position_mm) > 1.0


def test_track_bridges_and_halves_a_long_step_and_recovers_exactly_at_the_end(machine, monkeypatch):
    """A 300 mm move in one row: bridged through BRIDGE_MM leg steps, or (bridging off) halved
    until Newton takes each step; with no halving left, the exact solver's root closest to the
    pose before (a counted fallback)."""
    from hexa_plant import plant_model
    from hexa_plant.fkp import exact_fkp

    lengths, pos, R = desynchronized(machine)
    far = lengths[[0, -1]]
    exact = exact_fkp(make(machine, ErrorModel.off()).true_machine, far[1], pos[-1], R[-1])[0]
    results = {}
    cases = (
        ('bridged', plant_model.BRIDGE_MM, 0),
        ('halved', np.inf, plant_model.TRACK_HALVINGS),
        ('exact', np.inf, 0),
    )
    for name, bridge_mm, halvings in cases:
        monkeypatch.setattr(plant_model, 'BRIDGE_MM', bridge_mm)
        monkeypatch.setattr(plant_model, 'TRACK_HALVINGS', halvings)
        plant = make(machine, ErrorModel.off())
        plant.locate(far[:1], pos[:1], R[:1])
        got = plant.track(far[1:])
        results[name] = (plant.fallbacks, int(got.method[0]), np.linalg.norm(got.position_mm[0] - exact.position_mm))
    assert results['bridged'][:2] == results['halved'][:2] == (0, METHOD_TRACK)
    assert results['bridged'][2] < 1e-9 and results['halved'][2] < 1e-9
    assert results['exact'] == (1, METHOD_RECOVERED, 0.0)  # the same root, msolve's own


def test_track_continues_a_located_pose_only(machine):
    plant = make(machine, ErrorModel.off())
    with pytest.raises(RuntimeError, match='locate the first one'):
        plant.track(desynchronized(machine)[0][:3])
