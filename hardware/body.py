"""The arm's own collision geometry from joint angles: what the safety envelope keeps clear.

A UR integrator's safety configuration checks the robot's body, not only its
tool centre point: the elbow and the tool must stay above the table plane, and
the tool must stay out of the robot's own base. :class:`BodyModel` is that body
for the UR10e of this project: every link's structural shapes (the same
primitives the simulator builds its links from, :data:`LINK_SHAPES`), the skin
pads on them (from the rig config or the simulated skin) and the gripper
(body and the two fingers at full opening, which bounds every opening).

For a batch of joint configurations it gives each part's lowest point
(:meth:`BodyModel.lowest_z`) and its least horizontal distance from the base
axis (:meth:`BodyModel.base_distance`). Lowest points are exact for boxes,
capsules and cylinders; base distances treat every part as a capsule around
it (never closer than the part). Each part belongs to a :class:`Zone`, so the
envelope can keep the arm higher than the tool.

Pure numpy, no pybullet: the real rig's safety layer uses the same model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from hardware import kinematics as kin
from hardware.interfaces import PadGeometry, rotation_matrix

__all__ = [
    "ShapeKind",
    "Shape",
    "Zone",
    "Part",
    "BodyModel",
    "LINKS",
    "LINK_SHAPES",
    "GRIPPER_BODY_HALF",
    "GRIPPER_BODY_Z",
    "FINGER_HALF",
    "FINGER_Z",
]

#: The arm's links in joint order; link ``k`` sits on joint ``k + 1`` and turns with it.
LINKS = ("shoulder", "upper_arm", "forearm", "wrist1", "wrist2", "wrist3")


class ShapeKind(Enum):
    """The primitive a shape is."""

    BOX = "box"
    CYLINDER = "cylinder"
    CAPSULE = "capsule"


@dataclass(frozen=True)
class Shape:
    """A primitive in a link frame: box half extents, or cylinder/capsule (radius, length)."""

    kind: ShapeKind
    dims: tuple[float, ...]
    pos: tuple[float, float, float]
    axis: str = "z"
    "The cylinder's or capsule's axis in the link frame."


A2, A3, D1 = kin.A2, kin.A3, kin.D1

#: Structural shapes per link (link frames as in :func:`hardware.airskin.geometry.link_frames`):
#: the real robot's sizes and offsets (upper arm 17.6 cm and forearm 3.9 cm along the joint axes).
LINK_SHAPES: dict[str, tuple[Shape, ...]] = {
    "shoulder": (
        Shape(ShapeKind.CYLINDER, (0.075, 0.13), (0.0, 0.0, 0.155)),
        Shape(ShapeKind.CYLINDER, (0.075, 0.20), (0.0, -0.07, D1), "y"),
    ),
    "upper_arm": (
        Shape(ShapeKind.CAPSULE, (0.062, abs(A2)), (A2 / 2.0, 0.0, 0.176), "x"),
        Shape(ShapeKind.CYLINDER, (0.07, 0.15), (A2, 0.0, 0.175)),
    ),
    "forearm": (
        Shape(ShapeKind.CYLINDER, (0.06, 0.12), (0.0, 0.0, 0.04)),
        Shape(ShapeKind.CAPSULE, (0.052, abs(A3) - 0.06), (A3 / 2.0, 0.0, 0.039), "x"),
    ),
    "wrist1": (Shape(ShapeKind.CYLINDER, (0.06, 0.26), (0.0, 0.0, 0.105)),),
    "wrist2": (Shape(ShapeKind.CYLINDER, (0.06, 0.22), (0.0, 0.0, 0.06)),),
    "wrist3": (Shape(ShapeKind.CYLINDER, (0.045, 0.15), (0.0, 0.0, 0.04)),),
}

#: The RG6-like gripper in the flange frame (z out of the flange, jaws along y): a body box
#: 7 x 11 x 13 cm, and fingers 6 cm wide (x), 3 cm thick (y), 10 cm long (z, 13 to 23 cm).
GRIPPER_BODY_HALF = (0.035, 0.055, 0.065)
GRIPPER_BODY_Z = 0.065
FINGER_HALF = (0.03, 0.015, 0.05)
FINGER_Z = 0.18


class Zone(Enum):
    """Which clearance a part keeps: the arm (links and pads) or the tool (wrist 3 and gripper)."""

    ARM = "arm"
    TOOL = "tool"


@dataclass(frozen=True)
class Part:
    """One rigid part: a segment with a radius (capsule, cylinder) or a box's corners."""

    name: str
    link: int
    "Index into :data:`LINKS` of the link it moves with (5: wrist 3, which carries the tool)."
    zone: Zone
    kind: ShapeKind
    points: tuple[tuple[float, float, float], ...]
    "Segment end points (capsule, cylinder) or the eight corners (box), in the link frame."
    radius: float = 0.0
    "Capsule or cylinder radius (0 for boxes)."


_AXES = {
    "x": np.array([1.0, 0.0, 0.0]),
    "y": np.array([0.0, 1.0, 0.0]),
    "z": np.array([0.0, 0.0, 1.0]),
}


def _segment_part(name: str, link: int, zone: Zone, shape: Shape) -> Part:
    r, length = shape.dims
    c = np.asarray(shape.pos, dtype=float)
    h = 0.5 * length * _AXES[shape.axis]
    return Part(name, link, zone, shape.kind, (tuple(c - h), tuple(c + h)), float(r))


def _box_part(name: str, link: int, zone: Zone, half: Sequence[float], T: np.ndarray) -> Part:
    """A box with ``half`` extents at pose ``T`` (4x4, link frame)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    local = signs * np.asarray(half, dtype=float)
    corners = local @ T[:3, :3].T + T[:3, 3]
    return Part(name, link, zone, ShapeKind.BOX, tuple(map(tuple, corners)), 0.0)


def _box_spine(half: Sequence[float], T: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The capsule around a box: along its longest axis, radius the other two half-diagonals."""
    h = np.asarray(half, dtype=float)
    k = int(np.argmax(h))
    others = [h[i] for i in range(3) if i != k]
    d = T[:3, :3][:, k] * h[k]
    return T[:3, 3] - d, T[:3, 3] + d, float(math.hypot(*others))


class BodyModel:
    """The UR10e's links, its skin pads and the gripper, for the safety envelope.

    ``pads`` are the skin pads (on their links, as in the rig config);
    ``max_width`` the widest jaw opening (the fingers are modelled there).
    """

    def __init__(
        self,
        pads: Sequence[PadGeometry] = (),
        *,
        max_width: float = 0.15,
    ) -> None:
        parts: list[Part] = []
        spines: list[tuple[np.ndarray, np.ndarray, float]] = []
        for k, link in enumerate(LINKS):
            zone = Zone.TOOL if link == "wrist3" else Zone.ARM
            for i, shape in enumerate(LINK_SHAPES[link]):
                part = _segment_part(f"{link}[{i}]", k, zone, shape)
                parts.append(part)
                spines.append((np.array(part.points[0]), np.array(part.points[1]), part.radius))
        for pad in pads:
            k = LINKS.index(pad.link)
            T = np.eye(4)
            T[:3, :3] = rotation_matrix(np.asarray(pad.quat, dtype=float))
            T[:3, 3] = np.asarray(pad.offset, dtype=float)
            half = (pad.size[0] / 2.0, pad.size[1] / 2.0, pad.thickness / 2.0)
            zone = Zone.TOOL if pad.link == "wrist3" else Zone.ARM
            parts.append(_box_part(f"pad {pad.name}", k, zone, half, T))
            spines.append(_box_spine(half, T))
        # the tool hangs on wrist 3's frame, the flange D6 further along its z axis
        tool: list[tuple[str, tuple[float, float, float], np.ndarray]] = []
        T = np.eye(4)
        T[2, 3] = kin.D6 + GRIPPER_BODY_Z
        tool.append(("gripper", GRIPPER_BODY_HALF, T))
        # one box from the closed finger to the fully open one bounds every opening; it
        # reaches up to the bridge that joins the finger to the body (2 cm above the finger)
        reach = max_width / 2.0 + 2.0 * FINGER_HALF[1]
        z0, z1 = FINGER_Z - FINGER_HALF[2] - 0.015, FINGER_Z + FINGER_HALF[2]
        for sign, name in ((1.0, "finger a"), (-1.0, "finger b")):
            T = np.eye(4)
            T[1, 3] = sign * reach / 2.0
            T[2, 3] = kin.D6 + (z0 + z1) / 2.0
            tool.append((name, (FINGER_HALF[0], reach / 2.0, (z1 - z0) / 2.0), T))
        for name, half, T in tool:
            parts.append(_box_part(name, 5, Zone.TOOL, half, T))
            spines.append(_box_spine(half, T))
        self.parts: tuple[Part, ...] = tuple(parts)
        self.zones = np.array([p.zone for p in parts])
        self._link = np.array([p.link for p in parts])
        self._seg = np.array([p.kind is not ShapeKind.BOX for p in parts])
        self._cyl = np.array([p.kind is ShapeKind.CYLINDER for p in parts])
        self._radius = np.array([p.radius for p in parts])
        n = len(parts)
        pts = np.zeros((n, 8, 4))
        pts[..., 3] = 1.0
        for i, p in enumerate(parts):
            arr = np.asarray(p.points, dtype=float)
            pts[i, : len(arr), :3] = arr
            pts[i, len(arr) :, :3] = arr[-1]  # pad segments with their last point
        self._pts = pts
        sp = np.ones((n, 2, 4))
        for i, (a, b, _) in enumerate(spines):
            sp[i, 0, :3], sp[i, 1, :3] = a, b
        self._spine = sp
        self._spine_r = np.array([r for _, _, r in spines])

    def names(self) -> list[str]:
        """The parts' names, in the order of the arrays this model returns."""
        return [p.name for p in self.parts]

    def _frames(self, q: np.ndarray) -> np.ndarray:
        """Link frames, shape (N, 6, 4, 4): DH frame ``k`` turned by joint ``k + 1``."""
        qa = np.atleast_2d(np.asarray(q, dtype=float))
        dh = kin.fk_all(qa)
        c, s = np.cos(qa), np.sin(qa)
        rz = np.zeros(qa.shape + (4, 4))
        rz[..., 0, 0], rz[..., 0, 1], rz[..., 1, 0], rz[..., 1, 1] = c, -s, s, c
        rz[..., 2, 2] = rz[..., 3, 3] = 1.0
        return np.stack([dh[k] @ rz[:, k] for k in range(6)], axis=1)

    def lowest_z(self, q: np.ndarray) -> np.ndarray:
        """Each part's lowest point (m) for every configuration: shape (N, parts)."""
        F = self._frames(q)[:, self._link]  # (N, P, 4, 4)
        w = np.einsum("npij,pkj->npki", F, self._pts)[..., :3]  # (N, P, 8, 3)
        z = w[..., 2]
        low = z.min(axis=2)
        seg = self._seg
        if seg.any():
            a, b = w[:, seg, 0], w[:, seg, 1]
            axis = b - a
            az = axis[..., 2] / np.maximum(np.linalg.norm(axis, axis=-1), 1e-12)
            r = self._radius[seg]
            drop = np.where(self._cyl[seg], r * np.sqrt(np.clip(1.0 - az * az, 0.0, 1.0)), r)
            low[:, seg] = np.minimum(a[..., 2], b[..., 2]) - drop
        return low

    def base_distance(self, q: np.ndarray) -> np.ndarray:
        """Each part's least horizontal distance (m) from the base's axis: shape (N, parts)."""
        F = self._frames(q)[:, self._link]
        w = np.einsum("npij,pkj->npki", F, self._spine)[..., :2]  # (N, P, 2, 2)
        a, b = w[..., 0, :], w[..., 1, :]
        d = b - a
        t = np.clip(
            -np.einsum("npi,npi->np", a, d) / np.maximum(np.einsum("npi,npi->np", d, d), 1e-12),
            0.0,
            1.0,
        )
        closest = a + t[..., None] * d
        return np.linalg.norm(closest, axis=-1) - self._spine_r
