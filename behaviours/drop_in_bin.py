"""The drop in the bin: carry the grasped object to the basket and let it go there.

Paper, "Grasping": the object is moved to the bin. :class:`DropInBin` carries it
upright (or tool-down), picks a drop spot clear of what is already in the
basket (:mod:`behaviours.basket`), lowers it in, opens, and checks the release
by what the gripper reports.
"""

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any, Literal

import numpy as np

from behaviours import geometry as geo
from behaviours.basket import GripperFootprint, Placed, choose_drop, drop_spot, drop_turns
from behaviours.legs import (
    TRANSIT_ACCEL,
    TRANSIT_SPEED,
    Leg,
    LegOutcome,
    LegRole,
    action_leg,
    gripper_idle,
    zeroed_at_rest,
)
from behaviours.motion import DrivesArm
from bt_blind.behaviour import Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Pose, rotation_matrix

__all__ = ["DropInBin", "DropInBinParams", "DropStage", "LostGrip"]


class DropStage(Enum):
    """Where a drop is: rising, carrying tool-down or upright, releasing over the basket."""

    RISE = "rise"
    TOOL_DOWN = "tool_down"
    UPRIGHT = "upright"
    RELEASE = "release"


def _turned_about_z(q: Any, angle: float) -> tuple[tuple[float, ...], np.ndarray]:
    """A tool orientation turned by ``angle`` (rad) about the vertical: quaternion, matrix."""
    c, s_ = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ rotation_matrix(q)
    return tuple(float(v) for v in geo.tool_quat(R[:, 2], R[:, 1])), R


def release_leg(gripper: Any, width: float, force: float, settle: float) -> Leg:
    """Open the jaws to ``width`` (m) and wait ``settle`` rig seconds once they stop."""
    return action_leg(
        lambda: gripper.move(width, force), "release", until=gripper_idle(gripper), dwell=settle
    )


def open_if_held(gripper: Any, force: float) -> Leg:
    """Open fully when partly opened jaws still touch the object (it leans on a finger),
    so that pulling back does not drag it along."""

    def still_held() -> None:
        if gripper.state().grasp_detected:
            gripper.move(gripper.max_width, force)

    return action_leg(still_held, "open fully if held", until=gripper_idle(gripper))


def pull_back(
    here: Pose, approach: np.ndarray, backoff: float, drop_z: float, speed: float, accel: float
) -> list[Leg]:
    """Back along the approach by ``backoff`` (m) at the release height, then up to ``drop_z``."""
    back = here.xyz[:2] - approach * backoff
    z = float(here.xyz[2])
    x, y = float(back[0]), float(back[1])
    return [
        Leg(here.with_position((x, y, z)), speed, accel, label="pull back"),
        Leg(here.with_position((x, y, max(z, drop_z))), speed, accel, label="rise"),
    ]


def carry_tool_down(
    here: Pose,
    basket_xy: tuple[float, float],
    high: float,
    drop_z: float,
    speed: float,
    accel: float,
    guard: Any,
) -> list[Leg]:
    """Pitch the tool down where it is, carry at ``high`` to the basket, lower to ``drop_z``.

    Pitching down in place about the jaw axis never meets the UR wrist
    singularity (tool axis parallel to the shoulder axes), whatever the
    lateral grasp's direction; the object then hangs from the fingers.
    """
    bx, by = basket_xy
    jaw = rotation_matrix(here.q)[:, 1]
    down = Pose(
        (float(here.xyz[0]), float(here.xyz[1]), max(high, float(here.xyz[2]))),
        tuple(float(v) for v in geo.tool_quat((0.0, 0.0, -1.0), jaw)),
    )
    top = float(down.xyz[2])
    return [
        Leg(down, speed, accel, guard=guard, label="tool down"),
        Leg(down.with_position((bx, by, top)), speed, accel, guard=guard, label="carry"),
        Leg(
            down.with_position((bx, by, drop_z)),
            speed,
            accel,
            guard=guard,
            label="over basket",
            role=LegRole.OVER_BASKET,
        ),
    ]


def base_swing(
    q: Any, here: Pose, basket_xy: tuple[float, float]
) -> tuple[np.ndarray, tuple[float, ...], np.ndarray]:
    """The joints after turning the base towards the basket, the tool's orientation and its
    approach (x, y) there."""
    q1 = np.asarray(q, dtype=float).copy()
    bx, by = basket_xy
    turn = math.atan2(by, bx) - math.atan2(float(here.xyz[1]), float(here.xyz[0]))
    turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
    q1[0] += turn
    quat, R = _turned_about_z(here.q, turn)
    return q1, quat, geo.unit(R[:2, 2])


def lower_into_basket(
    here: Pose,
    over: Pose,
    place_z: float,
    speeds: tuple[float, float, float, float],
    guard: Any,
    ft: Any,
    place_force: float,
    over_spot: Any,
    rest: tuple[int, float] = (0, 0.0),
) -> list[Leg]:
    """Up to ``over``'s height, over the spot, zero the F/T, lower to ``place_z`` until placed.

    ``speeds``: the move over the spot, the rise, the lowering (m/s) and the
    acceleration (m/s^2). The lowering also stops where the held object meets
    something (``place_force`` on the wrist F/T, zeroed over the spot: an
    object binned before). ``rest`` = (samples, sigmas): with samples > 0 the
    F/T is first read at rest that many ticks, their mean is tared off and the
    threshold is at least ``sigmas`` of their spread, so the sensor's own noise
    does not end the lowering at once (and the object fall from the carry
    height). ``over_spot`` is called when the arm is there.
    """
    over_speed, speed, place_speed, accel = speeds
    drop_z = float(over.xyz[2])
    legs = []
    if float(here.xyz[2]) < drop_z - 1e-3:
        up = here.with_position((here.xyz[0], here.xyz[1], drop_z))
        legs.append(Leg(up, speed, accel, guard=guard, label="rise"))
    legs.append(
        Leg(over, over_speed, accel, guard=guard, label="over basket", role=LegRole.OVER_BASKET)
    )
    lower_guard = guard
    if ft is not None:
        samples, sigmas = rest
        at_rest, zero = zeroed_at_rest(ft, samples)
        legs += zero

        def lower_guard() -> bool:
            return guard() or at_rest.any_exceeded(ft.samples(), place_force, sigmas)

    legs.append(action_leg(over_spot, "over the spot"))
    low = over.with_position((float(over.xyz[0]), float(over.xyz[1]), place_z))
    legs.append(
        Leg(
            low,
            place_speed,
            accel,
            guard=lower_guard,
            label="lower into basket",
            role=LegRole.LOWER_INTO_BASKET,
        )
    )
    return legs


#: Ticks in a row with the jaws closed past their empty width: the held object slipped out.
EMPTY_TICKS = 3

#: Other spots of the basket tried when the object comes to rest on one binned before.
SPOT_TRIES = 3


class LostGrip:
    """The carry's guard: True once the held object is lost (a callable for a :class:`Leg`).

    Jaws closing past ``min_width`` :data:`EMPTY_TICKS` ticks in a row: the object slipped
    out. The contact-based detection alone flickers in motion, so it must fail
    ``lost_ticks`` ticks in a row (and, with ``lost_closing``, the jaws must
    also have closed that much past ``width``, their width at the start).
    Once :attr:`over_basket` it is not consulted: a held object pressed onto
    one binned before loses finger contact for a while, and one that slips
    there is binned.
    """

    def __init__(
        self,
        gripper: Any,
        width: float,
        min_width: float,
        lost_ticks: int,
        lost_closing: float | None,
    ) -> None:
        """Watch ``gripper``, which holds the object at ``width`` (m)."""
        self.gripper = gripper
        self.width = width
        self.min_width = min_width
        self.lost_ticks = lost_ticks
        self.lost_closing = lost_closing
        self.misses = 0
        self.empty = 0
        self.over_basket = False
        self.lost = False

    def __call__(self) -> bool:
        """Whether the object is lost, from this tick's gripper state."""
        st = self.gripper.state()
        self.empty = self.empty + 1 if st.width <= self.min_width else 0
        if self.over_basket:
            self.misses = 0
        else:
            self.misses = 0 if st.grasp_detected else self.misses + 1
        missed = self.misses >= self.lost_ticks
        if missed and self.lost_closing is not None:
            missed = st.width < self.width - self.lost_closing
        self.lost = self.empty >= EMPTY_TICKS or missed
        return self.lost


@dataclass(frozen=True)
class DropInBinParams:
    """Parameters of :class:`DropInBin`."""

    lift: float = param(0.12, "First rise by this much (m), at least to carry_z.")
    carry_z: float = param(0.3, "Carry height of the TCP (m): room to pitch the tool down.")
    drop_z: float | None = param(None, "TCP height above the basket (m); default the workspace's.")
    speed: float = param(TRANSIT_SPEED, "Carry speed (m/s).")
    accel: float = param(TRANSIT_ACCEL, "Carry acceleration (m/s^2).")
    min_width: float = param(0.01, "A width below this means the jaws are empty (m).")
    force: float = param(40.0, "Force for opening (N).")
    settle: float = param(0.3, "Rig seconds to wait after opening before the check.")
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
    joint_speed: float = param(1.0, "upright carry: base speed of the swing (rad/s).")
    joint_accel: float = param(1.5, "upright carry: base acceleration of the swing (rad/s^2).")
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
    place_speed: float = param(0.15, "upright carry: speed of the lowering into the basket (m/s).")
    place_force: float = param(
        6.0,
        "upright carry: the lowering stops where the held object meets something (a force "
        "this large on the wrist F/T, zeroed over the basket; N) -- an object binned before.",
    )
    rest_samples: int = param(
        12,
        "upright carry: ticks of F/T readings at rest over the spot before the lowering; "
        "their mean is tared off and their spread sets its guard (0: place_force alone).",
    )
    guard_sigmas: float = param(
        6.0, "upright carry: the lowering's guard is at least this many rest spreads of force."
    )
    object_radius: float = param(
        0.055,
        "upright carry: least footprint radius (m) of a held object in the basket; the closed "
        "jaw width's half plus 5 mm when that is larger.",
    )
    wall_margin: float = param(
        0.035,
        "upright carry: keep a dropped object's disc this far (m) inside the basket's outer "
        "size: the wall's thickness and 2.5 cm for where the object really sits in the jaws "
        "(a windex 1.3 cm deeper than hold_depth stood on the wall's top and tipped out).",
    )
    stack_tolerance: float = param(
        0.05,
        "upright carry: a lowering that stops this much above place_z (m) met an object "
        "binned before; that place is marked taken and the next spot is tried (three at "
        "most) before letting go there.",
    )
    release_gap: float | None = param(
        None,
        "upright carry: open only this much (m) wider than the held object at the release, "
        "not fully, so the opened fingers need less room among the objects binned before; "
        "None opens fully.",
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
    turn_speed: float = param(
        0.2,
        "upright carry: speed (m/s) of the line over the basket when it turns the tool: a "
        "fast turn swings a heavy object out of the jaws.",
    )
    backoff: float = param(
        0.12,
        "upright carry: after opening, pull the fingers back along the approach this far (m) "
        "before rising, so nothing of the object (a bottle's overhanging head) rests on them.",
    )


class DropInBin(DrivesArm):
    """Carry the grasped object to the basket, release it, confirm it left the gripper.

    Paper: "until a successful grasp is detected -- and then the object is
    moved to a bin". FAILURE "object lost in transit" if the grasp is lost on
    the way; FAILURE if the object is still held after opening.
    """

    NAME = "DropInBin"
    Params = DropInBinParams
    NEEDS = ("arm", "gripper")
    INPUTS = {
        "grasp_depth": Port(
            "float",
            "Optional: the held object's size along the grasp's approach (m; GraspResult's, from the fitted outline). "
            "With it the object's footprint in the basket is a rectangle (this by the jaw "
            "width), not a disc.",
        ),
    }

    def setup(self, **kwargs: Any) -> None:
        """A new run: the basket is empty."""
        super().setup(**kwargs)
        self._placed: list[Placed] = []

    def initialise(self) -> None:
        """Plan: rise, carry to the basket (guarded by the grasp), open, settle."""
        p = self.params
        if not hasattr(self, "_placed"):
            self._placed = []
        ws = self.rig.workspace
        g = self.rig.gripper
        here = self.rig.arm.tcp_pose()
        self.drop_z = p.drop_z if p.drop_z is not None else ws.basket_drop_z
        self.high = max(float(here.xyz[2]) + p.lift, self.drop_z, p.carry_z)
        width = float(g.state().width)
        self.guard = LostGrip(g, width, p.min_width, p.lost_ticks, p.lost_closing)
        self.radius = max(p.object_radius, width / 2.0 + 0.005)
        depth = self.read("grasp_depth", None)
        self.half: tuple[float, float] | None = None
        if depth is not None and float(depth) > 0.0:
            self.half = (float(depth) / 2.0 + 0.005, width / 2.0 + 0.005)
        full = GripperFootprint()
        self.open_width = float(g.max_width)
        self.footprint = full
        if p.release_gap is not None:
            self.open_width = min(self.open_width, width + p.release_gap)
            finger = full.finger_half - float(g.max_width) / 2.0  # a finger's thickness
            self.footprint = replace(full, finger_half=self.open_width / 2.0 + finger)
        rise = Leg(
            here.with_position((here.xyz[0], here.xyz[1], self.high)),
            p.speed,
            p.accel,
            guard=self.guard,
            label="rise",
        )
        # A grasp from above (the tool already points down) has nothing to keep upright.
        from_above = float(rotation_matrix(here.q)[2, 2]) < -0.7
        if p.carry == "upright" and not from_above:
            self.stage = DropStage.RISE
            self.runner = self.run_legs([rise])
        else:
            self.stage = DropStage.TOOL_DOWN
            self.runner = self.run_legs([rise, *self._tool_down_legs()])

    def _release(self, width: float | None = None) -> Leg:
        g = self.rig.gripper
        w = float(g.max_width) if width is None else width
        return release_leg(g, w, self.params.force, self.params.settle)

    def _tool_down_legs(self) -> list[Leg]:
        """Pitch the tool down where it is, carry high to the basket, lower, release."""
        p = self.params
        here = self.rig.arm.tcp_pose()
        carry = carry_tool_down(
            here, self.rig.workspace.basket_xy, self.high, self.drop_z, p.speed, p.accel, self.guard
        )
        return [*carry, self._release()]

    def _upright_legs(self) -> list[Leg]:
        """Swing about the base (joint 1 only) towards the basket, then a line over it.

        Turning the base alone carries the whole arm round the vertical axis:
        the tool stays horizontal and keeps its angle to the radial direction,
        so the object stays upright and the wrist never nears the singularity
        the lateral grasp already kept clear of.
        """
        p = self.params
        arm = self.rig.arm
        here = arm.tcp_pose()
        q1, quat, approach = base_swing(arm.joint_positions(), here, self.rig.workspace.basket_xy)
        self.quat = self.quat0 = quat
        self.approach_xy = self.approach0 = approach
        self.spot_tries = 0
        self.no_turn = False
        self.turned = False
        self.taken: list[Placed] = []
        return [
            Leg(here, p.joint_speed, p.joint_accel, guard=self.guard, label="swing", joints=q1),
            *self._spot_legs(),
        ]

    def _spot_legs(self) -> list[Leg]:
        """Over the next drop spot in the basket (high), zero the F/T, lower until placed.

        The spot (:func:`behaviours.basket.drop_spot`) keeps the object, the
        opened fingers and the gripper body clear of the objects binned before
        and of places a lowering found taken, filling the basket from its far
        side.
        """
        p = self.params
        ws = self.rig.workspace
        place = min(max(p.place_z, float(ws.table_z) + 0.05), self.drop_z)
        turns = [0.0]
        if not self.no_turn:
            turns = drop_turns(self.approach0, ws.basket_xy, p.max_turn_deg, p.turn_step_deg)

        def quat_for(turn: float) -> tuple[float, ...]:
            return self.quat0 if turn == 0.0 else _turned_about_z(self.quat0, math.radians(turn))[0]

        def reachable(turn: float, spot: np.ndarray, approach: np.ndarray) -> bool:
            drop = spot + approach * p.hold_depth
            q = quat_for(turn)
            return all(
                self.rig.arm.reachable(Pose((float(drop[0]), float(drop[1]), z), q))
                for z in (self.drop_z, place)
            )

        def spot_for(approach: np.ndarray) -> tuple[np.ndarray, float]:
            return drop_spot(
                ws.basket_xy,
                ws.basket_size,
                approach,
                self.radius,
                [*self._placed, *self.taken],
                hold_depth=p.hold_depth,
                gripper=self.footprint,
                wall_margin=p.wall_margin,
                fill=ws.basket_xy,  # radial from the robot's base, at the origin
                half=self.half,
            )

        choice = choose_drop(turns, self.approach0, reachable, spot_for)
        gap, self.spot, self.approach_xy = choice.gap, choice.spot, choice.approach
        self.quat = quat_for(choice.turn)
        self.turned = float(self.approach_xy @ self.approach0) < 1.0 - 1e-6
        if gap < 0.0:
            self.emit(
                EventKind.INFO, f"basket crowded: the drop spot overlaps by {-gap * 100:.1f} cm"
            )
        drop = self.spot + self.approach_xy * p.hold_depth
        self.place = place
        speed = min(p.speed, p.turn_speed) if self.turned else p.speed

        def over_spot() -> None:
            self.guard.over_basket = True

        return lower_into_basket(
            self.rig.arm.tcp_pose(),
            Pose((float(drop[0]), float(drop[1]), self.drop_z), self.quat),
            place,
            (speed, p.speed, p.place_speed, p.accel),
            self.guard,
            getattr(self.rig, "ft", None),
            p.place_force,
            over_spot,
            (p.rest_samples, p.guard_sigmas),
        )

    def _here_placed(self) -> Placed:
        """The held object as placed at the current drop spot (disc or rectangle)."""
        axis = None
        if self.half is not None:
            axis = (float(self.approach_xy[0]), float(self.approach_xy[1]))
        return Placed((float(self.spot[0]), float(self.spot[1])), self.radius, self.half, axis)

    def _release_legs(self) -> list[Leg]:
        """Open where the lowering ended, pull the fingers back along the approach, rise."""
        p = self.params
        g = self.rig.gripper
        here = self.rig.arm.tcp_pose()
        legs = [self._release(self.open_width)]
        if self.open_width < float(g.max_width):
            legs.append(open_if_held(g, p.force))
        return [*legs, *pull_back(here, self.approach_xy, p.backoff, self.drop_z, p.speed, p.accel)]

    def update(self) -> Status:
        """Run the carry; check the release."""
        r = self.runner.poll()
        if r is LegOutcome.RUNNING:
            return Status.RUNNING
        if (
            self.stage is DropStage.UPRIGHT
            and r in (LegOutcome.GUARDED, LegOutcome.ERROR)
            and not self.guard.lost
            and self.runner.current is not None
            and self.runner.current.role is LegRole.LOWER_INTO_BASKET
            and float(self.rig.arm.tcp_pose().xyz[2]) > self.place + self.params.stack_tolerance
            and self.spot_tries < SPOT_TRIES
        ):
            # Resting on an object binned before: mark the place taken, try another spot.
            self.spot_tries += 1
            self.taken.append(self._here_placed())
            self.runner = self.run_legs(self._spot_legs())
            return Status.RUNNING
        if self.stage is DropStage.UPRIGHT and (
            r is LegOutcome.DONE
            or (
                r is LegOutcome.GUARDED
                and not self.guard.lost
                and self.runner.guard_leg is not None
                and self.runner.guard_leg.role is LegRole.LOWER_INTO_BASKET
            )
            or (
                r is LegOutcome.ERROR
                and self.runner.current is not None
                and self.runner.current.role is LegRole.LOWER_INTO_BASKET
            )
        ):
            # Over the basket, low (or resting on an object binned before): let go.
            self.stage = DropStage.RELEASE
            self.runner = self.run_legs(self._release_legs())
            return Status.RUNNING
        if r is LegOutcome.GUARDED and self.stage is DropStage.UPRIGHT and self.guard.over_basket:
            # Slipped out over the basket: it fell in. Open and check as after a drop.
            self.stage = DropStage.RELEASE
            self.runner = self.run_legs(self._release_legs())
            return Status.RUNNING
        if r is LegOutcome.GUARDED:
            return self.fail("object lost in transit")
        if r is LegOutcome.DONE and self.stage is DropStage.RISE:
            self.stage = DropStage.UPRIGHT
            self.runner = self.run_legs(self._upright_legs())
            return Status.RUNNING
        if (
            r is LegOutcome.ERROR
            and self.stage is DropStage.UPRIGHT
            and self.turned
            and self.runner.current is not None
            and self.runner.current.role is LegRole.OVER_BASKET
        ):
            # The line that turns the tool was refused (a singularity on the way): the
            # drop spot for the grasp's own approach instead.
            self.emit(EventKind.INFO, f"turn over the basket refused ({self.runner.error})")
            self.no_turn = True
            self.runner = self.run_legs(self._spot_legs())
            return Status.RUNNING
        if r is LegOutcome.ERROR and self.stage is DropStage.UPRIGHT:
            # The swing or the line over the basket was refused: carry tool-down instead.
            self.emit(
                EventKind.INFO, f"upright carry refused ({self.runner.error}); carrying tool-down"
            )
            self.stage = DropStage.TOOL_DOWN
            self.runner = self.run_legs(self._tool_down_legs())
            return Status.RUNNING
        released = self.stage is DropStage.RELEASE and not self.rig.gripper.state().grasp_detected
        if r is LegOutcome.ERROR and not released:
            return self.fail(f"carry to the basket: {self.runner.error}")
        if self.rig.gripper.state().grasp_detected:
            return self.fail("the object did not leave the gripper")
        if self.stage is DropStage.RELEASE and hasattr(self, "spot"):
            self._placed.append(self._here_placed())
        self.emit(EventKind.OBJECT_BINNED, "object released over the basket")
        if r is LegOutcome.ERROR:
            # The jaws opened over the basket and hold nothing: the object was let go
            # there; what failed is the way out (a finger caught on a wall, say).
            self.emit(EventKind.INFO, f"after the release: {self.runner.error}")
        self.feedback_message = "object in the basket"
        return Status.SUCCESS
