"""The per-tick messages as serialized CDR bytes, written and read without message objects.

A lock-step tick moves about ten messages through the graph; building and parsing rclpy
message objects costs 30-50 µs each (Python attribute checks per field), more than the DDS
write and take around them. The hot streams therefore travel through raw publishers and
subscriptions (``publish(bytes)``, ``create_subscription(..., raw=True)``) and are encoded and
decoded here, with struct, as exactly the standard types: any ROS 2 node reads them as
ordinary sensor_msgs/JointState, geometry_msgs/PoseStamped, trajectory_msgs/JointTrajectory
and rosgraph_msgs/Clock, and any node's messages decode here.

Units (REP 103): the messages carry metres, m/s and m/s^2 (JointState position and velocity,
JointTrajectory positions, velocities and accelerations, the Pose's point), while every
function here takes and returns the core's millimetres, mm/s and mm/s^2: the writers encode
with hexa_common.units.mm_to_m, the readers decode with m_to_mm (each one IEEE operation per
value, so mm -> m -> mm is hexa_common.units.through_wire_mm). JointState effort, quaternions,
stamps and times pass unchanged.

Format: OMG CDR (XCDR1, what rmw_fastrtps writes for ROS 2): a 4-byte encapsulation header
(0x00 0x01 = little endian), then the fields in declaration order, each primitive aligned to
its size counted from the end of the header; a string is a uint32 length that includes the
terminating NUL, then the bytes and the NUL; a sequence is a uint32 count, then the elements.
Padding is written as zeros and never read (rmw leaves it uninitialized, and may leave
trailing bytes). The decoders read big-endian data too and reject truncated or inconsistent
buffers with WireError. Pure Python (no rclpy): hexa_eval.bag reads recorded bytes with it.
"""

from __future__ import annotations

import functools
import operator
import struct

import numpy as np

from hexa_common.timegrid import NS_PER_S
from hexa_common.units import MM_PER_M, mm_to_m
from hexa_ros.exceptions import WireError

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
HEADER_BYTES = 4
STAMP = struct.Struct('<iI')
# A sequence longer than this in a per-tick message is corrupt data, not a message.
MAX_SEQUENCE = 1 << 24
# Decoded layouts kept per stream shape (a graph has a handful), and per message size.
LAYOUT_CACHE = 64
LAYOUTS_PER_SIZE = 8


def _stamp_bytes(ns: int) -> bytes:
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return STAMP.pack(sec, nanosec)


def _string_bytes(text: str, offset: int) -> bytes:
    """A CDR string starting at body offset `offset` (with its leading alignment)."""
    data = text.encode('utf-8')
    return b'\x00' * (-offset % 4) + struct.pack('<I', len(data) + 1) + data + b'\x00'


def _picker(at):
    """Values -> tuple of values[i] for i in at, in one C call (itemgetter, which returns a bare
    value for one index)."""
    at = tuple(at)
    if len(at) == 1:
        return lambda values: (values[at[0]],)
    return operator.itemgetter(*at) if at else (lambda values: ())


class _Layout:
    """One message shape with every length fixed: the constant frame_id / name bytes after the
    stamp, then one struct for the rest. items: ('seq', n) a float64 sequence of n, ('count', m)
    a bare uint32, ('time',) an int32 + uint32 pair (a Duration)."""

    __slots__ = (
        'frame_id',
        'fixed',
        'struct',
        'items',
        'names',
        'columns',
        'plan',
        '_counts_at',
        '_counts',
        '_nsec_at',
    )

    def __init__(self, frame_id: str, names, items) -> None:
        self.frame_id = frame_id
        offset = 8  # the body after the stamp
        fixed = _string_bytes(frame_id, offset)
        offset += len(fixed)
        if names is not None:
            part = b'\x00' * (-offset % 4) + struct.pack('<I', len(names))
            offset += len(part)
            for name in names:
                s = _string_bytes(name, offset)
                part += s
                offset += len(s)
            fixed += part
        self.fixed = fixed
        self.names = None if names is None else tuple(names)
        self.items = tuple(items)
        fmt = f'<{len(fixed)}s'
        # Where each item sits in the unpacked values (values[0] is the constant bytes): the
        # counts to check, the nanoseconds to range-check, and per item what unpack returns
        # (a slice of doubles, or the index of a sec, nanosec pair).
        counts_at, counts, nsec_at, plan, j = [], [], [], [], 1
        for item in self.items:
            pad = -offset % 4
            if item[0] == 'time':
                fmt += f'{pad}xiI'
                offset += pad + 8
                plan.append(j)
                nsec_at.append(j + 1)
                j += 2
                continue
            fmt += f'{pad}xI'
            offset += pad + 4
            counts_at.append(j)
            counts.append(item[1])
            j += 1
            if item[0] == 'seq':
                plan.append(slice(j, j + item[1]))
                j += item[1]
                if item[1]:
                    pad = -offset % 8
                    fmt += f'{pad}x{item[1]}d'
                    offset += pad + 8 * item[1]
        self.struct = struct.Struct(fmt)
        self._counts_at, self._counts = _picker(counts_at), tuple(counts)
        self._nsec_at, self.plan = _picker(nsec_at), tuple(plan)  # plan: per item, see unpack
        self.columns = None

    def match(self, data):
        """The raw unpacked values, or None when data does not have exactly this layout."""
        if len(data) < HEADER_BYTES + 8 + self.struct.size or data[1] != 1:
            return None
        values = self.struct.unpack_from(data, HEADER_BYTES + 8)
        if values[0] != self.fixed or self._counts_at(values) != self._counts:
            return None
        if max(self._nsec_at(values), default=0) >= NS_PER_S:
            return None
        return values

    def unpack(self, data):
        """Field values per item (a tuple of doubles per sequence, ns per time), or None."""
        values = self.match(data)
        if values is None:
            return None
        return [values[at] if type(at) is slice else values[at] * NS_PER_S + values[at + 1] for at in self.plan]

    def gather(self, every: int, which: int):
        """A function of match()'s values: the doubles of items which, which + every, ... of
        the plan (one column of a repeated record) as one flat tuple, in one C call."""
        return _picker([i for sl in self.plan[which::every] for i in range(sl.start, sl.stop)])

    def times(self, every: int, which: int):
        """Like gather, for time items: their ns values."""
        at = self.plan[which::every]
        return lambda values: [values[i] * NS_PER_S + values[i + 1] for i in at]


# -- writing -------------------------------------------------------------------------------------
def clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return ENCAPSULATION_LE + _stamp_bytes(stamp_ns)


def _values(a) -> list:
    return np.asarray(a, dtype=float).ravel().tolist()


def _metres(a) -> list:
    """Core values (mm, mm/s, mm/s^2) as the floats on the wire (m, m/s, m/s^2)."""
    return mm_to_m(np.asarray(a, dtype=float).ravel()).tolist()


def _mm(values) -> tuple:
    """Wire floats (m, m/s, m/s^2) of a tuple as core values (mm, ...): m_to_mm per value."""
    return tuple([v * MM_PER_M for v in values])


@functools.lru_cache(maxsize=LAYOUT_CACHE)
def _joint_state_layout(frame_id: str, names: tuple, counts: tuple) -> _Layout:
    return _Layout(frame_id, names, [('seq', n) for n in counts])


def joint_state(stamp_ns: int, names, position, velocity=(), effort=(), frame_id: str = '') -> bytes:
    """sensor_msgs/JointState; position mm and velocity mm/s go out in m and m/s, effort as given."""
    pos, vel, eff = _metres(position), _metres(velocity), _values(effort)
    lay = _joint_state_layout(frame_id, tuple(names), (len(pos), len(vel), len(eff)))
    return (
        ENCAPSULATION_LE
        + _stamp_bytes(stamp_ns)
        + lay.struct.pack(lay.fixed, len(pos), *pos, len(vel), *vel, len(eff), *eff)
    )


class JointStateWriter:
    """joint_state() for one stream whose names and sequence lengths never change: the layout
    is looked up once, a message is one struct.pack of header, stamp and body (a servo
    publishes one every tick). write(stamp_ns, values): values are the floats of position (mm),
    velocity (mm/s), effort in a row; position and velocity go out in m and m/s."""

    __slots__ = ('_fixed', '_struct', '_counts', '_split')

    def __init__(self, names, n_position: int, n_velocity: int = 0, n_effort: int = 0, frame_id: str = ''):
        counts = (n_position, n_velocity, n_effort)
        lay = _joint_state_layout(frame_id, tuple(names), counts)
        self._fixed = lay.fixed
        self._struct = struct.Struct('<4siI' + lay.struct.format[1:])
        self._counts = counts
        self._split = (n_position, n_position + n_velocity, sum(counts))

    def write(self, stamp_ns: int, values) -> bytes:
        a, b, n = self._split
        if len(values) != n:
            raise ValueError(f'JointStateWriter: {len(values)} values for sequences of {self._counts}')
        sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
        metres = [v / MM_PER_M for v in values[:b]]  # mm_to_m of position and velocity
        return self._struct.pack(
            ENCAPSULATION_LE, sec, nanosec, self._fixed, a, *metres[:a], b - a, *metres[a:], n - b, *values[b:]
        )


@functools.lru_cache(maxsize=LAYOUT_CACHE)
def _pose_layout(frame_id: str) -> _Layout:
    # Pose: 7 float64 in a row; written as one 'seq' of 7 without its count.
    lay = _Layout(frame_id, None, [])
    offset = 8 + len(lay.fixed)
    lay.struct = struct.Struct(f'<{len(lay.fixed)}s{-offset % 8}x7d')
    return lay


def pose_stamped(stamp_ns: int, position_mm, quaternion_xyzw, frame_id: str) -> bytes:
    """geometry_msgs/PoseStamped (Point x y z in m from position_mm, Quaternion x y z w)."""
    lay = _pose_layout(frame_id)
    p = mm_to_m(np.asarray(position_mm, dtype=float).reshape(3)).tolist()
    q = np.asarray(quaternion_xyzw, dtype=float).reshape(4).tolist()
    return ENCAPSULATION_LE + _stamp_bytes(stamp_ns) + lay.struct.pack(lay.fixed, *p, *q)


@functools.lru_cache(maxsize=LAYOUT_CACHE)
def _trajectory_layout(frame_id: str, names: tuple, m: int, rates: tuple) -> _Layout:
    n = len(names)
    point = [('seq', n)] + [('seq', n if have else 0) for have in rates] + [('seq', 0), ('time',)]
    lay = _Layout(frame_id, names, [('count', m)] + point * m)
    # read_trajectory's columns: positions, velocities, accelerations of every point, times
    lay.columns = (lay.gather(5, 0), lay.gather(5, 1), lay.gather(5, 2), lay.times(5, 4))
    return lay


def trajectory(stamp_ns: int, names, times_ns, position, velocity=None, accel=None, frame_id: str = '') -> bytes:
    """trajectory_msgs/JointTrajectory; arrays (m, n_joints) in mm, mm/s, mm/s^2 (sent in m, m/s,
    m/s^2), missing rates -> empty sequences."""
    names = tuple(names)
    m, n = len(times_ns), len(names)

    def metres(a):
        return None if a is None else mm_to_m(np.asarray(a, dtype=float).reshape(m, n)).tolist()

    rows = [metres(position), metres(velocity), metres(accel)]
    lay = _trajectory_layout(frame_id, names, m, (velocity is not None, accel is not None))
    args = [lay.fixed, m]
    for j in range(m):
        for a in rows:
            if a is None:
                args.append(0)
            else:
                args.append(n)
                args.extend(a[j])
        args.append(0)  # effort
        args.extend(divmod(int(times_ns[j]), NS_PER_S))  # time_from_start
    return ENCAPSULATION_LE + _stamp_bytes(stamp_ns) + lay.struct.pack(*args)


# -- reading -------------------------------------------------------------------------------------
class _Reader:
    """Field-by-field CDR reader (the general path; learns each new layout for the fast one)."""

    __slots__ = ('data', 'pos', 'end', 'order', 'what')

    def __init__(self, data, what: str) -> None:
        self.data = data
        self.what = what
        if len(data) < HEADER_BYTES:
            raise WireError(f'{what}: {len(data)} bytes, shorter than the CDR header')
        if data[0] != 0 or data[1] not in (0, 1):
            raise WireError(f'{what}: encapsulation {bytes(data[:2]).hex()} is not plain CDR')
        self.order = '<' if data[1] == 1 else '>'
        self.pos = HEADER_BYTES
        self.end = len(data)

    def _take(self, n: int, align: int) -> int:
        self.pos += -(self.pos - HEADER_BYTES) % align
        start = self.pos
        self.pos += n
        if self.pos > self.end:
            raise WireError(f'{self.what}: truncated at byte {start} (needs {n} of {self.end - start} left)')
        return start

    def u32(self) -> int:
        return struct.unpack_from(self.order + 'I', self.data, self._take(4, 4))[0]

    def count(self) -> int:
        n = self.u32()
        if n > MAX_SEQUENCE:
            raise WireError(f'{self.what}: sequence of {n} elements')
        return n

    def stamp(self) -> int:
        sec, nanosec = struct.unpack_from(self.order + 'iI', self.data, self._take(8, 4))
        return _stamp_ns(sec, nanosec, self.what)

    def string(self) -> str:
        n = self.u32()
        if n == 0:
            raise WireError(f'{self.what}: string without its terminating NUL')
        start = self._take(n, 1)
        raw = bytes(self.data[start : start + n])
        if raw[-1] != 0:
            raise WireError(f'{self.what}: string not NUL-terminated')
        try:
            return raw[:-1].decode('utf-8')
        except UnicodeDecodeError:
            raise WireError(f'{self.what}: string is not UTF-8') from None

    def strings(self) -> list[str]:
        return [self.string() for _ in range(self.count())]

    def doubles(self, n: int | None = None) -> tuple:
        n = self.count() if n is None else n
        if n == 0:
            return ()
        return struct.unpack_from(f'{self.order}{n}d', self.data, self._take(8 * n, 8))


def _learn(cache: dict, data, layout_of) -> None:
    """Remember the layout of a little-endian message just read the slow way. Several streams
    share a size (six axes' commands differ only in the joint name), so a size maps the length
    of the constant bytes after the stamp to those bytes to the layout: one dictionary look-up
    per message, whichever stream it is from."""
    if data[1] == 1:
        if len(data) not in cache and len(cache) >= LAYOUT_CACHE:
            cache.pop(next(iter(cache)))
        lay = layout_of()
        by_fixed = cache.setdefault(len(data), {}).setdefault(len(lay.fixed), {})
        if len(by_fixed) >= LAYOUTS_PER_SIZE:
            by_fixed.pop(next(iter(by_fixed)))
        by_fixed[lay.fixed] = lay


_FIXED_AT = HEADER_BYTES + 8  # the constant bytes start after the header and the stamp


def _fast(cache: dict, data, raw: bool = False):
    """(layout, field values) of a known layout that data has exactly, or (None, None);
    raw: match()'s values instead of unpack()'s."""
    for n_fixed, layouts in cache.get(len(data), {}).items():
        lay = layouts.get(data[_FIXED_AT : _FIXED_AT + n_fixed])
        if lay is not None:
            got = lay.match(data) if raw else lay.unpack(data)
            if got is not None:
                return lay, got
    return None, None


def _stamp_ns(sec: int, nanosec: int, what: str) -> int:
    if nanosec >= NS_PER_S:
        raise WireError(f'{what}: nanosec {nanosec} out of range')
    return sec * NS_PER_S + nanosec


def _fast_stamp(data) -> int:
    """The stamp of a little-endian buffer that matched a layout (so it is long enough)."""
    return _stamp_ns(*STAMP.unpack_from(data, HEADER_BYTES), 'stamp')


def read_stamp(data) -> int:
    """Stamp (ns) of a message whose first field is a Time: a Header or rosgraph_msgs/Clock."""
    return _Reader(data, 'stamp').stamp()


def read_clock(data) -> int:
    return read_stamp(data)


_JOINT_STATES: dict = {}


def read_joint_state(data):
    """(stamp ns, names, position (n,) mm, velocity (n,) mm/s or empty, effort) of a sensor_msgs/JointState."""
    stamp, names, pos, vel, eff = read_joint_state_values(data)
    return (stamp, list(names), np.array(pos, dtype=float), np.array(vel, dtype=float), np.array(eff, dtype=float))


def read_joint_state_values(data):
    """read_joint_state() with tuples of floats instead of arrays (names a tuple): for the
    per-tick callbacks that want a value or two, not arrays. Position mm, velocity mm/s."""
    return _joint_state_values(data)[1]


def _joint_state_values(data):
    """(the layout data has, read_joint_state_values(data)); the layout is learned when data
    was read the slow way."""
    data = bytes(data)
    lay, got = _fast(_JOINT_STATES, data)
    if lay is not None:
        return lay, (_fast_stamp(data), lay.names, _mm(got[0]), _mm(got[1]), got[2])
    r = _Reader(data, 'sensor_msgs/JointState')
    stamp = r.stamp()
    frame = r.string()
    names = tuple(r.strings())
    pos, vel, eff = r.doubles(), r.doubles(), r.doubles()
    lay = _joint_state_layout(frame, names, (len(pos), len(vel), len(eff)))
    _learn(_JOINT_STATES, data, lambda: lay)
    return lay, (stamp, names, _mm(pos), _mm(vel), eff)


class JointStateReader:
    """read_joint_state_values() for one subscription: a stream keeps its layout, so the layout
    of the last message is tried first (one struct unpack and three comparisons), the general
    reader only when it does not match."""

    __slots__ = ('_lay',)

    def __init__(self) -> None:
        self._lay = None

    def read(self, data):
        lay = self._lay
        if lay is not None:
            values = lay.match(data)
            if values is not None:
                pos, vel, eff = lay.plan
                return _fast_stamp(data), lay.names, _mm(values[pos]), _mm(values[vel]), values[eff]
        self._lay, out = _joint_state_values(data)  # a big-endian message never matches it
        return out


_POSES: dict = {}


def read_pose_stamped(data):
    """(stamp ns, frame_id, position (3,) mm, quaternion x y z w (4,)) of a geometry_msgs/PoseStamped."""
    stamp, frame, values = read_pose_stamped_values(data)
    values = np.array(values, dtype=float)
    return stamp, frame, values[:3], values[3:]


def read_pose_stamped_values(data):
    """(stamp ns, frame_id, (x, y, z, qx, qy, qz, qw)): read_pose_stamped() without arrays, x y z in mm."""
    data = bytes(data)
    lay, got = _fast(_POSES, data, raw=True)
    if got is not None:
        return _fast_stamp(data), lay.frame_id, _mm(got[1:4]) + got[4:8]
    r = _Reader(data, 'geometry_msgs/PoseStamped')
    stamp = r.stamp()
    frame = r.string()
    values = r.doubles(7)
    _learn(_POSES, data, lambda: _pose_layout(frame))
    return stamp, frame, _mm(values[:3]) + values[3:]


_TRAJECTORIES: dict = {}


def read_trajectory(data):
    """(stamp ns, joint names, times ns (m,) int64, position (m,n) mm, velocity mm/s, accel mm/s^2)
    of a trajectory_msgs/JointTrajectory; a rate missing from any point -> (0, n) empty."""
    stamp, names, times, p, v, a = read_trajectory_values(data)
    m, n = len(times), len(names)

    def stack(values):
        return np.array(values, dtype=float).reshape((m, n) if len(values) == m * n else (0, n))

    return stamp, list(names), np.array(times, dtype=np.int64), stack(p), stack(v), stack(a)


def read_trajectory_values(data):
    """read_trajectory() without arrays: (stamp ns, names tuple, times ns list, position,
    velocity, accel), each rate a flat tuple of the m x n values point by point, () when it is
    missing from any point (a follower block's callback wants a few floats, not arrays)."""
    data = bytes(data)
    lay, got = _fast(_TRAJECTORIES, data, raw=True)
    if got is not None:
        p, v, a, times = (column(got) for column in lay.columns)
        return _fast_stamp(data), lay.names, times, _mm(p), _mm(v), _mm(a)
    r = _Reader(data, 'trajectory_msgs/JointTrajectory')
    stamp = r.stamp()
    frame = r.string()
    names = tuple(r.strings())
    rows = {'p': [], 'v': [], 'a': []}
    times, effort = [], 0
    for _ in range(r.count()):
        for key in 'pva':
            rows[key].append(r.doubles())
        effort += len(r.doubles())
        times.append(r.stamp())
    n = len(names)
    # The fast layout holds when every point has the same shape: positions of every joint,
    # velocities and accelerations all present or all absent, no effort.
    shapes = {key: {len(v) for v in rows[key]} for key in 'pva'}
    if times and not effort and shapes['p'] == {n} and all(shapes[k] in ({0}, {n}) for k in 'va'):
        has = (shapes['v'] == {n} and n > 0, shapes['a'] == {n} and n > 0)
        _learn(_TRAJECTORIES, data, lambda: _trajectory_layout(frame, names, len(times), has))

    def flat(key):
        got_rows = rows[key]
        if not times or any(len(v) != n for v in got_rows):
            return ()
        return _mm(x for row in got_rows for x in row)

    return stamp, names, times, flat('p'), flat('v'), flat('a')
