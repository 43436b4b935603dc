"""Ranked lateral and top grasps on a fitted outline, each checked by the jaw width.

:class:`RankedGrasp` tries lateral grasps along the fitted shape's principal
axes, best gripper fit first (top grasps for objects lying down); the jaw
width after closing is compared with the fitted width across the jaws (a
check before lifting, and a measurement that is reported; docs/plus.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours import shape_fit as sf
from behaviours.grasp import GraspPhase, holds_object
from behaviours.motion import (
    TRANSIT_ACCEL,
    DrivesArm,
    Leg,
    LegOutcome,
    LegRole,
    LegRunner,
    _doc,
    action_leg,
)
from behaviours.run_memory import MEMORY_PORT, memory_of, wrist_up
from bt_blind.behaviour import Port, Status
from hardware.interfaces import Pose, rotation_matrix

__all__ = [
    "RankedGraspParams",
    "RankedGrasp",
]


# --------------------------------------------------------------------------- ranked grasps


@dataclass(frozen=True)
class RankedGraspParams:
    """Parameters of :class:`RankedGrasp`."""

    max_attempts: int = _doc(6, "Close the jaws at most this many times.")
    min_clearance: float = _doc(0.012, "Least room per finger around the object, jaws open (m).")
    approach_distance: float = _doc(0.22, "Pre-grasp standoff behind the target (m).")
    approach_speed: float = _doc(0.08, "Final approach speed (m/s).")
    transit_speed: float = _doc(0.4, "Speed of the other moves (m/s).")
    accel: float = _doc(TRANSIT_ACCEL, "Acceleration (m/s^2).")
    clearance: float = _doc(0.30, "Move between attempts at this TCP height (m), above objects.")
    force: float = _doc(60.0, "Grip force (N).")
    min_width: float = _doc(0.01, "A closed width below this means the jaws are empty (m).")
    width_ratio: float = _doc(
        0.55, "Refuse to lift when the closed width is below this fraction of the fitted width."
    )
    lift: float = _doc(0.08, "Lift after closing, to confirm the object comes along (m).")
    free_weight: float = _doc(
        1.0, "Ranking bonus for an approach whose arm corridor is known free (0: off)."
    )
    other_side_tol: float = _doc(
        0.015, "A closed width this close to the fitted length is a face grasp too (m)."
    )
    home_speed: float = _doc(1.2, "Joint speed of the move to the tool-down home (rad/s).")
    unwind_speed: float = _doc(
        2.5, "Joint speed of wrist 3's full turn back towards its home angle (rad/s)."
    )
    basket_margin: float = _doc(
        0.06, "An arm corridor this close to the basket's walls is blocked (m)."
    )
    home_accel: float = _doc(1.5, "Joint acceleration of that move (rad/s^2).")
    max_width_excess: float = _doc(
        0.03, "Refuse to lift when the closed width exceeds the fitted width by this (m)."
    )
    lying_length: float = _doc(
        0.13,
        "A fitted rectangle at least this long (m) is an object lying on its side, too low "
        "for a lateral grasp: grasped from above, jaws across its width, first (0: off).",
    )
    top_z: float = _doc(0.025, "TCP (fingertip) height of a grasp from above (m).")
    top_force: float = _doc(
        15.0, "A grasp from above stops its descent at this force on the wrist F/T (N)."
    )


#: Ranking penalty of an approach whose arm corridor crosses the basket (below every other).
_BASKET_PENALTY = 10.0
#: Ranking penalty of the rival circle's grasps when the fit is a rectangle.
_RIVAL_PENALTY = 5.0

#: Reference approach directions (deg) of the turn into the lateral orientation, in order.
_REF_TURNS_DEG = (180.0, 0.0)


class RankedGrasp(DrivesArm):
    """Lateral grasps along the fitted shape's principal axes, best gripper fit first.

    Candidates come from :func:`behaviours.shape_fit.grasp_candidates`: for a
    rectangle, approaches along both principal axes so the jaws close across
    the other one (dropped when the gripper's 15 cm leave less than
    ``min_clearance`` per finger), ranked by clearance and by how radial the
    approach is; then small sideways shifts and turns. For a circle, the
    radial approach and turns of it. Each attempt: over the pre-grasp at the
    clearance height, down, open, approach, close; the closed width must be at
    least ``width_ratio`` of the fitted width across (else the jaws hold an
    edge, or nothing: open and try the next), then lift and check the grasp
    holds. The measured width is reported with the fitted one. Between
    attempts the arm rises to the clearance height, so it never sweeps the
    object between two approaches.
    """

    NAME = "RankedGrasp"
    Params = RankedGraspParams
    NEEDS = ("arm", "gripper")
    INPUTS = {
        "shape": Port("FittedOutline", "The fitted outline (ProbeShapeFT's shape)."),
        "grasp_z": Port("float", "Grasp height (m)."),
    }
    OUTPUTS = {
        "grasp_pose": Port("Pose", "The TCP pose of the successful grasp."),
        "grasp_attempts": Port("int", "How many times the jaws closed."),
        "grasp_width": Port("float", "The closed jaw width of the successful grasp (m)."),
        "grasp_depth": Port(
            "float", "The held object's size along the grasp's approach (m), from the outline."
        ),
        "plus_memory": MEMORY_PORT,
    }

    def initialise(self) -> None:
        """Rank the candidates; plan the first attempt."""
        self.runner: LegRunner | None = None
        self.error: str | None = None
        self.attempts = 0
        self.skipped = 0
        try:
            outline = sf.as_outline(self.read("shape"))
            self.z = float(self.read("grasp_z"))
            shape, alt = outline.shape, outline.alt
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            self.error = f"grasp needs a fitted shape and a height ({e})"
            return
        g = self.rig.gripper
        self.shape = shape
        self.cands = []
        for s in (shape, alt):
            if s is None:
                continue
            cands = sf.grasp_candidates(
                s,
                max_opening=float(g.max_width),
                min_clearance=self.params.min_clearance,
                circle_dirs_deg=(45.0, 20.0, 70.0, -10.0, 100.0),
            )
            if s is alt and shape.kind == "rect":
                # The rival circle's grasps close across a rectangle's diagonal at best
                # (measured: the commonest loss in transit); only after the rectangle's.
                cands = [replace(c, score=c.score - _RIVAL_PENALTY) for c in cands]
            self.cands += cands
        self.cands = self._top_candidates(shape) + self._rank_by_free_space(self.cands)
        self.top_added = any(c.kind is sf.GraspKind.TOP for c in self.cands)
        if not self.cands:
            self.error = (
                f"no lateral grasp fits the fitted {shape.kind} "
                f"({shape.length * 100:.1f} x {shape.width * 100:.1f} cm) in the gripper"
            )
            return
        self.index = -1
        self.ref_try = 0
        self._next_attempt()

    def _top_candidates(self, shape: sf.Shape, lying: bool = False) -> list[sf.GraspCandidate]:
        """Grasps from above for an outline too long to stand: jaws across its width.

        A rectangle at least ``lying_length`` long is no standing object of a
        tabletop (none is that long and narrow): it lies on its side, lower than
        the lateral grasp height. The tool points down over the centre, the
        jaws across the width (then turned 15 degrees either way, then 3 cm to
        either side along the length); the ``approach`` of such a candidate is
        the jaw axis. ``lying``: the object is known to lie lower than the
        lateral grasp (the jaws closed on nothing there), whatever its length.
        """
        p = self.params
        g = self.rig.gripper
        if (
            p.lying_length <= 0
            or shape.kind != "rect"
            or (shape.length < p.lying_length and not lying)
            or shape.width > float(g.max_width) - 2 * p.min_clearance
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
            label = (
                "top" + (f" along{off:+.2f}" if off else "") + (f" yaw{turn:+.0f}" if turn else "")
            )
            out.append(
                sf.GraspCandidate(
                    approach=(float(jaw[0]), float(jaw[1])),
                    target=(float(target[0]), float(target[1])),
                    across=float(shape.width),
                    clearance=(float(g.max_width) - float(shape.width)) / 2.0,
                    score=0.0,
                    label=label,
                    center=(float(shape.c[0]), float(shape.c[1])),
                    kind=sf.GraspKind.TOP,
                )
            )
        return out

    def _top_legs(self, c: sf.GraspCandidate) -> tuple[list[Leg], list[Leg], Pose] | None:
        """Over the target tool-down, jaws across; open, descend (F/T-guarded), close."""
        p = self.params
        arm = self.rig.arm
        here = arm.tcp_pose()
        jaw = np.array([*c.approach, 0.0])
        if float(rotation_matrix(here.q)[:, 1] @ jaw) < 0.0:
            jaw = -jaw  # the same grasp with the wrist turned the shorter way
        q = tuple(float(v) for v in geo.tool_quat((0.0, 0.0, -1.0), jaw))
        z = float(self.rig.workspace.table_z) + p.top_z
        top = max(float(here.xyz[2]), p.clearance)
        target = np.asarray(c.target, dtype=float)
        over = self._pose(target, top, q)
        near = self._pose(target, z + 0.1, q)
        grasp = self._pose(target, z, q)
        if not all(arm.reachable(x) for x in (over, near, grasp)):
            return None
        rise = here.with_position((here.xyz[0], here.xyz[1], top))
        unwind = self._unwind(rise)
        legs_over = [
            Leg(rise, p.transit_speed, p.accel, label="rise", role=LegRole.RISE),
            *([unwind] if unwind is not None else []),
            self._to_tool_down(rise, target, top),
            Leg(over, p.transit_speed, p.accel, label="over", role=LegRole.OVER),
        ]
        ft = getattr(self.rig, "ft", None)
        guard = None
        zero: list[Leg] = []
        if ft is not None:
            zero = [action_leg(None, "settle", dwell=0.1), action_leg(ft.zero, "zero F/T")]

            def guard() -> bool:
                return ft.wrench().force_magnitude > p.top_force

        legs_down = [
            Leg(
                near,
                p.transit_speed,
                p.accel,
                label="down to pre-grasp",
                role=LegRole.PRE_GRASP_DOWN,
            ),
            self._jaws_leg("open"),
            *zero,
            Leg(grasp, p.approach_speed, p.accel, guard=guard, label="approach"),
            self._jaws_leg("close"),
        ]
        return legs_over, legs_down, grasp

    def _jaws_leg(self, to: str) -> Leg:
        """Open the jaws fully or close them (``to``: "open" or "close"), until they stop."""
        g = self.rig.gripper
        width = float(g.max_width) if to == "open" else 0.0
        return action_leg(
            lambda: g.move(width, self.params.force),
            to,
            until=lambda: not g.state().busy,
            dwell=0.05,
        )

    def _pose(self, xy: np.ndarray, z: float, q: tuple[float, ...]) -> Pose:
        return self.clear_of_table(Pose((float(xy[0]), float(xy[1]), float(z)), q), "grasp pose")

    def _rank_by_free_space(self, cands: list[sf.GraspCandidate]) -> list[sf.GraspCandidate]:
        """Prefer approaches whose arm corridor is known empty (stable sort).

        With a lateral tool the wrist and forearm reach back along the
        approach, low over the table: behind the pre-grasp they sweep where a
        neighbour may stand. Points of that corridor that are known free (the
        memory's free space: empty descents, probe bands, binned objects) or
        off the table count; an approach from the unexplored side ranks lower.
        """
        mem = memory_of(self)
        ws = self.rig.workspace
        table = geo.Rect(ws.x_range[0], ws.x_range[1], ws.y_range[0], ws.y_range[1])

        bx, by = ws.basket_xy
        hx = ws.basket_size[0] / 2 + self.params.basket_margin
        hy = ws.basket_size[1] / 2 + self.params.basket_margin
        basket = geo.Rect(bx - hx, bx + hx, by - hy, by + hy)

        def known(c: sf.GraspCandidate) -> float:
            d = np.asarray(c.approach, dtype=float)
            pre = np.asarray(c.target, dtype=float) - d * self.params.approach_distance
            pts = [pre - d * t for t in (0.0, 0.1, 0.2, 0.3, 0.4)]
            if any(basket.contains(q) for q in pts):
                return -_BASKET_PENALTY  # the wrist would meet the basket's wall: try last
            ok = [not table.contains(q) or mem.free.contains(q) for q in pts[1:]]
            return sum(ok) / len(ok)

        return sorted(cands, key=lambda c: -(c.score + self.params.free_weight * known(c)))

    def _unwind(self, here: Pose) -> Leg | None:
        """A full turn of wrist 3 back towards its home angle, when the probes wound it up.

        The probes turn the tool about the vertical; after a few rounds wrist 3
        can sit more than half a turn from its home angle, and the straight line
        to the tool-down orientation would then need it past its +-360 degree
        limit (the planner refuses it as a singularity crossing). Turning it a
        whole turn leaves the tool's pose unchanged, high above the objects.
        """
        q = np.asarray(self.rig.arm.joint_positions(), dtype=float)
        home6 = float(self.rig.workspace.home_q[5])
        k = round((home6 - q[5]) / (2 * math.pi))
        if k == 0:
            return None
        q[5] += 2 * math.pi * k
        return Leg(
            here,
            self.params.unwind_speed,
            self.params.home_accel,
            label="unwind",
            joints=q,
            role=LegRole.UNWIND,
        )

    def _home_joints(self, here: Pose) -> Leg:
        """A joint move to the workspace's home posture (tool down, high over the table)."""
        p = self.params
        return Leg(
            here,
            p.home_speed,
            p.home_accel,
            label="home joints",
            role=LegRole.HOME_JOINTS,
            joints=np.asarray(self.rig.workspace.home_q, dtype=float),
        )

    def _to_tool_down(self, here: Pose, pre: np.ndarray, top: float) -> Leg:
        """The move to the tool-down orientation above the pre-grasp, where the turn starts.

        A straight line at the clearance height, in the tool-down orientation the
        localization started from (the home posture's, kept in the run memory): a
        joint move to home from over the table swings the wrist low and can knock
        over a tall neighbour.
        """
        p = self.params
        q_down = memory_of(self).home_quat
        if q_down is None:
            return replace(self._home_joints(here), label="home", role=LegRole.HOME)
        return Leg(
            Pose((float(pre[0]), float(pre[1]), top), q_down),
            p.transit_speed,
            p.accel,
            label="home",
            role=LegRole.HOME,
        )

    def _next_attempt(self, same: bool = False) -> None:
        """Plan the next candidate (or, with ``same``, the current one through the other turn)."""
        p = self.params
        self.home_joints_tried = False
        arm = self.rig.arm
        if same and self.ref_try + 1 < len(_REF_TURNS_DEG):
            self.ref_try += 1
        else:
            same = False
        while not same:
            self.index += 1
            self.ref_try = 0
            if self.index >= len(self.cands) or self.attempts >= p.max_attempts:
                self.runner = None
                return
            c = self.cands[self.index]
            if c.kind is sf.GraspKind.TOP:
                planned = self._top_legs(c)
                if planned is None:
                    self.skipped += 1
                    continue
                self.legs_over, self.legs_down, self.target_pose = planned
                self.cand = c
                self.phase = GraspPhase.OVER
                self.runner = self.run_legs(self.legs_over)
                self._emit_attempt()
                return
            d = np.asarray(c.approach, dtype=float)
            target = np.asarray(c.target, dtype=float)
            q = tuple(float(v) for v in geo.lateral_grasp_quat(d))
            pre = target - d * p.approach_distance
            grasp = self._pose(target, self.z, q)
            pre_low = self._pose(pre, self.z, q)
            high = self._pose(pre, max(p.clearance, self.z + 0.1), q)
            if not (arm.reachable(grasp) and arm.reachable(pre_low) and arm.reachable(high)):
                self.skipped += 1
                continue
            break
        c = self.cands[self.index]
        d = np.asarray(c.approach, dtype=float)
        target = np.asarray(c.target, dtype=float)
        q = tuple(float(v) for v in geo.lateral_grasp_quat(d))
        pre = target - d * p.approach_distance
        grasp = self._pose(target, self.z, q)
        pre_low = self._pose(pre, self.z, q)
        high = self._pose(pre, max(p.clearance, self.z + 0.1), q)
        here = arm.tcp_pose()
        top = max(float(here.xyz[2]), float(high.xyz[2]))
        # From the tool-down home posture, turn into the lateral orientation through a
        # reference approach along -x (else +x), then about the vertical to the
        # candidate's: this keeps a UR arm's wrist above the tool (a direct turn often
        # ends wrist-down, and a wrist-down descent meets the table). Measured over the
        # table in the simulator (docs/plus.md).
        a = math.radians(_REF_TURNS_DEG[self.ref_try])
        q_ref = tuple(float(v) for v in geo.lateral_grasp_quat((math.cos(a), math.sin(a))))
        rise = here.with_position((here.xyz[0], here.xyz[1], top))
        unwind = self._unwind(rise)
        self.legs_over = [
            Leg(rise, p.transit_speed, p.accel, label="rise", role=LegRole.RISE),
            *([unwind] if unwind is not None else []),
            self._to_tool_down(rise, pre, top),
            Leg(
                Pose((float(pre[0]), float(pre[1]), top), q_ref),
                p.transit_speed,
                p.accel,
                label="reference turn",
                role=LegRole.REFERENCE_TURN,
                optional=True,
            ),
            Leg(
                high.with_position((pre[0], pre[1], top)),
                p.transit_speed,
                p.accel,
                label="over",
                role=LegRole.OVER,
            ),
        ]
        legs = self.legs_over
        self.legs_down = [
            Leg(
                pre_low,
                p.transit_speed,
                p.accel,
                label="down to pre-grasp",
                role=LegRole.PRE_GRASP_DOWN,
            ),
            self._jaws_leg("open"),
            Leg(grasp, p.approach_speed, p.accel, label="approach"),
            self._jaws_leg("close"),
        ]
        self.cand = self.cands[self.index]
        self.target_pose = grasp
        self.phase = GraspPhase.OVER
        self.runner = self.run_legs(legs)
        self._emit_attempt()

    def _emit_attempt(self) -> None:
        self.emit(
            "grasp_attempt",
            f"grasp attempt {self.attempts + 1}: {self.cand.label}, "
            f"{self.cand.across * 100:.1f} cm across",
            index=self.attempts,
            pose=[*self.target_pose.position],
            candidate=self.cand.label,
            expected_width=self.cand.across,
        )

    def _replan(self, shape: sf.Shape, *, rank: bool) -> None:
        """Take ``shape`` as the outline; the candidates not tried yet become its (``rank``: by corridor)."""
        tried = {c.label for c in self.cands[: self.index + 1]}
        rest = sf.grasp_candidates(
            shape,
            max_opening=float(self.rig.gripper.max_width),
            min_clearance=self.params.min_clearance,
        )
        rest = [c for c in rest if c.label not in tried]
        self.shape = shape
        self.cands = self.cands[: self.index + 1] + (
            self._rank_by_free_space(rest) if rank else rest
        )

    def _turned_square(self) -> None:
        """The jaws closed across a diagonal: a near-square's faces lie 45 degrees off.

        The width then measures the diagonal, not a side, so the outline keeps
        its size; a near-square outline (sides within 30 %) is turned by 45
        degrees and the candidates not tried yet are ranked for it, so the next
        attempt closes on two faces. A long outline is left as it was.
        """
        s = self.shape
        if s.kind != "rect" or s.length > 1.3 * s.width:
            return
        turned = sf.Shape("rect", s.center, s.yaw + math.pi / 4, s.length, s.width)
        self._replan(turned, rank=True)
        self.emit(
            "info",
            f"jaws across a diagonal: outline turned to yaw {math.degrees(turned.yaw):.0f} deg",
            shape=turned.to_json(),
        )

    def _depth_along(self, approach: Any) -> float:
        """The fitted outline's size along a horizontal direction (m)."""
        s = self.shape
        if s.kind != "rect":
            return float(s.length)
        d = geo.unit(np.asarray(approach, dtype=float))
        u = s.axis
        return abs(float(d @ u)) * s.length + abs(float(d[0] * u[1] - d[1] * u[0])) * s.width

    def _measured(self, width: float) -> None:
        """The jaws closed on the object at ``width``: a measurement of its size across them.

        The shape's dimension across this candidate's jaws becomes the measured
        one and the candidates not tried yet are ranked again for the corrected
        shape (a fit that mistook the object's width is corrected by one touch).
        """
        s = self.shape
        if s.kind != "rect":
            return
        d = np.asarray(self.cand.approach, dtype=float)
        along_long = abs(float(d @ s.axis)) >= abs(float(d @ np.array([-s.axis[1], s.axis[0]])))
        length, width_ = (s.length, width) if along_long else (width, s.width)
        if length < width_:
            length, width_ = width_, length
            yaw = s.yaw + math.pi / 2
        else:
            yaw = s.yaw
        fixed = sf.Shape("rect", s.center, yaw, length, width_)
        self._replan(fixed, rank=False)
        self.emit(
            "info",
            f"jaw width {width * 100:.1f} cm measured: outline now {length * 100:.1f} x "
            f"{width_ * 100:.1f} cm",
            shape=fixed.to_json(),
        )

    def update(self) -> Status:
        """Drive the attempts."""
        if self.error is not None:
            return self.fail(self.error)
        p = self.params
        g = self.rig.gripper
        while True:
            if self.runner is None:
                self.write("grasp_attempts", self.attempts)
                return self.fail(
                    f"empty grasp after {self.attempts} ranked attempts"
                    + (f" ({self.skipped} unreachable skipped)" if self.skipped else "")
                )
            r = self.runner.poll()
            if r is LegOutcome.RUNNING:
                return Status.RUNNING
            if r is LegOutcome.ERROR:
                leg = self.runner.current
                self.emit("info", f"grasp candidate {self.cand.label}: {self.runner.error}")
                if leg is not None and leg.role in (LegRole.OVER, LegRole.REFERENCE_TURN):
                    self._next_attempt(same=True)  # the other reference turn, then the next
                    continue
                if leg is not None and leg.role is LegRole.HOME and not self.home_joints_tried:
                    # The straight line to the tool-down orientation left the workspace
                    # (from a lateral pose near the base): a joint move to the home posture
                    # instead, high above the objects, then the rest of the way over.
                    self.home_joints_tried = True
                    rest = self.runner.legs[self.runner.index + 1 :]
                    self.runner = self.run_legs(
                        [self._home_joints(self.rig.arm.tcp_pose()), *rest],
                    )
                    continue
                if leg is not None and leg.role in (
                    LegRole.RISE,
                    LegRole.UNWIND,
                    LegRole.HOME,
                    LegRole.HOME_JOINTS,
                    LegRole.PRE_GRASP_DOWN,
                ):
                    self.skipped += 1
                    self._next_attempt()
                    continue
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.OVER:
                top = self.cand.kind is sf.GraspKind.TOP
                if not top and not wrist_up(self.rig.arm.joint_positions()):
                    self.emit("info", f"grasp candidate {self.cand.label}: wrist below the tool")
                    self._next_attempt(same=True)
                    continue
                self.phase = GraspPhase.APPROACH
                self.runner = self.run_legs(self.legs_down)
                continue
            if self.phase is GraspPhase.APPROACH:
                self.attempts += 1
                st = g.state()
                expected = self.cand.across
                fits = p.width_ratio * expected <= st.width <= expected + p.max_width_excess
                if self.cand.kind is sf.GraspKind.TOP:
                    # From above the jaws may close across a lying bottle's rounded body at a
                    # slant: anything held short of the full opening is lifted and checked.
                    fits = p.width_ratio * expected <= st.width <= float(g.max_width) - 0.01
                # Closed at the shape's other side instead (the fit swapped its sides):
                # still a grasp across two faces, not across a diagonal.
                fits = fits or abs(st.width - self.shape.length) <= p.other_side_tol
                if holds_object(g, p.min_width) and fits:
                    here = self.rig.arm.tcp_pose()
                    self.closed_width = float(st.width)
                    self.phase = GraspPhase.LIFT
                    self.runner = self.run_legs(
                        [
                            Leg(
                                here.with_position(here.xyz + [0.0, 0.0, p.lift]),
                                p.transit_speed,
                                p.accel,
                                label="lift",
                            )
                        ],
                    )
                    continue
                why = "empty grasp"
                if holds_object(g, p.min_width):
                    why = "jaws on an edge" if st.width < expected else "jaws across a diagonal"
                self.emit(
                    "grasp_result",
                    f"{why}: closed at {st.width * 100:.1f} cm, fitted {expected * 100:.1f} cm",
                    success=False,
                    width=float(st.width),
                    expected_width=expected,
                )
                if self.cand.kind is sf.GraspKind.TOP:
                    pass  # the outline's length is not in question
                elif why == "empty grasp" and not self.top_added:
                    # Closed on nothing at grasp height on a fitted outline: the object
                    # lies lower than the jaws (tipped by a probe, shorter than its outline
                    # says it stands). Grasps from above come next.
                    tops = self._top_candidates(self.shape, lying=True)
                    if tops:
                        self.top_added = True
                        self.cands[self.index + 1 : self.index + 1] = tops
                        self.emit(
                            "info",
                            "closed on nothing at grasp height: grasps from above next",
                        )
                elif why == "jaws across a diagonal":
                    self._turned_square()
                elif holds_object(g, p.min_width):
                    self._measured(float(st.width))
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.LIFT:
                if self.runner is not None and r is LegOutcome.DONE:
                    st = g.state()
                    if holds_object(g, p.min_width):
                        self.write("grasp_pose", self.target_pose)
                        self.write("grasp_attempts", self.attempts)
                        self.write("grasp_width", float(st.width))
                        self.write("grasp_depth", self._depth_along(self.cand.approach))
                        self.emit(
                            "grasp_result",
                            f"object grasped ({self.cand.label}): jaws at "
                            f"{st.width * 100:.1f} cm, fitted {self.cand.across * 100:.1f} cm",
                            success=True,
                            width=float(st.width),
                            expected_width=self.cand.across,
                        )
                        self.feedback_message = f"grasped on attempt {self.attempts}"
                        return Status.SUCCESS
                    self.emit(
                        "grasp_result",
                        "object slipped while lifting",
                        success=False,
                        width=float(st.width),
                    )
                    self.phase = GraspPhase.FAILED
                else:
                    r2 = self.runner.poll()
                    if r2 is LegOutcome.RUNNING:
                        return Status.RUNNING
                    if r2 is LegOutcome.DONE:
                        r = LegOutcome.DONE
                        continue
                    self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.FAILED:
                here = self.rig.arm.tcp_pose()
                d = np.asarray(self.cand.approach, dtype=float)
                back = here.xyz[:2] - d * p.approach_distance
                lift = 0.0
                if self.cand.kind is sf.GraspKind.TOP:
                    back, lift = here.xyz[:2], 0.1  # straight up, off the object
                self.phase = GraspPhase.BACKOUT
                self.runner = self.run_legs(
                    [
                        self._jaws_leg("open"),
                        Leg(
                            here.with_position((back[0], back[1], here.xyz[2] + lift)),
                            p.transit_speed,
                            p.accel,
                            label="back out",
                            optional=True,
                        ),
                    ],
                )
                continue
            if self.phase is GraspPhase.BACKOUT:
                self._next_attempt()
                continue
