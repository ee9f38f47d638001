"""The in-process simulator: paper §4-5 properties on the paper's tasks, and tick-by-tick
equivalence with what the nodes do (one axis per servo, one tick per plant step)."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hexa_cnc.servo import IdealServo, PidServo
from hexa_common.units import through_wire_mm
from hexa_eval.runner import (
    PidGains,
    SimConfig,
    Ticks,
    evaluate,
    make_plant,
    path_seeds,
    prepare,
    simulate,
    tracking_seeds,
)
from hexa_plant.errors import SOURCES, ErrorModel
from hexa_plant.kinematics import quaternions_from_matrices

OFF = ErrorModel.off()


def run(**kw):
    return simulate(SimConfig(**kw))


@pytest.mark.parametrize('order', [1, 3, 5])
def test_without_errors_and_nothing_to_interpolate_the_tool_is_on_the_nominal_pose(order):
    # T_s = T_p: every servo tick is a set-point; the plant must land on the nominal pose.
    r = run(task='paper-arc', order=order, T_p_s=0.002, T_s_s=0.002, errors=OFF)
    nominal = prepare(r.config).task.evaluate(r.ticks.t_s)
    assert_allclose(r.ticks.position_mm, nominal.position_mm, rtol=0, atol=1e-9)
    assert r.summary.eps_max_um < 1e-6


def test_seed_reproduces_bit_for_bit_and_seeds_differ():
    a, b = run(order=3, seed=11), run(order=3, seed=11)
    assert a.summary.to_dict() == b.summary.to_dict()
    assert_array_equal(a.ticks.position_mm, b.ticks.position_mm)
    c = run(order=3, seed=12)
    assert c.summary.dev_max_um != a.summary.dev_max_um


def test_each_error_source_alone_changes_the_result_and_off_is_bit_identical():
    base = run(order=1, errors=OFF)
    again = run(order=1, errors=dataclasses.replace(OFF))
    assert_array_equal(base.ticks.position_mm, again.ticks.position_mm)
    for source in SOURCES:
        alone = run(order=1, errors=ErrorModel.only(source))
        moved = np.abs(alone.ticks.position_mm - base.ticks.position_mm).max()
        assert moved > 1e-9, source
    # a source set to zero magnitude is the same as off
    zeroed = run(order=1, errors=ErrorModel.only('sensor').replace(sensor_max_mm=0.0))
    assert_array_equal(zeroed.ticks.position_mm, base.ticks.position_mm)


def test_first_order_deviation_scales_with_feed_and_cycle_squared():
    # Linear interpolation of smooth leg functions: error ~ (F_r T_p)^2 / 8 * curvature.
    dev = {}
    for feed, tp in ((30, 0.005), (60, 0.005), (30, 0.010)):
        dev[feed, tp] = run(task='paper-arc', order=1, feed_m_min=feed, T_p_s=tp, errors=OFF).summary.dev_max_um
    assert dev[60, 0.005] / dev[30, 0.005] == pytest.approx(4.0, rel=0.10)
    assert dev[30, 0.010] / dev[30, 0.005] == pytest.approx(4.0, rel=0.10)


def test_deviation_from_nominal_and_from_theoretical_polyline_agree_within_chord_error():
    r = run(task='paper-arc', order=3, errors=ErrorModel.only('sensor'), chord_mm=0.001)
    gap = np.abs(r.errors.dev_um - r.errors.dev_poly_um)
    assert gap.max() <= 1.0 + 1e-6  # E_c = 1 um
    assert gap.max() > 0.05  # the polyline really is a chord approximation


def nodes_style(config):
    """What the node graph computes: follower block by block, one servo per axis, one plant
    tick at a time seeded from the task at that tick, then the evaluator's evaluate(). Every
    value that crosses a process boundary is rounded as the wire rounds it (mm -> m -> mm)."""
    wire = through_wire_mm
    prep = prepare(config)
    f = prep.follower
    seeds = path_seeds(prep)
    plant = make_plant(prep, seeds)
    if config.servo == 'ideal':
        servos = [IdealServo(1) for _ in range(6)]
    else:
        g = config.gains
        servos = [PidServo(1, config.T_s_s, g.kp_1_s, g.ki_1_s2, g.kd, g.kff) for _ in range(6)]
    rows = {k: [] for k in ('t', 'sp', 'c', 'cv', 'meas', 'samp', 'pos', 'q')}
    measured = wire(wire(prep.table.length_mm[0]))  # /setpoints to the plant, /joint_states at tick -1
    for k in range(f.n_blocks):
        t_blk, sp_blk, spv_blk = f.block(k)
        sp_blk, spv_blk = wire(sp_blk), wire(spv_blk)  # axis_<i>/setpoint
        for u in range(f.n_per_block):
            cmds = [servos[i].step(sp_blk[u, i : i + 1], spv_blk[u, i : i + 1], measured[i : i + 1]) for i in range(6)]
            c = wire(np.array([x.position_mm[0] for x in cmds]))  # axis_<i>/command
            cv = wire(np.array([x.velocity_mm_s[0] for x in cmds]))
            seed_p, seed_R = tracking_seeds(seeds, t_blk[u : u + 1])
            motion, located = plant.step(c, cv, seed_p, seed_R)
            measured = wire(motion.measured_mm[0])  # /joint_states
            for key, val in (
                ('t', t_blk[u]),
                ('sp', sp_blk[u]),
                ('c', c),
                ('cv', cv),
                ('meas', measured),
                ('samp', wire(motion.sampled_mm[0])),  # /true_joint_states
                ('pos', wire(located.position_mm[0])),  # /tool_pose
                ('q', quaternions_from_matrices(located.R)[0]),
            ):
                rows[key].append(val)
    ticks = Ticks(*(np.array(rows[k]) for k in ('t', 'sp', 'c', 'cv', 'meas', 'samp', 'pos', 'q')))
    return ticks, evaluate(prep, ticks)[1]


@pytest.mark.parametrize('servo', ['ideal', 'pid'])
def test_tick_by_tick_node_style_equals_the_stacked_runner_bit_for_bit(servo):
    config = SimConfig(task='paper-arc', order=3, T_p_s=0.010, servo=servo, seed=5)
    stacked = simulate(config)
    ticks, summary = nodes_style(config)
    assert_array_equal(ticks.t_s, stacked.ticks.t_s)
    for name in ('setpoint_mm', 'command_mm', 'command_mm_s', 'measured_mm', 'sampled_mm', 'position_mm'):
        assert_array_equal(getattr(ticks, name), getattr(stacked.ticks, name), err_msg=name)
    assert_array_equal(ticks.quaternion, stacked.ticks.quaternion)
    assert summary.to_dict() == stacked.summary.to_dict()


def test_pid_servo_follows_with_a_small_following_error():
    ideal = run(task='paper-arc', order=3, errors=OFF)
    pid = run(task='paper-arc', order=3, errors=OFF, servo='pid')
    # The drive lags: the pid run deviates more than the ideal one. With feed-forward the lag is
    # that of the 2 ms velocity loop (leg speeds up to ~300 mm/s here: tenths of a millimetre);
    # without it a P loop lags by v / kp, tens of millimetres at kp = 30 1/s.
    assert pid.summary.dev_max_um > ideal.summary.dev_max_um
    following = np.abs(pid.ticks.sampled_mm - pid.ticks.setpoint_mm).max()
    assert 0.01 < following < 0.3
    # what the servos report: set-point minus encoder reading, per axis
    assert 10.0 < pid.following_error_max_um.max() < 300.0
    assert len(pid.to_dict()['following_error_max_um']) == 6
    slow = run(task='paper-arc', order=3, errors=OFF, servo='pid', gains=PidGains(kp_1_s=30.0, kff=0.0))
    assert np.abs(slow.ticks.sampled_mm - slow.ticks.setpoint_mm).max() > 10 * following


@pytest.mark.parametrize('task', ['paper-line', 'paper-arc'])
def test_third_order_without_errors_deviates_less_than_005_um(task):
    r = run(task=task, order=3, errors=OFF)
    assert r.summary.dev_max_um < 0.05
    assert r.summary.n_ticks > 1000  # the cut, not the lead moves
    first = run(task=task, order=1, errors=OFF)
    assert first.summary.dev_max_um > 100 * r.summary.dev_max_um


_WHOLE_RUNS: dict = {}


@pytest.mark.parametrize('blocks', [1, 7, 100])
@pytest.mark.parametrize(
    'kw',
    [
        dict(task='paper-line'),
        dict(task='paper-arc', order=1, errors=OFF),
        dict(task='paper-arc', order=21, seed=4),
        dict(task='paper-line', servo='pid'),
        dict(task='tests/hexa_eval/helix_one_turn.nc', order=5),
    ],
    ids=['line', 'arc-o1-off', 'arc-o21', 'line-pid', 'helix-o5'],
)
def test_a_streamed_run_has_the_summary_of_the_whole_run_bit_for_bit(monkeypatch, kw, blocks):
    """simulate(keep_ticks=False) evaluates STREAM_BLOCKS blocks at a time (here 1, 7 or 100:
    chunk boundaries everywhere, also inside arcs and at the relative error's tick before)."""
    import hexa_eval.runner as runner

    key = repr(sorted(kw.items()))  # the whole run once per case, not once per block size
    if key not in _WHOLE_RUNS:
        _WHOLE_RUNS[key] = simulate(SimConfig(**kw))
    whole = _WHOLE_RUNS[key]
    monkeypatch.setattr(runner, 'STREAM_BLOCKS', blocks)
    streamed = simulate(SimConfig(**kw), keep_ticks=False)
    assert streamed.ticks is None and streamed.errors is None
    assert streamed.summary.to_dict() == whole.summary.to_dict()
    a, b = whole.to_dict(), streamed.to_dict()
    del a['wall_s'], b['wall_s']
    assert repr(a) == repr(b)  # every float to its last bit, NaN included
    assert streamed.summary.n_ticks > 10 * blocks


def test_a_streamed_run_holds_what_it_keeps_not_every_tick():
    """Memory of hexa sim grows with what is kept: 4x the ticks (the paper line at a quarter of
    the feed) costs a streamed run well under 150 bytes a tick of peak (the summary's 24 bytes,
    the T_p-rate CAM tables), where keeping every tick costs over 800 (numpy allocations, traced)."""
    import tracemalloc

    def peak_bytes(feed, keep):
        config = SimConfig(task='paper-line', feed_m_min=feed)
        simulate(config, keep_ticks=False)  # exact FKP cached, kernels loaded: not in the figure
        tracemalloc.start()
        try:
            result = simulate(config, keep_ticks=keep)
            return tracemalloc.get_traced_memory()[1], result.summary.n_ticks
        finally:
            tracemalloc.stop()

    (short_s, n_short), (long_s, n_long) = peak_bytes(6.0, False), peak_bytes(1.5, False)
    (short_k, _), (long_k, _) = peak_bytes(6.0, True), peak_bytes(1.5, True)
    assert n_long >= 3.9 * n_short
    assert (long_s - short_s) / (n_long - n_short) < 150
    assert (long_k - short_k) / (n_long - n_short) > 800


def test_a_task_with_feed_auto_runs_the_plan_of_the_feed_auto_option(tmp_path):
    """`feed: auto:60` in the task YAML is `--feed auto:60`: the same planned table, the same feed plan."""
    from hexa_cam.task import builtin_task_text
    from hexa_eval.runner import SimConfig, prepare

    path = tmp_path / 'line.yaml'
    path.write_text(builtin_task_text('paper-line') + 'feed: auto:60\n')
    asked, option = prepare(SimConfig(task=str(path))), prepare(SimConfig(feed_m_min='auto:60'))
    assert asked.task.duration_s == option.task.duration_s > 1.475  # slower than at a constant 60 m/min
    assert np.array_equal(asked.table.length_mm, option.table.length_mm)
    assert np.array_equal(asked.table.velocity_mm_s, option.table.velocity_mm_s)
    a, b = dict(asked.task.plan_summary), dict(option.task.plan_summary)
    a.pop('plan_s'), b.pop('plan_s')
    assert a == b and a['programmed_feed_m_min'] == 60.0
