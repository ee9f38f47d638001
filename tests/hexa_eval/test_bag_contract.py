"""hexa_eval.bag and the topic contract: a bag recorded before metres went on the wire (no
contract version in its /hexa/config) or under another contract is refused in one line
(exit 2), never decoded into numbers 1000 times off; a bag of this contract is read."""

import json
import os
import subprocess
import sys

import pytest

from hexa_eval.bag import BagWriter, analyze_bag, config_document, config_of, typestore
from hexa_eval.exceptions import BagError
from hexa_eval.runner import SimConfig
from hexa_ros.topics import CONTRACT_VERSION

STRING = 'std_msgs/msg/String'


def write_bag(path, config_doc, pose_mm=None):
    """A bag of a finished run's documents, and one tool pose written as that run wrote it."""
    store = typestore()
    bag = BagWriter(path)

    def put(topic, doc, t):
        bag.add_topic(topic, STRING)
        bag.write(topic, t, store.serialize_cdr(store.types[STRING](data=json.dumps(doc)), STRING))

    put('/hexa/config', config_doc, 1)
    put('/hexa/status', {'state': 'done', 'T_s_ns': 1_000_000, 't0_ns': 0, 'n_ticks': 1}, 2)
    if pose_mm is not None:
        bag.add_topic('/hexa/tool_pose', 'geometry_msgs/msg/PoseStamped')
        bag.write('/hexa/tool_pose', 3, pose_mm)
    bag.close()
    return path


def old_contract_pose():
    """A contract-1 tool pose (frame hexa_base, the point in millimetres), as rclpy wrote it."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message

    msg = PoseStamped()
    msg.header.frame_id = 'hexa_base'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 100.0, -20.0, 1150.0
    return serialize_message(msg)


def test_the_config_document_names_this_contract_and_reads_back():
    config = SimConfig(task='paper-arc', seed=3)
    doc = json.loads(json.dumps(config_document(config)))
    assert doc['contract_version'] == CONTRACT_VERSION
    assert config_of('bag', doc) == config
    assert doc['contract_version'] == CONTRACT_VERSION  # the caller's document is left as it was


def test_a_bag_from_before_the_contract_version_is_refused_in_one_line(tmp_path):
    old = SimConfig().to_dict()  # what the evaluator published before: no version
    bag = write_bag(tmp_path / 'old', old, old_contract_pose())
    with pytest.raises(BagError) as err:
        analyze_bag(bag)
    message = str(err.value)
    assert message.startswith(f'{bag}: the bag names no topic contract')
    assert 'millimetres' in message and f'contract {CONTRACT_VERSION}' in message and '\n' not in message
    with pytest.raises(BagError, match='names no topic contract'):
        analyze_bag(bag, partial=True)  # not read as a partial run either


def test_a_bag_of_another_contract_is_refused_naming_it(tmp_path):
    doc = dict(SimConfig().to_dict(), contract_version=CONTRACT_VERSION - 1)
    bag = write_bag(tmp_path / 'other', doc)
    with pytest.raises(BagError, match=rf'was recorded under topic contract {CONTRACT_VERSION - 1}; this hexa reads'):
        analyze_bag(bag)


def test_hexa_analyze_exits_2_with_one_line_on_an_old_bag(tmp_path):
    bag = write_bag(tmp_path / 'old', SimConfig().to_dict(), old_contract_pose())
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run(
        [sys.executable, '-m', 'hexa_eval.cli', 'analyze', str(bag)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'names no topic contract' in lines[0] and 'Traceback' not in proc.stderr
    assert proc.stdout == ''


def test_a_bag_of_this_contract_passes_the_check(tmp_path):
    # past the contract check, the run is read: this one holds no ticks, which analyze then says
    bag = write_bag(tmp_path / 'new', config_document(SimConfig()))
    with pytest.raises(BagError, match='no tick has both'):
        analyze_bag(bag)
