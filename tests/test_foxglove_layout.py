"""docs/foxglove/hexa.json, the Foxglove (and Lichtblick) layout the README points to, names only what
the contract has: every topic of its panels is a stream of hexa_ros.contract in the default namespace
(or the frame tree the bag gets, hexa_eval.bag_tf), every plotted field exists in that stream's message
type, each plotted index is the element its label names, and the 3-D panel follows the base frame."""

import json
import re
from pathlib import Path

import pytest

from hexa_eval.bag import typestore
from hexa_eval.bag_tf import LIVE_TOPICS, TF_TYPE
from hexa_plant import visualization as vis
from hexa_ros import topics
from hexa_ros.contract import STREAMS, axis_topic
from hexa_ros.conversions import LEG_NAMES

LAYOUT = Path(__file__).resolve().parents[1] / 'docs' / 'foxglove' / 'hexa.json'
NAMESPACE = '/hexa'  # hexa run's default --namespace
#: /hexa/errors' joint names (SEAM17 B: the evaluator's, in metres).
ERROR_NAMES = ('epsilon', 'epsilon_z', 'tangential', 'transverse', 'delta')
PATH = re.compile(r'^(?P<topic>/[A-Za-z0-9_/]+)\.(?P<field>[a-z_]+)\[(?P<index>\d+)\]$')


def layout() -> dict:
    return json.loads(LAYOUT.read_text())


def resolved(topic: str) -> str:
    """A contract topic's full name in the default namespace (relative names: SEAM17 B)."""
    return topic if topic.startswith('/') else f'{NAMESPACE}/{topic}'


def contract() -> dict:
    """Full topic name -> message type ('pkg/msg/Type') of every stream, axes expanded, and the frames."""
    out = {}
    for s in STREAMS:
        pkg, _, name = s.msg_type.partition('/')
        for i in topics.AXES:
            out[resolved(axis_topic(s, i))] = f'{pkg}/msg/{name}'
    out.update({t: TF_TYPE for t in LIVE_TOPICS})
    return out


def leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return leaves(node['first']) + leaves(node['second'])


def plot_paths():
    for panel_id, config in layout()['configById'].items():
        if panel_id.startswith('Plot!'):
            for path in config['paths']:
                yield panel_id, path


def test_the_layout_tree_shows_every_configured_panel_once():
    doc = layout()
    shown = leaves(doc['layout'])
    assert sorted(shown) == sorted(doc['configById']) and len(set(shown)) == len(shown)
    kinds = sorted(p.split('!')[0] for p in shown)
    assert kinds == ['3D', 'Plot', 'Plot']


def test_the_3d_panel_shows_the_markers_and_the_path_in_the_frame_tree_from_base():
    (panel,) = [c for p, c in layout()['configById'].items() if p.startswith('3D!')]
    known = contract()
    assert panel['followTf'] == vis.BASE
    for topic, settings in panel['topics'].items():
        assert topic in known, f'{topic}: not a stream of the contract'
        assert settings['visible'] is True
    types = {known[t] for t in panel['topics']}
    assert types == {'visualization_msgs/msg/MarkerArray', 'nav_msgs/msg/Path', TF_TYPE}
    assert resolved(topics.MARKERS) in panel['topics']
    assert {k.removeprefix('frame:') for k in panel['transforms']} == {vis.BASE, vis.PLATFORM, vis.TOOL}
    assert panel['layers']['grid']['frameId'] == vis.BASE


@pytest.mark.parametrize('panel_id,path', list(plot_paths()), ids=lambda v: v if isinstance(v, str) else v['value'])
def test_every_plotted_path_is_a_field_of_a_contract_stream_and_its_label_names_the_element(panel_id, path):
    m = PATH.match(path['value'])
    assert m, f'{path["value"]}: not TOPIC.field[index]'
    topic, field, index = m['topic'], m['field'], int(m['index'])
    known = contract()
    if topic == f'{NAMESPACE}/errors' and topic not in known:
        pytest.skip("the evaluator's errors stream is not in this branch's contract yet (SEAM17 B)")
    assert topic in known, f'{topic}: not a stream of the contract'
    msg_type = typestore().types[known[topic]]
    assert field in msg_type.__dataclass_fields__, f'{known[topic]} has no field {field}'
    names = {f'{NAMESPACE}/errors': ERROR_NAMES, f'{NAMESPACE}/joint_states': LEG_NAMES}[topic]
    assert index < len(names) and names[index] in path['label'], (path['label'], names)
    assert path['timestampMethod'] == 'headerStamp'  # sim time: every per-tick message carries its tick
    assert path['enabled'] is True


def test_the_plots_are_the_ones_the_issue_asks_for():
    paths = {p['value'] for _, p in plot_paths()}
    assert {f'{NAMESPACE}/errors.position[{ERROR_NAMES.index(n)}]' for n in ('epsilon_z', 'delta')} <= paths
    assert {f'{NAMESPACE}/joint_states.position[{i}]' for i in range(6)} <= paths


def test_the_errors_stream_when_the_contract_has_it_is_a_joint_state():
    errors = [s for s in STREAMS if resolved(s.topic) == f'{NAMESPACE}/errors']
    if not errors:
        pytest.skip("the evaluator's errors stream is not in this branch's contract yet (SEAM17 B)")
    (stream,) = errors
    assert stream.msg_type == 'sensor_msgs/JointState'
    if all(name in stream.content for name in ERROR_NAMES):  # where the row lists the names: in this order
        at = [stream.content.index(f'{name}') for name in ERROR_NAMES]
        assert at == sorted(at), stream.content
