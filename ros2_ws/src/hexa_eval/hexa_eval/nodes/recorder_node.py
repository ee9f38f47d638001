"""recorder: every hexa topic (and /clock) into a rosbag2 bag with MCAP storage.

Topics are discovered as they appear; each is read raw (the serialized bytes are written
as delivered) with reliable keep-all QoS and the durability its publishers offer, so
transient_local streams arrive complete even when the recorder matched late. Each topic's
offered QoS goes into the bag as rosbag2 records it, and each message gets a log time in sim
time (mode lockstep) or its reception time (realtime): hexa_eval.nodes.recording. Samples are
taken in batches every TAKE_PERIOD_S (hexa_ros.batch) and written in the order they were
received (a message that would go back in time on its topic: when the bag closes, with the
streams derived at close: Recorder.close_writers). The bag is closed when the run's summary has
been recorded, every required topic has been subscribed (a publisher this process has not
discovered yet is not missed: its transient_local history arrives when it is), and the
subscriptions have been quiet for QUIET_SCANS scan periods; or on SIGINT/SIGTERM after
draining; either way it opens.
"""

from __future__ import annotations

import json
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from hexa_eval.bag import BagWriter, typestore
from hexa_eval.bag_tf import LIVE_TOPICS, PoseFrames
from hexa_eval.nodes.recording import Timeline, contract_qos_names, is_stamped, offered_qos
from hexa_ros import qos, topics
from hexa_ros.batch import TAKE_PERIOD_S, BatchReader
from hexa_ros.params import ParamSpec, declare_all
from hexa_ros.runtime import node_main
from hexa_ros.sim_time import setup_sim_time
from hexa_ros.timers import create_timer

SCAN_PERIOD_S = 0.1
QUIET_SCANS = 3
DRAIN_LIMIT_S = 5.0
IGNORED = ('/rosout', '/parameter_events')

PARAMS = [
    ParamSpec('bag_dir', '', 'directory of the new bag (must not exist)'),
    ParamSpec(
        'prefixes',
        ['', topics.CLOCK],
        "record topics whose names start with one of these (relative: in the node's namespace, '' all of "
        'it; /clock as remapped)',
    ),
    ParamSpec(
        'required',
        [topics.SUMMARY],
        "topics the bag must hold before it closes (relative: in the node's namespace; hexa run: every stream "
        'of the run)',
    ),
    ParamSpec(
        'mode',
        'lockstep',
        "timing mode: the log times are sim time (lockstep: a message's header stamp, /clock's time, "
        'else the latest stamp received) or reception time (realtime)',
        choices=('lockstep', 'realtime'),
    ),
]


def observer_qos(publisher_infos) -> QoSProfile:
    """Reliable keep-all, as durable as every publisher offers (else incompatible)."""
    durable = bool(publisher_infos) and all(
        i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in publisher_infos
    )
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in publisher_infos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE,
    )


class Recorder(Node):
    PARAMS = PARAMS  # --help lists them (hexa_ros.runtime.node_main)

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        setup_sim_time(self)  # before any timer: how /clock is read (hexa_ros.sim_time)
        p = declare_all(self, PARAMS)
        if not p['bag_dir']:
            raise ValueError('recorder: bag_dir: must name the directory of the new bag')
        # relative names are the node's namespace's (hexa_ros.topics); /clock follows its remap
        ns = self.get_namespace()
        self.prefixes = tuple(
            self.resolve_topic_name(x) if x == topics.CLOCK else topics.prefix_in(ns, x) for x in p['prefixes']
        )
        self.required = frozenset(self.resolve_topic_name(t) for t in p['required'] if t)
        self._summary_topic = self.resolve_topic_name(topics.SUMMARY)
        self._own_status = self.resolve_topic_name(topics.RECORDER_STATUS)
        self.writer = BagWriter(p['bag_dir'])
        self.timeline = Timeline(sim_time=p['mode'] == 'lockstep')
        self._store = typestore()
        self._contract_qos = contract_qos_names(self.resolve_topic_name)
        #: Called with the BagWriter just before it closes, after every recorded message: streams
        #: derived from the recorded ones add their connections and messages here.
        self.close_writers = []
        self._in = BatchReader(self)
        self._received = 0
        self._seen_at_scan = 0
        self._quiet_scans = 0
        self._summary_seen = False
        self._frames = PoseFrames()  # the bag's /tf from the tool poses (hexa_eval.bag_tf), at close
        self.close_writers.append(self._frames.write)
        self._status_pub = self.create_publisher(String, topics.RECORDER_STATUS, qos.STATUS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = create_timer(self, SCAN_PERIOD_S, self._scan, clock=steady)
        self._take_timer = create_timer(self, TAKE_PERIOD_S, self._take, clock=steady)

    @property
    def closed(self) -> bool:
        return self.writer.closed

    def _wanted(self, name: str) -> bool:
        if name in LIVE_TOPICS:  # a live frame tree (a real ROS install's visualizer) is recorded as is
            return True
        return name not in IGNORED and name != self._own_status and name.startswith(self.prefixes)

    def _scan(self) -> None:
        if self.closed:
            return
        added = False
        for name, types in self.get_topic_names_and_types():
            if name in self._in.topics or not self._wanted(name):
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue
            contract = self._contract_qos.get(name)
            self.writer.add_topic(
                name,
                types[0],
                offered_qos([i.qos_profile for i in infos], getattr(qos, contract) if contract else None),
            )
            self.timeline.add_topic(name, is_stamped(self._store, types[0]))
            self._in.subscribe(_type_of(types[0]), name, observer_qos(infos))
            added = True
        # a new subscription is not quiet: its transient_local history is still on its way
        quiet = self._received == self._seen_at_scan and not added
        self._seen_at_scan = self._received
        self._quiet_scans = self._quiet_scans + 1 if quiet else 0
        if self._summary_seen and self._quiet_scans >= QUIET_SCANS and self.required <= set(self._in.topics):
            self.close()

    def _take(self) -> int:
        """Write every waiting sample, in the order received, at its log time; how many."""
        if self.closed:
            return 0
        batch = []
        self._in.take_all(lambda topic, data, received_ns: batch.append((received_ns, topic, data)))
        batch.sort(key=lambda sample: sample[0])
        timeline = self.timeline
        for received_ns, topic, data in batch:
            log_ns = timeline.log_time(topic, data, received_ns)
            if timeline.admit(topic, log_ns, data):
                self.writer.write(topic, log_ns, data)
            self._frames.record(topic, log_ns, data)
            if topic == self._summary_topic:
                self._summary_seen = True
        self._received += len(batch)
        return len(batch)

    def close(self) -> None:
        """Write what is left (the held messages, then the derived streams) and close the bag."""
        if self.closed:
            return
        for topic, log_ns, data in self.timeline.release():
            self.writer.write(topic, log_ns, data)
        for write in self.close_writers:
            write(self.writer)
        self.writer.close()
        doc = {'state': 'closed', 'path': str(self.writer.path), 'counts': dict(self.writer.counts)}
        self._status_pub.publish(String(data=json.dumps(doc)))

    def on_stop(self, _executor) -> None:
        """Drain what the middleware still holds (no executor needed: the samples are taken), then
        close the bag."""
        if self.closed:
            return
        t_end = time.monotonic() + DRAIN_LIMIT_S
        idle = 0
        while idle < QUIET_SCANS and time.monotonic() < t_end:
            idle = 0 if self._take() else idle + 1
            time.sleep(SCAN_PERIOD_S / 2)
        self.close()

    def destroy_node(self):
        self._in.destroy()
        return super().destroy_node()


def _type_of(name: str):
    """Message class of 'pkg/msg/Type'."""
    import importlib

    pkg, _, typ = name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), typ)


def main(argv=None) -> int:
    return node_main(Recorder, argv)


if __name__ == '__main__':
    raise SystemExit(main())
