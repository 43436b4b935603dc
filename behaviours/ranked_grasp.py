"""Ranked lateral and top grasps on a fitted outline, as steps of a tree: the moves.

``trees/grasp_plus.yaml`` composes them (docs/plus.md): :class:`RankGrasps`
ranks the candidates (:mod:`behaviours.grasp_plan`) into a
:class:`~behaviours.grasp_plan.GraspSession`; then, for each candidate,
:class:`NextGrasp` plans it, :class:`MoveOverGrasp` turns the tool over it,
:class:`CloseOnObject` goes down and closes, :class:`CheckJawWidth` compares
the closed width with the fitted one (a check before lifting, and a
measurement that corrects the outline), :class:`LiftObject` and
:class:`CheckHeld` confirm the object comes along, and :class:`BackOut`
recovers from a failed attempt. :class:`GraspResult` ends the grasp. The ranking and the
checks are in :mod:`behaviours.grasp_checks`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from behaviours import geometry as geo
from behaviours import grasp_plan as gp
from behaviours.legs import (
    TRANSIT_ACCEL,
    Leg,
    LegOutcome,
    LegRole,
    LegRunner,
    jaws_leg,
    zeroed_at_rest,
)
from behaviours.motion import DrivesArm
from behaviours.run_memory import MEMORY_PORT, memory_of, wrist_up
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Pose, rotation_matrix

__all__ = [
    "SESSION_PORT",
    "session_of",
    "no_session",
    "declined",
    "NextGraspParams",
    "NextGrasp",
    "MoveOverGraspParams",
    "MoveOverGrasp",
    "CloseOnObjectParams",
    "CloseOnObject",
    "LiftObjectParams",
    "LiftObject",
    "BackOutParams",
    "BackOut",
    "BEHAVIOURS",
]

#: The session the grasp steps share (a GraspSession, made by RankGrasps).
SESSION_PORT = Port(
    "GraspSession",
    "The ranked candidates and the attempts so far; read-write for the steps that change it.",
)


def session_of(b: BlindBehaviour) -> gp.GraspSession | None:
    """The grasp session on the behaviour's ``grasp`` port (None if there is none)."""
    return b.read_as("grasp", gp.GraspSession)


def declined(b: BlindBehaviour, reason: str) -> Status:
    """A FAILURE the tree recovers from (the next candidate): said in an ``info`` event."""
    b.feedback_message = reason
    b.emit(EventKind.INFO, reason)
    return Status.FAILURE


def no_session(b: BlindBehaviour) -> Status:
    """FAILURE: the tree runs a grasp step before RankGrasps."""
    return b.fail("no grasp session (RankGrasps runs first)")


# --------------------------------------------------------------------------- the next candidate


@dataclass(frozen=True)
class NextGraspParams:
    """Parameters of :class:`NextGrasp`."""

    max_attempts: int = param(6, "Close the jaws at most this many times.")
    clearance: float = param(0.30, "Move between attempts at this TCP height (m), above objects.")
    top_z: float = param(0.025, "TCP (fingertip) height of a grasp from above (m).")


class NextGrasp(DrivesArm):
    """Plan the next reachable candidate (or the same one through the other reference turn).

    A lateral grasp reaches its target from a pre-grasp ``approach_distance``
    behind it, at grasp height, coming down there from the clearance height; a
    grasp from above points the tool down over the target, jaws across. An
    unreachable candidate is skipped. SUCCESS with the attempt's poses;
    FAILURE, quietly, when the object is held, ``max_attempts`` closes are
    spent or no candidate is left: the end of the tree's loop over them.
    """

    NAME = "NextGrasp"
    Params = NextGraspParams
    NEEDS = ("arm",)
    OUTPUTS = {"grasp": SESSION_PORT}

    def update(self) -> Status:
        """Pick and plan; emit ``grasp_attempt``."""
        s = session_of(self)
        if s is None:
            return no_session(self)
        if s.held:
            self.feedback_message = "holding the object"
            return Status.FAILURE
        same = s.same_again and s.ref_try + 1 < len(gp.REF_TURNS_DEG) and s.poses is not None
        same = same and s.candidate.kind is gp.GraspKind.LATERAL
        s.same_again = False
        s.touched = False
        poses = None
        if same:
            s.ref_try += 1
            poses = self._lateral(s, s.cands[s.index])
        while poses is None:
            s.index += 1
            s.ref_try = 0
            if s.index >= len(s.cands) or s.attempts >= self.params.max_attempts:
                self.feedback_message = "no candidate left"
                return Status.FAILURE
            c = s.cands[s.index]
            poses = self._top(s, c) if c.kind is gp.GraspKind.TOP else self._lateral(s, c)
            if poses is None:
                s.skipped += 1
        s.poses = poses
        c = poses.candidate
        self.emit(
            EventKind.GRASP_ATTEMPT,
            f"grasp attempt {s.attempts + 1}: {c.label}, {c.across * 100:.1f} cm across",
            index=s.attempts,
            pose=[*poses.grasp.position],
            candidate=c.label,
            expected_width=c.across,
        )
        self.feedback_message = c.label
        return Status.SUCCESS

    def _pose(self, xy: np.ndarray, z: float, q: tuple[float, ...]) -> Pose:
        return self.clear_of_table(Pose((float(xy[0]), float(xy[1]), float(z)), q), "grasp pose")

    def _lateral(self, s: gp.GraspSession, c: gp.GraspCandidate) -> gp.GraspPoses | None:
        """A lateral grasp's poses; None when the arm cannot reach them."""
        arm = self.rig.arm
        d = np.asarray(c.approach, dtype=float)
        target = np.asarray(c.target, dtype=float)
        q = tuple(float(v) for v in geo.lateral_grasp_quat(d))
        pre = target - d * s.ranking.approach_distance
        grasp = self._pose(target, s.z, q)
        pre_low = self._pose(pre, s.z, q)
        high = self._pose(pre, max(self.params.clearance, s.z + 0.1), q)
        if not (arm.reachable(grasp) and arm.reachable(pre_low) and arm.reachable(high)):
            return None
        top = max(float(arm.tcp_pose().xyz[2]), float(high.xyz[2]))
        # From the tool-down home posture, turn into the lateral orientation through a
        # reference approach along -x (else +x), then about the vertical to the
        # candidate's: this keeps a UR arm's wrist above the tool (a direct turn often
        # ends wrist-down, and a wrist-down descent meets the table). Measured over the
        # table in the simulator (docs/plus.md).
        a = math.radians(gp.REF_TURNS_DEG[s.ref_try])
        q_ref = tuple(float(v) for v in geo.lateral_grasp_quat((math.cos(a), math.sin(a))))
        over = high.with_position((pre[0], pre[1], top))
        return gp.GraspPoses(c, over, pre_low, grasp, (float(pre[0]), float(pre[1])), top, q_ref)

    def _top(self, s: gp.GraspSession, c: gp.GraspCandidate) -> gp.GraspPoses | None:
        """A grasp from above: tool down over the target, jaws across; None if unreachable."""
        arm = self.rig.arm
        here = arm.tcp_pose()
        jaw = np.array([*c.approach, 0.0])
        if float(rotation_matrix(here.q)[:, 1] @ jaw) < 0.0:
            jaw = -jaw  # the same grasp with the wrist turned the shorter way
        q = tuple(float(v) for v in geo.tool_quat((0.0, 0.0, -1.0), jaw))
        z = float(self.rig.workspace.table_z) + self.params.top_z
        top = max(float(here.xyz[2]), self.params.clearance)
        target = np.asarray(c.target, dtype=float)
        over = self._pose(target, top, q)
        near = self._pose(target, z + 0.1, q)
        grasp = self._pose(target, z, q)
        if not all(arm.reachable(x) for x in (over, near, grasp)):
            return None
        return gp.GraspPoses(c, over, near, grasp, (float(target[0]), float(target[1])), top)


# --------------------------------------------------------------------------- moves


@dataclass(frozen=True)
class GraspMoveParams:
    """Speeds of the grasp's moves (the base of the moving steps' parameters)."""

    transit_speed: float = param(0.4, "Speed of the moves between attempts (m/s).")
    accel: float = param(TRANSIT_ACCEL, "Acceleration (m/s^2).")


@dataclass(frozen=True)
class MoveOverGraspParams(GraspMoveParams):
    """Parameters of :class:`MoveOverGrasp`."""

    home_speed: float = param(1.2, "Joint speed of the move to the tool-down home (rad/s).")
    home_accel: float = param(1.5, "Joint acceleration of that move (rad/s^2).")
    unwind_speed: float = param(
        2.5, "Joint speed of wrist 3's full turn back towards its home angle (rad/s)."
    )


class _AttemptStep(DrivesArm):
    """A step of one grasp attempt that runs legs: the session is read-write."""

    OUTPUTS = {"grasp": SESSION_PORT}

    def initialise(self) -> None:
        """Plan the legs for the session's attempt."""
        self.runner: LegRunner | None = None
        self.session = session_of(self)
        if self.session is not None and self.session.poses is not None:
            self.runner = self.run_legs(self.legs(self.session, self.session.poses))

    def legs(self, s: gp.GraspSession, poses: gp.GraspPoses) -> list[Leg]:
        """The legs of this step."""
        raise NotImplementedError

    def jaws(self, to_open: bool, force: float) -> Leg:
        """Open the jaws fully or close them, until they stop."""
        g = self.rig.gripper
        width = float(g.max_width) if to_open else 0.0
        return jaws_leg(g, width, force, "open" if to_open else "close")

    def update(self) -> Status:
        """Poll the legs; the outcome goes to :meth:`ended`."""
        if self.session is None or self.runner is None:
            return no_session(self)
        r = self.runner.poll()
        if r is LegOutcome.RUNNING:
            return Status.RUNNING
        return self.ended(r)

    def ended(self, r: LegOutcome) -> Status:
        """SUCCESS when the legs are done; else the attempt failed (the tree backs out)."""
        if r is LegOutcome.DONE:
            return Status.SUCCESS
        c = self.session.candidate
        return declined(self, f"grasp candidate {c.label}: {self.runner.error or 'stopped'}")


class MoveOverGrasp(_AttemptStep):
    """Rise, turn the tool down, then into the grasp's orientation over its pre-grasp.

    The lateral tool turns through a reference approach (docs/plus.md) so the
    wrist ends above the tool; a refused turn, or a wrist below the tool,
    tries the same candidate through the other reference turn next. A
    straight line to the tool-down orientation that leaves the workspace is
    replaced by a joint move to the home posture, once. A move that cannot
    start (rise, unwind, home) skips the candidate.
    """

    NAME = "MoveOverGrasp"
    Params = MoveOverGraspParams
    NEEDS = ("arm",)
    OUTPUTS = {"grasp": SESSION_PORT, "plus_memory": MEMORY_PORT}

    def legs(self, s: gp.GraspSession, poses: gp.GraspPoses) -> list[Leg]:
        """Rise, unwind, tool down, (reference turn), over."""
        p = self.params
        self.home_joints_tried = False
        here = self.rig.arm.tcp_pose()
        rise = here.with_position((here.xyz[0], here.xyz[1], poses.top))
        unwind = self._unwind(rise)
        legs = [
            Leg(rise, p.transit_speed, p.accel, label="rise", role=LegRole.RISE),
            *([unwind] if unwind is not None else []),
            self._to_tool_down(rise, poses.turn_xy, poses.top),
        ]
        if poses.ref_quat is not None:
            ref = Pose((poses.turn_xy[0], poses.turn_xy[1], poses.top), poses.ref_quat)
            legs.append(
                Leg(
                    ref,
                    p.transit_speed,
                    p.accel,
                    label="reference turn",
                    role=LegRole.REFERENCE_TURN,
                    optional=True,
                )
            )
        legs.append(Leg(poses.over, p.transit_speed, p.accel, label="over", role=LegRole.OVER))
        return legs

    def _unwind(self, here: Pose) -> Leg | None:
        """A full turn of wrist 3 back towards its home angle, when the probes wound it up.

        The probes turn the tool about the vertical; after a few rounds wrist 3
        can sit more than half a turn from its home angle, and the straight line
        to the tool-down orientation would then need it past its +-360 degree
        limit (the planner refuses it as a singularity crossing). Turning it a
        whole turn leaves the tool's pose unchanged, high above the objects.
        """
        q = np.asarray(self.rig.arm.joint_positions(), dtype=float)
        k = round((float(self.rig.workspace.home_q[5]) - q[5]) / (2 * math.pi))
        if k == 0:
            return None
        q[5] += 2 * math.pi * k
        p = self.params
        return Leg(
            here, p.unwind_speed, p.home_accel, label="unwind", joints=q, role=LegRole.UNWIND
        )

    def _home_joints(self, here: Pose) -> Leg:
        """A joint move to the workspace's home posture (tool down, high over the table)."""
        p = self.params
        home = np.asarray(self.rig.workspace.home_q, dtype=float)
        return Leg(
            here,
            p.home_speed,
            p.home_accel,
            label="home joints",
            role=LegRole.HOME_JOINTS,
            joints=home,
        )

    def _to_tool_down(self, here: Pose, xy: tuple[float, float], top: float) -> Leg:
        """The straight line to the tool-down orientation over ``xy``, where the turn starts.

        In the tool-down orientation the localization started from (the home
        posture's, kept in the run memory): a joint move to home from over the
        table swings the wrist low and can knock over a tall neighbour.
        """
        p = self.params
        q_down = memory_of(self).home_quat
        if q_down is None:
            return replace(self._home_joints(here), label="home", role=LegRole.HOME)
        return Leg(
            Pose((xy[0], xy[1], top), q_down),
            p.transit_speed,
            p.accel,
            label="home",
            role=LegRole.HOME,
        )

    def update(self) -> Status:
        """Poll; on a refused line to tool-down, the joint move home instead (once)."""
        if self.session is None or self.runner is None:
            return no_session(self)
        r = self.runner.poll()
        leg = self.runner.current
        if r is LegOutcome.ERROR and leg is not None and leg.role is LegRole.HOME:
            if not self.home_joints_tried:
                # The straight line to the tool-down orientation left the workspace
                # (from a lateral pose near the base): a joint move to the home posture
                # instead, high above the objects, then the rest of the way over.
                self.home_joints_tried = True
                self.emit(
                    EventKind.INFO,
                    f"grasp candidate {self.session.candidate.label}: {self.runner.error}",
                )
                rest = self.runner.legs[self.runner.index + 1 :]
                self.runner = self.run_legs([self._home_joints(self.rig.arm.tcp_pose()), *rest])
                r = self.runner.poll()
        if r is LegOutcome.RUNNING:
            return Status.RUNNING
        return self.ended(r)

    def ended(self, r: LegOutcome) -> Status:
        """Over the pre-grasp with the wrist up: SUCCESS; else the next try."""
        s = self.session
        c = s.candidate
        if r is LegOutcome.DONE:
            if c.kind is gp.GraspKind.TOP or wrist_up(self.rig.arm.joint_positions()):
                return Status.SUCCESS
            s.same_again = True
            return declined(self, f"grasp candidate {c.label}: wrist below the tool")
        leg = self.runner.current
        if leg is not None and leg.role in (LegRole.OVER, LegRole.REFERENCE_TURN):
            s.same_again = True  # the other reference turn, then the next
        else:
            s.skipped += 1
        return declined(self, f"grasp candidate {c.label}: {self.runner.error or 'stopped'}")


@dataclass(frozen=True)
class CloseOnObjectParams(GraspMoveParams):
    """Parameters of :class:`CloseOnObject`."""

    approach_speed: float = param(0.08, "Final approach speed (m/s).")
    force: float = param(60.0, "Grip force (N).")
    top_force: float = param(
        15.0,
        "A grasp from above stops its descents where the wrist force, less its mean at "
        "rest, exceeds this (N).",
    )
    rest_samples: int = param(
        12,
        "A grasp from above reads the F/T at rest this many ticks before its descents; "
        "their mean is tared off and their spread raises the guard (0: top_force alone).",
    )
    guard_sigmas: float = param(
        6.0, "The guard of a grasp from above is at least this many rest spreads (N/N)."
    )
    top_descent_speed: float = param(
        0.04,
        "A grasp from above descends to its pre-grasp at this speed (m/s), guarded: at "
        "0.08 m/s the palm landing on a standing bottle's top passed the safety layer's 100 N "
        "before the guard stopped it.",
    )


class CloseOnObject(_AttemptStep):
    """Down to the pre-grasp, open, approach the target, close: the jaws close once.

    A grasp from above opens the jaws over the target, zeroes the wrist F/T,
    reads it at rest, and guards both descents by the force
    (:class:`~behaviours.force_watch.RestForce`, ``top_force``). A descent to
    the pre-grasp (10 cm above the table) stopped by the force met an object
    standing taller than a lying one: the outline was long, but the object is
    upright. The remaining grasps from above are dropped and the lateral ones
    come next, instead of pressing on its top. A stopped approach to the
    target landed on the object: the width check decides. SUCCESS when the
    jaws closed (or the approach was stopped); a descent to the pre-grasp
    that cannot start skips the candidate.
    """

    NAME = "CloseOnObject"
    Params = CloseOnObjectParams
    NEEDS = ("arm", "gripper")

    def legs(self, s: gp.GraspSession, poses: gp.GraspPoses) -> list[Leg]:
        """Down, open, approach, close (from above: open, settle, zero, read at rest first)."""
        p = self.params
        ft = getattr(self.rig, "ft", None)
        down_speed = p.transit_speed
        before: list[Leg] = []
        guard = None
        if poses.candidate.kind is gp.GraspKind.TOP and ft is not None:
            at_rest, zero = zeroed_at_rest(ft, p.rest_samples)

            def guard() -> bool:
                return at_rest.any_exceeded(ft.samples(), p.top_force, p.guard_sigmas)

            before = [self.jaws(True, p.force), *zero]
            down_speed = p.top_descent_speed
        return [
            *before,
            Leg(
                poses.pre,
                down_speed,
                p.accel,
                guard=guard,
                label="down to pre-grasp",
                role=LegRole.PRE_GRASP_DOWN,
            ),
            *([] if before else [self.jaws(True, p.force)]),
            Leg(poses.grasp, p.approach_speed, p.accel, guard=guard, label="approach"),
            self.jaws(False, p.force),
        ]

    def ended(self, r: LegOutcome) -> Status:
        """Closed (or stopped on the object): one attempt more; SUCCESS."""
        s = self.session
        leg = self.runner.current
        down = leg is not None and leg.role is LegRole.PRE_GRASP_DOWN
        if r is LegOutcome.ERROR and down:
            s.skipped += 1
            return declined(self, f"grasp candidate {s.candidate.label}: {self.runner.error}")
        s.touched = True
        if r is LegOutcome.GUARDED and down:
            return self._stands(s)
        if r is LegOutcome.ERROR:
            return declined(self, f"grasp candidate {s.candidate.label}: {self.runner.error}")
        s.attempts += 1
        return Status.SUCCESS

    def _stands(self, s: gp.GraspSession) -> Status:
        """The descent from above met the object high: drop the grasps from above."""
        dropped = gp.without_top(s)
        z = float(self.rig.arm.tcp_pose().xyz[2]) - float(self.rig.workspace.table_z)
        return declined(
            self,
            f"grasp candidate {s.candidate.label}: met the object {z * 100:.0f} cm above the "
            f"table, standing; {dropped} grasps from above dropped, lateral grasps next",
        )


@dataclass(frozen=True)
class LiftObjectParams(GraspMoveParams):
    """Parameters of :class:`LiftObject`."""

    lift: float = param(0.08, "Lift after closing, to confirm the object comes along (m).")


class LiftObject(_AttemptStep):
    """Lift the closed jaws by ``lift``, so the check can see whether the object comes along."""

    NAME = "LiftObject"
    Params = LiftObjectParams
    NEEDS = ("arm",)

    def legs(self, s: gp.GraspSession, poses: gp.GraspPoses) -> list[Leg]:
        """Straight up."""
        p = self.params
        here = self.rig.arm.tcp_pose()
        up = here.with_position(here.xyz + [0.0, 0.0, p.lift])
        return [Leg(up, p.transit_speed, p.accel, label="lift")]


@dataclass(frozen=True)
class BackOutParams(GraspMoveParams):
    """Parameters of :class:`BackOut`."""

    force: float = param(60.0, "Force of the jaws' opening (N).")


class BackOut(_AttemptStep):
    """After a failed attempt: open and back out along the approach (up, from above).

    Nothing to do when the attempt never went down to the object. SUCCESS,
    whatever the moves met: the next candidate comes next.
    """

    NAME = "BackOut"
    Params = BackOutParams
    NEEDS = ("arm", "gripper")

    def legs(self, s: gp.GraspSession, poses: gp.GraspPoses) -> list[Leg]:
        """Open, then back out (optional)."""
        if not s.touched:
            return []
        p = self.params
        here = self.rig.arm.tcp_pose()
        d = np.asarray(poses.candidate.approach, dtype=float)
        back, lift = here.xyz[:2] - d * s.ranking.approach_distance, 0.0
        if poses.candidate.kind is gp.GraspKind.TOP:
            back, lift = here.xyz[:2], 0.1  # straight up, off the object
        out = here.with_position((back[0], back[1], here.xyz[2] + lift))
        return [
            self.jaws(True, p.force),
            Leg(out, p.transit_speed, p.accel, label="back out", optional=True),
        ]

    def ended(self, r: LegOutcome) -> Status:
        """Backed out (or could not): SUCCESS."""
        return Status.SUCCESS


BEHAVIOURS = [
    NextGrasp,
    MoveOverGrasp,
    CloseOnObject,
    LiftObject,
    BackOut,
]
