"""`hexa analyze` on the bag of a run that did not finish (issue 12): a killed run (no final status,
the last ticks missing) and an MCAP cut by a crash are analysed over every complete tick, with the
same numbers as `hexa sim` over those ticks, said to be incomplete (exit 1); garbage is one line
(exit 2). A complete bag is unchanged (exit 0, tests/ros/test_graph.py)."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexa_eval.bag import BagWriter, _records, analyze_bag, stream_of, typestore
from hexa_eval.exceptions import BagError
from hexa_eval.runner import evaluate, prepare, simulate
from hexa_ros import wire

TICK_TOPICS = ('/hexa/tool_pose', '/hexa/true_joint_states', '/hexa/joint_states', '/hexa/clock')


@pytest.fixture(scope='module')
def recorded(tmp_path_factory, short_config):
    """One composed graph run of the short line with its bag, and hexa sim of the same config."""
    from hexa_eval.graph.launcher import run_graph

    bag = tmp_path_factory.mktemp('partial') / 'bag'
    live = run_graph(short_config, composed=True, bag_dir=bag)
    return bag, live, simulate(short_config)


@pytest.fixture(scope='module')
def short_config():
    from hexa_eval.runner import SimConfig

    return SimConfig(task=str(Path(__file__).with_name('short_line.yaml')))


def sim_summary_of_first(sim, n: int) -> dict:
    """Hexa sim's metrics over its first n ticks, through the same evaluation (hexa_eval.metrics)."""
    ticks = dataclasses.replace(
        sim.ticks, **{f.name: getattr(sim.ticks, f.name)[:n] for f in dataclasses.fields(sim.ticks)}
    )
    return evaluate(prepare(sim.config), ticks)[1].to_dict()


def json_of(data) -> dict:
    return json.loads(typestore().deserialize_cdr(data, 'std_msgs/msg/String').data)


def rewrite(src, dst, keep) -> int:
    """A copy of bag ``src`` holding the messages keep(topic, data) accepts, in order; how many were dropped."""
    writer = BagWriter(dst)
    dropped = 0
    for conn, t, data in _records(src):
        if keep(conn.topic, data):
            writer.add_topic(conn.topic, conn.msgtype)
            writer.write(conn.topic, t, data)
        else:
            dropped += 1
    writer.close()
    return dropped


def not_done(topic, data):
    """Everything but the plant's final status and the evaluator's summary: the end markers."""
    if topic == '/hexa/status':
        return json_of(data).get('state') != 'done'
    return topic != '/hexa/summary'


def test_complete_bag_is_unchanged(recorded):
    bag, live, sim = recorded
    result = analyze_bag(bag, partial=True)
    assert result.partial is None and 'complete' not in result.to_dict()
    assert result.summary.to_dict() == live.summary.to_dict() == sim.summary.to_dict()


def test_missing_end_marker_analyses_every_tick_and_says_so(recorded, tmp_path):
    bag, live, sim = recorded
    killed = tmp_path / 'killed'
    assert rewrite(bag, killed, not_done) == 2  # the 'done' status and the summary
    with pytest.raises(BagError, match=r'the run did not finish \(last /hexa/status state: running\)$'):
        analyze_bag(killed)  # the graph's own check stays strict
    result = analyze_bag(killed, partial=True)
    n = len(sim.ticks.t_s)
    assert result.partial.last_tick == n - 1 and not result.partial.truncated
    assert result.summary.to_dict() == sim.summary.to_dict()


@pytest.mark.parametrize('n_missing', [1, 7, 60])
def test_killed_run_analyses_the_complete_ticks_like_hexa_sim(recorded, tmp_path, n_missing):
    bag, live, sim = recorded
    n = len(sim.ticks.t_s)
    t0_ns = json_of(next(_records(bag, {'/hexa/status'}))[2])['t0_ns']
    cut_ns = t0_ns + (n - n_missing) * 1_000_000

    def keep(topic, data):
        if not not_done(topic, data):
            return False
        if topic in TICK_TOPICS or topic.endswith('/command'):
            return wire.read_stamp(data) < cut_ns
        return True

    killed = tmp_path / 'killed'
    rewrite(bag, killed, keep)
    result = analyze_bag(killed, partial=True)
    assert result.partial.last_tick == n - n_missing - 1
    assert result.partial.ticks_planned == n and not result.partial.truncated
    assert len(result.ticks.t_s) == n - n_missing
    assert result.summary.to_dict() == sim_summary_of_first(sim, n - n_missing)  # bit for bit
    doc = result.to_dict()
    assert doc['complete'] is False and doc['last_tick'] == n - n_missing - 1 and doc['truncated'] is False


def cut_copy(bag, folder, offset: int):
    """The bag as a crash leaves it: the MCAP cut at ``offset`` bytes, no metadata.yaml."""
    folder.mkdir(parents=True, exist_ok=True)
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    (folder / mcap.name).write_bytes(data[:offset])
    return folder, len(data)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.0, 1.0, exclude_max=True))
def test_truncated_mcap_reads_as_far_as_complete_records_go(recorded, tmp_path_factory, fraction):
    bag, live, sim = recorded
    size = next(bag.glob('*.mcap')).stat().st_size
    offset = int(fraction * size)
    folder, _ = cut_copy(bag, tmp_path_factory.mktemp('cut'), offset)
    try:
        result = analyze_bag(folder, partial=True)
    except BagError as exc:  # cut before anything analysable: one line that says why
        message = str(exc)
        assert '\n' not in message and str(folder) in message
        assert 'no /hexa/config' in message or 'did not finish' in message or 'not an MCAP' in message, message
        return
    assert result.partial is not None and result.partial.truncated
    k = result.partial.last_tick + 1
    assert 1 <= k <= len(sim.ticks.t_s)
    assert result.summary.to_dict() == sim_summary_of_first(sim, k)
    stream = stream_of(folder)
    assert stream.truncated


def test_later_cuts_read_more(recorded, tmp_path):
    bag, live, sim = recorded
    size = next(bag.glob('*.mcap')).stat().st_size
    seen = []
    for i, fraction in enumerate((0.5, 0.7, 0.9, 0.99)):
        folder, _ = cut_copy(bag, tmp_path / f'c{i}', int(fraction * size))
        result = analyze_bag(folder, partial=True)
        seen.append((result.partial.messages, result.partial.last_tick))
    assert seen == sorted(seen) and seen[0][1] < seen[-1][1]
    assert seen[-1][1] >= len(sim.ticks.t_s) - 10  # 1 % short: nearly every tick


def hexa(*args):
    return subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', *map(str, args)], capture_output=True, text=True, timeout=120
    )


def test_cli_exit_codes(recorded, tmp_path):
    bag, live, sim = recorded
    proc = hexa('analyze', bag, '--json')
    assert proc.returncode == 0 and 'complete' not in json.loads(proc.stdout), proc.stderr
    folder, size = cut_copy(bag, tmp_path / 'cut', 0)
    (folder / next(bag.glob('*.mcap')).name).write_bytes(next(bag.glob('*.mcap')).read_bytes()[: int(size * 0.8)])
    proc = hexa('analyze', folder, '--json')
    assert proc.returncode == 1, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc['complete'] is False and doc['truncated'] is True and doc['last_tick'] > 0
    assert proc.stderr.count('\n') == 1 and 'the bag is truncated' in proc.stderr
    assert f'metrics over ticks 0..{doc["last_tick"]}' in proc.stderr
    proc = hexa('analyze', folder)  # the table, then the line
    assert proc.returncode == 1 and 'ε max' in proc.stdout and 'Traceback' not in proc.stderr
    assert proc.stderr.count('\n') == 1 and 'the run did not finish' in proc.stderr
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'junk.mcap').write_bytes(bytes(range(256)) * 8)
    for target in (junk, junk / 'junk.mcap'):
        proc = hexa('analyze', target)
        assert proc.returncode == 2 and proc.stderr.count('\n') == 1, proc.stderr
        assert 'not an MCAP file' in proc.stderr
