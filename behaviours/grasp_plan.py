"""Planning of ranked grasps on a fitted outline: candidates, ranking, the jaw-width verdict.

:func:`grasp_candidates` gives the lateral grasps along a fitted shape's
principal axes, ranked by how well the 15 cm gripper fits across the object,
how radial the approach is (UR wrist) and how much clearance the fingers get.

Pure functions over plain values (the outline, the workspace, the run's free
space), used by the grasp steps of :mod:`behaviours.ranked_grasp` and tested on
their own. :class:`GraspSession` is the typed blackboard value those steps
share while they try the candidates one after the other (docs/plus.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours import shape_fit as sf
from behaviours.free_space import FreeSpace
from behaviours.shape_fit import perp as _perp
from hardware.interfaces import Pose, Workspace

__all__ = [
    "GraspKind",
    "GraspCandidate",
    "grasp_candidates",
    "Ranking",
    "GraspPoses",
    "GraspSession",
    "JawVerdict",
    "ranked_candidates",
    "top_candidates",
    "rank_by_free_space",
    "replanned",
    "without_top",
    "turned_square",
    "measured_outline",
    "depth_along",
    "jaw_verdict",
]

# --------------------------------------------------------------------------- candidates


class GraspKind(Enum):
    """How the jaws come to the object: from its side (lateral) or from above (top)."""

    LATERAL = "lateral"
    TOP = "top"


@dataclass(frozen=True)
class GraspCandidate:
    """A grasp: approach direction, TCP (fingertip) target, expected closed width.

    ``across`` is the object's width between the jaws (the fit's), ``clearance``
    the room each finger has when the jaws are open, ``score`` the ranking
    value (higher first), ``label`` says which axis and variant it is (for
    people), ``kind`` whether it is a lateral or a top grasp (for code).
    """

    approach: tuple[float, float]
    target: tuple[float, float]
    across: float
    clearance: float
    score: float
    label: str = ""
    center: tuple[float, float] = (0.0, 0.0)
    depth: float = 0.0
    kind: GraspKind = GraspKind.LATERAL


def grasp_candidates(
    shape: sf.Shape,
    *,
    max_opening: float = 0.15,
    finger_length: float = 0.08,
    min_clearance: float = 0.01,
    base_xy: Sequence[float] = (0.0, 0.0),
    max_off_radial_deg: float = 180.0,
    preferred_turn_deg: float = 45.0,
    reach_weight: float = 0.3,
    side_offsets: Sequence[float] = (0.0, 0.015, -0.015),
    yaw_offsets_deg: Sequence[float] = (0.0, 12.0, -12.0),
    circle_dirs_deg: Sequence[float] = (0.0, 25.0, -25.0, 50.0, -50.0),
) -> list[GraspCandidate]:
    """Lateral grasps ranked by gripper fit, for a fitted shape.

    Rectangles: approaches along both principal axes (both senses), so the
    jaws close across the other axis; a candidate whose width across leaves
    less than ``min_clearance`` per finger is dropped. Circles: the radial
    approach (from the base outwards) and turns of it. Each base candidate's
    score adds the finger clearance (capped at 3 cm, normalised) and a reach
    term (below); approaches more than ``max_off_radial_deg`` off the radial
    direction are dropped. Variants (sideways shifts, small
    turns) follow all base candidates, best first. The target puts the
    object's centre ``depth`` behind the fingertips, so it sits between the
    fingers without reaching the finger bridges ``finger_length`` behind the
    tips (an object longer than that along the approach sticks out past them).

    The reach term prefers approaches turned ``preferred_turn_deg`` counter-clockwise
    from the radial direction: a UR arm reaching over the table with a
    horizontal tool cannot point it straight away from its base near the base's
    axis (the shoulder offset), and from its tool-down posture it reaches
    approaches turned to its left with the wrist above the tool (measured in
    the simulator, docs/plus.md).
    """
    c = shape.c
    radial = c - np.asarray(base_xy, dtype=float)[:2]
    nr = float(np.linalg.norm(radial))
    radial = radial / nr if nr > 1e-9 else np.array([0.0, 1.0])
    bases: list[tuple[np.ndarray, float, str]] = []
    if shape.kind == "circle":
        yaw0 = math.atan2(radial[1], radial[0])
        for dd in circle_dirs_deg:
            a = yaw0 + math.radians(dd)
            bases.append((np.array([math.cos(a), math.sin(a)]), shape.length, f"radial{dd:+.0f}"))
    else:
        e1 = shape.axis
        e2 = _perp(e1)
        for d, across, lab in ((e1, shape.width, "long"), (e2, shape.length, "short")):
            for sgn in (1.0, -1.0):
                bases.append((sgn * d, across, f"along-{lab}{'+' if sgn > 0 else '-'}"))
    scored = []
    for d, across, lab in bases:
        clearance = (max_opening - across) / 2.0
        if clearance < min_clearance:
            continue
        cosr = float(d @ radial)
        off = math.degrees(math.acos(max(-1.0, min(1.0, cosr))))
        if off > max_off_radial_deg:
            continue
        t = math.radians(preferred_turn_deg)
        pref = np.array(
            [
                math.cos(t) * radial[0] - math.sin(t) * radial[1],
                math.sin(t) * radial[0] + math.cos(t) * radial[1],
            ]
        )
        score = min(clearance, 0.03) / 0.03 + reach_weight * float(d @ pref)
        scored.append((score, d, across, clearance, lab))
    scored.sort(key=lambda t: -t[0])
    out: list[GraspCandidate] = []
    variants = [(s, y) for y in yaw_offsets_deg for s in side_offsets]
    variants.sort(key=lambda v: (abs(v[1]) > 0, abs(v[0]) > 0))
    for k, (s_off, y_off) in enumerate(variants):
        for score, d0, _across, _clearance, lab in scored:
            a = math.radians(y_off)
            d = np.array(
                [
                    math.cos(a) * d0[0] - math.sin(a) * d0[1],
                    math.sin(a) * d0[0] + math.cos(a) * d0[1],
                ]
            )
            half_along = shape.extent_along(d)
            half_across = shape.extent_along(_perp(d))
            across_v = 2 * half_across
            clear_v = (max_opening - across_v) / 2.0
            if clear_v < min_clearance:
                continue
            # The object's centre sits ``depth`` behind the fingertips: far enough in to
            # be held across its widest section, never so deep that its far side reaches
            # the finger bridges near the palm (it may stick out past the tips instead).
            depth = max(min(half_along + 0.005, finger_length - half_along - 0.005), 0.02)
            center = c + _perp(d) * s_off
            target = center + d * depth
            out.append(
                GraspCandidate(
                    (float(d[0]), float(d[1])),
                    (float(target[0]), float(target[1])),
                    float(across_v),
                    float(clear_v),
                    float(score - 0.1 * k),
                    lab + ("" if k == 0 else f" side{s_off:+.3f} yaw{y_off:+.0f}"),
                    (float(center[0]), float(center[1])),
                    depth,
                )
            )
    return out


# --------------------------------------------------------------------------- ranking

#: Ranking penalty of an approach whose arm corridor crosses the basket (below every other).
BASKET_PENALTY = 10.0
#: Ranking penalty of the rival circle's grasps when the fit is a rectangle.
RIVAL_PENALTY = 5.0
#: Reference approach directions (deg) of the turn into the lateral orientation, in order.
REF_TURNS_DEG = (180.0, 0.0)


@dataclass(frozen=True)
class Ranking:
    """How candidates are made and ranked (the gripper and the ranking's weights).

    ``max_opening``: the jaws' full opening (m); ``min_clearance``: least
    room per finger (m); ``approach_distance``: the pre-grasp's standoff (m);
    ``basket_margin``: a corridor this close to the basket is blocked (m);
    ``free_weight``: the bonus of a corridor known free; ``lying_length``: a
    rectangle this long lies on its side (grasped from above first; 0: off).
    """

    max_opening: float
    min_clearance: float = 0.012
    approach_distance: float = 0.22
    basket_margin: float = 0.06
    free_weight: float = 1.0
    lying_length: float = 0.16


@dataclass(frozen=True)
class GraspPoses:
    """One planned attempt: the candidate and the TCP poses that reach it.

    ``over``: above the pre-grasp at the transit height ``top``; ``pre``: the
    pre-grasp (lateral: behind the target at grasp height; top: 10 cm above
    it); ``grasp``: the TCP at the grasp; ``turn_xy``: where the tool turns
    tool-down before the lateral turn; ``ref_quat``: the reference turn's
    orientation (lateral grasps only).
    """

    candidate: GraspCandidate
    over: Pose
    pre: Pose
    grasp: Pose
    turn_xy: tuple[float, float]
    top: float
    ref_quat: tuple[float, ...] | None = None


@dataclass
class GraspSession:
    """The ranked candidates of one object and how far the attempts have come.

    ``index`` is the candidate being tried, ``ref_try`` which reference turn
    (:data:`REF_TURNS_DEG`) it uses, ``attempts`` how often the jaws closed,
    ``skipped`` candidates found unreachable, ``touched`` whether this attempt
    went down to the object (a back out is needed), ``same_again`` whether the
    next attempt is this candidate through the other reference turn.
    """

    shape: sf.Shape
    z: float
    ranking: Ranking
    cands: list[GraspCandidate]
    index: int = -1
    ref_try: int = 0
    attempts: int = 0
    skipped: int = 0
    top_added: bool = False
    touched: bool = False
    same_again: bool = False
    held: bool = False
    closed_width: float = 0.0
    poses: GraspPoses | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def candidate(self) -> GraspCandidate | None:
        """The candidate being tried (None before the first)."""
        return self.poses.candidate if self.poses is not None else None

    def blackboard_view(self) -> dict[str, object]:
        """What the viewer and the tick log show of the session."""
        c = self.candidate
        return {
            "candidate": c.label if c is not None else None,
            "outline": [
                self.shape.kind,
                round(self.shape.length, 4),
                round(self.shape.width, 4),
                round(self.shape.yaw, 4),
            ],
            "index": self.index,
            "ref_try": self.ref_try,
            "left": max(len(self.cands) - self.index - 1, 0),
            "attempts": self.attempts,
            "skipped": self.skipped,
            "held": self.held,
        }


def top_candidates(shape: sf.Shape, r: Ranking, lying: bool = False) -> list[GraspCandidate]:
    """Grasps from above for an outline too long to stand: jaws across its width.

    A rectangle at least ``lying_length`` long is no standing object of a
    tabletop (none is that long and narrow): it lies on its side, lower than
    the lateral grasp height. The tool points down over the centre, the jaws
    across the width (then turned 15 degrees either way, then 3 cm to either
    side along the length); the ``approach`` of such a candidate is the jaw
    axis. ``lying``: the object is known to lie lower than the lateral grasp
    (the jaws closed on nothing there), whatever its length.
    """
    if (
        r.lying_length <= 0
        or shape.kind != "rect"
        or (shape.length < r.lying_length and not lying)
        or shape.width > r.max_opening - 2 * r.min_clearance
    ):
        return []
    axis = np.asarray(shape.axis, dtype=float)
    out = []
    for off, turn in ((0.0, 0.0), (0.0, 15.0), (0.0, -15.0), (0.03, 0.0), (-0.03, 0.0)):
        a = math.radians(turn)
        ax = np.array(
            [
                axis[0] * math.cos(a) - axis[1] * math.sin(a),
                axis[0] * math.sin(a) + axis[1] * math.cos(a),
            ]
        )
        jaw = np.array([-ax[1], ax[0]])
        target = np.asarray(shape.c, dtype=float) + axis * off
        label = "top" + (f" along{off:+.2f}" if off else "") + (f" yaw{turn:+.0f}" if turn else "")
        out.append(
            GraspCandidate(
                approach=(float(jaw[0]), float(jaw[1])),
                target=(float(target[0]), float(target[1])),
                across=float(shape.width),
                clearance=(r.max_opening - float(shape.width)) / 2.0,
                score=0.0,
                label=label,
                center=(float(shape.c[0]), float(shape.c[1])),
                kind=GraspKind.TOP,
            )
        )
    return out


def rank_by_free_space(
    cands: list[GraspCandidate], r: Ranking, free: FreeSpace, ws: Workspace
) -> list[GraspCandidate]:
    """Prefer approaches whose arm corridor is known empty (stable sort).

    With a lateral tool the wrist and forearm reach back along the approach,
    low over the table: behind the pre-grasp they sweep where a neighbour may
    stand. Points of that corridor that are known free (the memory's free
    space: empty descents, probe bands, binned objects) or off the table
    count; an approach from the unexplored side ranks lower, one whose
    corridor meets the basket last of all.
    """
    table = geo.Rect(ws.x_range[0], ws.x_range[1], ws.y_range[0], ws.y_range[1])
    bx, by = ws.basket_xy
    hx = ws.basket_size[0] / 2 + r.basket_margin
    hy = ws.basket_size[1] / 2 + r.basket_margin
    basket = geo.Rect(bx - hx, bx + hx, by - hy, by + hy)

    def known(c: GraspCandidate) -> float:
        d = np.asarray(c.approach, dtype=float)
        pre = np.asarray(c.target, dtype=float) - d * r.approach_distance
        pts = [pre - d * t for t in (0.0, 0.1, 0.2, 0.3, 0.4)]
        if any(basket.contains(q) for q in pts):
            return -BASKET_PENALTY
        ok = [not table.contains(q) or free.contains(q) for q in pts[1:]]
        return sum(ok) / len(ok)

    return sorted(cands, key=lambda c: -(c.score + r.free_weight * known(c)))


def ranked_candidates(
    outline: sf.FittedOutline, r: Ranking, free: FreeSpace, ws: Workspace
) -> list[GraspCandidate]:
    """Every candidate for a fitted outline, in the order they are tried.

    Grasps from above for a lying rectangle first; then the lateral grasps of
    the outline and of its rival shape (the rival circle's after a
    rectangle's: they close across its diagonal at best), ranked by fit and
    by how much of their arm corridor is known free.
    """
    shape, alt = outline.shape, outline.alt
    cands: list[GraspCandidate] = []
    for s in (shape, alt):
        if s is None:
            continue
        these = grasp_candidates(
            s,
            max_opening=r.max_opening,
            min_clearance=r.min_clearance,
            circle_dirs_deg=(45.0, 20.0, 70.0, -10.0, 100.0),
        )
        if s is alt and shape.kind == "rect":
            these = [replace(c, score=c.score - RIVAL_PENALTY) for c in these]
        cands += these
    return top_candidates(shape, r) + rank_by_free_space(cands, r, free, ws)


def replanned(
    session: GraspSession,
    shape: sf.Shape,
    free: FreeSpace | None,
    ws: Workspace | None,
) -> list[GraspCandidate]:
    """The candidates tried so far, then ``shape``'s not tried yet (ranked by corridor
    when ``free`` and ``ws`` are given)."""
    r = session.ranking
    done = session.cands[: session.index + 1]
    tried = {c.label for c in done}
    rest = grasp_candidates(shape, max_opening=r.max_opening, min_clearance=r.min_clearance)
    rest = [c for c in rest if c.label not in tried]
    if free is not None and ws is not None:
        rest = rank_by_free_space(rest, r, free, ws)
    return done + rest


def without_top(session: GraspSession) -> int:
    """Drop the grasps from above not tried yet (the object stands); how many were dropped."""
    done = session.cands[: session.index + 1]
    rest = session.cands[session.index + 1 :]
    kept = [c for c in rest if c.kind is not GraspKind.TOP]
    session.cands = done + kept
    return len(rest) - len(kept)


def turned_square(shape: sf.Shape) -> sf.Shape | None:
    """A near-square outline turned by 45 degrees (the jaws closed across its diagonal).

    The width then measured the diagonal, not a side, so the outline keeps its
    size; a near-square outline (sides within 30 %) is turned so the next
    attempt closes on two faces. None for a long outline or a circle.
    """
    if shape.kind != "rect" or shape.length > 1.3 * shape.width:
        return None
    return sf.Shape("rect", shape.center, shape.yaw + math.pi / 4, shape.length, shape.width)


def measured_outline(shape: sf.Shape, approach: Any, width: float) -> sf.Shape | None:
    """The outline with its size across the jaws (approach ``approach``) set to ``width``.

    The jaws closed on the object: a measurement of its size across them, which
    corrects a fit that mistook the object's width. None for a circle.
    """
    if shape.kind != "rect":
        return None
    d = np.asarray(approach, dtype=float)
    u = shape.axis
    along_long = abs(float(d @ u)) >= abs(float(d @ np.array([-u[1], u[0]])))
    length, width_ = (shape.length, width) if along_long else (width, shape.width)
    yaw = shape.yaw
    if length < width_:
        length, width_ = width_, length
        yaw = shape.yaw + math.pi / 2
    return sf.Shape("rect", shape.center, yaw, length, width_)


def depth_along(shape: sf.Shape, approach: Any) -> float:
    """The outline's size along a horizontal direction (m)."""
    if shape.kind != "rect":
        return float(shape.length)
    d = geo.unit(np.asarray(approach, dtype=float))
    u = shape.axis
    return abs(float(d @ u)) * shape.length + abs(float(d[0] * u[1] - d[1] * u[0])) * shape.width


@dataclass(frozen=True)
class JawVerdict:
    """What the closed jaws say: whether to lift, and if not, why (for people and the replan)."""

    lift: bool
    why: str = ""

    @property
    def empty(self) -> bool:
        """The jaws closed on nothing."""
        return self.why == "empty grasp"

    @property
    def diagonal(self) -> bool:
        """The jaws closed wider than the fitted width: across a diagonal."""
        return self.why == "jaws across a diagonal"


def jaw_verdict(
    cand: GraspCandidate,
    shape: sf.Shape,
    width: float,
    holds: bool,
    *,
    max_opening: float,
    width_ratio: float,
    max_width_excess: float,
    other_side_tol: float,
) -> JawVerdict:
    """Whether a closed width fits the candidate's expected width across the jaws.

    At least ``width_ratio`` of the fitted width and at most ``max_width_excess``
    above it (a grasp from above: anything held short of the full opening, as
    the jaws may close across a lying bottle's rounded body at a slant), or
    within ``other_side_tol`` of the outline's length (the fit swapped its
    sides: still a grasp across two faces). ``holds``: the gripper's own grasp
    detection with a width above the empty one.
    """
    expected = cand.across
    fits = width_ratio * expected <= width <= expected + max_width_excess
    if cand.kind is GraspKind.TOP:
        fits = width_ratio * expected <= width <= max_opening - 0.01
    fits = fits or abs(width - shape.length) <= other_side_tol
    if holds and fits:
        return JawVerdict(True)
    if not holds:
        return JawVerdict(False, "empty grasp")
    return JawVerdict(False, "jaws on an edge" if width < expected else "jaws across a diagonal")
