"""The drop in the bin as steps: plan the carry, rise, swing, pick a spot, lower, let go.

Paper, "Grasping": the object is moved to the bin. ``trees/steps/drop_in_bin.yaml``
writes the carry as a tree of the steps here; a tree names it ``DropInBin``
(:mod:`behaviours.drop_in_bin`). The upright carry swings the arm about its base,
tries drop spots clear of what the basket holds (:mod:`behaviours.basket`) and
lowers the object in; where the swing or the line over the basket is refused,
the tree falls back on the tool-down carry. The steps share a
:class:`~behaviours.carry.CarryState`; what the run has binned is a
:class:`~behaviours.carry.Basket` on the blackboard.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from behaviours.basket import GripperFootprint
from behaviours.carry import (
    Basket,
    CarryState,
    LostGrip,
    carry_tool_down,
    open_if_held,
    pull_back,
    release_leg,
)
from behaviours.legs import (
    TRANSIT_ACCEL,
    TRANSIT_SPEED,
    Leg,
    LegOutcome,
)
from behaviours.motion import MovingBehaviour
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import rotation_matrix

__all__ = [
    "PlanCarry",
    "RiseWithObject",
    "CarryUpright",
    "StillHolding",
    "CarryToolDown",
    "ReleaseInBasket",
    "CheckReleased",
    "BEHAVIOURS",
]

CARRY_PORT = Port("CarryState", "The carry in progress (PlanCarry's).")
BASKET_PORT = Port("Basket", "What the run has binned so far.", key="/basket")


def carry_of(b: BlindBehaviour) -> CarryState | None:
    """The carry on the behaviour's ``carry`` port (None if there is none)."""
    return b.read_as("carry", CarryState)


def upright_refused(b: BlindBehaviour, error: str | None) -> Status:
    """FAILURE the tree recovers from by carrying tool-down, said in an ``info`` event."""
    b.emit(EventKind.INFO, f"upright carry refused ({error}); carrying tool-down")
    b.feedback_message = "upright carry refused"
    return Status.FAILURE


def no_carry(b: BlindBehaviour) -> Status:
    """FAILURE: the tree runs a carry step before PlanCarry."""
    return b.fail("no carry planned (PlanCarry runs first)")


@dataclass(frozen=True)
class CarryMoveParams:
    """Speeds of a carry motion."""

    speed: float = param(TRANSIT_SPEED, "Carry speed (m/s).")
    accel: float = param(TRANSIT_ACCEL, "Carry acceleration (m/s^2).")


class CarryMotion(MovingBehaviour):
    """A carry step that runs legs for the carry in progress; :meth:`ended` reads how they
    ended."""

    NEEDS = ("arm", "gripper")
    INPUTS = {"carry": CARRY_PORT}

    def plan(self) -> list[Leg] | str:
        """This step's legs for the carry."""
        self.carry = carry_of(self)
        if self.carry is None:
            return "no carry planned (PlanCarry runs first)"
        return self.legs(self.carry)

    def legs(self, c: CarryState) -> list[Leg]:
        """The legs of this step."""
        raise NotImplementedError

    def on_done(self) -> Status:
        """The legs are done."""
        return self.ended(LegOutcome.DONE, self.carry)

    def on_guarded(self) -> Status:
        """The grip's guard (or the lowering's F/T) fired."""
        return self.ended(LegOutcome.GUARDED, self.carry)

    def on_error(self) -> Status:
        """A leg could not run."""
        return self.ended(LegOutcome.ERROR, self.carry)

    def ended(self, r: LegOutcome, c: CarryState) -> Status:
        """SUCCESS when done; the object lost or a leg refused: FAILURE with the reason."""
        if r is LegOutcome.DONE:
            return Status.SUCCESS
        if r is LegOutcome.GUARDED:
            return self.fail("object lost in transit")
        return self.fail(f"carry to the basket: {self.runner.error}")


# --------------------------------------------------------------------------- the plan


@dataclass(frozen=True)
class PlanCarryParams:
    """Parameters of :class:`PlanCarry`."""

    lift: float = param(0.12, "First rise by this much (m), at least to carry_z.")
    carry_z: float = param(0.3, "Carry height of the TCP (m): room to pitch the tool down.")
    drop_z: float | None = param(None, "TCP height above the basket (m); default the workspace's.")
    min_width: float = param(0.01, "A width below this means the jaws are empty (m).")
    lost_ticks: int = param(
        25, "Ticks in a row without grasp detection that mean the object was lost."
    )
    lost_closing: float | None = param(
        None,
        "If set: missing grasp detection means lost only once the jaws have also closed this "
        "much (m) past their width at the start of the carry (a force-controlled grip closes "
        "on an object that slips out); a heavy block swung fast loses finger contact for a "
        "while but stays between the jaws. None: the detection alone.",
    )
    carry: Literal["upright", "tool_down"] = param(
        "upright",
        "upright: keep the lateral grasp's orientation and swing the arm about its base to the "
        "basket, so the object stays standing in the jaws; tool_down: pitch the tool down "
        "first (the object then hangs from the fingers, which a diagonal grasp may not hold).",
    )
    object_radius: float = param(
        0.055,
        "upright carry: least footprint radius (m) of a held object in the basket; the closed "
        "jaw width's half plus 5 mm when that is larger.",
    )
    release_gap: float | None = param(
        None,
        "upright carry: open only this much (m) wider than the held object at the release, "
        "not fully, so the opened fingers need less room among the objects binned before; "
        "None opens fully.",
    )


class PlanCarry(BlindBehaviour):
    """Plan the carry of the held object: its guard, heights and footprint, and whether it
    goes upright (a lateral grasp) or tool-down (a grasp from above, or by the param)."""

    NAME = "PlanCarry"
    Params = PlanCarryParams
    NEEDS = ("arm", "gripper")
    INPUTS = {
        "grasp_depth": Port(
            "float",
            "Optional: the held object's size along the grasp's approach (m; GraspResult's, "
            "from the fitted outline). With it the object's footprint in the basket is a "
            "rectangle (this by the jaw width), not a disc.",
        ),
    }
    OUTPUTS = {"carry": CARRY_PORT, "basket": BASKET_PORT}

    def update(self) -> Status:
        """Write the carry (and an empty basket on the first drop of the run)."""
        p = self.params
        ws = self.rig.workspace
        g = self.rig.gripper
        here = self.rig.arm.tcp_pose()
        drop_z = p.drop_z if p.drop_z is not None else ws.basket_drop_z
        high = max(float(here.xyz[2]) + p.lift, drop_z, p.carry_z)
        width = float(g.state().width)
        guard = LostGrip(g, width, p.min_width, p.lost_ticks, p.lost_closing)
        radius = max(p.object_radius, width / 2.0 + 0.005)
        depth = self.read("grasp_depth", None)
        half = None
        if depth is not None and float(depth) > 0.0:
            half = (float(depth) / 2.0 + 0.005, width / 2.0 + 0.005)
        full = GripperFootprint()
        open_width, footprint = float(g.max_width), full
        if p.release_gap is not None:
            open_width = min(open_width, width + p.release_gap)
            finger = full.finger_half - float(g.max_width) / 2.0  # a finger's thickness
            footprint = replace(full, finger_half=open_width / 2.0 + finger)
        # A grasp from above (the tool already points down) has nothing to keep upright.
        from_above = float(rotation_matrix(here.q)[2, 2]) < -0.7
        upright = p.carry == "upright" and not from_above
        self.write(
            "carry",
            CarryState(guard, drop_z, high, radius, half, open_width, footprint, upright),
        )
        if not isinstance(self.read("basket", None), Basket):
            self.write("basket", Basket())
        return Status.SUCCESS


class RiseWithObject(CarryMotion):
    """Straight up to the carry height, guarded by the grip."""

    NAME = "RiseWithObject"
    Params = CarryMoveParams

    def legs(self, c: CarryState) -> list[Leg]:
        """One line up."""
        here = self.rig.arm.tcp_pose()
        up = here.with_position((here.xyz[0], here.xyz[1], c.high))
        return [Leg(up, self.params.speed, self.params.accel, guard=c.guard, label="rise")]


class CarryUpright(BlindBehaviour):
    """SUCCESS when the carry goes upright (PlanCarry's choice), FAILURE for tool-down."""

    NAME = "CarryUpright"
    INPUTS = {"carry": CARRY_PORT}

    def update(self) -> Status:
        """Read the plan."""
        c = carry_of(self)
        if c is None:
            return no_carry(self)
        return Status.SUCCESS if c.upright else Status.FAILURE


class StillHolding(BlindBehaviour):
    """SUCCESS while the carry's guard has not lost the object."""

    NAME = "StillHolding"
    INPUTS = {"carry": CARRY_PORT}

    def update(self) -> Status:
        """Read the guard."""
        c = carry_of(self)
        if c is None:
            return no_carry(self)
        return Status.FAILURE if c.guard.lost else Status.SUCCESS


# --------------------------------------------------------------------------- tool-down


class CarryToolDown(CarryMotion):
    """Pitch the tool down where it is, carry at the carry height to the basket, lower to
    the drop height (the object then hangs from the fingers)."""

    NAME = "CarryToolDown"
    Params = CarryMoveParams

    def legs(self, c: CarryState) -> list[Leg]:
        """Three guarded lines."""
        p = self.params
        here = self.rig.arm.tcp_pose()
        c.upright = False
        basket = self.rig.workspace.basket_xy
        return carry_tool_down(here, basket, c.high, c.drop_z, p.speed, p.accel, c.guard)


# --------------------------------------------------------------------------- the release


@dataclass(frozen=True)
class ReleaseInBasketParams(CarryMoveParams):
    """Parameters of :class:`ReleaseInBasket`."""

    force: float = param(40.0, "Force for opening (N).")
    settle: float = param(0.3, "Rig seconds to wait after opening before the check.")
    backoff: float = param(
        0.12,
        "upright carry: after opening, pull the fingers back along the approach this far (m) "
        "before rising, so nothing of the object (a bottle's overhanging head) rests on them.",
    )


class ReleaseInBasket(CarryMotion):
    """Let go: the tool-down carry opens fully; the upright one opens to the release width,
    fully if the object still leans on a finger, and pulls the fingers back and up."""

    NAME = "ReleaseInBasket"
    Params = ReleaseInBasketParams

    def legs(self, c: CarryState) -> list[Leg]:
        """Open (and pull back)."""
        p = self.params
        g = self.rig.gripper
        if not c.upright:
            return [release_leg(g, float(g.max_width), p.force, p.settle)]
        here = self.rig.arm.tcp_pose()
        legs = [release_leg(g, c.open_width, p.force, p.settle)]
        if c.open_width < float(g.max_width):
            legs.append(open_if_held(g, p.force))
        return [*legs, *pull_back(here, c.approach_xy, p.backoff, c.drop_z, p.speed, p.accel)]

    def ended(self, r: LegOutcome, c: CarryState) -> Status:
        """After an upright release the jaws may hold nothing while the way out failed
        (a finger caught on a wall): the object was let go there."""
        if r is LegOutcome.ERROR and c.upright and not self.rig.gripper.state().grasp_detected:
            c.release_error = self.runner.error  # said once the object is binned
            return Status.SUCCESS
        return super().ended(r, c)


class CheckReleased(BlindBehaviour):
    """Check that the object left the gripper; then it is in the basket (``object_binned``)."""

    NAME = "CheckReleased"
    NEEDS = ("gripper",)
    INPUTS = {"carry": CARRY_PORT}
    OUTPUTS = {"basket": BASKET_PORT}

    def update(self) -> Status:
        """SUCCESS when the gripper holds nothing."""
        c = carry_of(self)
        if c is None:
            return no_carry(self)
        if self.rig.gripper.state().grasp_detected:
            return self.fail("the object did not leave the gripper")
        basket = self.read("basket", None)
        if c.upright and c.spot is not None and isinstance(basket, Basket):
            basket.placed.append(c.placed_here())
        self.emit(EventKind.OBJECT_BINNED, "object released over the basket")
        if c.release_error is not None:
            self.emit(EventKind.INFO, f"after the release: {c.release_error}")
        self.feedback_message = "object in the basket"
        return Status.SUCCESS


BEHAVIOURS = [
    PlanCarry,
    RiseWithObject,
    CarryUpright,
    StillHolding,
    CarryToolDown,
    ReleaseInBasket,
    CheckReleased,
]
