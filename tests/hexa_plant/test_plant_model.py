"""The plant: stacks and ticks agree bit for bit; each error source does what it says."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from hexa_plant.actuator import AxisLimits, AxisModel
from hexa_plant.config import load_machine
from hexa_plant.errors import SOURCES, ErrorModel
from hexa_plant.kinematics import ikp
from hexa_plant.plant_model import METHOD_EXACT, METHOD_TRACK, Plant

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


@pytest.mark.parametrize('errors', [ErrorModel(), ErrorModel.off(), ErrorModel.only('fkp')],
                         ids=['all-on', 'off', 'fkp-budget'])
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
    assert ErrorModel().enabled() == list(SOURCES)
    assert ErrorModel.only('sensor', 'async').enabled() == ['sensor', 'async']
    with pytest.raises(ValueError, match='unknown error source'):
        ErrorModel.only('gravity')
    with pytest.raises(ValueError, match='>= 0'):
        ErrorModel().replace(sensor_max_mm=-1)
