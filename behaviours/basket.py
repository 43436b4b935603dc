"""Where in the basket the next object goes: pure table-plane geometry.

The upright carry lowers a held object into the basket with the gripper
horizontal, so the fingers and the gripper body (with the wrist behind it)
reach back from the object along the approach, at a height where the objects
binned before stand. :func:`drop_spot` picks the object's centre for the next
drop so that the object stays inside the walls and neither the object nor
the opened fingers nor the body land on an object binned before, and it
fills the basket from its far side (along the approach) first, so the
gripper of every later drop reaches in behind the objects already there.

Plain numpy on 2-D table-plane points (metres), no pybullet and no py_trees,
so it is unit-tested on its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from behaviours.geometry import as_xy, unit

__all__ = ["Placed", "GripperFootprint", "drop_spot"]


@dataclass(frozen=True)
class Placed:
    """An object already in the basket (or a place the lowering found taken): a disc."""

    xy: tuple[float, float]
    radius: float


@dataclass(frozen=True)
class GripperFootprint:
    """The opened gripper's outline in the table plane, relative to the TCP.

    ``a`` runs along the approach (forward), ``c`` across it, along the jaws.
    The fingers span ``a`` in ``[-finger_reach, finger_tip]`` and ``c`` in
    ``±finger_half`` (opened: half the 15 cm opening plus a finger's
    thickness); the body and the wrist behind it span ``a`` in
    ``[-body_reach, -body_start]`` and ``c`` in ``±body_half``. The defaults are
    the RG6 on a UR10e's wrist.
    """

    finger_tip: float = 0.01
    finger_reach: float = 0.10
    finger_half: float = 0.105
    body_start: float = 0.085
    body_reach: float = 0.33
    body_half: float = 0.06

    def boxes(self) -> tuple[tuple[float, float, float, float], ...]:
        """The two boxes as (a_min, a_max, c_min, c_max), relative to the TCP."""
        return (
            (-self.finger_reach, self.finger_tip, -self.finger_half, self.finger_half),
            (-self.body_reach, -self.body_start, -self.body_half, self.body_half),
        )


def _box_distance(p: np.ndarray, box: tuple[float, float, float, float]) -> float:
    """Distance from a point (a, c) to an axis-aligned box; 0 inside."""
    a0, a1, c0, c1 = box
    da = max(a0 - p[0], 0.0, p[0] - a1)
    dc = max(c0 - p[1], 0.0, p[1] - c1)
    return float(np.hypot(da, dc))


def _clearances(
    spot: np.ndarray,
    radius: float,
    placed: Sequence[Placed],
    e_a: np.ndarray,
    e_c: np.ndarray,
    tcp: np.ndarray,
    gripper: GripperFootprint,
) -> float:
    """Least gap (m) between the object disc or the gripper and any placed disc; inf if none."""
    gap = np.inf
    for o in placed:
        xy = as_xy(o.xy)
        gap = min(gap, float(np.linalg.norm(xy - spot)) - radius - o.radius)
        local = np.array([(xy - tcp) @ e_a, (xy - tcp) @ e_c])
        for box in gripper.boxes():
            gap = min(gap, _box_distance(local, box) - o.radius)
    return gap


def drop_spot(
    center: Sequence[float],
    inner: Sequence[float],
    approach: Sequence[float],
    radius: float,
    placed: Sequence[Placed] = (),
    *,
    hold_depth: float = 0.035,
    gripper: GripperFootprint = GripperFootprint(),
    wall_margin: float = 0.01,
    gap: float = 0.01,
    step: float = 0.01,
    fill: Sequence[float] | None = None,
) -> tuple[np.ndarray, float]:
    """The next object's centre in the basket, and its least gap to what is there.

    ``center`` and ``inner`` are the basket's centre and inner size (x, y);
    ``approach`` the gripper's horizontal approach direction; ``radius`` the
    held object's footprint radius; ``placed`` the objects already binned.
    The TCP sits ``hold_depth`` ahead of the object's centre along the
    approach. Candidates on a ``step`` grid keep the object disc
    ``wall_margin`` inside the walls; of those whose object, fingers and body
    keep ``gap`` from every placed disc, the one farthest along ``fill``
    wins (then the one nearest the ``fill`` line through the centre).
    ``fill`` defaults to the approach; a carry that swings about the robot's
    base passes the radial direction to the basket, the same for every
    object, so the basket fills from the side away from the robot whatever
    each grasp's approach (per-grasp approaches left the far side of one
    approach in the way of the next). When
    none does, the candidate with the largest gap is returned (negative: it
    overlaps), so a full basket still gets a drop.
    """
    c = as_xy(center)
    hx = float(inner[0]) / 2.0 - radius - wall_margin
    hy = float(inner[1]) / 2.0 - radius - wall_margin
    e_a = unit(approach)
    e_c = np.array([-e_a[1], e_a[0]])
    e_f = unit(fill) if fill is not None else e_a
    e_fc = np.array([-e_f[1], e_f[0]])
    if hx < 0.0 or hy < 0.0:
        return c.copy(), -np.inf
    xs = np.arange(-hx, hx + 1e-9, step)
    ys = np.arange(-hy, hy + 1e-9, step)
    best_ok: tuple[float, float, np.ndarray, float] | None = None
    best_any: tuple[float, np.ndarray] | None = None
    for dx in xs:
        for dy in ys:
            spot = c + (dx, dy)
            g = _clearances(spot, radius, placed, e_a, e_c, spot + e_a * hold_depth, gripper)
            if best_any is None or g > best_any[0]:
                best_any = (g, spot)
            if g >= gap:
                rel = spot - c
                key = (-round(float(rel @ e_f), 6), abs(float(rel @ e_fc)))
                if best_ok is None or key < best_ok[:2]:
                    best_ok = (*key, spot, g)
    if best_ok is not None:
        return best_ok[2], best_ok[3]
    assert best_any is not None
    return best_any[1], best_any[0]
