"""What the machine looks like at each tick, in metres (REP 103): legs, plates, tool and frames.

Pure numpy (no rclpy): the visualizer node turns a scene into a visualization_msgs/MarkerArray, the
recorder turns its transforms into the bag's /tf, and `hexa view` draws the markers back. Every
function takes a stack of n tool poses as the plant produces them (tool point C in mm, base frame;
quaternion x y z w, platform -> base) and is vectorized over the stack.

The frame tree (docs: README, "Look at a run"):

- ``base``: the machine's base frame R_f (fixed; the base joints A_i are given in it);
- ``platform``: the moving plate, at its centre c (the centroid of the platform joints B_i in R_m),
  with the axes of R_m; base -> platform is (C + R c, R), per tick;
- ``tool``: the tool point C, the origin of R_m, at the fixed offset -c in ``platform``.

Composing base -> platform -> tool gives the tool pose back (C, R). Lengths are metres:
millimetres divided by MM_PER_M once, a single correctly rounded operation per coordinate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexa_plant.config import Machine
from hexa_plant.kinematics import _rotate, matrices_from_quaternions

MM_PER_M = 1000.0
#: A strut drawn this thick when the machine file gives no strut diameter (mm).
DEFAULT_STRUT_DIAMETER_MM = 40.0
#: Frame names (before the frame prefix).
BASE, PLATFORM, TOOL = 'base', 'platform', 'tool'
IDENTITY_QUATERNION = (0.0, 0.0, 0.0, 1.0)
#: Below this, 1 + cos of the angle from +z to a leg is a leg pointing straight down (rotation axis undefined).
_ANTIPARALLEL = 1e-12


def mm_to_m(x):
    """Millimetres to metres, elementwise (the wire's encoding, hexa_common.units.mm_to_m's arithmetic)."""
    return np.asarray(x, dtype=float) / MM_PER_M


@dataclass(frozen=True)
class Transforms:
    """A stack of rigid transforms parent -> child: child origin in the parent frame (n, 3) m and
    child axes as quaternions x y z w (n, 4)."""

    translation_m: np.ndarray
    quaternion: np.ndarray


@dataclass(frozen=True)
class Scene:
    """The machine at n poses, everything in the base frame, metres.

    legs_m (n, 6, 2, 3): leg i from its base joint A_i to its platform joint B_i; base_outline_m
    (k + 1, 3): the base plate's outline through the A_i, closed (the same at every pose);
    platform_outline_m (n, k + 1, 3): the moving plate's through the B_i, closed; tool_m (n, 2, 3):
    from the plate's centre to the tool point C; base_to_platform, platform_to_tool: the frames."""

    legs_m: np.ndarray
    base_outline_m: np.ndarray
    platform_outline_m: np.ndarray
    tool_m: np.ndarray
    base_to_platform: Transforms
    platform_to_tool: Transforms

    @property
    def n(self) -> int:
        return self.legs_m.shape[0]


def _outline_order(points: np.ndarray) -> np.ndarray:
    """Indices that walk the points around their centroid (by angle in their x-y plane), closed:
    a machine file may list its joints in any order, its plate is the polygon around them."""
    d = points[:, :2] - points[:, :2].mean(axis=0)
    order = np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind='stable')
    return np.concatenate([order, order[:1]])


def plate_centre_mm(machine: Machine) -> np.ndarray:
    """The moving plate's centre c in the platform frame R_m: the centroid of the B_i (mm)."""
    return np.asarray(machine.platform_mm, dtype=float).mean(axis=0)


def strut_diameter_m(machine: Machine) -> float:
    d = machine.strut_diameter_mm if machine.strut_diameter_mm is not None else DEFAULT_STRUT_DIAMETER_MM
    return float(mm_to_m(d))


def _poses(position_mm, quaternion_xyzw):
    p = np.asarray(position_mm, dtype=float).reshape(-1, 3)
    q = np.asarray(quaternion_xyzw, dtype=float).reshape(-1, 4)
    if p.shape[0] != q.shape[0]:
        raise ValueError(f'{p.shape[0]} positions but {q.shape[0]} quaternions')
    return p, q, matrices_from_quaternions(q)


def frames(centre_mm, position_mm, quaternion_xyzw) -> tuple[Transforms, Transforms]:
    """(base -> platform, platform -> tool) at each tool pose, the plate's centre at centre_mm in R_m."""
    p, q, R = _poses(position_mm, quaternion_xyzw)
    c = np.asarray(centre_mm, dtype=float).reshape(3)
    return _frames(c, p, q, R)


def _frames(c, p, q, R):
    n = p.shape[0]
    centre = p + _apply(R, np.broadcast_to(c, (n, 3)))
    return (
        Transforms(mm_to_m(centre), q.copy()),
        Transforms(mm_to_m(np.broadcast_to(-c, (n, 3)).copy()), _identity(n)),
    )


def scene(machine: Machine, position_mm, quaternion_xyzw, centre_mm=None) -> Scene:
    """The machine at each tool pose (see Scene). B_i = C + R b_i as hexa_plant.kinematics computes
    it, so each leg's length is the IKP's length of that pose, in metres. centre_mm: the platform
    frame's origin in R_m (default: this machine's plate centre; the visualizer gives the nominal
    machine's, the recorder's /tf too)."""
    p, q, R = _poses(position_mm, quaternion_xyzw)
    n = p.shape[0]
    base = np.asarray(machine.base_mm, dtype=float)
    plat = np.asarray(machine.platform_mm, dtype=float)
    b = p[:, None, :] + _rotate(R, plat)  # (n, 6, 3) mm, kinematics.platform_points
    legs = np.empty((n, base.shape[0], 2, 3))
    legs[:, :, 0, :] = base
    legs[:, :, 1, :] = b
    c = plate_centre_mm(machine) if centre_mm is None else np.asarray(centre_mm, dtype=float).reshape(3)
    base_to_platform, platform_to_tool = _frames(c, p, q, R)
    centre = p + _apply(R, np.broadcast_to(c, (n, 3)))  # (n, 3) mm: the plate's centre in the base frame
    tool = np.stack([centre, p], axis=1)
    return Scene(
        legs_m=mm_to_m(legs),
        base_outline_m=mm_to_m(base[_outline_order(base)]),
        platform_outline_m=mm_to_m(b[:, _outline_order(plat), :]),
        tool_m=mm_to_m(tool),
        base_to_platform=base_to_platform,
        platform_to_tool=platform_to_tool,
    )


def _identity(n: int) -> np.ndarray:
    return np.broadcast_to(np.array(IDENTITY_QUATERNION), (n, 4)).copy()


def quaternion_multiply(a, b) -> np.ndarray:
    """Hamilton products a b of quaternions x y z w, (n, 4) each (the rotation b, then a)."""
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=1,
    )


def _apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R_k v_k for every k: (n, 3, 3) x (n, 3) -> (n, 3), written out per component."""
    return R[:, :, 0] * v[:, 0, None] + R[:, :, 1] * v[:, 1, None] + R[:, :, 2] * v[:, 2, None]


def compose(first: Transforms, second: Transforms) -> Transforms:
    """Parent -> child from parent -> middle (first) and middle -> child (second), pose by pose."""
    R = matrices_from_quaternions(first.quaternion)
    t2 = np.broadcast_to(np.asarray(second.translation_m, dtype=float).reshape(-1, 3), (R.shape[0], 3))
    t = np.asarray(first.translation_m, dtype=float).reshape(-1, 3) + _apply(R, t2)
    return Transforms(t, quaternion_multiply(first.quaternion, second.quaternion))


def cylinders(segments_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A cylinder marker per segment (..., 2, 3): its centre (..., 3), the quaternion (..., 4) that
    turns +z onto the segment's direction (a marker cylinder's axis is its z), its length (...)."""
    s = np.asarray(segments_m, dtype=float)
    a, b = s[..., 0, :], s[..., 1, :]
    d = b - a
    length = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + d[..., 2] ** 2)
    u = d / np.where(length > 0, length, 1.0)[..., None]
    # the shortest rotation from z to u: axis z x u = (-u_y, u_x, 0), half angle from 1 + z.u
    q = np.stack([-u[..., 1], u[..., 0], np.zeros_like(length), 1.0 + u[..., 2]], axis=-1)
    down = q[..., 3] < _ANTIPARALLEL
    q[down] = (1.0, 0.0, 0.0, 0.0)  # straight down: half a turn about x
    q /= np.sqrt(np.sum(q * q, axis=-1))[..., None]
    return (a + b) / 2.0, q, length


def cylinder_segments(centre_m, quaternion_xyzw, length_m) -> np.ndarray:
    """The segments (..., 2, 3) of cylinders given as cylinders() gives them: the inverse, to read
    a marker back (`hexa view`)."""
    c = np.asarray(centre_m, dtype=float)
    q = np.asarray(quaternion_xyzw, dtype=float)
    shape = c.shape[:-1]
    axis = matrices_from_quaternions(q.reshape(-1, 4))[:, :, 2].reshape(*shape, 3)
    half = (np.asarray(length_m, dtype=float) / 2.0)[..., None] * axis
    return np.stack([c - half, c + half], axis=-2)


def decimate(stamps_ns, period_ns: int, origin_ns: int | None = None, last_bucket: int | None = None):
    """Which of the (increasing) stamps to draw at one frame per period of sim time: the first stamp
    of each period bucket counted from origin_ns (default: the first stamp), after last_bucket (the
    bucket drawn last, or None). Returns (mask (n,) bool, the last bucket drawn, origin_ns)."""
    t = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
    if period_ns <= 0:
        raise ValueError(f'decimate: period {period_ns} ns must be positive')
    if t.size == 0:
        return np.zeros(0, dtype=bool), last_bucket, origin_ns
    if origin_ns is None:
        origin_ns = int(t[0])
    bucket = (t - origin_ns) // period_ns
    before = bucket[0] - 1 if last_bucket is None else last_bucket
    mask = bucket > np.maximum.accumulate(np.concatenate([[before], bucket[:-1]]))
    drawn = bucket[mask]
    return mask, (int(drawn[-1]) if drawn.size else last_bucket), origin_ns


def frame_prefix_of(base_frame: str) -> str:
    """The frame prefix of a base frame id (``m2/base`` -> ``m2/``): what the tool pose's frame_id
    says, so that the bag's /tf names the same tree as the pose."""
    return base_frame[: -len(BASE)] if base_frame.endswith(BASE) else base_frame + '/'
