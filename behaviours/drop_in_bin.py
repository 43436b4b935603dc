"""The drop in the bin: carry the grasped object to the basket and let it go there.

Paper, "Grasping": the object is moved to the bin. :class:`DropInBin` is the name a
tree uses; its work is the steps tree ``trees/steps/drop_in_bin.yaml`` of the steps in
:mod:`behaviours.drop_steps`: it carries the object upright (or tool-down), picks a
drop spot clear of what is already in the basket (:mod:`behaviours.basket`), lowers
it in, opens, and checks the release by what the gripper reports. The legs, the
carry's guard and its state are :mod:`behaviours.carry`.
"""

from dataclasses import dataclass
from typing import Literal

from behaviours.carry import EMPTY_TICKS, SPOT_TRIES, LostGrip
from behaviours.drop_steps import (
    CarryMoveParams,
    CheckReleased,
    PlanCarry,
    PlanCarryParams,
    ReleaseInBasketParams,
)
from behaviours.drop_upright import (
    LowerIntoBasketParams,
    MoveOverSpotParams,
    NextDropSpotParams,
    SwingToBasketParams,
    ZeroOverSpotParams,
)
from bt_blind.behaviour import StepTree, param_of

__all__ = ["DropInBin", "DropInBinParams", "LostGrip", "EMPTY_TICKS", "SPOT_TRIES"]


@dataclass(frozen=True)
class DropInBinParams:
    """Parameters of :class:`DropInBin` (each passed on to the steps that use it)."""

    lift: float = param_of(PlanCarryParams, "lift")
    carry_z: float = param_of(PlanCarryParams, "carry_z")
    drop_z: float | None = param_of(PlanCarryParams, "drop_z")
    speed: float = param_of(CarryMoveParams, "speed")
    accel: float = param_of(CarryMoveParams, "accel")
    min_width: float = param_of(PlanCarryParams, "min_width")
    force: float = param_of(ReleaseInBasketParams, "force")
    settle: float = param_of(ReleaseInBasketParams, "settle")
    lost_ticks: int = param_of(PlanCarryParams, "lost_ticks")
    lost_closing: float | None = param_of(PlanCarryParams, "lost_closing")
    carry: Literal["upright", "tool_down"] = param_of(PlanCarryParams, "carry")
    joint_speed: float = param_of(SwingToBasketParams, "joint_speed")
    joint_accel: float = param_of(SwingToBasketParams, "joint_accel")
    hold_depth: float = param_of(NextDropSpotParams, "hold_depth")
    place_z: float = param_of(NextDropSpotParams, "place_z")
    place_speed: float = param_of(LowerIntoBasketParams, "place_speed")
    place_force: float = param_of(LowerIntoBasketParams, "place_force")
    rest_samples: int = param_of(ZeroOverSpotParams, "rest_samples")
    guard_sigmas: float = param_of(LowerIntoBasketParams, "guard_sigmas")
    object_radius: float = param_of(PlanCarryParams, "object_radius")
    wall_margin: float = param_of(NextDropSpotParams, "wall_margin")
    stack_tolerance: float = param_of(LowerIntoBasketParams, "stack_tolerance")
    release_gap: float | None = param_of(PlanCarryParams, "release_gap")
    max_turn_deg: float = param_of(NextDropSpotParams, "max_turn_deg")
    turn_step_deg: float = param_of(NextDropSpotParams, "turn_step_deg")
    turn_speed: float = param_of(MoveOverSpotParams, "turn_speed")
    backoff: float = param_of(ReleaseInBasketParams, "backoff")


class DropInBin(StepTree):
    """Carry the grasped object to the basket, release it, confirm it left the gripper.

    Paper: "until a successful grasp is detected -- and then the object is
    moved to a bin". Made of steps: plan the carry, rise; upright (a lateral
    grasp): swing about the base, then up to ``SPOT_TRIES`` + 1 drop spots (one
    that a lowering finds taken by an object binned before is marked and the
    next is tried; a refused turn over the basket is tried without turning); a
    refused swing or line falls back on the tool-down carry; then open and check.
    FAILURE "object lost in transit" if the grasp is lost on the way; FAILURE if
    the object is still held after opening.
    """

    NAME = "DropInBin"
    Params = DropInBinParams
    NEEDS = ("arm", "gripper")
    STEPS = "steps/drop_in_bin"
    INPUTS = PlanCarry.INPUTS
    OUTPUTS = CheckReleased.OUTPUTS
