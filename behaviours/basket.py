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

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from behaviours.geometry import as_xy, unit

__all__ = ["Placed", "GripperFootprint", "drop_spot", "drop_turns", "DropChoice", "choose_drop"]


@dataclass(frozen=True)
class Placed:
    """An object already in the basket (or a place the lowering found taken).

    A disc of ``radius`` about ``xy``; or, with ``half`` set, a rectangle of half
    sizes ``half`` = (along ``axis``, across it) about ``xy``: a flat bottle held
    across its narrow side stands as a 5 x 10 cm rectangle, not a 11 cm disc.
    """

    xy: tuple[float, float]
    radius: float
    half: tuple[float, float] | None = None
    axis: tuple[float, float] | None = None

    def corners(self) -> np.ndarray | None:
        """The rectangle's four corners (4 x 2), or None for a disc."""
        if self.half is None:
            return None
        e_a = unit(self.axis if self.axis is not None else (1.0, 0.0))
        return _rect(as_xy(self.xy), e_a, self.half[0], self.half[1])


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


def _rect(c: np.ndarray, e_a: np.ndarray, ha: float, hc: float) -> np.ndarray:
    """Corners of the rectangle about ``c`` with half sizes ``ha`` along ``e_a``, ``hc`` across."""
    e_c = np.array([-e_a[1], e_a[0]])
    return np.array(
        [c + sa * ha * e_a + sc * hc * e_c for sa, sc in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    )


def _polygon_gap(p: np.ndarray, q: np.ndarray) -> float:
    """Signed gap between two convex polygons (corners in order) by separating axes.

    Positive: they are at least this far apart (exact when a face separates them,
    a lower bound near corners); negative: they overlap by at least this much.
    """
    gap = -np.inf
    for poly in (p, q):
        edges = np.roll(poly, -1, axis=0) - poly
        for e in edges:
            n = np.array([-e[1], e[0]])
            n = n / np.linalg.norm(n)
            a, b = p @ n, q @ n
            gap = max(gap, float(b.min() - a.max()), float(a.min() - b.max()))
    return gap


def _point_polygon_distance(x: np.ndarray, poly: np.ndarray) -> float:
    """Distance from a point to a convex polygon; 0 inside."""
    inside = True
    best = np.inf
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        e = b - a
        if (e[0] * (x[1] - a[1]) - e[1] * (x[0] - a[0])) < 0.0:
            inside = False
        t = float(np.clip((x - a) @ e / (e @ e), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(x - (a + t * e))))
    return 0.0 if inside else best


def _gap(a_xy: np.ndarray, a_r: float, a_poly: np.ndarray | None, b: Placed) -> float:
    """Signed gap between a disc (``a_poly`` None) or polygon and a placed object."""
    b_poly = b.corners()
    b_xy = as_xy(b.xy)
    if a_poly is None and b_poly is None:
        return float(np.linalg.norm(a_xy - b_xy)) - a_r - b.radius
    if a_poly is None:
        return _point_polygon_distance(a_xy, b_poly) - a_r
    if b_poly is None:
        return _point_polygon_distance(b_xy, a_poly) - b.radius
    return _polygon_gap(a_poly, b_poly)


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
    half: tuple[float, float] | None = None,
) -> float:
    """Least gap (m) between the held object or the gripper and anything placed; inf if none.

    The held object is a disc of ``radius``, or with ``half`` a rectangle (half
    sizes along the approach and across it).
    """
    gap = np.inf
    poly = None if half is None else _rect(spot, e_a, half[0], half[1])
    boxes = None
    for o in placed:
        xy = as_xy(o.xy)
        if o.half is None and poly is None:
            gap = min(gap, float(np.linalg.norm(xy - spot)) - radius - o.radius)
        else:
            gap = min(gap, _gap(spot, radius, poly, o))
        if o.half is None:
            local = np.array([(xy - tcp) @ e_a, (xy - tcp) @ e_c])
            for box in gripper.boxes():
                gap = min(gap, _box_distance(local, box) - o.radius)
        else:
            if boxes is None:
                boxes = [
                    _rect(
                        tcp + e_a * (a0 + a1) / 2.0 + e_c * (c0 + c1) / 2.0,
                        e_a,
                        (a1 - a0) / 2.0,
                        (c1 - c0) / 2.0,
                    )
                    for a0, a1, c0, c1 in gripper.boxes()
                ]
            o_poly = o.corners()
            for b in boxes:
                gap = min(gap, _polygon_gap(b, o_poly))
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
    half: tuple[float, float] | None = None,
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

    With ``half`` (half sizes along the approach and across it) the held object
    is that rectangle, turned with the approach, instead of the disc: for the
    walls, the placed objects and the :class:`Placed` record of it.
    """
    c = as_xy(center)
    e_a = unit(approach)
    e_c = np.array([-e_a[1], e_a[0]])
    ex = ey = radius
    if half is not None:
        ex = abs(e_a[0]) * half[0] + abs(e_c[0]) * half[1]
        ey = abs(e_a[1]) * half[0] + abs(e_c[1]) * half[1]
    hx = float(inner[0]) / 2.0 - ex - wall_margin
    hy = float(inner[1]) / 2.0 - ey - wall_margin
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
            tcp = spot + e_a * hold_depth
            g = _clearances(spot, radius, placed, e_a, e_c, tcp, gripper, half)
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


def drop_turns(
    approach: Sequence[float] | np.ndarray,
    basket_xy: Sequence[float],
    max_turn_deg: float,
    turn_step_deg: float,
) -> list[float]:
    """The turns (deg) about the vertical a drop may try, in order; ``[0.0]`` when it may not turn.

    First the turns that point the approach along the basket's x or y axis, the
    one further from the robot (at the origin) first: objects and fingers in
    line with the walls pack tighter than turned ones, and the gripper body
    stays on the robot's side. Then no turn, then ``turn_step_deg`` steps both
    ways up to ``max_turn_deg``.
    """
    turns = [0.0]
    if max_turn_deg <= 0.0 or turn_step_deg <= 0.0:
        return turns
    a0 = np.asarray(approach, dtype=float)
    ang = math.degrees(math.atan2(a0[1], a0[0]))
    r = unit(basket_xy)
    axes = sorted(
        (0.0, 90.0, 180.0, -90.0),
        key=lambda a: -(math.cos(math.radians(a)) * r[0] + math.sin(math.radians(a)) * r[1]),
    )[:2]
    aligned = [((a - ang + 180.0) % 360.0) - 180.0 for a in axes]
    turns = [t for t in aligned if abs(t) <= max_turn_deg] + turns
    for k in range(1, int(max_turn_deg / turn_step_deg + 1e-9) + 1):
        turns += [k * turn_step_deg, -k * turn_step_deg]
    return turns


@dataclass(frozen=True)
class DropChoice:
    """The chosen drop: the object's centre, the approach there, the turn (deg) and the gap (m)."""

    spot: np.ndarray
    approach: np.ndarray
    turn: float
    gap: float


def choose_drop(
    turns: Sequence[float],
    approach: Sequence[float] | np.ndarray,
    reachable: Callable[[float, np.ndarray, np.ndarray], bool],
    spot_for: Callable[[np.ndarray], tuple[np.ndarray, float]],
) -> DropChoice:
    """The first turn whose drop spot keeps 1 cm clear of everything, else the widest gap.

    ``spot_for(approach)`` is :func:`drop_spot` for that approach (spot, gap);
    ``reachable(turn, spot, approach)`` says whether the arm reaches the drop there
    (consulted for turned approaches only: the grasp's own is where the arm
    already goes). ``turns`` must hold 0.0, the grasp's own approach.
    """
    a0 = np.asarray(approach, dtype=float)
    best: DropChoice | None = None
    for turn in turns:
        a = math.radians(turn)
        c, s = math.cos(a), math.sin(a)
        d = np.array([[c, -s], [s, c]]) @ a0
        spot, gap = spot_for(d)
        if turn != 0.0 and not reachable(turn, spot, d):
            continue
        if best is None or gap > best.gap + 1e-9:
            best = DropChoice(spot, d, turn, gap)
        if gap >= 0.01:
            break
    if best is None:
        raise ValueError("choose_drop needs the turn 0.0 among the turns")
    return best
