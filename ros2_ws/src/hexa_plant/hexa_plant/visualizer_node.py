"""visualizer: the machine as a visualization_msgs/MarkerArray, so that a 3-D view shows it moving.

It reads the plant's tool poses (``tool_pose``, raw, with the observers' reliable keep-all QoS) in
batches every TAKE_PERIOD_S (hexa_ros.batch: an observer, not in the lock-step barrier, and no
/clock reader), keeps one pose per 1/rate_hz of sim time (the poses' stamps; hexa_plant.visualization
.decimate) and publishes for it, stamped with the pose's tick, ``markers``: the six legs (cylinders,
ns ``legs``, ids 1-6), the base plate and the moving plate (closed line strips through the joints,
ns ``base_plate`` / ``platform_plate``), the joints (ns ``joints``, a sphere list), the tool (ns
``tool``: id 0 the spindle from the plate's centre to the tool point, id 1 the tool point), in
metres, frame ``<frame_prefix>base``. The legs are those of the true machine the plant moves (the
same machine, seed and configuration errors as the plant's parameters say), so each leg is as long
as the plant's true length at that tick.

Where tf2_msgs is importable (a real ROS 2 install: it is not on PyPI), it also publishes the frame
tree live: ``/tf`` base -> platform with every marker frame, ``/tf_static`` platform -> tool once.
The bag gets ``/tf`` from the recorder either way (hexa_eval.bag_tf).
"""

from __future__ import annotations

import math
import struct
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hexa_common.limits import SIM_LIMITS
from hexa_common.timegrid import seconds_to_ns
from hexa_plant import visualization as vis
from hexa_plant.config import load_machine
from hexa_plant.errors import LIMITS as ERROR_LIMITS
from hexa_plant.errors import ErrorDraws
from hexa_plant.exceptions import MachineError
from hexa_ros import conversions, qos, topics, wire
from hexa_ros.batch import TAKE_PERIOD_S, BatchReader
from hexa_ros.exceptions import ParameterError
from hexa_ros.params import FRAME_PREFIX, ParamSpec, declare_all
from hexa_ros.runtime import node_main
from hexa_ros.timers import create_timer

try:  # a real ROS 2 install has it; the PyPI wheels do not
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the install
    TFMessage = None

DEFAULT_RATE_HZ = 25.0
TF_TOPIC, TF_STATIC_TOPIC = '/tf', '/tf_static'
#: Line width of the plates' outlines and size of the joints' spheres, tool point and spindle (m).
LINE_WIDTH_M = 0.01
JOINT_DIAMETER_M = 0.03
TOOL_POINT_DIAMETER_M = 0.02
SPINDLE_DIAMETER_M = 0.05
COLOURS = {  # r, g, b, a
    'legs': (0.27, 0.51, 0.71, 1.0),
    'base_plate': (0.25, 0.25, 0.25, 1.0),
    'platform_plate': (0.93, 0.55, 0.14, 1.0),
    'joints': (0.1, 0.1, 0.1, 1.0),
    'tool': (0.80, 0.15, 0.15, 1.0),
}

PARAMS = [
    ParamSpec.of('machine', SIM_LIMITS['machine'], 'paper', "built-in machine name or machine YAML path (the plant's)"),
    ParamSpec.of('seed', SIM_LIMITS['seed'], 0, "seed of the configuration error draw (the plant's)"),
    ParamSpec.of(
        'errors.oa_max_mm', ERROR_LIMITS['oa_max_mm'], 0.0, "base joint position error (the plant's), uniform(±max) [m]"
    ),
    ParamSpec.of(
        'errors.cb_max_mm',
        ERROR_LIMITS['cb_max_mm'],
        0.0,
        "platform joint position error (the plant's), uniform(±max) [m]",
    ),
    ParamSpec('rate_hz', DEFAULT_RATE_HZ, 'marker frames per second of sim time (tool pose stamps)', low=0.1, high=1e4),
    FRAME_PREFIX,
]

#: markers: every frame reaches a late or slow reader (the recorder) as the control streams do.
MARKERS_QOS = qos.OBSERVED
TF_STATIC_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def true_machine(name: str, seed: int, oa_max_mm: float, cb_max_mm: float):
    """(nominal, true) machine, the true one drawn as hexa_plant.plant_model.Plant draws it."""
    nominal = load_machine(name)
    return nominal, nominal.perturbed(ErrorDraws.from_seed(seed).configuration, oa_max_mm, cb_max_mm)


def _marker(ns: str, mid: int, kind: int, frame: str) -> Marker:
    m = Marker()
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    r, g, b, a = COLOURS[ns]
    m.color = ColorRGBA(r=r, g=g, b=b, a=a)
    return m


def _points(rows) -> list:
    return [Point(x=x, y=y, z=z) for x, y, z in np.asarray(rows, dtype=float).tolist()]


def _set_cylinder(m: Marker, centre, quaternion, length: float, diameter: float) -> None:
    p, o = m.pose.position, m.pose.orientation
    p.x, p.y, p.z = (float(v) for v in centre)
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
    m.scale.x = m.scale.y = diameter
    m.scale.z = float(length)


class MarkerBuilder:
    """The MarkerArray of one machine, built once and updated per frame (what changes: stamps, the
    legs' poses and lengths, the moving plate's points, the tool)."""

    def __init__(self, machine, frame: str):
        self.machine = machine
        self.strut_m = vis.strut_diameter_m(machine)
        self.legs = [_marker('legs', i, Marker.CYLINDER, frame) for i in range(1, 7)]
        self.base_plate = _marker('base_plate', 0, Marker.LINE_STRIP, frame)
        self.platform_plate = _marker('platform_plate', 0, Marker.LINE_STRIP, frame)
        self.joints = _marker('joints', 0, Marker.SPHERE_LIST, frame)
        self.spindle = _marker('tool', 0, Marker.CYLINDER, frame)
        self.tip = _marker('tool', 1, Marker.SPHERE, frame)
        for m in (self.base_plate, self.platform_plate):
            m.scale.x = LINE_WIDTH_M
        self.joints.scale.x = self.joints.scale.y = self.joints.scale.z = JOINT_DIAMETER_M
        self.tip.scale.x = self.tip.scale.y = self.tip.scale.z = TOOL_POINT_DIAMETER_M
        self.markers = [*self.legs, self.base_plate, self.platform_plate, self.joints, self.spindle, self.tip]
        self.base_points = None

    def build(self, stamp_ns: int, scene: vis.Scene, j: int) -> MarkerArray:
        """The markers of pose j of scene, stamped stamp_ns."""
        stamp = conversions.time_msg(stamp_ns)
        centre, quat, length = vis.cylinders(scene.legs_m[j])
        for i, m in enumerate(self.legs):
            _set_cylinder(m, centre[i], quat[i], length[i], self.strut_m)
        if self.base_points is None:  # the base plate does not move
            self.base_plate.points = self.base_points = _points(scene.base_outline_m)
        self.platform_plate.points = _points(scene.platform_outline_m[j])
        self.joints.points = _points(scene.legs_m[j].reshape(-1, 3))
        c, q, n = vis.cylinders(scene.tool_m[j])
        _set_cylinder(self.spindle, c, q, n, SPINDLE_DIAMETER_M)
        tip = self.tip.pose.position
        tip.x, tip.y, tip.z = (float(v) for v in scene.tool_m[j, 1])
        for m in self.markers:
            m.header.stamp = stamp
        return MarkerArray(markers=self.markers)


class MarkerWriter:
    """MarkerBuilder's arrays as serialized CDR, written by patching the bytes of one template.

    Converting a MarkerArray of eleven markers from Python to C costs rclpy ~2 ms (per field checks),
    and only its doubles and stamps change from frame to frame, always at the same byte offsets (the
    shape is fixed: six legs, 7 + 7 outline points, 12 joints). The template is serialized once with a
    distinct sentinel in every changing field, the sentinels' offsets are found in the bytes (each
    must occur exactly once), and a frame is the template with its values written there.
    tests/hexa_plant/test_visualizer_node.py holds the bytes equal to rclpy's serialization."""

    def __init__(self, builder: MarkerBuilder, scene: vis.Scene):
        self.builder = builder
        n_doubles = self._n_doubles(scene)
        sentinels = [math.ldexp(1.0 + (i + 1) / 4096.0, 900) for i in range(n_doubles)]
        secs = [2_000_000_000 - i for i in range(len(builder.markers))]
        nsecs = [999_000_000 + i for i in range(len(builder.markers))]
        template = conversions.serialized(self._fill(builder.build(0, scene, 0), sentinels, secs, nsecs))
        self._doubles = np.array([self._offset(template, struct.pack('<d', v)) for v in sentinels])
        self._sec = np.array([self._offset(template, struct.pack('<i', v)) for v in secs])
        self._nsec = np.array([self._offset(template, struct.pack('<I', v)) for v in nsecs])
        self._template = np.frombuffer(template, dtype=np.uint8).copy()
        self._double_bytes = (self._doubles[:, None] + np.arange(8)).ravel()
        self._int_bytes = (np.concatenate([self._sec, self._nsec])[:, None] + np.arange(4)).ravel()
        self.builder.build(0, scene, 0)  # the builder's markers back to real values

    @staticmethod
    def _offset(data: bytes, pattern: bytes) -> int:
        at = data.find(pattern)
        if at < 0 or data.find(pattern, at + 1) >= 0:
            raise RuntimeError('visualizer: a marker field is not at one fixed place in the serialized array')
        return at

    def _n_doubles(self, scene) -> int:
        return len(self.values(scene, 0))

    def values(self, scene: vis.Scene, j: int) -> np.ndarray:
        """The changing doubles of pose j, in the order _fill() sets them."""
        centre, quat, length = vis.cylinders(scene.legs_m[j])
        c, q, n = vis.cylinders(scene.tool_m[j])
        return np.concatenate(
            [
                np.column_stack([centre, quat, length]).ravel(),
                scene.platform_outline_m[j].ravel(),
                scene.legs_m[j].reshape(-1),
                c,
                q,
                [n],
                scene.tool_m[j, 1],
            ]
        )

    def _fill(self, array: MarkerArray, values, secs, nsecs) -> MarkerArray:
        """The array with values (in values()' order) and stamps set: the template's sentinels."""
        it = iter(values)
        for m in self.builder.legs:
            p, o = m.pose.position, m.pose.orientation
            p.x, p.y, p.z, o.x, o.y, o.z, o.w, m.scale.z = (next(it) for _ in range(8))
        for pt in list(self.builder.platform_plate.points) + list(self.builder.joints.points):
            pt.x, pt.y, pt.z = next(it), next(it), next(it)
        sp = self.builder.spindle
        p, o = sp.pose.position, sp.pose.orientation
        p.x, p.y, p.z, o.x, o.y, o.z, o.w, sp.scale.z = (next(it) for _ in range(8))
        tip = self.builder.tip.pose.position
        tip.x, tip.y, tip.z = next(it), next(it), next(it)
        for m, sec, nsec in zip(self.builder.markers, secs, nsecs):
            m.header.stamp = Time(sec=sec, nanosec=nsec)  # its own (build() shares one among the markers)
        return array

    def write(self, stamp_ns: int, scene: vis.Scene, j: int) -> bytes:
        """The serialized MarkerArray of pose j of scene, stamped stamp_ns."""
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        out = self._template.copy()
        out[self._double_bytes] = np.ascontiguousarray(self.values(scene, j), dtype='<f8').view(np.uint8)
        k = len(self._sec)
        ints = np.concatenate(
            [np.full(k, sec, dtype='<i4').view(np.uint8), np.full(k, nsec, dtype='<u4').view(np.uint8)]
        )
        out[self._int_bytes] = ints
        return out.tobytes()


class Visualizer(Node):
    def __init__(self, **kwargs):
        super().__init__('visualizer', **kwargs)
        p = declare_all(self, PARAMS)
        try:
            self.nominal, self.machine = true_machine(
                p['machine'], p['seed'], p['errors.oa_max_mm'], p['errors.cb_max_mm']
            )
        except MachineError as exc:  # one line naming the node and the parameter (hexa_ros.runtime.node_main)
            raise ParameterError(f'{self.get_name()}: machine={p["machine"]!r}: {exc.one_line()}') from None
        self.prefix = p['frame_prefix']
        self.frames = {name: self.prefix + name for name in (vis.BASE, vis.PLATFORM, vis.TOOL)}
        # the frames are the nominal plate's (a definition, not a measurement), the legs the true machine's
        self.centre_mm = vis.plate_centre_mm(self.nominal)
        self.period_ns = max(1, seconds_to_ns(1.0 / p['rate_hz']))
        self._origin = self._last_bucket = None
        self._markers = MarkerBuilder(self.machine, self.frames[vis.BASE])
        self._writer = None  # MarkerWriter, from the first scene (its shape fixes the byte offsets)
        self._pub = self.create_publisher(MarkerArray, topics.MARKERS, MARKERS_QOS)
        self._tf = self._tf_static = None
        if TFMessage is not None:
            self._tf = self.create_publisher(TFMessage, TF_TOPIC, qos.CONTROL)
            self._tf_static = self.create_publisher(TFMessage, TF_STATIC_TOPIC, TF_STATIC_QOS)
            self._static_sent = False
        self.published = 0
        self.publish_s = 0.0  # wall time spent building and publishing (the cost per frame)
        self._in = BatchReader(self)
        self._in.subscribe(PoseStamped, topics.TOOL_POSE, qos.OBSERVER)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._take_timer = create_timer(self, TAKE_PERIOD_S, self._take, clock=steady)

    def _take(self) -> None:
        poses = []
        self._in.take_all(lambda _topic, data, _received: poses.append(wire.read_pose_stamped_values(data)))
        if poses:
            self.draw([s for s, _, _ in poses], np.array([v for _, _, v in poses], dtype=float))

    def draw(self, stamps_ns, values) -> int:
        """Publish the frames of these poses (stamps (n,), rows x y z qx qy qz qw in mm) that the rate
        keeps; how many."""
        t0 = time.perf_counter()
        mask, self._last_bucket, self._origin = vis.decimate(stamps_ns, self.period_ns, self._origin, self._last_bucket)
        keep = np.flatnonzero(mask)
        if keep.size == 0:
            return 0
        values = np.asarray(values, dtype=float)[keep]
        scene = vis.scene(self.machine, values[:, :3], values[:, 3:], centre_mm=self.centre_mm)
        if self._writer is None:  # once: not a frame's cost
            setup = time.perf_counter()
            self._writer = MarkerWriter(self._markers, scene)
            t0 += time.perf_counter() - setup
        for j, k in enumerate(keep):
            stamp = int(stamps_ns[k])
            self._pub.publish(self._writer.write(stamp, scene, j))
            if self._tf is not None:
                self._publish_tf(stamp, scene, j)
        self.published += keep.size
        self.publish_s += time.perf_counter() - t0
        return int(keep.size)

    def _publish_tf(self, stamp_ns: int, scene: vis.Scene, j: int) -> None:  # pragma: no cover - needs tf2_msgs
        def transform(parent, child, t, q):
            msg = TransformStamped()
            msg.header.stamp = conversions.time_msg(stamp_ns)
            msg.header.frame_id, msg.child_frame_id = parent, child
            tr, rot = msg.transform.translation, msg.transform.rotation
            tr.x, tr.y, tr.z = (float(v) for v in t)
            rot.x, rot.y, rot.z, rot.w = (float(v) for v in q)
            return msg

        f = self.frames
        b2p, p2t = scene.base_to_platform, scene.platform_to_tool
        self._tf.publish(
            TFMessage(transforms=[transform(f['base'], f['platform'], b2p.translation_m[j], b2p.quaternion[j])])
        )
        if not self._static_sent:
            static = transform(f['platform'], f['tool'], p2t.translation_m[j], p2t.quaternion[j])
            self._tf_static.publish(TFMessage(transforms=[static]))
            self._static_sent = True

    def destroy_node(self):
        if hasattr(self, '_in'):
            self._in.destroy()
        return super().destroy_node()


def main(argv=None) -> int:
    return node_main(Visualizer, argv)


if __name__ == '__main__':
    raise SystemExit(main())
