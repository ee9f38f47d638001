"""The bag's frame tree: ``/tf`` and ``/tf_static`` (tf2_msgs/msg/TFMessage) from the tool poses.

tf2_msgs is not on PyPI, so no node here publishes /tf live; the recorder gives the bag the frames
anyway (SEAM17 B): it hands every sample it writes to PoseFrames.record(), which keeps the tool
poses (stamp, log time, 7 doubles: 72 bytes a tick) and the run's machine (from the SimConfig on
``config``), and at close PoseFrames.write() adds, serialized with rosbags' typestore,

- ``/tf``: base -> platform for every recorded tool pose, stamped with the pose's tick and logged at
  the pose's own log time, so a player scrubs them together;
- ``/tf_static``: platform -> tool once (the fixed offset), at the first pose's time.

Frames as hexa_plant.visualization defines them (the platform frame at the nominal plate's centre);
the parent is the tool pose's own frame_id and the children carry its prefix (``m2/base`` ->
``m2/platform``, ``m2/tool``), so the tree is the pose's. When the bag holds a live /tf (a real
ROS 2 install, where the visualizer publishes it), nothing is derived.
"""

from __future__ import annotations

import json
from array import array

import numpy as np

from hexa_common.timegrid import NS_PER_S
from hexa_ros import wire

TF, TF_STATIC = '/tf', '/tf_static'
TF_TYPE = 'tf2_msgs/msg/TFMessage'
LIVE_TOPICS = (TF, TF_STATIC)


def _is(topic: str, name: str) -> bool:
    """Topic is the contract's ``name`` whatever the namespace (/hexa/tool_pose, /m2/tool_pose)."""
    return topic == name or topic.endswith('/' + name)


class PoseFrames:
    """What the recorder needs for the bag's /tf (module docstring)."""

    def __init__(self) -> None:
        self.live = False  # a live /tf was recorded: nothing to derive
        self._log_ns = array('q')
        self._stamp_ns = array('q')
        self._values = array('d')  # x y z qx qy qz qw per pose (mm: hexa_ros.wire's core units)
        self.frame_id = None
        self.machine = None  # the run's machine name or path (SimConfig.machine)
        self.problem = None  # why no /tf was written, or None

    def record(self, topic: str, log_ns: int, data) -> None:
        """One sample the recorder has just written (topic, its log time, its bytes)."""
        if topic == TF:
            self.live = True
        elif _is(topic, 'tool_pose'):
            stamp, frame, values = wire.read_pose_stamped_values(data)
            self._log_ns.append(int(log_ns))
            self._stamp_ns.append(int(stamp))
            self._values.extend(values)
            self.frame_id = frame
        elif _is(topic, 'config') and self.machine is None:
            from hexa_eval.bag import typestore

            doc = json.loads(typestore().deserialize_cdr(bytes(data), 'std_msgs/msg/String').data)
            self.machine = doc.get('machine') if isinstance(doc, dict) else None

    @property
    def n_poses(self) -> int:
        return len(self._stamp_ns)

    def messages(self):
        """(topic, log time ns, serialized TFMessage) to add to the bag: empty when a live /tf was
        recorded, no pose was, or the machine is unknown (self.problem says which)."""
        if self.live:
            return []
        if not self.n_poses:
            self.problem = 'no tool pose recorded'
            return []
        if self.machine is None:
            self.problem = 'no run configuration recorded (the machine of the frames)'
            return []
        from hexa_eval.bag import typestore
        from hexa_plant.config import load_machine
        from hexa_plant.exceptions import MachineError
        from hexa_plant.visualization import PLATFORM, TOOL, frame_prefix_of, frames, plate_centre_mm

        try:
            machine = load_machine(self.machine)
        except MachineError as exc:
            self.problem = f'cannot load the machine of the frames: {exc}'
            return []
        values = np.frombuffer(self._values, dtype=float).reshape(-1, 7)
        to_platform, to_tool = frames(plate_centre_mm(machine), values[:, :3], values[:, 3:])
        prefix = frame_prefix_of(self.frame_id)
        store = typestore()
        T = store.types
        Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
        Vector3, Quaternion = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
        Transform, Stamped = T['geometry_msgs/msg/Transform'], T['geometry_msgs/msg/TransformStamped']
        TFMessage = T[TF_TYPE]

        def message(stamp_ns, parent, child, t, q) -> bytes:
            sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
            one = Stamped(
                header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=parent),
                child_frame_id=child,
                transform=Transform(
                    translation=Vector3(x=t[0], y=t[1], z=t[2]), rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
                ),
            )
            return bytes(store.serialize_cdr(TFMessage(transforms=[one]), TF_TYPE))

        platform, tool = prefix + PLATFORM, prefix + TOOL
        t_m, q = to_platform.translation_m.tolist(), to_platform.quaternion.tolist()
        out = [(TF_STATIC, self._log_ns[0], message(self._stamp_ns[0], platform, tool, *_row(to_tool, 0)))]
        order = np.argsort(np.frombuffer(self._log_ns, dtype=np.int64), kind='stable')  # a topic's log times rise
        out += [
            (TF, self._log_ns[j], message(self._stamp_ns[j], self.frame_id, platform, t_m[j], q[j]))
            for j in order.tolist()
        ]
        return out

    def write(self, writer) -> int:
        """Add the derived frames to a hexa_eval.bag.BagWriter still open (the recorder's close_writers);
        how many messages. Offered QoS as tf2's publishers offer it, so `ros2 bag play` republishes
        /tf_static latched."""
        out = self.messages()
        if out:
            writer.add_topic(TF, TF_TYPE, [tf_qos(static=False)])
            writer.add_topic(TF_STATIC, TF_TYPE, [tf_qos(static=True)])
        for topic, log_ns, data in out:
            writer.write(topic, log_ns, data)
        return len(out)


def tf_qos(static: bool):
    """rosbag2's record of tf2's publisher QoS: /tf reliable volatile keep-last 100, /tf_static
    reliable transient_local keep-last 1; no deadline, lifespan or lease (rmw's infinite)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    infinite = QosTime(9223372036, 854775807)
    return Qos(
        QosHistory.KEEP_LAST,
        1 if static else 100,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if static else QosDurability.VOLATILE,
        infinite,
        infinite,
        QosLiveliness.AUTOMATIC,
        infinite,
        False,
    )


def _row(transforms, j: int):
    return transforms.translation_m[j].tolist(), transforms.quaternion[j].tolist()
