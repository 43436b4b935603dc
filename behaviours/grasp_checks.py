"""The checks and bookkeeping of ranked grasps: rank the candidates, check the jaw width and
the hold, give the grasp's outcome (the moves are :mod:`behaviours.ranked_grasp`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from behaviours import grasp_plan as gp
from behaviours import shape_fit as sf
from behaviours.lattice_grasp import holds_object
from behaviours.ranked_grasp import SESSION_PORT, no_session, session_of
from behaviours.run_memory import MEMORY_PORT, memory_of
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind

__all__ = [
    "RankGraspsParams",
    "RankGrasps",
    "CheckJawWidthParams",
    "CheckJawWidth",
    "CheckHeldParams",
    "CheckHeld",
    "GraspResult",
    "BEHAVIOURS",
]


# --------------------------------------------------------------------------- ranking


@dataclass(frozen=True)
class RankGraspsParams:
    """Parameters of :class:`RankGrasps`."""

    min_clearance: float = param(0.012, "Least room per finger around the object, jaws open (m).")
    approach_distance: float = param(0.22, "Pre-grasp standoff behind the target (m).")
    free_weight: float = param(
        1.0, "Ranking bonus for an approach whose arm corridor is known free (0: off)."
    )
    basket_margin: float = param(
        0.06, "An arm corridor this close to the basket's walls is blocked (m)."
    )
    lying_length: float = param(
        0.16,
        "A fitted rectangle at least this long (m) is an object lying on its side, too low "
        "for a lateral grasp: grasped from above, jaws across its width, first (0: off).",
    )


class RankGrasps(BlindBehaviour):
    """Rank the grasp candidates of the fitted outline: a new grasp session.

    For a rectangle, approaches along both principal axes so the jaws close
    across the other one (dropped when the gripper's opening leaves less than
    ``min_clearance`` per finger), ranked by clearance, by how radial the
    approach is and by how much of the arm's corridor is known free; then
    small sideways shifts and turns. For a circle, the radial approach and
    turns of it. A long rectangle lies on its side: grasps from above first.
    FAILURE when no candidate fits the gripper.
    """

    NAME = "RankGrasps"
    Params = RankGraspsParams
    NEEDS = ("gripper",)
    INPUTS = {
        "shape": Port("FittedOutline", "The fitted outline (FitOutline's shape)."),
        "grasp_z": Port("float", "Grasp height (m)."),
    }
    OUTPUTS = {"grasp": SESSION_PORT, "plus_memory": MEMORY_PORT}

    def update(self) -> Status:
        """Rank; SUCCESS with the session, FAILURE when nothing fits."""
        p = self.params
        try:
            outline = sf.as_outline(self.read("shape"))
            z = float(self.read("grasp_z"))
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            return self.fail(f"grasp needs a fitted shape and a height ({e})")
        r = gp.Ranking(
            float(self.rig.gripper.max_width),
            p.min_clearance,
            p.approach_distance,
            p.basket_margin,
            p.free_weight,
            p.lying_length,
        )
        cands = gp.ranked_candidates(outline, r, memory_of(self).free, self.rig.workspace)
        shape = outline.shape
        if not cands:
            return self.fail(
                f"no lateral grasp fits the fitted {shape.kind} "
                f"({shape.length * 100:.1f} x {shape.width * 100:.1f} cm) in the gripper"
            )
        top = any(c.kind is gp.GraspKind.TOP for c in cands)
        self.write("grasp", gp.GraspSession(shape, z, r, cands, top_added=top))
        self.feedback_message = f"{len(cands)} candidates"
        return Status.SUCCESS


# --------------------------------------------------------------------------- checks


@dataclass(frozen=True)
class CheckJawWidthParams:
    """Parameters of :class:`CheckJawWidth`."""

    min_width: float = param(0.01, "A closed width below this means the jaws are empty (m).")
    width_ratio: float = param(
        0.55, "Refuse to lift when the closed width is below this fraction of the fitted width."
    )
    max_width_excess: float = param(
        0.03, "Refuse to lift when the closed width exceeds the fitted width by this (m)."
    )
    other_side_tol: float = param(
        0.015, "A closed width this close to the fitted length is a face grasp too (m)."
    )


class CheckJawWidth(BlindBehaviour):
    """Compare the closed jaw width with the fitted width across the jaws, before lifting.

    SUCCESS when it fits (:func:`behaviours.grasp_plan.jaw_verdict`). Otherwise
    a ``grasp_result`` event says why, the outline learns from it, and
    FAILURE: closed on nothing (the object lies lower: grasps from above
    next), across a diagonal (a near-square outline turns by 45 degrees), on
    an edge (the width measured becomes the outline's).
    """

    NAME = "CheckJawWidth"
    Params = CheckJawWidthParams
    NEEDS = ("gripper",)
    OUTPUTS = {"grasp": SESSION_PORT, "plus_memory": MEMORY_PORT}

    def update(self) -> Status:
        """Check; on a misfit, correct the outline and the candidates not tried yet."""
        p = self.params
        s = session_of(self)
        if s is None or s.poses is None:
            return no_session(self)
        g = self.rig.gripper
        c = s.poses.candidate
        width = float(g.state().width)
        holds = holds_object(g, p.min_width)
        v = gp.jaw_verdict(
            c,
            s.shape,
            width,
            holds,
            max_opening=float(g.max_width),
            width_ratio=p.width_ratio,
            max_width_excess=p.max_width_excess,
            other_side_tol=p.other_side_tol,
        )
        if v.lift:
            s.closed_width = width
            return Status.SUCCESS
        self.emit(
            EventKind.GRASP_RESULT,
            f"{v.why}: closed at {width * 100:.1f} cm, fitted {c.across * 100:.1f} cm",
            success=False,
            width=width,
            expected_width=c.across,
        )
        self.feedback_message = v.why
        if c.kind is gp.GraspKind.TOP:
            return Status.FAILURE  # the outline's length is not in question
        if v.empty:
            if not s.top_added:
                # Closed on nothing at grasp height on a fitted outline: the object
                # lies lower than the jaws (tipped by a probe, shorter than its outline
                # says it stands). Grasps from above come next.
                tops = gp.top_candidates(s.shape, s.ranking, lying=True)
                if tops:
                    s.top_added = True
                    s.cands[s.index + 1 : s.index + 1] = tops
                    self.emit(
                        EventKind.INFO, "closed on nothing at grasp height: grasps from above next"
                    )
            return Status.FAILURE
        if v.diagonal:
            turned = gp.turned_square(s.shape)
            if turned is not None:
                s.cands = gp.replanned(s, turned, memory_of(self).free, self.rig.workspace)
                s.shape = turned
                self.emit(
                    EventKind.INFO,
                    f"jaws across a diagonal: outline turned to yaw "
                    f"{math.degrees(turned.yaw):.0f} deg",
                    shape=turned.to_json(),
                )
            return Status.FAILURE
        fixed = gp.measured_outline(s.shape, c.approach, width)
        if fixed is not None:
            s.cands = gp.replanned(s, fixed, None, None)
            s.shape = fixed
            self.emit(
                EventKind.INFO,
                f"jaw width {width * 100:.1f} cm measured: outline now "
                f"{fixed.length * 100:.1f} x {fixed.width * 100:.1f} cm",
                shape=fixed.to_json(),
            )
        return Status.FAILURE


@dataclass(frozen=True)
class CheckHeldParams:
    """Parameters of :class:`CheckHeld`."""

    min_width: float = param(0.01, "A closed width below this means the jaws are empty (m).")


class CheckHeld(BlindBehaviour):
    """After the lift: the gripper still detects the object (the paper's check). SUCCESS:
    the session holds it; FAILURE: it slipped (a ``grasp_result`` event)."""

    NAME = "CheckHeld"
    Params = CheckHeldParams
    NEEDS = ("gripper",)
    OUTPUTS = {"grasp": SESSION_PORT}

    def update(self) -> Status:
        """Check the grasp."""
        s = session_of(self)
        if s is None or s.poses is None:
            return no_session(self)
        g = self.rig.gripper
        width = float(g.state().width)
        c = s.poses.candidate
        if not holds_object(g, self.params.min_width):
            self.emit(
                EventKind.GRASP_RESULT, "object slipped while lifting", success=False, width=width
            )
            self.feedback_message = "slipped"
            return Status.FAILURE
        s.held = True
        s.closed_width = width
        self.emit(
            EventKind.GRASP_RESULT,
            f"object grasped ({c.label}): jaws at {width * 100:.1f} cm, "
            f"fitted {c.across * 100:.1f} cm",
            success=True,
            width=width,
            expected_width=c.across,
        )
        return Status.SUCCESS


class GraspResult(BlindBehaviour):
    """The grasp's outcome: SUCCESS with the grasp written when the session holds the object,
    FAILURE (with the attempts and skips) when every candidate failed."""

    NAME = "GraspResult"
    INPUTS = {"grasp": SESSION_PORT}
    OUTPUTS = {
        "grasp_pose": Port("Pose", "The TCP pose of the successful grasp."),
        "grasp_attempts": Port("int", "How many times the jaws closed."),
        "grasp_width": Port("float", "The closed jaw width of the successful grasp (m)."),
        "grasp_depth": Port(
            "float", "The held object's size along the grasp's approach (m), from the outline."
        ),
    }

    def update(self) -> Status:
        """Write the outputs; SUCCESS or FAILURE."""
        s = session_of(self)
        if s is None:
            return no_session(self)
        self.write("grasp_attempts", s.attempts)
        if not s.held or s.poses is None:
            return self.fail(
                f"empty grasp after {s.attempts} ranked attempts"
                + (f" ({s.skipped} unreachable skipped)" if s.skipped else "")
            )
        self.write("grasp_pose", s.poses.grasp)
        self.write("grasp_width", s.closed_width)
        self.write("grasp_depth", gp.depth_along(s.shape, s.poses.candidate.approach))
        self.feedback_message = f"grasped on attempt {s.attempts}"
        return Status.SUCCESS


BEHAVIOURS = [RankGrasps, CheckJawWidth, CheckHeld, GraspResult]
