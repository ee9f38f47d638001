"""hexa_eval.live: the evaluator's running evaluation gives, chunk by chunk, the rows and the
summary `hexa sim` computes over the whole run, bit for bit (chunk boundaries anywhere, also at
the relative error's tick before); its errors rows are the cutting ticks' in metres; which ticks
are ready; what the diagnostics say (health) and which nodes left the graph (NodeWatch)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexa_eval.exceptions import MetricsError
from hexa_eval.live import (
    ERROR,
    ERROR_FIELDS,
    ERROR_NAMES,
    OK,
    UM_PER_M,
    WARN,
    LiveEvaluation,
    NodeWatch,
    health,
    ready_stamps,
    running_metrics,
)
from hexa_eval.runner import SimConfig, evaluate_partial, prepare, simulate, take_rows

ROOT = Path(__file__).resolve().parents[2]
SHORT_LINE = str(ROOT / 'tests' / 'ros' / 'short_line.yaml')
T_S_NS = 1_000_000
T0_NS = 5_000_000_000
# A rapid lead-in (not cutting: not in the summary, not on the errors topic), then a 10 mm cut.
LEAD_IN = """\
name: lead-in
units: mm
feed_m_min: 30
accel_m_s2: 10
orientation: {type: constant, axis: [0, 0, 1]}
start: [500, 20, 1203]
segments:
  - line: {to: [500, 20, 1200]}
    rapid: true
  - line: {to: [510, 20, 1200]}
"""


@pytest.fixture(scope='module')
def lead_in(tmp_path_factory):
    path = tmp_path_factory.mktemp('live') / 'lead_in.yaml'
    path.write_text(LEAD_IN)
    config = SimConfig(task=str(path))
    return config, simulate(config), prepare(config)


def stamps_of(n):
    return T0_NS + np.arange(n, dtype=np.int64) * T_S_NS


def run_live(prep, ticks, cuts, aborted=False):
    """Feed ticks to a LiveEvaluation in chunks ending at cuts, then finish: (errors, summary, rows)."""
    n = len(ticks.t_s)
    stamps = stamps_of(n)
    live = LiveEvaluation(prep)
    rows = []
    a = 0
    for b in cuts:
        rows.append(live.advance(take_rows(ticks, slice(a, b)), stamps[a:b]))
        a = b
    errors, summary, last = live.finish(ticks, stamps, aborted=aborted)
    return live, errors, summary, rows + [last]


def assert_same_errors(a, b):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_chunks_anywhere_give_the_rows_and_summary_of_hexa_sim_bit_for_bit(lead_in, data):
    config, sim, prep = lead_in
    n = len(sim.ticks.t_s)
    cuts = sorted(data.draw(st.sets(st.integers(1, n - 1), max_size=12)))
    live, errors, summary, rows = run_live(prep, sim.ticks, cuts)
    assert repr(summary.to_dict()) == repr(sim.summary.to_dict())  # every float to its last bit
    assert_same_errors(errors, sim.errors)
    assert live.n_evaluated == n and live.stamps == stamps_of(n).tolist()


def test_the_errors_rows_are_the_cutting_ticks_in_metres(lead_in):
    config, sim, prep = lead_in
    n = len(sim.ticks.t_s)
    _, _, _, rows = run_live(prep, sim.ticks, [3, 40, n // 2])
    stamps = np.concatenate([r.stamps_ns for r in rows])
    values = np.concatenate([r.values_m for r in rows])
    k = (stamps - T0_NS) // T_S_NS
    cut = np.asarray(prep.task.cutting)[prep.task.evaluate(sim.ticks.t_s).segment]
    assert 40 < (~cut).sum() < n - 60  # a real lead-in: ticks left out, ticks kept
    np.testing.assert_array_equal(k, np.flatnonzero(cut))
    assert values.shape == (cut.sum(), len(ERROR_NAMES))
    for j, name in enumerate(ERROR_FIELDS):
        np.testing.assert_array_equal(values[:, j], getattr(sim.errors, name)[cut] / 1e6, err_msg=name)
    assert UM_PER_M == 1e6 and ERROR_NAMES == ('epsilon', 'epsilon_z', 'tangential', 'transverse', 'delta')
    # metres: the line's errors are microns
    assert 1e-7 < np.abs(values[:, 1]).max() < 1e-4 and (values[:, 4] >= 0).all()


def test_the_running_metrics_are_the_summary_of_the_cutting_ticks_so_far(lead_in):
    config, sim, prep = lead_in
    n = len(sim.ticks.t_s)
    live = LiveEvaluation(prep)
    stamps = stamps_of(n)
    live.advance(take_rows(sim.ticks, slice(0, 20)), stamps[:20])  # the rapid only: nothing cut yet
    first = live.running()
    assert first['ticks_evaluated'] == 20 and first['cutting_ticks_evaluated'] == 0
    assert first['finish_um'] is None and first['within_tolerance'] is None and first['tolerance_um'] == 10.0
    half = n * 3 // 4
    live.advance(take_rows(sim.ticks, slice(20, half)), stamps[20:half])
    got = live.running()
    _, part = evaluate_partial(prep, take_rows(sim.ticks, slice(0, half)))
    assert got['cutting_ticks_evaluated'] == part.n_ticks > 0
    assert got['finish_um'] == part.finish_um and got['dev_max_um'] == part.dev_max_um
    assert got['ez_abs_max_um'] == max(abs(part.ez_max_um), abs(part.ez_min_um))
    assert got['within_tolerance'] == part.within_tolerance


def test_an_abort_before_any_cutting_tick_has_no_summary_and_a_plain_run_refuses(lead_in):
    config, sim, prep = lead_in
    ticks = take_rows(sim.ticks, slice(0, 15))  # the rapid only
    _, errors, summary, rows = run_live(prep, ticks, [5], aborted=True)
    assert summary is None and errors.n_ticks == 15 and sum(len(r) for r in rows) == 0
    with pytest.raises(MetricsError, match='no ticks to summarize'):
        run_live(prep, ticks, [5], aborted=False)


def test_a_late_tick_makes_the_finish_evaluate_the_whole_run(lead_in):
    """Realtime: should a tick evaluated live not be the run's next (a sample that came late), the
    final summary is still the whole run's and no row goes out twice."""
    config, sim, prep = lead_in
    n = len(sim.ticks.t_s)
    stamps = stamps_of(n)
    keep = np.ones(n, dtype=bool)
    keep[30] = False  # tick 30 had not arrived when ticks 31.. were evaluated
    live = LiveEvaluation(prep)
    early = live.advance(take_rows(sim.ticks, keep & (np.arange(n) < 60)), stamps[keep & (np.arange(n) < 60)])
    errors, summary, late = live.finish(sim.ticks, stamps, aborted=False)
    assert repr(summary.to_dict()) == repr(sim.summary.to_dict())
    assert_same_errors(errors, sim.errors)
    sent = np.concatenate([early.stamps_ns, late.stamps_ns])
    assert len(set(sent.tolist())) == len(sent)
    cut = np.asarray(prep.task.cutting)[prep.task.evaluate(sim.ticks.t_s).segment]
    assert sorted(sent.tolist()) == stamps[cut].tolist()


def test_advance_refuses_ticks_out_of_order(lead_in):
    config, sim, prep = lead_in
    stamps = stamps_of(len(sim.ticks.t_s))
    live = LiveEvaluation(prep)
    live.advance(take_rows(sim.ticks, slice(0, 10)), stamps[:10])
    with pytest.raises(ValueError, match='is not after'):
        live.advance(take_rows(sim.ticks, slice(5, 12)), stamps[5:12])
    with pytest.raises(ValueError, match='3 stamps for 2 ticks'):
        live.advance(take_rows(sim.ticks, slice(10, 12)), stamps[10:13])


def test_ready_stamps_stop_at_a_half_arrived_tick():
    s = [T0_NS + k * T_S_NS for k in range(8)]
    pose = {s[k]: () for k in (0, 1, 2, 4, 5)}
    sampled = {s[k]: () for k in (0, 1, 2, 3, 4, 5, 6)}
    assert ready_stamps(pose, sampled, s[0], T_S_NS, every_tick=True) == s[:3]  # tick 3's pose pending
    assert ready_stamps(pose, sampled, s[4], T_S_NS, every_tick=True) == s[4:6]
    # realtime: a tick with neither (skipped by the plant) is stepped over, up to the last lengths
    pose = {s[k]: () for k in (0, 2, 3, 6)}
    sampled = {s[k]: () for k in (0, 2, 3, 6)}
    assert ready_stamps(pose, sampled, s[0], T_S_NS, every_tick=False) == [s[0], s[2], s[3], s[6]]
    assert ready_stamps(pose, sampled, s[0], T_S_NS, every_tick=True) == [s[0]]
    assert ready_stamps({}, {}, s[0], T_S_NS, every_tick=False) == []


def test_health_is_error_for_a_stall_or_a_dead_node_warn_out_of_tolerance_or_aborted():
    within = {'within_tolerance': True, 'dev_max_um': 3.25, 'tolerance_um': 10.0}
    outside = {'within_tolerance': False, 'dev_max_um': 12.5, 'tolerance_um': 10.0}
    assert health(within) == (OK, 'within the 10 µm tolerance (max ‖δ‖ 3.250 µm)')
    assert health({'within_tolerance': None, 'tolerance_um': 10.0}) == (OK, 'no cutting tick evaluated yet')
    assert health(outside) == (WARN, 'out of tolerance: max ‖δ‖ 12.500 µm > 10 µm')
    unknown = {'within_tolerance': False, 'dev_max_um': None, 'tolerance_um': 10.0}
    assert health(unknown) == (WARN, 'out of tolerance: no deviation known against 10 µm')
    abort = {'code': 'following_error', 'message': 'joint 3 following error', 'tick': 60, 't_s': 0.06}
    level, text = health(within, abort=abort)
    assert level == WARN
    assert text == 'aborted by the controller (following_error): joint 3 following error at tick 60 (t = 0.0600 s)'
    stall = {'state': 'stalled', 'tick': 41, 'idle_s': 5.2, 'waiting_for': ['servo_3']}
    level, text = health(outside, abort=abort, stall=stall, dead=('servo_3',))
    assert level == ERROR
    assert text.split('; ') == [
        'servo_3 left the graph during the run',
        'plant stalled at tick 41: no progress for 5.2 s, waiting for servo_3',
        'out of tolerance: max ‖δ‖ 12.500 µm > 10 µm',
        text.split('; ')[3],
    ] and text.split('; ')[3].startswith('aborted by the controller')
    assert health(within, stall=stall)[0] == ERROR and health(within, dead=('plant',))[0] == ERROR


def test_running_metrics_of_a_summary(lead_in):
    config, sim, prep = lead_in
    m = running_metrics(sim.summary, 10.0)
    s = sim.summary
    assert m == {
        'finish_um': s.finish_um,
        'dev_max_um': s.dev_max_um,
        'ez_abs_max_um': max(abs(s.ez_max_um), abs(s.ez_min_um)),
        'eps_max_um': s.eps_max_um,
        'within_tolerance': s.within_tolerance,
        'tolerance_um': 10.0,
    }
    assert running_metrics(None, 5.0)['finish_um'] is None


def test_a_node_is_dead_once_seen_and_gone_not_before_it_started():
    watch = NodeWatch(['cam', 'plant', 'servo_1'])
    assert watch.update(['cam']) == [] and watch.dead == []  # plant, servo_1 not started yet
    assert watch.update(['cam', 'plant', 'servo_1', 'someone_else']) == []
    assert watch.update(['cam', 'servo_1']) == ['plant']
    assert watch.update(['cam']) == ['servo_1'] and watch.dead == ['plant', 'servo_1']
    assert watch.update(['cam', 'plant']) == [] and watch.dead == ['plant', 'servo_1']  # left once: said once
