"""The grasp lattice's motions: to the pre-grasp, the jaws, the approach, the lift, the back
out (one motion each, for the pose in progress of :class:`~behaviours.lattice_grasp.LatticeGrasp`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from behaviours.lattice_grasp import LATTICE_PORT, LatticeGrasp, LatticePose, lattice_of
from behaviours.legs import TRANSIT_ACCEL, TRANSIT_SPEED, Leg, LegRole, jaws_leg
from behaviours.motion import MovingBehaviour
from bt_blind.behaviour import Status, param
from bt_blind.events import EventKind

__all__ = [
    "ToPreGrasp",
    "LatticeJaws",
    "ApproachGrasp",
    "LiftGrasp",
    "BackOutGrasp",
    "BEHAVIOURS",
]


@dataclass(frozen=True)
class LatticeMoveParams:
    """Speeds of a lattice motion."""

    speed: float = param(TRANSIT_SPEED, "Speed (m/s).")
    accel: float = param(TRANSIT_ACCEL, "Acceleration (m/s^2).")


class LatticeMotion(MovingBehaviour):
    """A lattice step that runs legs for the pose in progress: SUCCESS when they are done;
    FAILURE when one could not run, said in an ``info`` event (the tree backs out or skips
    the pose)."""

    NEEDS = ("arm",)
    INPUTS = {"lattice": LATTICE_PORT}

    def plan(self) -> list[Leg] | str:
        """This step's legs for the pose in progress."""
        self.state = lattice_of(self)
        if self.state is None or self.state.pose is None:
            return "no lattice pose in progress"
        return self.legs(self.state, self.state.pose)

    def legs(self, s: LatticeGrasp, pose: LatticePose) -> list[Leg]:
        """The legs of this step."""
        raise NotImplementedError

    def on_guarded(self) -> Status:
        """No lattice leg has a guard; as a refusal if one had."""
        return self.on_error()

    def on_error(self) -> Status:
        """Said in ``info``; FAILURE."""
        reason = f"grasp attempt {self.state.index + 1}: {self.runner.error or 'stopped'}"
        self.emit(EventKind.INFO, reason)
        self.feedback_message = reason
        return Status.FAILURE


@dataclass(frozen=True)
class ToPreGraspParams(LatticeMoveParams):
    """Parameters of :class:`ToPreGrasp`."""

    clearance: float = param(0.12, "Reorient this far above the grasp height (m).")


class ToPreGrasp(LatticeMotion):
    """To the pre-grasp at grasp height: from the probe (or after a refusal) first up by
    ``clearance`` and over it high, so the reorientation happens above the objects."""

    NAME = "ToPreGrasp"
    Params = ToPreGraspParams
    OUTPUTS = {"lattice": LATTICE_PORT}

    def legs(self, s: LatticeGrasp, pose: LatticePose) -> list[Leg]:
        """Rise and over (from the probe), then down to the pre-grasp."""
        p = self.params
        legs: list[Leg] = []
        if s.from_probe:
            here = self.rig.arm.tcp_pose()
            high = max(s.z + p.clearance, float(here.xyz[2]))
            up = here.with_position((here.xyz[0], here.xyz[1], high))
            over = self.clear_of_table(
                pose.pre.with_position((*pose.pre.xyz[:2], high)), "grasp pose"
            )
            legs.append(Leg(up, p.speed, p.accel, label="rise", role=LegRole.RISE))
            legs.append(Leg(over, p.speed, p.accel, label="over pre-grasp", role=LegRole.OVER))
            s.from_probe = False
        legs.append(
            Leg(pose.pre, p.speed, p.accel, label="to pre-grasp", role=LegRole.PRE_GRASP_DOWN)
        )
        return legs


@dataclass(frozen=True)
class LatticeJawsParams:
    """Parameters of :class:`LatticeJaws`."""

    close: bool = param(False, "Close the jaws (true) or open them fully (false).")
    force: float = param(60.0, "Grip force (N).")


class LatticeJaws(LatticeMotion):
    """Open the jaws fully (or close them) and wait until they stop."""

    NAME = "LatticeJaws"
    Params = LatticeJawsParams
    NEEDS = ("arm", "gripper")

    def legs(self, s: LatticeGrasp, pose: LatticePose) -> list[Leg]:
        """One jaw motion."""
        g = self.rig.gripper
        width = 0.0 if self.params.close else float(g.max_width)
        return [jaws_leg(g, width, self.params.force, "close" if self.params.close else "open")]


@dataclass(frozen=True)
class ApproachGraspParams(LatticeMoveParams):
    """Parameters of :class:`ApproachGrasp`."""

    speed: float = param(0.08, "Speed of the final approach (m/s).")


class ApproachGrasp(LatticeMotion):
    """Along the approach from the pre-grasp to the grasp pose, slowly."""

    NAME = "ApproachGrasp"
    Params = ApproachGraspParams

    def legs(self, s: LatticeGrasp, pose: LatticePose) -> list[Leg]:
        """One line."""
        return [Leg(pose.grasp, self.params.speed, self.params.accel, label="approach")]


@dataclass(frozen=True)
class LiftGraspParams(LatticeMoveParams):
    """Parameters of :class:`LiftGrasp`."""

    lift: float = param(0.08, "Lift after closing, to confirm the object comes along (m).")


class LiftGrasp(LatticeMotion):
    """Up by ``lift`` with the jaws closed, to see that the object comes along."""

    NAME = "LiftGrasp"
    Params = LiftGraspParams

    def legs(self, s: LatticeGrasp, pose: LatticePose) -> list[Leg]:
        """One line up."""
        here = self.rig.arm.tcp_pose()
        up = here.with_position(here.xyz + [0.0, 0.0, self.params.lift])
        return [Leg(up, self.params.speed, self.params.accel, label="lift")]


@dataclass(frozen=True)
class BackOutGraspParams(LatticeMoveParams):
    """Parameters of :class:`BackOutGrasp`."""

    distance: float = param(0.14, "Back out this far along the approach (m).")
    force: float = param(60.0, "Force for opening (N).")


class BackOutGrasp(LatticeMotion):
    """After a failed attempt: open, and back out along the approach at grasp height."""

    NAME = "BackOutGrasp"
    Params = BackOutGraspParams
    NEEDS = ("arm", "gripper")

    def legs(self, s: LatticeGrasp, pose: LatticePose) -> list[Leg]:
        """Open, then one line back."""
        here = self.rig.arm.tcp_pose()
        back = here.xyz - np.r_[pose.direction, 0.0] * self.params.distance
        return [
            jaws_leg(
                self.rig.gripper, float(self.rig.gripper.max_width), self.params.force, "open"
            ),
            Leg(
                here.with_position((back[0], back[1], s.z)),
                self.params.speed,
                self.params.accel,
                label="back out",
            ),
        ]


BEHAVIOURS = [ToPreGrasp, LatticeJaws, ApproachGrasp, LiftGrasp, BackOutGrasp]
