"""A task written out as the equivalent RS-274/NGC program (what a CNC such as LinuxCNC runs).

Every segment of the built task (lead moves and blend fillets included: they are motion the
machine makes) becomes one block, in millimetres, absolute distances, incremental arc centres,
exact path (G21 G90 G91.1 G61):

- a line: G1 X Y Z (G0 for a rapid), F in mm/min where the feed changes;
- an arc, a circle or a helix about a coordinate axis: G2/G3 in G17/G18/G19 with the in-plane
  centre offsets (I J, K I, J K), the end point (a rise along the plane normal is a helix) and
  P for the turns beyond the first;
- the orientation as A/B words, hexa's convention (docs/task-format.md): R = Rx(A) Ry(B), A and
  B linear over the segment's local time, exactly what hexa_cam.gcode reads back.

The program reads back through hexa's own front end (hexa_cam.gcode) as the same geometry: the same
points along every segment within 1e-6 mm and the same rotations (tested). What G-code cannot
express is refused with one line naming the segment: spirals and splines, a helix about an axis
that is not X, Y or Z, an orientation that is not A/B linear over its segment, an arc so close to a
full turn that G-code reads it as a full circle. Timing is the controller's: accelerations, ramps
and lead lengths are not G-code (the moves of the leads are written, as lines and arcs).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hexa_cam import paths
from hexa_cam.exceptions import GcodeWriteError
from hexa_cam.motion import Task
from hexa_cam.orientation import RotaryAB

__all__ = ['GcodeWriteError', 'segment_angles_deg', 'task_to_gcode', 'write_gcode']

#: Decimals written for lengths (mm) and angles (degrees): 1e-9, far below the round trip's 1e-6 mm.
DECIMALS = 9
#: A rotation reproduced by A/B words within this (matrix entries) is the segment's rotation.
ROTATION_TOL = 1e-9
#: Fractions of a segment's duration at which an orientation is checked against A/B linear in time.
_CHECK_FRACTIONS = np.linspace(0.0, 1.0, 9)
#: |n . axis| above this: the arc's normal is that coordinate axis.
_AXIS_COS = 1.0 - 1e-12
_PLANE_OF_AXIS = {2: ('G17', (0, 1)), 1: ('G18', (0, 2)), 0: ('G19', (1, 2))}  # normal -> plane, I/J/K used
_CENTRE_LETTERS = 'IJK'


def _num(x: float) -> str:
    """A number as hexa's front end and LinuxCNC read it: fixed point (no exponent), no trailing zeros."""
    text = f'{float(x) + 0.0:.{DECIMALS}f}'.rstrip('0').rstrip('.')
    return '0' if text in ('', '-0') else text


def _rotary_ab(R: np.ndarray) -> tuple[float, float] | None:
    """(A, B) in degrees with Rx(A) Ry(B) = R, or None when R has a component about z."""
    a = math.atan2(R[2, 1], R[1, 1])
    b = math.atan2(R[0, 2], R[0, 0])
    return (math.degrees(a), math.degrees(b)) if np.allclose(_rx_ry(a, b), R, atol=ROTATION_TOL, rtol=0) else None


def _rx_ry(a_rad: float, b_rad: float) -> np.ndarray:
    ca, sa, cb, sb = math.cos(a_rad), math.sin(a_rad), math.cos(b_rad), math.sin(b_rad)
    return np.array([[cb, 0.0, sb], [sa * sb, ca, -sa * cb], [-ca * sb, sa, ca * cb]])


def _unwrap_deg(angle: float, near: float) -> float:
    """Angle + k 360 closest to near (A/B move the shortest way from where they are)."""
    return angle + 360.0 * round((near - angle) / 360.0)


class _Writer:
    def __init__(self, task: Task):
        self.task = task
        self.lines: list[str] = []
        self.a_deg = self.b_deg = 0.0
        self.feed_mm_min: float | None = None

    def refuse(self, k: int, what: str):
        raise GcodeWriteError(f'{self.task.source}: {self.task.origins[k]} ({self.task.kinds[k]}): {what}')

    def angles(self, k: int) -> tuple[tuple[float, float], tuple[float, float]]:
        """A/B (degrees) at the start and the end of segment k, checked linear over its local time."""
        ori, seg = self.task.orientations[k], self.task.segments[k]
        if isinstance(ori, RotaryAB):
            ends = (
                (math.degrees(ori.a0_rad), math.degrees(ori.b0_rad)),
                (math.degrees(ori.a1_rad), math.degrees(ori.b1_rad)),
            )
        else:
            u = _CHECK_FRACTIONS * seg.duration_s
            R = ori.rotation(u)
            first, last = _rotary_ab(R[0]), _rotary_ab(R[-1])
            if first is None or last is None:
                self.refuse(k, f'orientation {ori.kind}: a rotation about z is not expressible as A/B words')
            a0, b0 = (_unwrap_deg(first[0], self.a_deg), _unwrap_deg(first[1], self.b_deg))
            a1, b1 = (_unwrap_deg(last[0], a0), _unwrap_deg(last[1], b0))
            ends = ((a0, b0), (a1, b1))
            linear = [
                _rx_ry(math.radians(a0 + f * (a1 - a0)), math.radians(b0 + f * (b1 - b0))) for f in _CHECK_FRACTIONS
            ]
            if not np.allclose(np.array(linear), R, atol=ROTATION_TOL, rtol=0):
                self.refuse(k, f'orientation {ori.kind}: not A/B linear over the segment (G-code A/B words)')
        return ends

    def rotary_words(self, end: tuple[float, float]) -> str:
        words = ''
        if _num(end[0]) != _num(self.a_deg):
            words += f' A{_num(end[0])}'
        if _num(end[1]) != _num(self.b_deg):
            words += f' B{_num(end[1])}'
        self.a_deg, self.b_deg = end
        return words

    def feed_word(self, k: int) -> str:
        if self.task.rapid[k]:
            return ''
        feed = float(self.task.feeds_mm_s[k]) * 60.0
        if self.feed_mm_min is not None and _num(feed) == _num(self.feed_mm_min):
            return ''
        self.feed_mm_min = feed
        return f' F{_num(feed)}'

    def write(self) -> str:
        task = self.task
        (a0, b0), _ = self.angles(0)
        self.a_deg, self.b_deg = a0, b0
        start = task.segments[0].start_mm
        self.lines += [
            f'(hexa: task {task.name!r} from {task.source}, {len(task.segments)} moves)',
            '(mm, absolute, incremental arc centres, exact path; A/B: R = Rx A times Ry B)',
            'G21 G90 G91.1 G17 G94 G40 G49 G61',
            'G0 X{} Y{} Z{}'.format(*(_num(c) for c in start))
            + (f' A{_num(a0)}' if _num(a0) != '0' else '')
            + (f' B{_num(b0)}' if _num(b0) != '0' else ''),
        ]
        plane = 'G17'
        for k, seg in enumerate(task.segments):
            (sa, sb), end_ab = self.angles(k)
            if _num(sa) != _num(self.a_deg) or _num(sb) != _num(self.b_deg):
                self.refuse(k, 'the orientation jumps at the start of the segment')
            comment = f' ({task.origins[k]})' if task.kinds[k] == 'lead' else ''
            if type(seg) is paths.Line:
                code = 'G0' if task.rapid[k] else 'G1'
                xyz = ' '.join(f'{c}{_num(v)}' for c, v in zip('XYZ', seg.end_mm))
                self.lines.append(f'{code} {xyz}{self.rotary_words(end_ab)}{self.feed_word(k)}{comment}')
            elif isinstance(seg, paths.Arc):
                if task.rapid[k]:
                    self.refuse(k, 'a rapid arc: G0 moves in straight lines')
                line, plane = self.arc(k, seg, plane)
                self.lines.append(f'{line}{self.rotary_words(end_ab)}{self.feed_word(k)}{comment}')
            else:
                self.refuse(k, f'G-code has no {seg.kind} (lines, arcs and helices about X, Y or Z only)')
        self.lines.append('M2')
        return '\n'.join(self.lines) + '\n'

    def arc(self, k: int, seg: paths.Arc, plane: str) -> tuple[str, str]:
        n = np.asarray(seg.normal, dtype=float)
        axis = int(np.argmax(np.abs(n)))
        if abs(n[axis]) < _AXIS_COS:
            self.refuse(k, f'its axis {np.round(n, 9).tolist()} is not X, Y or Z: G-code arcs turn about X, Y or Z')
        code_plane, letters = _PLANE_OF_AXIS[axis]
        ccw_sweep = seg.sweep_rad * math.copysign(1.0, n[axis])  # about +axis
        start, end = seg.start_mm, seg.end_mm
        u, v = paths.check_plane({'G17': 'xy', 'G18': 'zx', 'G19': 'yz'}[code_plane])[:2]
        d0, d1 = start - seg.center_mm, end - seg.center_mm
        chord = math.hypot((d1 - d0) @ u, (d1 - d0) @ v)
        turns_total = abs(ccw_sweep) / (2 * math.pi)
        full = abs(turns_total - round(turns_total)) < 1e-12 and round(turns_total) >= 1
        if chord <= paths.ARC_END_TOL_MM and not full:
            self.refuse(k, f'it ends {chord:.3g} mm from its start in its plane: G-code would read a full circle')
        if full:
            p = round(turns_total)
        else:
            a0, a1 = paths.in_plane_angle(d0, u, v), paths.in_plane_angle(d1, u, v)
            first = ((a1 - a0) if ccw_sweep > 0 else (a0 - a1)) % (2 * math.pi)
            p = 1 + round((abs(ccw_sweep) - first) / (2 * math.pi))
        code = 'G3' if ccw_sweep > 0 else 'G2'
        offsets = seg.center_mm - start
        centre = ' '.join(f'{_CENTRE_LETTERS[i]}{_num(offsets[i])}' for i in letters)
        xyz = ' '.join(f'{c}{_num(x)}' for c, x in zip('XYZ', end))
        prefix = f'{code_plane} ' if code_plane != plane else ''
        return f'{prefix}{code} {xyz} {centre}' + (f' P{p}' if p > 1 else ''), code_plane


def segment_angles_deg(task: Task) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The A/B words (degrees) of every segment, ((A0, B0), (A1, B1)) at its start and end, as the
    program writes them (GcodeWriteError where A/B cannot express the orientation)."""
    writer = _Writer(task)
    out = []
    for k in range(len(task.segments)):
        ends = writer.angles(k)
        writer.a_deg, writer.b_deg = ends[1]
        out.append(ends)
    return out


def task_to_gcode(task: Task) -> str:
    """The program text of ``task`` (a built Task: hexa_cam.task.load_task); GcodeWriteError (one line
    naming the segment) for what G-code cannot express."""
    return _Writer(task).write()


def write_gcode(task: Task, path) -> Path:
    """task_to_gcode written to ``path``; returns the path."""
    path = Path(path)
    path.write_text(task_to_gcode(task), encoding='ascii')
    return path
