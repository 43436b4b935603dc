"""The carry to the basket: its legs, its guard and its state, for the steps of DropInBin.

Pure leg builders (:func:`carry_tool_down`, :func:`base_swing`, :func:`over_spot_legs`,
:func:`lowering_leg`, :func:`pull_back`, ...), the carry's guard :class:`LostGrip`, and
the typed blackboard values the steps share: :class:`CarryState` (one carry) and
:class:`Basket` (what the run has binned so far).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours.basket import GripperFootprint, Placed
from behaviours.force_watch import RestForce
from behaviours.legs import Leg, LegRole, action_leg, gripper_idle, jaws_leg, zeroed_at_rest
from hardware.interfaces import Pose, rotation_matrix

__all__ = [
    "EMPTY_TICKS",
    "SPOT_TRIES",
    "LostGrip",
    "DropOutcome",
    "CarryState",
    "Basket",
    "release_leg",
    "open_if_held",
    "pull_back",
    "carry_tool_down",
    "base_swing",
    "turned_about_z",
    "over_spot_legs",
    "lowering_leg",
]


def turned_about_z(q: Any, angle: float) -> tuple[tuple[float, ...], np.ndarray]:
    """A tool orientation turned by ``angle`` (rad) about the vertical: quaternion, matrix."""
    c, s_ = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ rotation_matrix(q)
    return tuple(float(v) for v in geo.tool_quat(R[:, 2], R[:, 1])), R


def release_leg(gripper: Any, width: float, force: float, settle: float) -> Leg:
    """Open the jaws to ``width`` (m) and wait ``settle`` rig seconds once they stop."""
    return jaws_leg(gripper, width, force, "release", dwell=settle)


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
    quat, R = turned_about_z(here.q, turn)
    return q1, quat, geo.unit(R[:2, 2])


def over_spot_legs(
    here: Pose, over: Pose, speed: float, over_speed: float, accel: float, guard: Any
) -> list[Leg]:
    """Up to ``over``'s height (if lower), then the line over the drop spot (guarded by the
    grip: the object may slip out on the way)."""
    drop_z = float(over.xyz[2])
    legs = []
    if float(here.xyz[2]) < drop_z - 1e-3:
        up = here.with_position((here.xyz[0], here.xyz[1], drop_z))
        legs.append(Leg(up, speed, accel, guard=guard, label="rise"))
    legs.append(
        Leg(over, over_speed, accel, guard=guard, label="over basket", role=LegRole.OVER_BASKET)
    )
    return legs


def rest_legs(ft: Any, samples: int) -> tuple[RestForce, list[Leg]]:
    """Settle, zero the F/T and read it at rest ``samples`` ticks over the spot
    (:func:`~behaviours.legs.zeroed_at_rest`); without an F/T sensor, nothing."""
    if ft is None:
        return RestForce(), []
    return zeroed_at_rest(ft, samples)


def lowering_leg(
    over: Pose,
    place_z: float,
    speed: float,
    accel: float,
    guard: Any,
    ft: Any,
    place_force: float,
    at_rest: RestForce,
    sigmas: float,
) -> Leg:
    """Lower from ``over`` to ``place_z`` until placed: it also stops where the held object
    meets something (``place_force`` on the wrist F/T, zeroed over the spot: an object
    binned before), the threshold at least ``sigmas`` of the rest readings' spread, their
    mean tared off, so the sensor's own noise does not end the lowering at once."""
    lower_guard = guard
    if ft is not None:

        def lower_guard() -> bool:
            return guard() or at_rest.any_exceeded(ft.samples(), place_force, sigmas)

    low = over.with_position((float(over.xyz[0]), float(over.xyz[1]), place_z))
    return Leg(
        low,
        speed,
        accel,
        guard=lower_guard,
        label="lower into basket",
        role=LegRole.LOWER_INTO_BASKET,
    )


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


class DropOutcome(Enum):
    """How one try at a drop spot ended."""

    #: Low over the basket (or resting on an object binned before, or slipped out over
    #: the basket): let go here.
    PLACED = "placed"
    #: The lowering stopped high on an object binned before: mark the place taken.
    TAKEN = "taken"
    #: The line over the basket was refused.
    REFUSED = "refused"
    #: The line that turns the tool over the basket was refused (a singularity on the way).
    REFUSED_TURNED = "refused turned"
    #: The object was lost on the way.
    LOST = "lost"


@dataclass
class Basket:
    """What the run has binned so far, where (the drop spots keep clear of it)."""

    placed: list[Placed] = field(default_factory=list)

    def blackboard_view(self) -> dict[str, object]:
        """What the viewer and the tick log show of it."""
        return {"objects": len(self.placed)}


@dataclass
class CarryState:
    """One carry to the basket, the blackboard value the steps of DropInBin share.

    Planned by PlanCarry: the guard, the heights, the held object's footprint
    (``radius``, or the rectangle ``half``), the release opening and the gripper's
    outline there, whether the carry is ``upright``. The upright carry's drop
    spot (``spot``, the tool's ``quat`` and ``approach_xy``, the lowering's
    ``place`` height) is NextDropSpot's, ``outcome`` the last try's.
    """

    guard: LostGrip
    drop_z: float
    high: float
    radius: float
    half: tuple[float, float] | None
    open_width: float
    footprint: GripperFootprint
    upright: bool
    quat0: tuple[float, ...] | None = None
    approach0: np.ndarray | None = None
    quat: tuple[float, ...] | None = None
    approach_xy: np.ndarray | None = None
    spot: np.ndarray | None = None
    over: Pose | None = None
    place: float = 0.0
    turned: bool = False
    no_turn: bool = False
    spot_tries: int = 0
    taken: list[Placed] = field(default_factory=list)
    at_rest: RestForce = field(default_factory=RestForce)
    outcome: DropOutcome | None = None
    error: str | None = None
    #: Why the way out after an upright release failed (the object was let go).
    release_error: str | None = None

    def placed_here(self) -> Placed:
        """The held object as placed at the drop spot (disc or rectangle)."""
        axis = None
        if self.half is not None and self.approach_xy is not None:
            axis = (float(self.approach_xy[0]), float(self.approach_xy[1]))
        assert self.spot is not None
        return Placed((float(self.spot[0]), float(self.spot[1])), self.radius, self.half, axis)

    def blackboard_view(self) -> dict[str, object]:
        """What the viewer and the tick log show of it."""
        spot = None if self.spot is None else [round(float(v), 3) for v in self.spot]
        return {
            "upright": self.upright,
            "spot": spot,
            "tries": self.spot_tries,
            "outcome": None if self.outcome is None else self.outcome.value,
            "lost": self.guard.lost,
        }
