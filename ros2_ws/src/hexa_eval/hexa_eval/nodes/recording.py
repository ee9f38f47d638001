"""What the recorder writes beside each message's bytes, as rosbag2 does: each topic's offered QoS
(metadata.yaml and the MCAP channel, rosbag2's format) and each message's log time. Pure (no
rclpy): the recorder node hands in rclpy's QoS profiles, read here by attribute.

Offered QoS: one profile per publisher the recorder discovered when it subscribed (what rosbag2
records, and what `ros2 bag play` adapts its publishers to: the tables are republished
transient_local, so hexa's own late-joining readers still match). Reliability, durability,
deadline, lifespan and liveliness are the publisher's, from its discovered endpoint; history and
depth, which DDS discovery does not carry (rclpy reports them unknown, depth 0), are the ones the
hexa contract gives the stream (hexa_ros.contract, hexa_ros.qos); a topic outside the contract
keeps them unknown, as rosbag2 writes them.

Log times, so a player's timeline runs in the time the messages speak of:
- sim time (lock-step): a message whose first field is a std_msgs/Header or a Time (/clock's
  rosgraph_msgs/Clock) is logged at that stamp; any other (the JSON std_msgs/String documents:
  task, config, status, summary, abort; a MarkerArray) at the latest stamp the recorder has
  received before it, 0 before the first. The tables are stamped 0 and the ticks from t0 (1 s),
  so a lock-step bag spans 0 .. t0 + the run's simulated length.
- reception time (realtime): the middleware's reception time of each sample (stamps are wall
  times there as well).
A topic's log times never go back in the order the messages are written: one that would (a
topic with several publishers, a publisher out of order) is held back and written when the bag
closes, the held ones sorted by log time. Indexed readers (rosbags, the mcap library, ros2 bag,
Foxglove) read every topic in log-time order either way; everything in order is written as it
arrives, so a bag cut by a crash still holds it (hexa analyze reads a cut MCAP).
"""

from __future__ import annotations

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from hexa_common.timegrid import NS_PER_S
from hexa_ros import contract, topics, wire
from hexa_ros.exceptions import WireError

# A first field of one of these types is the message's stamp (what hexa_ros.wire.read_stamp reads).
STAMP_TYPES = ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time')


def _policy(enum, value):
    """The rosbags member named like an rclpy policy (by name: the numbering is the same but the
    members differ, MANUAL_BY_NODE); UNKNOWN for a name rosbags lacks."""
    return enum.__members__.get(getattr(value, 'name', str(value)), enum.UNKNOWN)


def qos_time(duration) -> QosTime:
    """An rclpy Duration (anything with .nanoseconds) as rosbag2 writes it: {sec, nsec}; rclpy's
    Infinite (2**63 - 1 ns) becomes RMW_DURATION_INFINITE, {9223372036, 854775807}."""
    sec, nsec = divmod(int(duration.nanoseconds), NS_PER_S)
    return QosTime(sec, nsec)


def bag_qos(offered, contract_profile=None) -> Qos:
    """rosbag2's record of one publisher's offered profile (an rclpy QoSProfile from its endpoint
    info); history and depth from ``contract_profile`` when the endpoint leaves them unknown."""
    history, depth = offered.history, offered.depth
    if contract_profile is not None and _policy(QosHistory, history) in (QosHistory.UNKNOWN, QosHistory.SYSTEM_DEFAULT):
        history, depth = contract_profile.history, contract_profile.depth
    return Qos(
        _policy(QosHistory, history),
        int(depth),
        _policy(QosReliability, offered.reliability),
        _policy(QosDurability, offered.durability),
        qos_time(offered.deadline),
        qos_time(offered.lifespan),
        _policy(QosLiveliness, offered.liveliness),
        qos_time(offered.liveliness_lease_duration),
        bool(offered.avoid_ros_namespace_conventions),
    )


def offered_qos(endpoint_profiles, contract_profile=None) -> list[Qos]:
    """One rosbag2 profile per discovered publisher of a topic (bag_qos)."""
    return [bag_qos(p, contract_profile) for p in endpoint_profiles]


def contract_qos_names(resolve) -> dict[str, str]:
    """Full topic name -> the hexa_ros.qos profile name the contract gives the stream (per-axis
    topics for every axis); ``resolve`` turns a contract topic into the name the recorder sees
    (Node.resolve_topic_name: the namespace and remappings of relative names)."""
    out = {}
    for stream in contract.STREAMS:
        names = [contract.axis_topic(stream, i) for i in topics.AXES] if '<i>' in stream.topic else [stream.topic]
        for name in names:
            out[resolve(name)] = stream.qos
    return out


def is_stamped(store, msgtype: str) -> bool:
    """The message's first field is a Header or a Time (its log time in sim time is that stamp)."""
    try:
        fields = store.fielddefs[msgtype][1]
    except KeyError:
        return False
    if not fields:
        return False
    _, (_, type_name) = fields[0]
    return type_name in STAMP_TYPES


class Timeline:
    """Log times of the recorded messages (module docstring), and the ones held back because they
    would go back in time on their topic."""

    def __init__(self, sim_time: bool) -> None:
        self.sim_time = sim_time
        self.latest_ns = 0  # the latest stamp received (sim time)
        self._stamped: dict[str, bool] = {}
        self._last: dict[str, int] = {}  # topic -> log time of its last message written
        self._held: list[tuple[int, int, str, bytes]] = []  # (log ns, arrival, topic, bytes)
        self.unreadable_stamps = 0  # stamped messages whose stamp did not decode: logged at latest_ns

    def add_topic(self, topic: str, stamped: bool) -> None:
        self._stamped[topic] = stamped

    def log_time(self, topic: str, data, received_ns: int) -> int:
        """The log time (ns) of a message received now (in reception order)."""
        if not self.sim_time:
            return int(received_ns)
        if self._stamped.get(topic, False):
            try:
                stamp = wire.read_stamp(data)
            except WireError:
                self.unreadable_stamps += 1
                return self.latest_ns
            stamp = max(stamp, 0)  # an MCAP log time is unsigned
            self.latest_ns = max(self.latest_ns, stamp)
            return stamp
        return self.latest_ns

    def admit(self, topic: str, log_ns: int, data) -> bool:
        """True: write the message now (not before its topic's last); else it is held for close."""
        if log_ns >= self._last.get(topic, 0):
            self._last[topic] = log_ns
            return True
        self._held.append((log_ns, len(self._held), topic, bytes(data)))
        return False

    @property
    def held(self) -> int:
        return len(self._held)

    def release(self) -> list[tuple[str, int, bytes]]:
        """The held messages, by log time (ties in arrival order), as (topic, log ns, bytes); once."""
        out = [(topic, log_ns, data) for log_ns, _, topic, data in sorted(self._held)]
        self._held = []
        return out
