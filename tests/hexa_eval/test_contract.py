"""docs/topics.md's generated tables are the code's (hexa_eval.graph.contract): the file is what
`make docs` makes of it, a change in the code shows up as a difference, the launcher passes no
parameter a node does not declare, and the recorder's streams are the contract's."""

from pathlib import Path

import pytest

from hexa_eval.graph import contract

ROOT = Path(__file__).resolve().parents[2]
TOPICS_MD = ROOT / 'docs' / 'topics.md'
SHORT_LINE = str(ROOT / 'tests' / 'ros' / 'short_line.yaml')


def test_docs_topics_md_is_what_the_code_generates():
    text = TOPICS_MD.read_text()
    assert contract.update(text) == text, 'docs/topics.md and the code disagree: run `make docs`'


def test_a_parameter_or_stream_changed_in_the_code_is_a_difference(monkeypatch):
    from hexa_cnc import servo_node
    from hexa_ros import contract as streams
    from hexa_ros.params import ParamSpec

    text = TOPICS_MD.read_text()
    monkeypatch.setattr(servo_node, 'PARAMS', servo_node.PARAMS + [ParamSpec('new_gain', 2.5, 'a new gain')])
    changed = contract.update(text)
    assert changed != text and '| new_gain | double | 2.5 |  | a new gain |' in changed
    monkeypatch.undo()
    monkeypatch.setattr(streams, 'STREAMS', streams.STREAMS[:-1])
    assert '| recorder_status |' in text
    assert '| recorder_status |' not in contract.update(text).split('<!-- generated: streams')[1].split('## ')[0]


def test_a_file_without_the_markers_is_refused_in_one_line():
    with pytest.raises(ValueError, match=r"^no generated part 'qos': expected the lines <!-- generated: qos"):
        contract.update('# topics\n')
    assert contract.main([str(ROOT / 'no-such.md')]) == 2


def test_every_parameter_the_launcher_passes_is_declared_by_its_node(tmp_path):
    from hexa_eval.graph.plan import node_plan
    from hexa_eval.runner import SimConfig

    declared = {exe.split('/')[1]: {s.name for s in specs} for _, exe, specs in contract.node_params()}
    for mode in ('lockstep', 'realtime'):
        plan = node_plan(SimConfig(task=SHORT_LINE, servo='pid'), mode=mode, bag_dir=tmp_path / 'bag')
        assert len(plan) == 12  # 10 nodes, the recorder, the visualizer
        for spec in plan:
            passed = set(spec.params) - {'use_sim_time'}  # rclpy's own
            assert passed <= declared[spec.executable], (spec.name, passed - declared[spec.executable])
            assert spec.executable != 'servo' or spec.params['contract_version'] == contract_version()


def contract_version():
    from hexa_ros.sdk import CONTRACT_VERSION

    return CONTRACT_VERSION


def test_the_recorder_records_every_stream_of_the_contract_but_its_own_and_the_diagnostics():
    from hexa_eval.graph.plan import recorded_topics
    from hexa_ros import topics
    from hexa_ros.contract import STREAMS, axis_topic

    every = {axis_topic(s, i) for s in STREAMS for i in topics.AXES}
    assert len(every) == len(STREAMS) - 2 + 2 * 6
    assert set(recorded_topics('lockstep')) == every - {topics.DIAGNOSTICS, topics.RECORDER_STATUS}
    assert set(recorded_topics('realtime')) == every - {topics.DIAGNOSTICS, topics.RECORDER_STATUS, topics.CLOCK}


def test_the_plan_writes_si_parameters_its_nodes_read_back_as_the_config_exactly(tmp_path):
    """The launcher's SI values (lower-case names) come back, through each node's own rows, as the
    core values the plan computed with, bit for bit; a "not set" stays unset."""
    from fractions import Fraction

    from hexa_eval.graph.plan import node_plan, node_specs
    from hexa_eval.runner import SimConfig

    config = SimConfig(task=SHORT_LINE, chord_mm=0.0123, feed_m_min=7.3, T_c_s=0.0031, tolerance_um=12.5).replace(
        sensor_max_mm=0.00037, v_max_mm_s=433.3, stiffness_N_per_um=123.456
    )
    plan = {s.name: s for s in node_plan(config, mode='lockstep', bag_dir=None, namespace='m7')}
    for name, spec in plan.items():
        assert all(k == k.lower() for k in spec.params), (name, spec.params)
    back = {
        name: {s.key: s.core(spec.params[s.name]) for s in node_specs(name) if s.name in spec.params}
        for name, spec in plan.items()
    }
    assert plan['cam'].params['chord_m'] == 1.23e-05 and back['cam']['chord_mm'] == 0.0123
    assert plan['cam'].params['feed_m_s'] == float(Fraction('7.3') / 60) and back['cam']['feed_m_min'] == 7.3
    assert plan['cam'].params['tc_s'] == 0.0031 and back['cam']['T_c_s'] == 0.0031
    assert plan['plant'].params['errors.sensor_max_m'] == 3.7e-07
    assert back['plant']['errors.sensor_max_mm'] == 0.00037 and back['plant']['axis.v_max_mm_s'] == 433.3
    assert plan['plant'].params['axis.stiffness_n_per_m'] == 123456000.0
    assert back['plant']['axis.stiffness_N_per_um'] == 123.456
    assert back['evaluator']['tolerance_um'] == 12.5 and plan['evaluator'].params['tolerance_m'] == 1.25e-05
    assert plan['path_follower'].params['accel_max_m_s2'] == 0.0  # not set (0) stays 0
    assert plan['evaluator'].params['accel_max_m_s2'] == -1.0  # the evaluator's "not set": -1, unscaled
    assert {s.namespace for s in plan.values()} == {'/m7'}
