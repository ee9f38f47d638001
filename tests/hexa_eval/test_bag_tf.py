"""hexa_eval.bag_tf: the bag's /tf and /tf_static from the recorded tool poses, read back with rosbags'
AnyReader (an independent reader): one base -> platform per pose at the pose's stamp and log time,
platform -> tool once, the frames of hexa_plant.visualization, the pose's frame prefix; nothing when
a live /tf was recorded, and a reason when the machine is unknown."""

import json

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from hexa_common.units import through_wire_mm
from hexa_eval.bag import BagWriter, typestore
from hexa_eval.bag_tf import TF, TF_STATIC, TF_TYPE, PoseFrames
from hexa_plant import visualization as vis
from hexa_plant.config import load_machine
from hexa_ros import wire

T0_NS = 1_000_000_000
N = 50


def config_bytes(machine: str) -> bytes:
    store = typestore()
    String = store.types['std_msgs/msg/String']
    return bytes(store.serialize_cdr(String(data=json.dumps({'machine': machine, 'task': 'x'})), 'std_msgs/msg/String'))


def record(tmp_path, *, frame='m2/base', machine='paper', live=False):
    """A bag of N tool poses through PoseFrames as the recorder feeds it; (bag, poses, log times, frames)."""
    rng = np.random.default_rng(11)
    pos = np.array([500.0, 20.0, 1200.0]) + rng.normal(size=(N, 3))
    q = Rotation.from_rotvec(rng.normal(size=(N, 3)) * 0.01).as_quat()
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    frames = PoseFrames()
    writer.add_topic('/m2/tool_pose', 'geometry_msgs/msg/PoseStamped')
    writer.add_topic('/m2/config', 'std_msgs/msg/String')
    if machine is not None:
        writer.write('/m2/config', 5, config_bytes(machine))
        frames.record('/m2/config', 5, config_bytes(machine))
    logs = 10**18 + np.arange(N) * 7_000_000 + rng.integers(0, 1000, N)  # reception times, not stamps
    for k in range(N):
        data = wire.pose_stamped(T0_NS + k * 1_000_000, pos[k], q[k], frame)
        writer.write('/m2/tool_pose', int(logs[k]), data)
        frames.record('/m2/tool_pose', int(logs[k]), data)
    if live:
        frames.record(TF, int(logs[0]), b'')
    frames.write(writer)
    writer.close()
    return bag, pos, q, logs, frames


def read(bag, topic):
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        assert all(c.msgtype == TF_TYPE for c in conns)
        if not conns:  # (no connections would read every topic)
            return []
        return [(t, reader.deserialize(data, c.msgtype)) for c, t, data in reader.messages(connections=conns)]


def test_every_recorded_pose_gets_its_base_to_platform_frame(tmp_path):
    bag, pos, q, logs, frames = record(tmp_path)
    tf = read(bag, TF)
    assert len(tf) == N and frames.n_poses == N and frames.problem is None
    machine = load_machine('paper')
    # the poses as the recorder got them: metres on the wire, back to mm (hexa_common.units)
    expected, _ = vis.frames(vis.plate_centre_mm(machine), through_wire_mm(pos), q)
    for k, (t, msg) in enumerate(tf):
        (one,) = msg.transforms
        assert t == logs[k]  # the pose's own log time: a player scrubs them together
        assert one.header.stamp.sec * 10**9 + one.header.stamp.nanosec == T0_NS + k * 1_000_000
        assert (one.header.frame_id, one.child_frame_id) == ('m2/base', 'm2/platform')
        tr, rot = one.transform.translation, one.transform.rotation
        np.testing.assert_array_equal([tr.x, tr.y, tr.z], expected.translation_m[k])
        np.testing.assert_array_equal([rot.x, rot.y, rot.z, rot.w], q[k])
        assert abs(tr.z - (pos[k, 2] + 236.458) / 1000.0) < 1e-3  # metres, the plate above the tool point


def test_the_fixed_platform_to_tool_offset_is_on_tf_static_once_and_composes_back(tmp_path):
    bag, pos, q, logs, _ = record(tmp_path)
    (static,) = read(bag, TF_STATIC)
    t, msg = static
    (one,) = msg.transforms
    assert t == logs[0] and (one.header.frame_id, one.child_frame_id) == ('m2/platform', 'm2/tool')
    offset = np.array([one.transform.translation.x, one.transform.translation.y, one.transform.translation.z])
    np.testing.assert_array_equal(offset, -vis.plate_centre_mm(load_machine('paper')) / 1000.0)
    for k, (_, m) in enumerate(read(bag, TF)):
        tr, rot = m.transforms[0].transform.translation, m.transforms[0].transform.rotation
        tool = np.array([tr.x, tr.y, tr.z]) + Rotation.from_quat([rot.x, rot.y, rot.z, rot.w]).apply(offset)
        assert np.max(np.abs(tool - pos[k] / 1000.0)) < 1e-12  # base -> platform -> tool is the tool pose


def test_a_live_tf_in_the_bag_is_not_duplicated(tmp_path):
    bag, *_, frames = record(tmp_path, live=True)
    assert frames.live and frames.messages() == []
    assert read(bag, TF) == [] and read(bag, TF_STATIC) == []


@pytest.mark.parametrize(
    'machine,why', [(None, 'no run configuration recorded'), ('no-such.yaml', 'cannot load the machine of the frames')]
)
def test_no_frames_without_the_machine_and_the_reason_is_kept(tmp_path, machine, why):
    bag, *_, frames = record(tmp_path, machine=machine)
    assert read(bag, TF) == [] and frames.problem.startswith(why)


def test_a_base_frame_without_prefix_gives_the_plain_tree(tmp_path):
    bag, *_ = record(tmp_path, frame='base')
    (_, msg), *_ = read(bag, TF)
    assert (msg.transforms[0].header.frame_id, msg.transforms[0].child_frame_id) == ('base', 'platform')
    (_, static), *_ = read(bag, TF_STATIC)
    assert (static.transforms[0].header.frame_id, static.transforms[0].child_frame_id) == ('platform', 'tool')
