"""Grasping: the initial lateral grasp and its lattice of alternatives (the drop: drop_in_bin).

Paper, "Grasping": the initial grasp has the jaws parallel to the table,
centred on the estimate, approaching along ``v2``; if it fails, a fixed
lattice of 2-D pose offsets (0-40 mm behind the centre, -45-45 mm sideways,
-30-30 degrees about the centre) is tried in sequence until a grasp is
detected, and the object is moved to the bin.

:class:`TryGraspLattice` is the name a tree uses; its work is the steps tree
``trees/steps/try_grasp_lattice.yaml`` of the steps in :mod:`behaviours.lattice_grasp`.
"""

from dataclasses import dataclass

from behaviours.drop_in_bin import DropInBin
from behaviours.drop_steps import BEHAVIOURS as DROP_STEPS
from behaviours.drop_upright import BEHAVIOURS as UPRIGHT_STEPS
from behaviours.lattice_grasp import BEHAVIOURS as LATTICE_STEPS
from behaviours.lattice_grasp import (
    GraspLatticeResult,
    MinWidthParams,
    NextLatticePoseParams,
    PlanGraspLattice,
    PlanGraspLatticeParams,
)
from behaviours.lattice_motions import BEHAVIOURS as LATTICE_MOTIONS
from behaviours.lattice_motions import (
    ApproachGraspParams,
    LatticeJawsParams,
    LiftGraspParams,
    ToPreGraspParams,
)
from bt_blind.behaviour import StepTree, param_of

__all__ = ["TryGraspLattice", "TryGraspLatticeParams", "BEHAVIOURS"]


@dataclass(frozen=True)
class TryGraspLatticeParams:
    """Parameters of :class:`TryGraspLattice` (each passed on to the step that uses it)."""

    behind_min: float = param_of(PlanGraspLatticeParams, "behind_min")
    behind_max: float = param_of(PlanGraspLatticeParams, "behind_max")
    behind_steps: int = param_of(PlanGraspLatticeParams, "behind_steps")
    side_min: float = param_of(PlanGraspLatticeParams, "side_min")
    side_max: float = param_of(PlanGraspLatticeParams, "side_max")
    side_steps: int = param_of(PlanGraspLatticeParams, "side_steps")
    yaw_min_deg: float = param_of(PlanGraspLatticeParams, "yaw_min_deg")
    yaw_max_deg: float = param_of(PlanGraspLatticeParams, "yaw_max_deg")
    yaw_steps: int = param_of(PlanGraspLatticeParams, "yaw_steps")
    max_attempts: int = param_of(NextLatticePoseParams, "max_attempts")
    tcp_depth: float = param_of(NextLatticePoseParams, "tcp_depth")
    min_wrist_deg: float = param_of(NextLatticePoseParams, "min_wrist_deg")
    approach_distance: float = param_of(NextLatticePoseParams, "approach_distance")
    approach_speed: float = param_of(ApproachGraspParams, "speed")
    transit_speed: float = param_of(ToPreGraspParams, "speed", "Speed of the other moves (m/s).")
    accel: float = param_of(ToPreGraspParams, "accel")
    clearance: float = param_of(ToPreGraspParams, "clearance")
    force: float = param_of(LatticeJawsParams, "force")
    min_width: float = param_of(MinWidthParams, "min_width")
    lift: float = param_of(LiftGraspParams, "lift")


class TryGraspLattice(StepTree):
    """The initial grasp along ``v2``, then the lattice of alternatives, until a grasp holds.

    Each attempt (a step each): to the pre-grasp (from the probe first up and
    over it high), open, approach along the (rotated) approach direction, close,
    check (gripper detection and width), lift, check again. A failed attempt
    opens and backs out along the approach, and the next lattice pose comes;
    poses the arm cannot take are skipped without counting, and so is one
    refused on the way. SUCCESS with the object lifted; FAILURE ("empty grasp
    after N attempts") when the lattice is spent.
    """

    NAME = "TryGraspLattice"
    Params = TryGraspLatticeParams
    NEEDS = ("arm", "gripper")
    STEPS = "steps/try_grasp_lattice"
    INPUTS = PlanGraspLattice.INPUTS
    OUTPUTS = GraspLatticeResult.OUTPUTS


#: The entry point ``grasp`` registers the lattice and the drop (its own module), and their
#: steps.
BEHAVIOURS = [
    TryGraspLattice,
    *LATTICE_STEPS,
    *LATTICE_MOTIONS,
    DropInBin,
    *DROP_STEPS,
    *UPRIGHT_STEPS,
]
