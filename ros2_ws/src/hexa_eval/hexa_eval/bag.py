"""rosbag2 bags with MCAP storage (via rosbags, no ROS install needed): writing what the
recorder receives, reading it back, and `hexa analyze`: the run's metrics again from the
bag alone, through the same evaluation the evaluator node and `hexa sim` use.

Messages are stored as the serialized CDR bytes the middleware delivered, with the
standard message definitions, so `ros2 bag info/play` and MCAP tools read the bag.
"""
from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

BAG_VERSION = 9
TYPESTORE = Stores.ROS2_KILTED
N_AXES = 6


class BagError(RuntimeError):
    """A bag is missing, unreadable or lacks what the analysis needs (one line)."""


def typestore():
    return get_typestore(TYPESTORE)


class BagWriter:
    """Append serialized messages to a new MCAP bag; topics are added as they appear."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: bag directory already exists')
        self._store = typestore()
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections = {}
        self.counts: dict[str, int] = defaultdict(int)
        self.closed = False

    def add_topic(self, topic: str, msgtype: str) -> None:
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self._store)

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        self._writer.write(self._connections[topic], int(timestamp_ns), bytes(data))
        self.counts[topic] += 1

    def close(self) -> None:
        if not self.closed:
            self._writer.close()
            self.closed = True


def read_messages(path: str | Path, topics=None):
    """Yield (topic, bag timestamp ns, deserialized message) in bag order."""
    path = Path(path)
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    store = typestore()
    with Reader(path) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, t, data in reader.messages(connections=conns):
            yield conn.topic, t, store.deserialize_cdr(data, conn.msgtype)


def message_counts(path: str | Path) -> dict[str, int]:
    path = Path(path)
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    with Reader(path) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def task_feed_m_min(task) -> float:
    """The task's feedrate in m/min (SimResult.feed_m_min), computed as hexa_eval.runner.simulate does."""
    return task.feed_mm_s * 60.0 / 1000.0


def _stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _by_stamp(items, what: str) -> dict[int, object]:
    out = {}
    for stamp, value in items:
        if stamp in out:
            raise BagError(f'{what}: two messages stamped {stamp} ns')
        out[stamp] = value
    return out


def ticks_from_messages(messages, T_s_ns: int, t0_ns: int, n_per_block: int, T_p_s: float, T_s_s: float):
    """Assemble runner Ticks from the per-tick streams (every tick must be present)."""
    from hexa_cnc.follower import tick_time_s
    from hexa_eval.runner import Ticks
    js, true_js, pose = [], [], []
    cmd = defaultdict(list)
    sp = defaultdict(list)
    for topic, msg in messages:
        if topic == '/hexa/joint_states':
            js.append((_stamp_ns(msg.header.stamp), np.asarray(msg.position, dtype=float)))
        elif topic == '/hexa/true_joint_states':
            true_js.append((_stamp_ns(msg.header.stamp), np.asarray(msg.position, dtype=float)))
        elif topic == '/hexa/tool_pose':
            p, o = msg.pose.position, msg.pose.orientation
            pose.append((_stamp_ns(msg.header.stamp), (np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w]))))
        elif topic.startswith('/hexa/axis_') and topic.endswith('/command'):
            i = int(topic.split('_')[1].split('/')[0])
            if len(msg.position):
                cmd[i].append((_stamp_ns(msg.header.stamp), (float(msg.position[0]),
                                                              float(msg.velocity[0]) if len(msg.velocity) else 0.0)))
        elif topic.startswith('/hexa/axis_') and topic.endswith('/setpoint'):
            i = int(topic.split('_')[1].split('/')[0])
            start = _stamp_ns(msg.header.stamp)
            for u, pt in enumerate(msg.points):
                sp[i].append((start + u * T_s_ns, float(pt.positions[0])))
    js_by, true_by, pose_by = _by_stamp(js, 'joint_states'), _by_stamp(true_js, 'true_joint_states'), _by_stamp(pose, 'tool_pose')
    ticks = sorted(k for k in pose_by)
    n = len(ticks)
    if n == 0:
        raise BagError('no /hexa/tool_pose messages')
    stamps = [t0_ns + j * T_s_ns for j in range(n)]
    if ticks != stamps:
        missing = sorted(set(stamps) - set(ticks))[:3]
        raise BagError(f'/hexa/tool_pose: ticks missing (first missing stamps {missing})')
    for name, table in (('joint_states', js_by), ('true_joint_states', true_by)):
        absent = [s for s in stamps if s not in table]
        if absent:
            raise BagError(f'/hexa/{name}: {len(absent)} of {n} ticks missing')
    cmd_by = {i: _by_stamp(cmd[i], f'axis_{i}/command') for i in range(1, N_AXES + 1)}
    sp_by = {i: _by_stamp(sp[i], f'axis_{i}/setpoint') for i in range(1, N_AXES + 1)}
    j = np.arange(n)
    t_s = tick_time_s(j // n_per_block, j % n_per_block, T_p_s, T_s_s)

    def axes(table, pick):
        return np.array([[pick(table[i][s]) for i in range(1, N_AXES + 1)] for s in stamps]) \
            if all(all(s in table[i] for s in stamps) for i in range(1, N_AXES + 1)) else np.full((n, N_AXES), np.nan)

    return Ticks(
        t_s=np.asarray(t_s, dtype=float),
        setpoint_mm=axes(sp_by, lambda v: v),
        command_mm=axes(cmd_by, lambda v: v[0]),
        command_mm_s=axes(cmd_by, lambda v: v[1]),
        measured_mm=np.array([js_by[s] for s in stamps]),
        sampled_mm=np.array([true_by[s] for s in stamps]),
        position_mm=np.array([pose_by[s][0] for s in stamps]),
        quaternion=np.array([pose_by[s][1] for s in stamps]),
    )


def _last_json(path, topic):
    doc = None
    for _, _, msg in read_messages(path, {topic}):
        doc = json.loads(msg.data)
    return doc


def analyze_bag(path: str | Path):
    """SimResult recomputed from a bag alone: the run's SimConfig from /hexa/config, the
    tick grid and FKP fallbacks from the plant's final /hexa/status, every tick from the
    streams; evaluated by hexa_eval.runner.evaluate like `hexa sim` and the evaluator."""
    import time
    from hexa_eval.runner import SimConfig, SimResult, evaluate, prepare
    wall0 = time.perf_counter()
    config_doc = _last_json(path, '/hexa/config')
    if config_doc is None:
        raise BagError(f'{path}: no /hexa/config message (was the evaluator running?)')
    status = _last_json(path, '/hexa/status')
    if status is None or status.get('state') != 'done':
        state = None if status is None else status.get('state')
        raise BagError(f'{path}: the run did not finish (last /hexa/status state: {state})')
    config = SimConfig.from_dict(config_doc)
    prep = prepare(config)
    f = prep.follower
    wanted = {'/hexa/joint_states', '/hexa/true_joint_states', '/hexa/tool_pose'}
    wanted |= {f'/hexa/axis_{i}/command' for i in range(1, N_AXES + 1)}
    wanted |= {f'/hexa/axis_{i}/setpoint' for i in range(1, N_AXES + 1)}
    msgs = ((topic, msg) for topic, _, msg in read_messages(path, wanted))
    ticks = ticks_from_messages(msgs, int(status['T_s_ns']), int(status['t0_ns']), f.n_per_block,
                                config.T_p_s, config.T_s_s)
    if len(ticks.t_s) != prep.n_ticks:
        raise BagError(f'{path}: {len(ticks.t_s)} ticks recorded, the run has {prep.n_ticks}')
    errors, summary = evaluate(prep, ticks)
    return SimResult(config, ticks, errors, summary, int(status.get('fkp_fallbacks', 0)),
                     time.perf_counter() - wall0, feed_m_min=task_feed_m_min(prep.task))
