"""The upright carry's steps: swing about the base, then drop spots until one is placed.

Paper, "Grasping": the object is moved to the bin. With a lateral grasp the object
stays standing in the jaws: the arm swings about its base towards the basket, then
each drop spot (:func:`behaviours.basket.drop_spot`) is tried in turn, over it, at
rest, lowered until placed (:mod:`behaviours.drop_steps` has the plan, the tool-down
carry and the release).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from behaviours.basket import choose_drop, drop_spot, drop_turns
from behaviours.carry import (
    SPOT_TRIES,
    Basket,
    CarryState,
    DropOutcome,
    base_swing,
    lowering_leg,
    over_spot_legs,
    rest_legs,
    turned_about_z,
)
from behaviours.drop_steps import (
    BASKET_PORT,
    CARRY_PORT,
    CarryMotion,
    CarryMoveParams,
    carry_of,
    no_carry,
    upright_refused,
)
from behaviours.legs import TRANSIT_ACCEL, Leg, LegOutcome, LegRole, action_leg
from bt_blind.behaviour import BlindBehaviour, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Pose

__all__ = [
    "SwingToBasket",
    "NextDropSpot",
    "MoveOverSpot",
    "ZeroOverSpot",
    "LowerIntoBasket",
    "DropPlaced",
    "BEHAVIOURS",
]


@dataclass(frozen=True)
class SwingToBasketParams:
    """Parameters of :class:`SwingToBasket`."""

    joint_speed: float = param(1.0, "upright carry: base speed of the swing (rad/s).")
    joint_accel: float = param(1.5, "upright carry: base acceleration of the swing (rad/s^2).")


class SwingToBasket(CarryMotion):
    """Swing about the base (joint 1 only) towards the basket.

    Turning the base alone carries the whole arm round the vertical axis: the
    tool stays horizontal and keeps its angle to the radial direction, so the
    object stays upright and the wrist never nears the singularity the lateral
    grasp already kept clear of. Refused: FAILURE, and the tree carries tool-down.
    """

    NAME = "SwingToBasket"
    Params = SwingToBasketParams
    OUTPUTS = {"carry": CARRY_PORT}

    def legs(self, c: CarryState) -> list[Leg]:
        """One joint move."""
        p = self.params
        arm = self.rig.arm
        here = arm.tcp_pose()
        q1, quat, approach = base_swing(arm.joint_positions(), here, self.rig.workspace.basket_xy)
        c.quat = c.quat0 = quat
        c.approach_xy = c.approach0 = approach
        c.spot_tries, c.no_turn, c.turned, c.taken, c.outcome = 0, False, False, [], None
        return [Leg(here, p.joint_speed, p.joint_accel, guard=c.guard, label="swing", joints=q1)]

    def ended(self, r: LegOutcome, c: CarryState) -> Status:
        """A refused swing: the tree falls back on the tool-down carry."""
        if r is LegOutcome.ERROR:
            return upright_refused(self, self.runner.error)
        return super().ended(r, c)


@dataclass(frozen=True)
class NextDropSpotParams:
    """Parameters of :class:`NextDropSpot`."""

    hold_depth: float = param(
        0.035,
        "upright carry: the object sits about this far behind the TCP along the approach (m; "
        "the middle of the fingers); the "
        "drop puts the object, not the TCP, over the basket's centre.",
    )
    place_z: float = param(
        0.17,
        "upright carry: lower the TCP to this height over the basket before opening (m): the "
        "gripper body clears the basket's 10 cm walls and the object drops only a few cm.",
    )
    wall_margin: float = param(
        0.035,
        "upright carry: keep a dropped object's disc this far (m) inside the basket's outer "
        "size: the wall's thickness and 2.5 cm for where the object really sits in the jaws "
        "(a windex 1.3 cm deeper than hold_depth stood on the wall's top and tipped out).",
    )
    max_turn_deg: float = param(
        0.0,
        "upright carry: over the basket the tool may turn about the vertical by up to this "
        "much (deg): first to an approach along the basket's x or y axis (the one pointing "
        "further from the robot first; objects and fingers in line with the walls pack "
        "tighter), then not at all, then both ways in turn_step_deg steps; the first whose "
        "drop spot keeps clear of the objects binned before is taken. 0: never turn.",
    )
    turn_step_deg: float = param(30.0, "upright carry: step of those turns (deg).")


class NextDropSpot(BlindBehaviour):
    """The next drop spot in the basket, from how the last try ended.

    First (and after a refused turn, without turning; after a lowering that
    stopped on an object binned before, with that place marked taken, at most
    :data:`~behaviours.carry.SPOT_TRIES` more) the spot of
    :func:`behaviours.basket.drop_spot`: clear of the objects binned before, the
    opened fingers and the gripper body too, filling the basket from its far
    side. FAILURE, quietly, when the last try placed the object or the upright
    carry cannot go on: the end of the tree's loop (DropPlaced tells which).
    """

    NAME = "NextDropSpot"
    Params = NextDropSpotParams
    NEEDS = ("arm",)
    INPUTS = {"basket": BASKET_PORT}
    OUTPUTS = {"carry": CARRY_PORT}

    def update(self) -> Status:
        """Decide, and pick the spot."""
        c = carry_of(self)
        if c is None or c.approach0 is None:
            return no_carry(self)
        last = c.outcome
        if last is DropOutcome.TAKEN:
            c.spot_tries += 1
            c.taken.append(c.placed_here())
        elif last is DropOutcome.REFUSED_TURNED:
            self.emit(EventKind.INFO, f"turn over the basket refused ({c.error})")
            c.no_turn = True
        elif last is DropOutcome.REFUSED:
            upright_refused(self, c.error)
        if last in (DropOutcome.PLACED, DropOutcome.REFUSED, DropOutcome.LOST):
            self.feedback_message = last.value
            return Status.FAILURE
        c.outcome = None
        self._choose(c)
        return Status.SUCCESS

    def _choose(self, c: CarryState) -> None:
        p = self.params
        ws = self.rig.workspace
        basket = self.read("basket", None)
        placed = list(basket.placed) if isinstance(basket, Basket) else []
        place = min(max(p.place_z, float(ws.table_z) + 0.05), c.drop_z)
        turns = [0.0]
        if not c.no_turn:
            turns = drop_turns(c.approach0, ws.basket_xy, p.max_turn_deg, p.turn_step_deg)

        def quat_for(turn: float) -> tuple[float, ...]:
            return c.quat0 if turn == 0.0 else turned_about_z(c.quat0, math.radians(turn))[0]

        def reachable(turn: float, spot: np.ndarray, approach: np.ndarray) -> bool:
            drop = spot + approach * p.hold_depth
            q = quat_for(turn)
            return all(
                self.rig.arm.reachable(Pose((float(drop[0]), float(drop[1]), z), q))
                for z in (c.drop_z, place)
            )

        def spot_for(approach: np.ndarray) -> tuple[np.ndarray, float]:
            return drop_spot(
                ws.basket_xy,
                ws.basket_size,
                approach,
                c.radius,
                [*placed, *c.taken],
                hold_depth=p.hold_depth,
                gripper=c.footprint,
                wall_margin=p.wall_margin,
                fill=ws.basket_xy,  # radial from the robot's base, at the origin
                half=c.half,
            )

        choice = choose_drop(turns, c.approach0, reachable, spot_for)
        c.spot, c.approach_xy = choice.spot, choice.approach
        c.quat = quat_for(choice.turn)
        c.turned = float(c.approach_xy @ c.approach0) < 1.0 - 1e-6
        c.place = place
        if choice.gap < 0.0:
            self.emit(
                EventKind.INFO,
                f"basket crowded: the drop spot overlaps by {-choice.gap * 100:.1f} cm",
            )
        self.feedback_message = f"spot {c.spot_tries + 1}"


@dataclass(frozen=True)
class MoveOverSpotParams(CarryMoveParams):
    """Parameters of :class:`MoveOverSpot`."""

    hold_depth: float = param(
        0.035, "upright carry: the object sits about this far behind the TCP (m)."
    )
    turn_speed: float = param(
        0.2,
        "upright carry: speed (m/s) of the line over the basket when it turns the tool: a "
        "fast turn swings a heavy object out of the jaws.",
    )


class MoveOverSpot(CarryMotion):
    """Over the drop spot at the drop height (up to it first if lower), the object, not the
    TCP, over the spot. How it ended goes to the carry's outcome."""

    NAME = "MoveOverSpot"
    Params = MoveOverSpotParams
    OUTPUTS = {"carry": CARRY_PORT}

    def legs(self, c: CarryState) -> list[Leg]:
        """Rise if needed, one line over the spot."""
        p = self.params
        drop = c.spot + c.approach_xy * p.hold_depth
        over = Pose((float(drop[0]), float(drop[1]), c.drop_z), c.quat)
        c.over = over
        speed = min(p.speed, p.turn_speed) if c.turned else p.speed
        return over_spot_legs(self.rig.arm.tcp_pose(), over, p.speed, speed, p.accel, c.guard)

    def ended(self, r: LegOutcome, c: CarryState) -> Status:
        """Refused (turned or not) or lost: said in the outcome, FAILURE. Lost over the
        basket (on the way to another spot): it fell in, and the tree lets go as after a
        drop."""
        if r is LegOutcome.DONE:
            return Status.SUCCESS
        if r is LegOutcome.GUARDED and c.guard.over_basket:
            c.outcome = DropOutcome.PLACED
            self.feedback_message = "slipped out over the basket"
            return Status.FAILURE
        if r is LegOutcome.GUARDED:
            c.outcome = DropOutcome.LOST
            return self.fail("object lost in transit")
        leg = self.runner.current
        turned = c.turned and leg is not None and leg.role is LegRole.OVER_BASKET
        c.outcome = DropOutcome.REFUSED_TURNED if turned else DropOutcome.REFUSED
        c.error = self.runner.error
        self.feedback_message = c.outcome.value
        return Status.FAILURE


@dataclass(frozen=True)
class ZeroOverSpotParams:
    """Parameters of :class:`ZeroOverSpot`."""

    rest_samples: int = param(
        12,
        "upright carry: ticks of F/T readings at rest over the spot before the lowering; "
        "their mean is tared off and their spread sets its guard (0: place_force alone).",
    )


class ZeroOverSpot(CarryMotion):
    """At rest over the spot: settle, zero the F/T, read it at rest; from here on the grip's
    guard no longer counts missed detections (an object pressed onto one binned before
    loses finger contact for a while, and one that slips here is binned)."""

    NAME = "ZeroOverSpot"
    Params = ZeroOverSpotParams
    OUTPUTS = {"carry": CARRY_PORT}

    def legs(self, c: CarryState) -> list[Leg]:
        """The rest legs and the switch of the guard."""
        c.at_rest, legs = rest_legs(getattr(self.rig, "ft", None), self.params.rest_samples)

        def over_basket() -> None:
            c.guard.over_basket = True

        return [*legs, action_leg(over_basket, "over the spot")]

    def ended(self, r: LegOutcome, c: CarryState) -> Status:
        """The F/T not read at rest in time: refused (the tree carries tool-down)."""
        if r is LegOutcome.ERROR:
            c.outcome, c.error = DropOutcome.REFUSED, self.runner.error
            self.feedback_message = c.outcome.value
            return Status.FAILURE
        return super().ended(r, c)


@dataclass(frozen=True)
class LowerIntoBasketParams:
    """Parameters of :class:`LowerIntoBasket`."""

    place_speed: float = param(0.15, "upright carry: speed of the lowering into the basket (m/s).")
    accel: float = param(TRANSIT_ACCEL, "Carry acceleration (m/s^2).")
    place_force: float = param(
        6.0,
        "upright carry: the lowering stops where the held object meets something (a force "
        "this large on the wrist F/T, zeroed over the basket; N) -- an object binned before.",
    )
    guard_sigmas: float = param(
        6.0, "upright carry: the lowering's guard is at least this many rest spreads of force."
    )
    stack_tolerance: float = param(
        0.05,
        "upright carry: a lowering that stops this much above place_z (m) met an object "
        "binned before; that place is marked taken and the next spot is tried (three at "
        "most) before letting go there.",
    )


class LowerIntoBasket(CarryMotion):
    """Lower the object into the basket until placed; the outcome says where it stopped.

    PLACED when low (or resting on an object binned before once the spots are
    spent, or slipped out over the basket); TAKEN when it stopped high on an
    object binned before while other spots are left (FAILURE then).
    """

    NAME = "LowerIntoBasket"
    Params = LowerIntoBasketParams
    OUTPUTS = {"carry": CARRY_PORT}

    def legs(self, c: CarryState) -> list[Leg]:
        """One guarded line down."""
        p = self.params
        over = c.over if c.over is not None else self.rig.arm.tcp_pose()
        ft = getattr(self.rig, "ft", None)
        leg = lowering_leg(
            over,
            c.place,
            p.place_speed,
            p.accel,
            c.guard,
            ft,
            p.place_force,
            c.at_rest,
            p.guard_sigmas,
        )
        return [leg]

    def ended(self, r: LegOutcome, c: CarryState) -> Status:
        """Placed, or a place taken."""
        high = float(self.rig.arm.tcp_pose().xyz[2]) > c.place + self.params.stack_tolerance
        if r is not LegOutcome.DONE and not c.guard.lost and high and c.spot_tries < SPOT_TRIES:
            c.outcome = DropOutcome.TAKEN  # resting on an object binned before
            self.feedback_message = "place taken"
            return Status.FAILURE
        c.outcome = DropOutcome.PLACED
        return Status.SUCCESS


class DropPlaced(BlindBehaviour):
    """SUCCESS when the upright carry placed the object (its last try's outcome)."""

    NAME = "DropPlaced"
    INPUTS = {"carry": CARRY_PORT}

    def update(self) -> Status:
        """Read the outcome."""
        c = carry_of(self)
        if c is None:
            return no_carry(self)
        return Status.SUCCESS if c.outcome is DropOutcome.PLACED else Status.FAILURE


BEHAVIOURS = [SwingToBasket, NextDropSpot, MoveOverSpot, ZeroOverSpot, LowerIntoBasket, DropPlaced]
