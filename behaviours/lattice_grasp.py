"""The paper's grasp lattice as steps: the plan, the pose choice and one motion per node.

Paper, "Grasping": the initial grasp has the jaws parallel to the table,
centred on the estimate, approaching along ``v2``; if it fails, a fixed
lattice of 2-D pose offsets (0-40 mm behind the centre, -45-45 mm sideways,
-30-30 degrees about the centre) is tried in sequence until a grasp is
detected. ``trees/steps/try_grasp_lattice.yaml`` writes that loop as a tree of
the steps here and their motions (:mod:`behaviours.lattice_motions`); a tree names it
``TryGraspLattice`` (:mod:`behaviours.grasp`).

The steps share one typed blackboard value, :class:`LatticeGrasp`: the
lattice, the pose in progress and the counts. :func:`next_lattice_pose` (pure)
picks the next pose the arm can take; each step does one motion or one check.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours.motion import DrivesArm
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Pose

__all__ = [
    "LatticeGrasp",
    "LatticePose",
    "next_lattice_pose",
    "holds_object",
    "PlanGraspLattice",
    "NextLatticePose",
    "CheckGraspClosed",
    "CheckGraspLifted",
    "BookGrasp",
    "SkipLatticePose",
    "GraspLatticeResult",
    "BEHAVIOURS",
]


def holds_object(gripper: Any, min_width: float) -> bool:
    """The paper's grasp check: the gripper's own detection and a width above the empty one."""
    st = gripper.state()
    return bool(st.grasp_detected) and st.width > min_width


@dataclass(frozen=True)
class LatticePose:
    """One lattice pose as the arm takes it: the grasp, the pre-grasp before it, the approach."""

    index: int
    grasp: Pose
    pre: Pose
    direction: np.ndarray
    offset: geo.LatticeEntry


@dataclass
class LatticeGrasp:
    """The grasp lattice in progress, the one blackboard value its steps share.

    ``index`` is the lattice pose in progress (-1 before the first); ``skipped``
    counts poses the arm could not take (unreachable, near the wrist singularity,
    refused on the way), which are not attempts. ``from_probe``: the next attempt
    starts with a rise and a reorientation high above the pre-grasp (the first
    one, and the one after a refusal). ``held`` is set by :class:`BookGrasp` alone.
    """

    center: np.ndarray
    approach: np.ndarray
    z: float
    lattice: list[geo.LatticeEntry]
    index: int = -1
    skipped: int = 0
    from_probe: bool = True
    pose: LatticePose | None = None
    held: bool = False
    said: set[str] = field(default_factory=set)

    @property
    def attempts(self) -> int:
        """Poses tried so far (the one in progress included; skipped ones not counted)."""
        return self.index + 1 - self.skipped if self.pose is not None else self.index - self.skipped

    def blackboard_view(self) -> dict[str, object]:
        """What the viewer and the tick log show of it."""
        return {
            "pose": self.index,
            "of": len(self.lattice),
            "attempts": self.attempts,
            "skipped": self.skipped,
            "held": self.held,
        }


def next_lattice_pose(
    state: LatticeGrasp,
    max_attempts: int,
    tcp_depth: float,
    approach_distance: float,
    min_wrist_deg: float,
    reachable: Callable[[Pose], bool],
    clear: Callable[[Pose], Pose],
) -> tuple[LatticePose | None, int, int]:
    """The next lattice pose after ``state.index`` that the arm can take, the index where the
    search stopped and how many poses it skipped (no pose when the lattice or ``max_attempts``
    is spent).

    The TCP goes ``tcp_depth`` past the lattice target along the approach; the
    pre-grasp is ``approach_distance`` before it at grasp height. A pose is
    skipped when ``reachable`` refuses either pose, or when its approach is within
    ``min_wrist_deg`` of perpendicular to the radial direction from the base (a UR
    wrist singularity). ``clear`` raises a pose as far as the envelope needs.
    Pure: ``state`` is not changed.
    """
    index, skipped = state.index, 0
    while True:
        index += 1
        tried = index - state.skipped - skipped
        if index >= len(state.lattice) or tried >= max_attempts:
            return None, index, skipped
        entry = state.lattice[index]
        target, d = geo.lattice_pose(state.center, state.approach, entry)
        target = target + d * tcp_depth
        q = tuple(float(v) for v in geo.lateral_grasp_quat(d))
        pre = target - d * approach_distance
        grasp = clear(Pose((float(target[0]), float(target[1]), state.z), q))
        pre_low = clear(Pose((float(pre[0]), float(pre[1]), state.z), q))
        if not (reachable(grasp) and reachable(pre_low)):
            skipped += 1
            continue
        radial = geo.unit(target) if np.linalg.norm(target) > 1e-6 else d
        off_radial = np.degrees(np.arccos(min(1.0, abs(float(d @ radial)))))
        if off_radial > 90.0 - min_wrist_deg:
            skipped += 1
            continue
        return LatticePose(index, grasp, pre_low, d, entry), index, skipped


LATTICE_PORT = Port("LatticeGrasp", "The grasp lattice in progress (PlanGraspLattice's).")


def lattice_of(b: BlindBehaviour) -> LatticeGrasp | None:
    """The lattice on the behaviour's ``lattice`` port (None if there is none)."""
    return b.read_as("lattice", LatticeGrasp)


# --------------------------------------------------------------------------- decisions


@dataclass(frozen=True)
class PlanGraspLatticeParams:
    """Parameters of :class:`PlanGraspLattice`: the lattice's offsets."""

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


class PlanGraspLattice(BlindBehaviour):
    """The lattice of grasp poses about the centre estimate: the initial grasp first.

    SUCCESS with ``lattice`` written; FAILURE when the centre, approach or grasp
    height is missing.
    """

    NAME = "PlanGraspLattice"
    Params = PlanGraspLatticeParams
    INPUTS = {
        "center": Port("Point2", "Estimated object centre (x, y)."),
        "approach": Port("Vector2", "Initial approach direction (v2)."),
        "grasp_z": Port("float", "Grasp height (m)."),
    }
    OUTPUTS = {"lattice": LATTICE_PORT}

    def update(self) -> Status:
        """Build and write the lattice."""
        p = self.params
        try:
            center = geo.as_xy(self.read("center"))
            approach = geo.unit(self.read("approach"))
            z = float(self.read("grasp_z"))
        except (KeyError, ValueError, TypeError) as e:
            return self.fail(f"grasp needs a centre, approach and height ({e})")
        lattice = geo.grasp_lattice(
            (p.behind_min, p.behind_max, p.behind_steps),
            (p.side_min, p.side_max, p.side_steps),
            (p.yaw_min_deg, p.yaw_max_deg, p.yaw_steps),
        )
        self.write("lattice", LatticeGrasp(center, approach, z, lattice))
        return Status.SUCCESS


@dataclass(frozen=True)
class NextLatticePoseParams:
    """Parameters of :class:`NextLatticePose`."""

    max_attempts: int = param(
        8, "Close the jaws at most this many times (poses the arm cannot reach are skipped)."
    )
    tcp_depth: float = param(
        0.08,
        "Put the TCP (finger tips) this far past the centre estimate (m), so the object sits "
        "between the fingers; it also absorbs the estimate's bias towards the approach side.",
    )
    approach_distance: float = param(
        0.14, "Pre-grasp standoff before the centre along the approach (m)."
    )
    min_wrist_deg: float = param(
        0.0,
        "Skip poses whose approach is within this angle of perpendicular to the radial "
        "direction from the base (near a UR wrist singularity); 0 (default) disables: the "
        "arm itself refuses lines through the singularity, and such poses are skipped "
        "without counting, while the shoulder offset keeps the paper's lateral grasp in "
        "front of the robot some 15 deg clear of it.",
    )


class NextLatticePose(DrivesArm):
    """Take the next lattice pose the arm can reach; emit ``grasp_attempt``.

    SUCCESS with the pose in ``lattice``; FAILURE, quietly, when the object is
    held or the lattice (or ``max_attempts``) is spent: the end of the tree's loop.
    """

    NAME = "NextLatticePose"
    Params = NextLatticePoseParams
    NEEDS = ("arm",)
    OUTPUTS = {"lattice": LATTICE_PORT}

    def update(self) -> Status:
        """Pick the pose."""
        s = lattice_of(self)
        if s is None:
            return self.fail("no grasp lattice (PlanGraspLattice runs first)")
        if s.held:
            self.feedback_message = "holding the object"
            return Status.FAILURE
        p = self.params
        pose, index, skipped = next_lattice_pose(
            s,
            p.max_attempts,
            p.tcp_depth,
            p.approach_distance,
            p.min_wrist_deg,
            self.rig.arm.reachable,
            lambda q: self.clear_of_table(q, "grasp pose"),
        )
        s.skipped += skipped
        s.index, s.pose = index, pose
        if pose is None:
            self.feedback_message = "lattice spent"
            return Status.FAILURE
        e = pose.offset
        self.emit(
            EventKind.GRASP_ATTEMPT,
            f"grasp attempt {s.attempts} (lattice pose {pose.index + 1})",
            index=pose.index,
            pose=[*pose.grasp.position],
            offset=[e.behind, e.side, float(np.degrees(e.yaw))],
        )
        self.feedback_message = f"lattice pose {pose.index + 1}"
        return Status.SUCCESS


@dataclass(frozen=True)
class MinWidthParams:
    """Parameters of the grasp checks."""

    min_width: float = param(0.01, "A closed width below this means the jaws are empty (m).")


class CheckGraspClosed(BlindBehaviour):
    """Check, with the jaws closed, that they hold something; emit ``grasp_result`` if not."""

    NAME = "CheckGraspClosed"
    Params = MinWidthParams
    NEEDS = ("gripper",)

    def update(self) -> Status:
        """SUCCESS when the gripper detects a grasp wider than an empty one."""
        g = self.rig.gripper
        if holds_object(g, self.params.min_width):
            return Status.SUCCESS
        width = g.state().width
        self.emit(EventKind.GRASP_RESULT, "empty grasp", success=False, width=width)
        self.feedback_message = "empty grasp"
        return Status.FAILURE


class CheckGraspLifted(BlindBehaviour):
    """Check, after the lift, that the object came along; emit ``grasp_result``."""

    NAME = "CheckGraspLifted"
    Params = MinWidthParams
    NEEDS = ("gripper",)

    def update(self) -> Status:
        """SUCCESS when the gripper still holds it."""
        g = self.rig.gripper
        st = g.state()
        if holds_object(g, self.params.min_width):
            self.emit(EventKind.GRASP_RESULT, "object grasped", success=True, width=st.width)
            return Status.SUCCESS
        self.emit(
            EventKind.GRASP_RESULT, "object slipped while lifting", success=False, width=st.width
        )
        self.feedback_message = "object slipped while lifting"
        return Status.FAILURE


class BookGrasp(BlindBehaviour):
    """Record the grasp that held: the lattice's ``held`` (which ends the loop)."""

    NAME = "BookGrasp"
    OUTPUTS = {"lattice": LATTICE_PORT}

    def update(self) -> Status:
        """Mark the lattice held."""
        s = lattice_of(self)
        if s is None or s.pose is None:
            return self.fail("no lattice pose in progress")
        s.held = True
        self.feedback_message = f"grasped on lattice pose {s.index + 1}"
        return Status.SUCCESS


class SkipLatticePose(BlindBehaviour):
    """A pose refused on the way: it does not count, and the next starts with a rise."""

    NAME = "SkipLatticePose"
    OUTPUTS = {"lattice": LATTICE_PORT}

    def update(self) -> Status:
        """Count the pose as skipped."""
        s = lattice_of(self)
        if s is None or s.pose is None:
            return self.fail("no lattice pose in progress")
        s.skipped += 1
        s.from_probe = True
        return Status.SUCCESS


class GraspLatticeResult(BlindBehaviour):
    """The lattice's outcome: SUCCESS with the grasp's pose and attempts written, or FAILURE
    ("empty grasp after N attempts")."""

    NAME = "GraspLatticeResult"
    INPUTS = {"lattice": LATTICE_PORT}
    OUTPUTS = {
        "grasp_pose": Port("Pose", "The TCP pose of the successful grasp."),
        "grasp_attempts": Port("int", "How many poses were tried (skipped ones not counted)."),
    }

    def update(self) -> Status:
        """Write the outputs."""
        s = lattice_of(self)
        if s is None:
            return self.fail("no grasp lattice (PlanGraspLattice runs first)")
        self.write("grasp_attempts", s.attempts)
        if s.held and s.pose is not None:
            self.write("grasp_pose", s.pose.grasp)
            self.feedback_message = f"grasped on attempt {s.index + 1}"
            return Status.SUCCESS
        skipped = f" ({s.skipped} unreachable or refused poses skipped)" if s.skipped else ""
        return self.fail(f"empty grasp after {s.attempts} attempts{skipped}")


BEHAVIOURS = [
    PlanGraspLattice,
    NextLatticePose,
    CheckGraspClosed,
    CheckGraspLifted,
    BookGrasp,
    SkipLatticePose,
    GraspLatticeResult,
]
