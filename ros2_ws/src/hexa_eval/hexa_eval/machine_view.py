"""The machine at one tick, as a 3-D figure drawn from a bag's markers (`hexa view`).

What a user sees in Foxglove's 3-D panel, rendered by matplotlib: the frames of the visualizer's
``markers`` (visualization_msgs/MarkerArray, metres: hexa_plant.visualizer_node) read back from the
bag: the six legs (cylinders, as segments again: hexa_plant.visualization.cylinder_segments), both
plates, the joints and the tool; with the nominal path of the run's task document (``task``) and
the nominal tool point at that time. Axes in millimetres, one scale on all three (a hexapod is
about a metre: millimetres are what a machinist reads), the title names the task, the machine and
the time. The Figure is built with the Agg canvas and no pyplot, as hexa_eval.plots does.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexa_eval.exceptions import BagError
from hexa_plant.visualization import MM_PER_M, cylinder_segments

MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'
#: Samples of the nominal path drawn per second of task time (and at least this many in all).
PATH_SAMPLES_PER_S = 400
PATH_SAMPLES_MIN = 200
DPI = 150
FIGSIZE_IN = (7.5, 7.5)
#: The cube around what is drawn is this much larger than its largest extent.
MARGIN = 1.06


def _name(topic: str) -> str:
    return topic.rpartition('/')[2]


@dataclass
class BagFrames:
    """What `hexa view` reads from a bag: the marker frames (stamp -> serialized MarkerArray), the
    run's tick grid (the plant's last status with one), the task document and the config."""

    path: Path
    markers: dict = field(default_factory=dict)  # stamp ns -> bytes
    markers_topic: str | None = None
    task_doc: dict | None = None
    config: dict | None = None
    t0_ns: int | None = None
    T_s_ns: int | None = None
    n_ticks: int | None = None

    @property
    def stamps(self) -> np.ndarray:
        return np.array(sorted(self.markers), dtype=np.int64)

    def tick_of(self, stamp_ns: int) -> int:
        return (int(stamp_ns) - self.t0_ns) // self.T_s_ns

    def time_of(self, stamp_ns: int) -> float:
        """Task time (s) of a stamp: tick k is at k T_s (hexa_common.timegrid.tick_time_s)."""
        return self.tick_of(stamp_ns) * self.T_s_ns / 1e9


def read_frames(path) -> BagFrames:
    """The markers and the run's grid, task and config of the bag at path (one pass over it)."""
    from hexa_eval.bag import message_counts, read_raw, stream_of, typestore

    path = Path(path)
    stream = stream_of(path)
    store = typestore()
    out = BagFrames(path)
    statuses = []

    def text(data) -> dict | None:
        try:
            doc = json.loads(store.deserialize_cdr(bytes(data), 'std_msgs/msg/String').data)
        except ValueError:
            return None
        return doc if isinstance(doc, dict) else None

    wanted = None  # only the topics it draws from, when the bag's index names them (a cut bag has none)
    if not stream.truncated:
        wanted = {t for t in message_counts(path) if _name(t) in ('markers', 'task', 'config', 'status')}
    for topic, _, data in read_raw(path, wanted, stream=stream):
        name = _name(topic)
        if name == 'markers':
            stamp = _markers_stamp(store, data)
            if stamp is not None:
                out.markers_topic = topic
                out.markers[stamp] = bytes(data)
        elif name == 'task' and out.task_doc is None:
            out.task_doc = text(data)
        elif name == 'config' and out.config is None:
            out.config = text(data)
        elif name == 'status':
            doc = text(data)
            if doc is not None and 't0_ns' in doc and 'T_s_ns' in doc:
                statuses.append(doc)
    if not out.markers:
        raise BagError(f'{path}: no markers in the bag (the run had no visualizer: hexa run without --no-viz)')
    if statuses:
        last = statuses[-1]
        out.t0_ns, out.T_s_ns = int(last['t0_ns']), int(last['T_s_ns'])
        out.n_ticks = int(last['n_ticks']) if last.get('state') == 'done' and 'n_ticks' in last else None
    else:  # no status reached the bag: the first frame is tick 0, T_s from the config
        T_s_s = (out.config or {}).get('T_s_s')
        if T_s_s is None:
            raise BagError(f'{path}: no /hexa/status and no /hexa/config: the tick grid is unknown')
        out.t0_ns, out.T_s_ns = int(out.stamps[0]), int(round(float(T_s_s) * 1e9))
    if out.n_ticks is None:
        out.n_ticks = out.tick_of(int(out.stamps[-1])) + 1
    return out


def _markers_stamp(store, data) -> int | None:
    """The stamp of a MarkerArray (its first marker's; the visualizer stamps all alike), None when empty."""
    msg = store.deserialize_cdr(bytes(data), MARKERS_TYPE)
    if not msg.markers:
        return None
    stamp = msg.markers[0].header.stamp
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@dataclass(frozen=True)
class MachineFrame:
    """One MarkerArray as geometry (metres, base frame): legs (6, 2, 3), base and platform outlines
    (k, 3), joints (m, 3), spindle (2, 3), tool point (3,), each drawn marker's colour (ns -> rgba)."""

    stamp_ns: int
    frame_id: str
    legs_m: np.ndarray
    base_outline_m: np.ndarray
    platform_outline_m: np.ndarray
    joints_m: np.ndarray
    spindle_m: np.ndarray
    tool_point_m: np.ndarray
    colours: dict


def decode_frame(data: bytes) -> MachineFrame:
    """The geometry of one serialized MarkerArray the visualizer wrote."""
    from hexa_eval.bag import typestore

    msg = typestore().deserialize_cdr(bytes(data), MARKERS_TYPE)
    by = {(m.ns, m.id): m for m in msg.markers}

    def points(m) -> np.ndarray:
        return np.array([[p.x, p.y, p.z] for p in m.points], dtype=float).reshape(-1, 3)

    def pose(m):
        p, o = m.pose.position, m.pose.orientation
        return np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])

    try:
        legs = [by[('legs', i)] for i in range(1, 7)]
        spindle, tip = by[('tool', 0)], by[('tool', 1)]
        base, plat, joints = by[('base_plate', 0)], by[('platform_plate', 0)], by[('joints', 0)]
    except KeyError as exc:
        raise BagError(f"markers: no marker {exc.args[0]} in the frame (not the visualizer's markers?)") from None
    centres, quats = zip(*(pose(m) for m in legs))
    legs_m = cylinder_segments(np.array(centres), np.array(quats), np.array([m.scale.z for m in legs]))
    c, q = pose(spindle)
    first = msg.markers[0]
    return MachineFrame(
        stamp_ns=first.header.stamp.sec * 1_000_000_000 + first.header.stamp.nanosec,
        frame_id=first.header.frame_id,
        legs_m=legs_m,
        base_outline_m=points(base),
        platform_outline_m=points(plat),
        joints_m=points(joints),
        spindle_m=cylinder_segments(c, q, np.float64(spindle.scale.z)),
        tool_point_m=pose(tip)[0],
        colours={m.ns: (m.color.r, m.color.g, m.color.b, m.color.a) for m in msg.markers},
    )


def nominal_path_mm(task_doc: dict):
    """(points (n, 3) mm, cutting (n,) bool, the Task) of the task document's nominal path."""
    from hexa_cam.motion import Task

    task = Task.from_document(task_doc)
    n = max(PATH_SAMPLES_MIN, int(task.duration_s * PATH_SAMPLES_PER_S))
    sample = task.evaluate(np.linspace(0.0, task.duration_s, n))
    cutting = np.array(task.cutting, dtype=bool)[sample.segment]
    return sample.position_mm, cutting, task


def _runs(mask: np.ndarray):
    """(start, stop) of each run of True in mask, each extended by one so that runs join up."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [(a, min(b + 1, mask.size)) for a, b in zip(edges[::2], edges[1::2])]


def machine_figure(
    frame: MachineFrame, *, title: str, path_mm=None, cutting=None, nominal_point_mm=None, source: str | None = None
):
    """The 3-D figure of one frame (see the module docstring). Axes in mm, equal scale."""
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    k = MM_PER_M
    fig = Figure(figsize=FIGSIZE_IN)
    ax = fig.add_subplot(projection='3d')
    colour = frame.colours
    for i, leg in enumerate(frame.legs_m * k):
        ax.plot(*leg.T, color=colour.get('legs'), lw=5, solid_capstyle='round', label='legs' if i == 0 else None)
    base, plat = frame.base_outline_m * k, frame.platform_outline_m * k
    ax.plot(*base.T, color=colour.get('base_plate'), lw=2, label='base plate')
    ax.add_collection3d(Poly3DCollection([base], facecolor=(0.5, 0.5, 0.5, 0.15), edgecolor='none'))
    ax.plot(*plat.T, color=colour.get('platform_plate'), lw=2, label='moving plate')
    ax.add_collection3d(Poly3DCollection([plat], facecolor=(0.93, 0.55, 0.14, 0.25), edgecolor='none'))
    ax.scatter(*(frame.joints_m * k).T, color=colour.get('joints'), s=12, depthshade=False)
    ax.plot(*(frame.spindle_m * k).T, color=colour.get('tool'), lw=4, label='tool')
    ax.scatter(*(frame.tool_point_m * k), color=colour.get('tool'), s=30, depthshade=False)
    drawn = [frame.legs_m.reshape(-1, 3) * k, base, plat]
    if path_mm is not None:
        path_mm = np.asarray(path_mm, dtype=float)
        cut = np.ones(len(path_mm), dtype=bool) if cutting is None else np.asarray(cutting, dtype=bool)
        for j, (a, b) in enumerate(_runs(cut)):
            ax.plot(*path_mm[a:b].T, color='tab:green', lw=2.5, label='nominal path (cut)' if j == 0 else None)
        for j, (a, b) in enumerate(_runs(~cut)):
            ax.plot(*path_mm[a:b].T, color='tab:green', lw=1, ls='--', label='lead moves' if j == 0 else None)
        drawn.append(path_mm)
    if nominal_point_mm is not None:
        ax.scatter(*np.asarray(nominal_point_mm, dtype=float), marker='x', color='k', s=40, label='nominal tool point')
    lo, hi = np.min(np.vstack(drawn), axis=0), np.max(np.vstack(drawn), axis=0)
    centre, half = (lo + hi) / 2.0, MARGIN * float(np.max(hi - lo)) / 2.0
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel('x (mm)')
    ax.set_ylabel('y (mm)')
    ax.set_zlabel('z (mm)')
    ax.view_init(elev=18, azim=-58)
    ax.set_title(title, fontsize=11)
    ax.legend(loc='upper left', fontsize=8, framealpha=0.8)
    if source:
        fig.text(0.5, 0.01, source, ha='center', va='bottom', fontsize=7, color='0.35')
    fig.subplots_adjust(left=0.0, right=0.95, bottom=0.03, top=0.93)
    return fig


def nearest_stamp(stamps: np.ndarray, target_ns: int) -> int:
    """The frame stamp nearest target_ns (the earlier one on a tie)."""
    i = int(np.searchsorted(stamps, target_ns))
    if i == 0:
        return int(stamps[0])
    if i == len(stamps):
        return int(stamps[-1])
    before, after = int(stamps[i - 1]), int(stamps[i])
    return before if target_ns - before <= after - target_ns else after


def view_figure(frames: BagFrames, tick: int):
    """(Figure, MachineFrame) of the frame nearest tick: the machine with the nominal path."""
    stamp = nearest_stamp(frames.stamps, frames.t0_ns + tick * frames.T_s_ns)
    frame = decode_frame(frames.markers[stamp])
    shown = frames.tick_of(stamp)
    t = frames.time_of(stamp)
    path_mm = cutting = point = None
    task_name = '?'
    if frames.task_doc is not None:
        path_mm, cutting, task = nominal_path_mm(frames.task_doc)
        point = task.evaluate([t]).position_mm[0]
        task_name = task.name
    machine = (frames.config or {}).get('machine', '?')
    title = f'{task_name} on {Path(str(machine)).stem}: t = {t:.3f} s (tick {shown} of {frames.n_ticks})'
    source = (
        f'{frames.markers_topic} (frame {frame.frame_id}) of {frames.path.name}; nominal path from the task document'
    )
    fig = machine_figure(frame, title=title, path_mm=path_mm, cutting=cutting, nominal_point_mm=point, source=source)
    return fig, frame


def save(fig, out: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.savefig(out, dpi=DPI, format='png')
    return out
