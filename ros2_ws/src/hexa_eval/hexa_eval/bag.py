"""rosbag2 bags with MCAP storage (via rosbags, no ROS install needed): writing what the
recorder receives, reading it back, and `hexa analyze`: the run's metrics again from the
bag alone, through the same evaluation the evaluator node and `hexa sim` use.

Messages are stored as the serialized CDR bytes the middleware delivered, with the
standard message definitions, so `ros2 bag info/play` and MCAP tools read the bag.

The streams are decoded by hexa_ros.wire into the core's units (the messages carry metres,
REP 103). A bag of another contract would decode into wrong numbers without an error (a bag
from before metres holds millimetres: 1000 times too long), so the run's /hexa/config
document names the contract version it was recorded under (config_document) and `hexa
analyze` refuses a bag that names another one, or none.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from hexa_eval.exceptions import BagError
from hexa_eval.runner import SimResult
from hexa_ros import wire
from hexa_ros.topics import CONTRACT_VERSION

BAG_VERSION = 9
TYPESTORE = Stores.ROS2_KILTED
N_AXES = 6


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

    def add_topic(self, topic: str, msgtype: str, offered_qos=()) -> None:
        """A new topic with its publishers' offered QoS (rosbags Qos profiles, what metadata.yaml
        and the MCAP channel record: hexa_eval.nodes.recording)."""
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self._store, offered_qos_profiles=list(offered_qos)
            )

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        self._writer.write(self._connections[topic], int(timestamp_ns), bytes(data))
        self.counts[topic] += 1

    def close(self) -> None:
        if not self.closed:
            self._writer.close()
            self.closed = True


MCAP_MAGIC = b'\x89MCAP0\r\n'
_OP_FOOTER, _OP_CHUNK = 0x02, 0x06


@dataclass
class Stream:
    """What a bag holds as read: ``truncated`` when its MCAP file ends without its footer (a
    crash, a kill, a full disk) and was read as a stream up to its last complete record."""

    mcap: Path | None
    truncated: bool = False
    messages: int = 0  # complete messages read from a truncated file
    cut_at: int = 0  # bytes of the file that held complete records
    # An open rosbags Reader (opened_stream) that every pass over the bag reuses: opening one parses
    # metadata.yaml and each topic's offered QoS with ruamel (0.96 s of the paper line's 3.6 s
    # `hexa analyze`, which reads the bag twice)
    reader: Reader | None = None

    @property
    def total(self) -> int | None:
        """Messages in the bag, from its open reader (None when streamed)."""
        return None if self.reader is None else self.reader.message_count


@dataclass(frozen=True)
class _Connection:
    topic: str
    msgtype: str


def _mcap_file(path: Path) -> Path | None:
    if path.is_file():
        return path
    files = sorted(path.glob('*.mcap')) if path.is_dir() else []
    return files[0] if len(files) == 1 else None


def _intact(mcap: Path) -> bool:
    """The file ends with a footer and the closing magic, as a closed writer leaves it."""
    size = mcap.stat().st_size
    if size < 2 * len(MCAP_MAGIC) + 9 + 20:
        return False
    with open(mcap, 'rb') as fh:
        fh.seek(size - len(MCAP_MAGIC) - 9 - 20)  # footer: opcode, length, 8 + 8 + 4 bytes
        tail = fh.read()
    return tail[0] == _OP_FOOTER and tail.endswith(MCAP_MAGIC)


def stream_of(path: str | Path) -> Stream:
    """How the bag at ``path`` (a bag directory, or its .mcap file) will be read; BagError if it
    is no bag at all. A directory with metadata.yaml and an intact MCAP goes through rosbags;
    an MCAP without its end (metadata.yaml is written on close, so a crash leaves none) is
    streamed."""
    path = Path(path)
    mcap = _mcap_file(path)
    if mcap is not None:
        with open(mcap, 'rb') as fh:
            head = fh.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BagError(f'{mcap}: not an MCAP file (no MCAP magic at the start)')
        if not _intact(mcap):
            return Stream(mcap, truncated=True)
    if path.is_dir() and (path / 'metadata.yaml').exists():
        return Stream(mcap)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')


@contextlib.contextmanager
def opened_stream(path: str | Path):
    """stream_of(path) with the bag's reader open for the block (a truncated MCAP: no reader)."""
    stream = stream_of(path)
    if stream.truncated:
        yield stream
        return
    try:
        reader = Reader(Path(path))
        reader.open()
    except Exception as exc:  # rosbags' reader errors: a damaged or foreign bag
        first = str(exc).splitlines()[0] if str(exc) else ''
        raise BagError(f'{path}: cannot read the bag ({type(exc).__name__}: {first})') from None
    stream.reader = reader
    try:
        yield stream
    finally:
        stream.reader = None
        reader.close()


def _stream_records(stream: Stream, topics=None):
    """(connection, log time ns, bytes) of every complete message of a truncated MCAP, in file order.

    Top-level records are framed here (opcode, length) to find the one the cut went through;
    the mcap library reads every complete one, chunks included, and then the records inside a
    cut chunk up to the last complete one (rosbags writes a bag as one uncompressed chunk)."""
    import io

    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    data = stream.mcap.read_bytes()
    pos, end = len(MCAP_MAGIC), len(data)
    while pos + 9 <= end:
        length = int.from_bytes(data[pos + 1 : pos + 9], 'little')
        if pos + 9 + length > end:
            break
        pos += 9 + length
    pieces = [data[len(MCAP_MAGIC) : pos]]
    if pos + 9 <= end and data[pos] == _OP_CHUNK:
        inner = _cut_chunk(data[pos + 9 :])
        if inner:
            pieces.append(inner)
    schemas, channels = {}, {}
    stream.messages, stream.cut_at = 0, pos
    for piece in pieces:
        records = StreamReader(io.BytesIO(piece), skip_magic=True).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception:  # the end of what is there: EndOfFile, or a record cut short
                break
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels[record.id] = _Connection(record.topic, schemas.get(record.schema_id, ''))
            elif isinstance(record, Message):
                conn = channels.get(record.channel_id)
                if conn is None:
                    continue
                stream.messages += 1
                if topics is None or conn.topic in topics:
                    yield conn, record.log_time, record.data


def _cut_chunk(body: bytes) -> bytes:
    """The records a chunk cut short still holds (decompressed as far as the bytes go)."""
    head = 8 + 8 + 8 + 4
    if len(body) < head + 4:
        return b''
    n = int.from_bytes(body[head : head + 4], 'little')
    compression = body[head + 4 : head + 4 + n].decode('ascii', 'replace')
    records = body[head + 4 + n + 8 :]
    try:
        if compression == '':
            return records
        if compression == 'zstd':
            import zstandard

            return zstandard.ZstdDecompressor().decompressobj().decompress(records)
        if compression == 'lz4':
            import lz4.frame

            return lz4.frame.LZ4FrameDecompressor().decompress(records)
    except Exception:  # a compressed chunk cut before its first block
        return b''
    return b''


def _records(path: str | Path, topics=None, stream: Stream | None = None):
    """(connection, bag timestamp ns, serialized bytes) in bag order; damage -> BagError.
    A truncated MCAP (see stream_of) is read up to its last complete record."""
    path = Path(path)
    stream = stream_of(path) if stream is None else stream
    if stream.truncated:
        yield from _stream_records(stream, topics)
        return
    try:
        with contextlib.nullcontext(stream.reader) if stream.reader is not None else Reader(path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, t, data in reader.messages(connections=conns):
                yield conn, t, data
    except Exception as exc:  # rosbags' reader errors: a damaged or foreign bag
        first = str(exc).splitlines()[0] if str(exc) else ''
        raise BagError(f'{path}: cannot read the bag ({type(exc).__name__}: {first})') from None


def read_raw(path: str | Path, topics=None, stream: Stream | None = None):
    """Yield (topic, bag timestamp ns, serialized bytes) in bag order."""
    for conn, t, data in _records(path, topics, stream):
        yield conn.topic, t, data


def read_messages(path: str | Path, topics=None, stream: Stream | None = None):
    """Yield (topic, bag timestamp ns, deserialized message) in bag order."""
    store = typestore()
    for conn, t, data in _records(path, topics, stream):
        yield conn.topic, t, store.deserialize_cdr(data, conn.msgtype)


def message_counts(path: str | Path) -> dict[str, int]:
    path = Path(path)
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        with Reader(path) as reader:
            return {c.topic: c.msgcount for c in reader.connections}
    except Exception as exc:
        raise BagError(f'{path}: cannot read the bag ({type(exc).__name__})') from None


@dataclass
class RunResult(SimResult):
    """A graph run's result: runner.SimResult plus the timing mode and, in realtime, what the
    plant counted (its final /hexa/status): per servo the cycles whose command was late or
    absent when the plant applied the tick (ticks the plant skipped included), and those skips."""

    mode: str = 'lockstep'
    missed_cycles: dict = field(default_factory=dict)
    plant_skipped: int = 0
    ticks_planned: int = 0
    reported_following_error_um: list | None = None  # the evaluator's, when no bag holds the ticks
    ticks_timed: int = 0  # ticks after the first block (start-up excluded) ...
    ticking_wall_s: float = 0.0  # ... and the plant's wall time for them
    partial: 'Partial | None' = None  # hexa analyze of a run that did not finish: how far it got

    @property
    def ticks_per_s(self) -> float:
        """The graph's steady tick rate (wall clock, first block excluded); 0 if unknown."""
        return self.ticks_timed / self.ticking_wall_s if self.ticking_wall_s > 0 else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second while ticking (1.0: as fast as the machine runs)."""
        return self.ticks_per_s * self.config.T_s_s

    @property
    def following_error_max_um(self) -> np.ndarray:
        if self.reported_following_error_um is not None:
            return np.asarray(self.reported_following_error_um, dtype=float)
        return super().following_error_max_um

    @property
    def missed_cycles_total(self) -> int:
        return int(sum(self.missed_cycles.values()))

    @property
    def missed_cycle_share(self) -> float:
        """Missed servo cycles over all servo cycles of the run (6 per tick)."""
        cycles = N_AXES * self.ticks_planned
        return self.missed_cycles_total / cycles if cycles else 0.0

    def to_dict(self) -> dict:
        out = super().to_dict()
        out.update(
            ticks_per_s=self.ticks_per_s,
            real_time_factor=self.real_time_factor,
            ticks_timed=self.ticks_timed,
            ticking_wall_s=self.ticking_wall_s,
        )
        out.update(
            mode=self.mode,
            missed_cycles=self.missed_cycles_total,
            missed_cycle_share=self.missed_cycle_share,
            missed_by_servo=dict(self.missed_cycles),
            plant_skipped=self.plant_skipped,
        )
        if self.partial is not None:
            out.update(self.partial.to_dict())
        return out

    @classmethod
    def from_status(cls, config, ticks, errors, summary, status: dict, wall_s: float, feed_m_min: float):
        return cls(
            config,
            ticks,
            errors,
            summary,
            int(status.get('fkp_fallbacks', 0)),
            wall_s,
            feed_m_min=feed_m_min,
            mode=status.get('mode', 'lockstep'),
            missed_cycles={k: int(v) for k, v in (status.get('missed_cycles') or {}).items()},
            plant_skipped=int(status.get('plant_skipped', 0)),
            ticks_planned=int(status.get('ticks_planned') or status.get('n_ticks') or len(ticks.t_s)),
            ticks_timed=int(status.get('ticks_timed', 0)),
            ticking_wall_s=float(status.get('ticking_wall_s', 0.0)),
        )


def task_feed_m_min(task) -> float:
    """The task's feedrate in m/min (SimResult.feed_m_min), computed as hexa_eval.runner.simulate does."""
    return task.feed_mm_s * 60.0 / 1000.0


class TickStreams:
    """Per-tick samples by stamp (ns), as they arrive: the evaluator fills the two streams the
    metrics need (tool pose, true lengths); `hexa analyze` fills all of them from a bag.
    Every stream goes through hexa_ros.wire, the decoder of the raw bytes the nodes send."""

    def __init__(self) -> None:
        self.pose: dict[int, tuple] = {}  # stamp -> (x, y, z, qx, qy, qz, qw)
        self.sampled: dict[int, tuple] = {}  # /hexa/true_joint_states position
        self.measured: dict[int, tuple] = {}
        self.command: dict[int, dict[int, tuple]] = defaultdict(dict)  # axis -> stamp -> (pos, vel)
        self.setpoint: dict[int, dict[int, float]] = defaultdict(dict)  # axis -> stamp -> pos
        self.blocks: dict[int, int] = defaultdict(int)  # axis -> blocks received
        self.duplicates: list[str] = []
        self._joint_states = defaultdict(wire.JointStateReader)  # topic -> its reader

    def _put(self, table: dict, stamp: int, value, what: str) -> None:
        if stamp in table:
            self.duplicates.append(f'{what}: two messages stamped {stamp} ns')
        table[stamp] = value

    def add(self, topic: str, data, T_s_ns: int | None = None) -> bool:
        """Decode one serialized message of a per-tick topic; False if the topic is not one.
        ``topic``: relative ('tool_pose') or full in any namespace ('/m2/tool_pose')."""
        topic = contract_name(topic)
        if topic == '/hexa/tool_pose':
            stamp, _, values = wire.read_pose_stamped_values(data)
            self._put(self.pose, stamp, values, topic)
        elif topic == '/hexa/true_joint_states':  # tuples, stacked into arrays by ticks()
            stamp, _, pos, _, _ = self._joint_states[topic].read(data)
            self._put(self.sampled, stamp, pos, topic)
        elif topic == '/hexa/joint_states':
            stamp, _, pos, _, _ = self._joint_states[topic].read(data)
            self._put(self.measured, stamp, pos, topic)
        elif topic.startswith('/hexa/axis_') and topic.endswith('/command'):
            stamp, _, pos, vel, _ = wire.read_joint_state(data)
            if pos.size:
                self._put(self.command[_axis(topic)], stamp, (float(pos[0]), float(vel[0]) if vel.size else 0.0), topic)
        elif topic.startswith('/hexa/axis_') and topic.endswith('/setpoint'):
            start, names, times, pos, _, _ = wire.read_trajectory_values(data)
            axis = _axis(topic)
            self.blocks[axis] += 1
            table = self.setpoint[axis]
            for t, value in zip(times, pos[:: len(names)] if names else ()):  # the first joint's column
                self._put(table, start + t, value, topic)
        else:
            return False
        return True

    def stamps(self) -> list[int]:
        """Ticks with both a tool pose and true lengths, in order."""
        return sorted(set(self.pose) & set(self.sampled))

    def ticks(
        self,
        T_s_ns: int,
        t0_ns: int,
        n_per_block: int,
        T_p_s: float,
        T_s_s: float,
        *,
        stamps=None,
        every_tick: bool = True,
    ):
        """runner.Ticks for the given stamps (default: all complete ones). every_tick (lock-step)
        requires ticks 0..n-1 without a gap. Streams not collected come out NaN."""
        from hexa_common.timegrid import tick_time_s
        from hexa_eval.runner import Ticks

        if self.duplicates:
            raise BagError(self.duplicates[0])
        stamps = self.stamps() if stamps is None else list(stamps)
        n = len(stamps)
        if n == 0:
            raise BagError('no tick has both /hexa/tool_pose and /hexa/true_joint_states')
        k = (np.array(stamps, dtype=np.int64) - t0_ns) // T_s_ns
        if np.any(t0_ns + k * T_s_ns != np.array(stamps, dtype=np.int64)):
            raise BagError(f'stamps off the tick grid (t0 {t0_ns} ns, T_s {T_s_ns} ns)')
        if every_tick and not np.array_equal(k, np.arange(n)):
            missing = sorted(set(range(int(k.max()) + 1)) - set(k.tolist()))[:3]
            raise BagError(f'/hexa/tool_pose: ticks missing (first missing ticks {missing})')

        nan = math.nan

        def axes(table, field=None):
            """(n, 6): per axis, the value at each stamp (field of a tuple value), NaN where none.
            One list per axis, then one array: the live diagnostics run this in the executor."""
            cols = []
            for i in range(1, N_AXES + 1):
                col = table.get(i, {})
                if field is None:
                    cols.append([col.get(s, nan) for s in stamps])
                else:
                    cols.append([col[s][field] if s in col else nan for s in stamps])
            return np.array(cols, dtype=float).T.copy()

        no_row = (nan,) * N_AXES
        measured = np.array([self.measured.get(s, no_row) for s in stamps], dtype=float)
        pose = np.array([self.pose[s] for s in stamps], dtype=float).reshape(n, 7)
        return Ticks(
            t_s=np.asarray(tick_time_s(k // n_per_block, k % n_per_block, T_p_s, T_s_s), dtype=float),
            setpoint_mm=axes(self.setpoint),
            command_mm=axes(self.command, 0),
            command_mm_s=axes(self.command, 1),
            measured_mm=measured.reshape(n, N_AXES),
            sampled_mm=np.array([self.sampled[s] for s in stamps]),
            position_mm=np.ascontiguousarray(pose[:, :3]),
            quaternion=np.ascontiguousarray(pose[:, 3:]),
        )


def contract_name(topic: str) -> str:
    """A hexa topic's name in the default namespace (/hexa/tool_pose) from its relative name or its
    full name in any namespace (hexa_ros.topics: every hexa topic is relative); /clock stays."""
    parts = topic.strip('/').split('/')
    if len(parts) >= 2 and parts[-2].startswith('axis_') and parts[-1] in ('command', 'setpoint'):
        return '/hexa/' + '/'.join(parts[-2:])
    return '/hexa/' + parts[-1]


class _Relative:
    """A topic filter by contract name (contract_name), whatever namespace the bag's run had."""

    def __init__(self, names) -> None:
        self.names = set(names)

    def __contains__(self, topic: str) -> bool:
        return contract_name(topic) in self.names


def _axis(topic: str) -> int:
    return int(topic.split('_')[1].split('/')[0])


def config_document(config) -> dict:
    """What the evaluator publishes on /hexa/config: the run's SimConfig and the version of the
    topic contract (units included) its streams follow."""
    return dict(config.to_dict(), contract_version=CONTRACT_VERSION)


def config_of(path, doc: dict):
    """The SimConfig of a /hexa/config document; BagError (one line) for a bag recorded under
    another contract than the one hexa_ros.wire decodes."""
    from hexa_eval.runner import SimConfig

    doc = dict(doc) if isinstance(doc, dict) else doc
    version = doc.pop('contract_version', None) if isinstance(doc, dict) else None
    if version != CONTRACT_VERSION:
        recorded = (
            'names no topic contract (recorded by a hexa before bags named it: millimetres on the wire)'
            if version is None
            else f'was recorded under topic contract {version!r}'
        )
        raise BagError(
            f'{path}: the bag {recorded}; this hexa reads contract {CONTRACT_VERSION} '
            '(metres, docs/topics.md): record the run again'
        )
    return SimConfig.from_dict(doc)


def _last_json(path, topic, stream: Stream | None = None):
    doc = None
    for _, _, msg in read_messages(path, {topic}, stream):
        doc = json.loads(msg.data)
    return doc


def _json_docs(path, topics, stream: Stream):
    """Topic -> every JSON document on it, in bag order (undecodable ones skipped: a cut bag)."""
    out = defaultdict(list)
    for topic, _, msg in read_messages(path, _Relative(topics), stream):
        try:
            out[contract_name(topic)].append(json.loads(msg.data))
        except ValueError:
            continue
    return out


@dataclass
class Partial:
    """Why a bag's run is incomplete and how far it got (``hexa analyze`` reports it, exit 1)."""

    last_tick: int  # the last complete tick (every stream present), 0-based
    ticks_planned: int
    truncated: bool
    messages: int  # complete messages read from a truncated file (else 0)
    last_state: str | None  # the plant's last /hexa/status state

    def line(self, path) -> str:
        how = (
            f'the bag is truncated (MCAP without its end; read {self.messages} complete messages)'
            if self.truncated
            else f'no final status (last /hexa/status state: {self.last_state})'
        )
        return (
            f'{path}: the run did not finish: {how}; metrics over ticks 0..{self.last_tick} '
            f'({self.last_tick + 1} of {self.ticks_planned} planned)'
        )

    def to_dict(self) -> dict:
        return {
            'complete': False,
            'last_tick': self.last_tick,
            'ticks_planned': self.ticks_planned,
            'truncated': self.truncated,
            'truncated_messages': self.messages,
        }


def _complete_stamps(streams: TickStreams, t0_ns: int, T_s_ns: int) -> list[int]:
    """Stamps of ticks 0, 1, ... up to the first one missing a stream (a tick is complete when
    the pose, the true and measured lengths, and every axis's command and set-point are there)."""
    tables = [streams.pose, streams.sampled, streams.measured]
    tables += [streams.command[i] for i in range(1, N_AXES + 1)]
    tables += [streams.setpoint[i] for i in range(1, N_AXES + 1)]
    out = []
    stamp = t0_ns
    while all(stamp in table for table in tables):
        out.append(stamp)
        stamp += T_s_ns
    return out


PROGRESS_EVERY = 1000  # messages read between two progress calls


def analyze_bag(path: str | Path, *, partial: bool = False, progress=None):
    """SimResult recomputed from a bag alone: the run's SimConfig from /hexa/config, the
    tick grid and FKP fallbacks from the plant's final /hexa/status, every tick from the
    streams; evaluated by hexa_eval.runner.evaluate like `hexa sim` and the evaluator.

    A run that did not finish (no final status: killed; or a truncated MCAP) is a BagError,
    unless ``partial``: then the result holds the metrics over every complete tick from the
    first (lock-step), and ``result.partial`` says how far the run got. ``progress(done,
    total)`` is called as the messages are read (total None for a truncated bag)."""
    import time

    wall0 = time.perf_counter()
    with opened_stream(path) as stream:
        return _analyze_stream(path, stream, partial, progress, wall0)


def _analyze_stream(path, stream: Stream, partial: bool, progress, wall0: float):
    import time

    from hexa_eval.runner import _cut_path, _plan_report, evaluate, evaluate_partial, prepare

    docs = _json_docs(path, ('/hexa/config', '/hexa/status', '/hexa/abort'), stream)
    config_doc = docs['/hexa/config'][-1] if docs['/hexa/config'] else None
    if config_doc is None:
        cut = f' (truncated: {stream.messages} complete messages)' if stream.truncated else ''
        raise BagError(f'{path}: no /hexa/config message (was the evaluator running?){cut}')
    config = config_of(path, config_doc)  # before anything is decoded: the units must be these
    statuses = [d for d in docs['/hexa/status'] if isinstance(d, dict)]
    status = statuses[-1] if statuses else None
    finished = status is not None and status.get('state') == 'done' and not stream.truncated
    if not finished and not partial:
        state = None if status is None else status.get('state')
        cut = ' (the bag is truncated)' if stream.truncated else ''
        raise BagError(f'{path}: the run did not finish (last /hexa/status state: {state}){cut}')
    prep = prepare(config)
    streams = TickStreams()
    n = 0
    try:
        for n, (topic, _, data) in enumerate(read_raw(path, stream=stream), 1):
            streams.add(topic, data)
            if progress is not None and n % PROGRESS_EVERY == 0:
                progress(n, stream.total)
    except wire.WireError as exc:
        raise BagError(f'{path}: {exc}') from None
    if progress is not None:
        progress(n, n)  # read; what is left (the evaluation) is a fraction of it
    if finished:
        realtime = status.get('mode') == 'realtime'
        ticks = streams.ticks(
            int(status['T_s_ns']),
            int(status['t0_ns']),
            prep.follower.n_per_block,
            config.T_p_s,
            config.T_s_s,
            every_tick=not realtime,
        )
        if len(ticks.t_s) != int(status['n_ticks']):
            raise BagError(f'{path}: {len(ticks.t_s)} ticks recorded, the plant stepped {status["n_ticks"]}')
        aborts = sorted((d for d in docs['/hexa/abort'] if isinstance(d, dict)), key=lambda d: d.get('tick', 0))
        aborted = bool(status.get('ended_by')) and bool(aborts)  # the controller ended it: the ticks before
        if not realtime and not aborted and len(ticks.t_s) != prep.n_ticks:
            raise BagError(f'{path}: {len(ticks.t_s)} ticks recorded, the run has {prep.n_ticks}')
        errors, summary = evaluate_partial(prep, ticks) if aborted else evaluate(prep, ticks)
        result = RunResult.from_status(
            config, ticks, errors, summary, status, time.perf_counter() - wall0, task_feed_m_min(prep.task)
        )
        result.controller = prep.profile.summary()
        # feed auto: the plan and the simulated feed, as hexa sim and the evaluator report them
        result.feed_plan = _plan_report(prep, *_cut_path(prep, ticks.t_s, ticks.position_mm))
        if aborted:
            result.abort = {k: v for k, v in aborts[0].items() if k != 'node'}
        return result
    return _partial_result(path, stream, config, prep, streams, statuses, wall0)


def _partial_result(path, stream: Stream, config, prep, streams: TickStreams, statuses: list, wall0: float):
    import time

    from hexa_eval.exceptions import MetricsError
    from hexa_eval.runner import evaluate

    grid = next((d for d in reversed(statuses) if 't0_ns' in d and 'T_s_ns' in d), None)
    if grid is not None:
        t0_ns, T_s_ns = int(grid['t0_ns']), int(grid['T_s_ns'])
    else:  # no status reached the bag: the grid from the first pose and T_s
        if not streams.pose:
            raise BagError(f'{path}: the run did not finish before its first tick was recorded')
        t0_ns, T_s_ns = min(streams.pose), int(round(config.T_s_s * 1e9))
    status = dict(statuses[-1]) if statuses else {}
    stamps = _complete_stamps(streams, t0_ns, T_s_ns)
    if not stamps:
        raise BagError(
            f'{path}: the run did not finish: not one tick has every stream'
            f'{" (the bag is truncated)" if stream.truncated else ""}'
        )
    ticks = streams.ticks(T_s_ns, t0_ns, prep.follower.n_per_block, config.T_p_s, config.T_s_s, stamps=stamps)
    try:
        errors, summary = evaluate(prep, ticks)
    except MetricsError:
        raise BagError(
            f'{path}: the run did not finish: its {len(stamps)} complete ticks hold no cutting tick '
            'to summarize (lead-in only)'
        ) from None
    status.update(n_ticks=len(stamps), ticks_planned=prep.n_ticks)
    result = RunResult.from_status(
        config, ticks, errors, summary, status, time.perf_counter() - wall0, task_feed_m_min(prep.task)
    )
    result.partial = Partial(
        last_tick=len(stamps) - 1,
        ticks_planned=prep.n_ticks,
        truncated=stream.truncated,
        messages=stream.messages,
        last_state=statuses[-1].get('state') if statuses else None,
    )
    return result
