"""Grasping: the initial lateral grasp and its lattice of alternatives (the drop: drop_in_bin).

Paper, "Grasping": the initial grasp has the jaws parallel to the table,
centred on the estimate, approaching along ``v2``; if it fails, a fixed
lattice of 2-D pose offsets (0-40 mm behind the centre, -45-45 mm sideways,
-30-30 degrees about the centre) is tried in sequence until a grasp is
detected, and the object is moved to the bin.
"""

from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours.drop_in_bin import DropInBin
from behaviours.legs import (
    TRANSIT_ACCEL,
    TRANSIT_SPEED,
    Leg,
    LegOutcome,
    LegRole,
    LegRunner,
    action_leg,
    gripper_idle,
)
from behaviours.motion import DrivesArm
from bt_blind.behaviour import Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Pose

__all__ = [
    "TryGraspLattice",
    "TryGraspLatticeParams",
    "BEHAVIOURS",
    "holds_object",
    "GraspPhase",
]


class GraspPhase(Enum):
    """Where a grasp attempt is: going to the object, lifting it, recovering, backing out."""

    APPROACH = "approach"
    LIFT = "lift"
    FAILED = "failed"
    BACKOUT = "backout"


_TRANSIT_LEGS = (LegRole.RISE, LegRole.OVER, LegRole.PRE_GRASP_DOWN)


def holds_object(gripper: Any, min_width: float) -> bool:
    """The paper's grasp check: the gripper's own detection and a width above the empty one."""
    st = gripper.state()
    return bool(st.grasp_detected) and st.width > min_width


@dataclass(frozen=True)
class TryGraspLatticeParams:
    """Parameters of :class:`TryGraspLattice`."""

    behind_min: float = param(
        0.0, "Lattice: least offset back from the centre towards the gripper (m)."
    )
    behind_max: float = param(0.04, "Lattice: largest offset back from the centre (m).")
    behind_steps: int = param(3, "Lattice: number of behind values.")
    side_min: float = param(-0.045, "Lattice: sideways offset, right (m).")
    side_max: float = param(0.045, "Lattice: sideways offset, left (m).")
    side_steps: int = param(5, "Lattice: number of sideways values.")
    yaw_min_deg: float = param(-30.0, "Lattice: least rotation about the centre (deg).")
    yaw_max_deg: float = param(30.0, "Lattice: largest rotation about the centre (deg).")
    yaw_steps: int = param(3, "Lattice: number of rotations.")
    max_attempts: int = param(
        8, "Close the jaws at most this many times (poses the arm cannot reach are skipped)."
    )
    tcp_depth: float = param(
        0.08,
        "Put the TCP (finger tips) this far past the centre estimate (m), so the object sits "
        "between the fingers; it also absorbs the estimate's bias towards the approach side.",
    )
    min_wrist_deg: float = param(
        0.0,
        "Skip poses whose approach is within this angle of perpendicular to the radial "
        "direction from the base (near a UR wrist singularity); 0 (default) disables: the "
        "arm itself refuses lines through the singularity, and such poses are skipped "
        "without counting, while the shoulder offset keeps the paper's lateral grasp in "
        "front of the robot some 15 deg clear of it.",
    )
    approach_distance: float = param(
        0.14, "Pre-grasp standoff before the centre along the approach (m)."
    )
    approach_speed: float = param(0.08, "Speed of the final approach (m/s).")
    transit_speed: float = param(TRANSIT_SPEED, "Speed of the other moves (m/s).")
    accel: float = param(TRANSIT_ACCEL, "Acceleration (m/s^2).")
    clearance: float = param(0.12, "Reorient this far above the grasp height (m).")
    force: float = param(60.0, "Grip force (N).")
    min_width: float = param(0.01, "A closed width below this means the jaws are empty (m).")
    lift: float = param(0.08, "Lift after closing, to confirm the object comes along (m).")


class TryGraspLattice(DrivesArm):
    """The initial grasp along ``v2``, then the lattice of alternatives, until a grasp holds.

    Each attempt: rise, reorient above the pre-grasp, descend to the grasp
    height, open, approach along the (rotated) approach direction, close,
    check (gripper detection and width), lift. A failed attempt opens, backs
    out along the approach and takes the next lattice pose; unreachable poses
    are skipped. SUCCESS with the object lifted; FAILURE ("empty grasp after N
    attempts") when the lattice is exhausted.
    """

    NAME = "TryGraspLattice"
    Params = TryGraspLatticeParams
    NEEDS = ("arm", "gripper")
    INPUTS = {
        "center": Port("Point2", "Estimated object centre (x, y)."),
        "approach": Port("Vector2", "Initial approach direction (v2)."),
        "grasp_z": Port("float", "Grasp height (m)."),
    }
    OUTPUTS = {
        "grasp_pose": Port("Pose", "The TCP pose of the successful grasp."),
        "grasp_attempts": Port("int", "How many poses were tried (skipped ones not counted)."),
    }

    def initialise(self) -> None:
        """Build the lattice and plan the first attempt."""
        self.runner: LegRunner | None = None
        self.error: str | None = None
        try:
            self.center = geo.as_xy(self.read("center"))
            self.approach = geo.unit(self.read("approach"))
            self.z = float(self.read("grasp_z"))
        except (KeyError, ValueError, TypeError) as e:
            self.error = f"grasp needs a centre, approach and height ({e})"
            return
        p = self.params
        self.lattice = geo.grasp_lattice(
            (p.behind_min, p.behind_max, p.behind_steps),
            (p.side_min, p.side_max, p.side_steps),
            (p.yaw_min_deg, p.yaw_max_deg, p.yaw_steps),
        )
        self.attempt = -1
        self.phase = GraspPhase.APPROACH
        self.skipped = 0
        self.first = True
        self._next_attempt()

    def _pose(self, xy: np.ndarray, z: float, q: tuple[float, ...]) -> Pose:
        return self.clear_of_table(Pose((float(xy[0]), float(xy[1]), float(z)), q), "grasp pose")

    def _next_attempt(self) -> None:
        p = self.params
        arm = self.rig.arm
        g = self.rig.gripper
        while True:
            self.attempt += 1
            if self.attempt >= len(self.lattice) or self.attempt - self.skipped >= p.max_attempts:
                self.runner = None
                return
            e = self.lattice[self.attempt]
            target, d = geo.lattice_pose(self.center, self.approach, e)
            target = target + d * p.tcp_depth
            q = tuple(float(v) for v in geo.lateral_grasp_quat(d))
            pre = target - d * p.approach_distance
            grasp = self._pose(target, self.z, q)
            pre_low = self._pose(pre, self.z, q)
            if not (arm.reachable(grasp) and arm.reachable(pre_low)):
                self.skipped += 1
                continue
            radial = geo.unit(target) if np.linalg.norm(target) > 1e-6 else d
            off_radial = np.degrees(np.arccos(min(1.0, abs(float(d @ radial)))))
            if off_radial > 90.0 - p.min_wrist_deg:
                # The tool axis would be (nearly) parallel to the shoulder axes:
                # a wrist singularity on a UR arm; the next pose turns away from it.
                self.skipped += 1
                continue
            break
        here = arm.tcp_pose()
        legs: list[Leg] = []
        if self.first:
            # From the probe pose: rise, reorient high above the pre-grasp, descend.
            high = max(self.z + p.clearance, float(here.xyz[2]))
            legs.append(
                Leg(
                    here.with_position((here.xyz[0], here.xyz[1], high)),
                    p.transit_speed,
                    p.accel,
                    label="rise",
                    role=LegRole.RISE,
                )
            )
            legs.append(
                Leg(
                    self._pose(pre, high, q),
                    p.transit_speed,
                    p.accel,
                    label="over pre-grasp",
                    role=LegRole.OVER,
                )
            )
            self.first = False
        legs += [
            Leg(
                pre_low, p.transit_speed, p.accel, label="to pre-grasp", role=LegRole.PRE_GRASP_DOWN
            ),
            action_leg(
                lambda: g.move(g.max_width, p.force), "open", until=gripper_idle(g), dwell=0.05
            ),
            Leg(grasp, p.approach_speed, p.accel, label="approach"),
            action_leg(lambda: g.move(0.0, p.force), "close", until=gripper_idle(g), dwell=0.05),
        ]
        self.target_pose = grasp
        self.pre_pose = pre_low
        self.phase = GraspPhase.APPROACH
        self.emit(
            EventKind.GRASP_ATTEMPT,
            f"grasp attempt {self.attempt + 1 - self.skipped} (lattice pose {self.attempt + 1})",
            index=self.attempt,
            pose=[*grasp.position],
            offset=[e.behind, e.side, float(np.degrees(e.yaw))],
        )
        self.runner = self.run_legs(legs)

    def update(self) -> Status:
        """Drive the attempts."""
        if self.error is not None:
            return self.fail(self.error)
        p = self.params
        g = self.rig.gripper
        while True:
            if self.runner is None:
                self.write("grasp_attempts", self.attempt - self.skipped)
                return self.fail(
                    f"empty grasp after {self.attempt - self.skipped} attempts"
                    + (
                        f" ({self.skipped} unreachable or refused poses skipped)"
                        if self.skipped
                        else ""
                    )
                )
            r = self.runner.poll()
            if r is LegOutcome.RUNNING:
                return Status.RUNNING
            if r is LegOutcome.ERROR:
                self.emit(EventKind.INFO, f"grasp attempt {self.attempt + 1}: {self.runner.error}")
                leg = self.runner.current
                backing_out = self.phase is GraspPhase.BACKOUT
                if backing_out or (leg is not None and leg.role in _TRANSIT_LEGS):
                    # Refused on the way (a wrist singularity, say): nothing was
                    # touched, it does not count as an attempt; the next pose
                    # starts with a rise from here.
                    self.skipped += 1
                    self.first = True
                    self._next_attempt()
                    continue
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.APPROACH:
                ok = holds_object(g, p.min_width)
                width = g.state().width
                if ok:
                    here = self.rig.arm.tcp_pose()
                    up = here.with_position(here.xyz + [0.0, 0.0, p.lift])
                    self.phase = GraspPhase.LIFT
                    self.runner = self.run_legs(
                        [Leg(up, p.transit_speed, p.accel, label="lift")],
                    )
                    return Status.RUNNING
                self.emit(EventKind.GRASP_RESULT, "empty grasp", success=False, width=width)
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.LIFT:
                st = g.state()
                if holds_object(g, p.min_width):
                    self.write("grasp_pose", self.target_pose)
                    self.write("grasp_attempts", self.attempt + 1 - self.skipped)
                    self.emit(
                        EventKind.GRASP_RESULT, "object grasped", success=True, width=st.width
                    )
                    self.feedback_message = f"grasped on attempt {self.attempt + 1}"
                    return Status.SUCCESS
                self.emit(
                    EventKind.GRASP_RESULT,
                    "object slipped while lifting",
                    success=False,
                    width=st.width,
                )
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.FAILED:
                # Open and back out along the approach, then the next pose.
                here = self.rig.arm.tcp_pose()
                back = here.xyz - np.r_[self._dir(), 0.0] * p.approach_distance
                self.phase = GraspPhase.BACKOUT
                self.runner = self.run_legs(
                    [
                        action_leg(
                            lambda: g.move(g.max_width, p.force),
                            "open",
                            until=gripper_idle(g),
                            dwell=0.05,
                        ),
                        Leg(
                            here.with_position((back[0], back[1], self.z)),
                            p.transit_speed,
                            p.accel,
                            label="back out",
                        ),
                    ],
                )
                continue
            if self.phase is GraspPhase.BACKOUT:
                self._next_attempt()
                continue

    def _dir(self) -> np.ndarray:
        return geo.lattice_pose(self.center, self.approach, self.lattice[self.attempt])[1]


#: The drop is its own module; the entry point ``grasp`` registers both.
BEHAVIOURS = [TryGraspLattice, DropInBin]
