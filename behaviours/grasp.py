"""Grasping: the initial lateral grasp, its lattice of alternatives, and the drop in the bin.

Paper, "Grasping": the initial grasp has the jaws parallel to the table,
centred on the estimate, approaching along ``v2``; if it fails, a fixed
lattice of 2-D pose offsets (0-40 mm behind the centre, -45-45 mm sideways,
-30-30 degrees about the centre) is tried in sequence until a grasp is
detected, and the object is moved to the bin.
"""

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any, Literal

import numpy as np

from behaviours import geometry as geo
from behaviours.basket import GripperFootprint, Placed, drop_spot
from behaviours.motion import (
    TRANSIT_ACCEL,
    TRANSIT_SPEED,
    DrivesArm,
    Leg,
    LegOutcome,
    LegRole,
    LegRunner,
    _doc,
    action_leg,
)
from bt_blind.behaviour import Port, Status
from hardware.interfaces import Pose, rotation_matrix

__all__ = [
    "TryGraspLattice",
    "DropInBin",
    "BEHAVIOURS",
    "holds_object",
    "GraspPhase",
    "DropStage",
]


class GraspPhase(Enum):
    """Where a grasp attempt is: going to the object, lifting it, recovering, backing out."""

    OVER = "over"
    APPROACH = "approach"
    LIFT = "lift"
    FAILED = "failed"
    BACKOUT = "backout"


class DropStage(Enum):
    """Where a drop is: rising, carrying tool-down or upright, releasing over the basket."""

    RISE = "rise"
    TOOL_DOWN = "tool_down"
    UPRIGHT = "upright"
    RELEASE = "release"


#: The legs of a lattice attempt that only carry the open gripper to the pre-grasp pose.
_TRANSIT_LEGS = (LegRole.RISE, LegRole.OVER, LegRole.PRE_GRASP_DOWN)


def holds_object(gripper: Any, min_width: float) -> bool:
    """The paper's grasp check: the gripper's own detection and a width above the empty one."""
    st = gripper.state()
    return bool(st.grasp_detected) and st.width > min_width


def _turned_about_z(q: Any, angle: float) -> tuple[tuple[float, ...], np.ndarray]:
    """A tool orientation turned by ``angle`` (rad) about the vertical: quaternion, matrix."""
    c, s_ = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ rotation_matrix(q)
    return tuple(float(v) for v in geo.tool_quat(R[:, 2], R[:, 1])), R


def _not_busy(gripper: Any) -> Any:
    return lambda: not gripper.state().busy


@dataclass(frozen=True)
class TryGraspLatticeParams:
    """Parameters of :class:`TryGraspLattice`."""

    behind_min: float = _doc(
        0.0, "Lattice: least offset back from the centre towards the gripper (m)."
    )
    behind_max: float = _doc(0.04, "Lattice: largest offset back from the centre (m).")
    behind_steps: int = _doc(3, "Lattice: number of behind values.")
    side_min: float = _doc(-0.045, "Lattice: sideways offset, right (m).")
    side_max: float = _doc(0.045, "Lattice: sideways offset, left (m).")
    side_steps: int = _doc(5, "Lattice: number of sideways values.")
    yaw_min_deg: float = _doc(-30.0, "Lattice: least rotation about the centre (deg).")
    yaw_max_deg: float = _doc(30.0, "Lattice: largest rotation about the centre (deg).")
    yaw_steps: int = _doc(3, "Lattice: number of rotations.")
    max_attempts: int = _doc(
        8, "Close the jaws at most this many times (poses the arm cannot reach are skipped)."
    )
    tcp_depth: float = _doc(
        0.08,
        "Put the TCP (finger tips) this far past the centre estimate (m), so the object sits "
        "between the fingers; it also absorbs the estimate's bias towards the approach side.",
    )
    min_wrist_deg: float = _doc(
        0.0,
        "Skip poses whose approach is within this angle of perpendicular to the radial "
        "direction from the base (near a UR wrist singularity); 0 (default) disables: the "
        "arm itself refuses lines through the singularity, and such poses are skipped "
        "without counting, while the shoulder offset keeps the paper's lateral grasp in "
        "front of the robot some 15 deg clear of it.",
    )
    approach_distance: float = _doc(
        0.14, "Pre-grasp standoff before the centre along the approach (m)."
    )
    approach_speed: float = _doc(0.08, "Speed of the final approach (m/s).")
    transit_speed: float = _doc(TRANSIT_SPEED, "Speed of the other moves (m/s).")
    accel: float = _doc(TRANSIT_ACCEL, "Acceleration (m/s^2).")
    clearance: float = _doc(0.12, "Reorient this far above the grasp height (m).")
    force: float = _doc(60.0, "Grip force (N).")
    min_width: float = _doc(0.01, "A closed width below this means the jaws are empty (m).")
    lift: float = _doc(0.08, "Lift after closing, to confirm the object comes along (m).")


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
                lambda: g.move(g.max_width, p.force), "open", until=_not_busy(g), dwell=0.05
            ),
            Leg(grasp, p.approach_speed, p.accel, label="approach"),
            action_leg(lambda: g.move(0.0, p.force), "close", until=_not_busy(g), dwell=0.05),
        ]
        self.target_pose = grasp
        self.pre_pose = pre_low
        self.phase = GraspPhase.APPROACH
        self.emit(
            "grasp_attempt",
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
                self.emit("info", f"grasp attempt {self.attempt + 1}: {self.runner.error}")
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
                self.emit("grasp_result", "empty grasp", success=False, width=width)
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.LIFT:
                st = g.state()
                if holds_object(g, p.min_width):
                    self.write("grasp_pose", self.target_pose)
                    self.write("grasp_attempts", self.attempt + 1 - self.skipped)
                    self.emit("grasp_result", "object grasped", success=True, width=st.width)
                    self.feedback_message = f"grasped on attempt {self.attempt + 1}"
                    return Status.SUCCESS
                self.emit(
                    "grasp_result", "object slipped while lifting", success=False, width=st.width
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
                            until=_not_busy(g),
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


@dataclass(frozen=True)
class DropInBinParams:
    """Parameters of :class:`DropInBin`."""

    lift: float = _doc(0.12, "First rise by this much (m), at least to carry_z.")
    carry_z: float = _doc(0.3, "Carry height of the TCP (m): room to pitch the tool down.")
    drop_z: float | None = _doc(None, "TCP height above the basket (m); default the workspace's.")
    speed: float = _doc(TRANSIT_SPEED, "Carry speed (m/s).")
    accel: float = _doc(TRANSIT_ACCEL, "Carry acceleration (m/s^2).")
    min_width: float = _doc(0.01, "A width below this means the jaws are empty (m).")
    force: float = _doc(40.0, "Force for opening (N).")
    settle: float = _doc(0.3, "Rig seconds to wait after opening before the check.")
    lost_ticks: int = _doc(
        25, "Ticks in a row without grasp detection that mean the object was lost."
    )
    lost_closing: float | None = _doc(
        None,
        "If set: missing grasp detection means lost only once the jaws have also closed this "
        "much (m) past their width at the start of the carry (a force-controlled grip closes "
        "on an object that slips out); a heavy block swung fast loses finger contact for a "
        "while but stays between the jaws. None: the detection alone.",
    )
    carry: Literal["upright", "tool_down"] = _doc(
        "upright",
        "upright: keep the lateral grasp's orientation and swing the arm about its base to the "
        "basket, so the object stays standing in the jaws; tool_down: pitch the tool down "
        "first (the object then hangs from the fingers, which a diagonal grasp may not hold).",
    )
    joint_speed: float = _doc(1.0, "upright carry: base speed of the swing (rad/s).")
    joint_accel: float = _doc(1.5, "upright carry: base acceleration of the swing (rad/s^2).")
    hold_depth: float = _doc(
        0.035,
        "upright carry: the object sits about this far behind the TCP along the approach (m; "
        "the middle of the fingers); the "
        "drop puts the object, not the TCP, over the basket's centre.",
    )
    place_z: float = _doc(
        0.17,
        "upright carry: lower the TCP to this height over the basket before opening (m): the "
        "gripper body clears the basket's 10 cm walls and the object drops only a few cm.",
    )
    place_speed: float = _doc(0.15, "upright carry: speed of the lowering into the basket (m/s).")
    place_force: float = _doc(
        6.0,
        "upright carry: the lowering stops where the held object meets something (a force "
        "this large on the wrist F/T, zeroed over the basket; N) -- an object binned before.",
    )
    object_radius: float = _doc(
        0.055,
        "upright carry: least footprint radius (m) of a held object in the basket; the closed "
        "jaw width's half plus 5 mm when that is larger.",
    )
    wall_margin: float = _doc(
        0.035,
        "upright carry: keep a dropped object's disc this far (m) inside the basket's outer "
        "size: the wall's thickness and 2.5 cm for where the object really sits in the jaws "
        "(a windex 1.3 cm deeper than hold_depth stood on the wall's top and tipped out).",
    )
    stack_tolerance: float = _doc(
        0.05,
        "upright carry: a lowering that stops this much above place_z (m) met an object "
        "binned before; that place is marked taken and the next spot is tried (three at "
        "most) before letting go there.",
    )
    release_gap: float | None = _doc(
        None,
        "upright carry: open only this much (m) wider than the held object at the release, "
        "not fully, so the opened fingers need less room among the objects binned before; "
        "None opens fully.",
    )
    max_turn_deg: float = _doc(
        0.0,
        "upright carry: over the basket the tool may turn about the vertical by up to this "
        "much (deg): first to an approach along the basket's x or y axis (the one pointing "
        "further from the robot first; objects and fingers in line with the walls pack "
        "tighter), then not at all, then both ways in turn_step_deg steps; the first whose "
        "drop spot keeps clear of the objects binned before is taken. 0: never turn.",
    )
    turn_step_deg: float = _doc(30.0, "upright carry: step of those turns (deg).")
    turn_speed: float = _doc(
        0.2,
        "upright carry: speed (m/s) of the line over the basket when it turns the tool: a "
        "fast turn swings a heavy object out of the jaws.",
    )
    backoff: float = _doc(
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
            "Optional: the held object's size along the grasp's approach (m; RankedGrasp's). "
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
        self.lost = False

        self.misses = 0
        self.empty = 0
        self.over_basket = False
        width = float(g.state().width)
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

        def lost() -> bool:
            # Jaws closing past min_width: the object slipped out (3 ticks in a
            # row); the contact-based detection alone flickers in motion, so it
            # must fail lost_ticks ticks in a row. Over the basket it is not
            # consulted: a held object pressed onto one binned before loses
            # finger contact for a while, and one that slips there is binned.
            st = g.state()
            self.empty = self.empty + 1 if st.width <= p.min_width else 0
            if self.over_basket:
                self.misses = 0
            else:
                self.misses = 0 if st.grasp_detected else self.misses + 1
            missed = self.misses >= p.lost_ticks
            if missed and p.lost_closing is not None:
                missed = st.width < width - p.lost_closing
            self.lost = self.empty >= 3 or missed
            return self.lost

        self.guard = lost
        rise = Leg(
            here.with_position((here.xyz[0], here.xyz[1], self.high)),
            p.speed,
            p.accel,
            guard=lost,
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
        w = g.max_width if width is None else width
        return action_leg(
            lambda: g.move(w, self.params.force),
            "release",
            until=_not_busy(g),
            dwell=self.params.settle,
        )

    def _tool_down_legs(self) -> list[Leg]:
        """Pitch the tool down where it is, carry high to the basket, lower, release.

        Pitching down in place about the jaw axis never meets the UR wrist
        singularity (tool axis parallel to the shoulder axes), whatever the
        lateral grasp's direction; the object then hangs from the fingers.
        """
        p = self.params
        here = self.rig.arm.tcp_pose()
        bx, by = self.rig.workspace.basket_xy
        jaw = rotation_matrix(here.q)[:, 1]
        down = Pose(
            (float(here.xyz[0]), float(here.xyz[1]), max(self.high, float(here.xyz[2]))),
            tuple(float(v) for v in geo.tool_quat((0.0, 0.0, -1.0), jaw)),
        )
        high = float(down.xyz[2])
        return [
            Leg(down, p.speed, p.accel, guard=self.guard, label="tool down"),
            Leg(
                down.with_position((bx, by, high)),
                p.speed,
                p.accel,
                guard=self.guard,
                label="carry",
            ),
            Leg(
                down.with_position((bx, by, self.drop_z)),
                p.speed,
                p.accel,
                guard=self.guard,
                label="over basket",
                role=LegRole.OVER_BASKET,
            ),
            self._release(),
        ]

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
        q = np.asarray(arm.joint_positions(), dtype=float)
        bx, by = self.rig.workspace.basket_xy
        turn = math.atan2(by, bx) - math.atan2(float(here.xyz[1]), float(here.xyz[0]))
        turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
        q1 = q.copy()
        q1[0] += turn
        quat, R = _turned_about_z(here.q, turn)
        approach = geo.unit(R[:2, 2])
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
        if p.max_turn_deg > 0.0 and p.turn_step_deg > 0.0 and not self.no_turn:
            # First the turns that point the approach along the basket's x or y axis, the
            # one further from the robot first: objects and fingers in line with the walls
            # pack tighter than turned ones, and the body stays on the robot's side.
            ang = math.degrees(math.atan2(self.approach0[1], self.approach0[0]))
            r = geo.unit(ws.basket_xy)
            axes = sorted(
                (0.0, 90.0, 180.0, -90.0),
                key=lambda a: (
                    -(math.cos(math.radians(a)) * r[0] + math.sin(math.radians(a)) * r[1])
                ),
            )[:2]
            aligned = [((a - ang + 180.0) % 360.0) - 180.0 for a in axes]
            turns = [t for t in aligned if abs(t) <= p.max_turn_deg] + turns
            for k in range(1, int(p.max_turn_deg / p.turn_step_deg + 1e-9) + 1):
                turns += [k * p.turn_step_deg, -k * p.turn_step_deg]
        best: tuple[float, np.ndarray, np.ndarray, tuple[float, ...]] | None = None
        for turn in turns:
            a = math.radians(turn)
            c, s_ = math.cos(a), math.sin(a)
            approach = np.array([[c, -s_], [s_, c]]) @ self.approach0
            quat = self.quat0 if turn == 0.0 else _turned_about_z(self.quat0, a)[0]
            spot, g = drop_spot(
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
            drop = spot + approach * p.hold_depth
            if turn != 0.0 and not all(
                self.rig.arm.reachable(Pose((float(drop[0]), float(drop[1]), z), quat))
                for z in (self.drop_z, place)
            ):
                continue
            if best is None or g > best[0] + 1e-9:
                best = (g, spot, approach, quat)
            if g >= 0.01:
                break
        assert best is not None  # the grasp's own approach is always a candidate
        gap, self.spot, self.approach_xy, self.quat = best
        self.turned = float(self.approach_xy @ self.approach0) < 1.0 - 1e-6
        if gap < 0.0:
            self.emit("info", f"basket crowded: the drop spot overlaps by {-gap * 100:.1f} cm")
        drop = self.spot + self.approach_xy * p.hold_depth
        over = Pose((float(drop[0]), float(drop[1]), self.drop_z), self.quat)
        here = self.rig.arm.tcp_pose()
        legs = []
        if float(here.xyz[2]) < self.drop_z - 1e-3:
            legs.append(
                Leg(
                    here.with_position((here.xyz[0], here.xyz[1], self.drop_z)),
                    p.speed,
                    p.accel,
                    guard=self.guard,
                    label="rise",
                )
            )
        speed = min(p.speed, p.turn_speed) if self.turned else p.speed
        legs.append(
            Leg(
                over,
                speed,
                p.accel,
                guard=self.guard,
                label="over basket",
                role=LegRole.OVER_BASKET,
            )
        )
        self.place = place
        ft = getattr(self.rig, "ft", None)
        lower_guard = self.guard
        if ft is not None:
            legs += [action_leg(None, "settle", dwell=0.1), action_leg(ft.zero, "zero F/T")]

            def lower_guard() -> bool:
                return self.guard() or ft.wrench().force_magnitude > p.place_force

        def over_spot() -> None:
            self.over_basket = True

        legs.append(action_leg(over_spot, "over the spot"))
        legs.append(
            Leg(
                over.with_position((float(drop[0]), float(drop[1]), place)),
                p.place_speed,
                p.accel,
                guard=lower_guard,
                label="lower into basket",
                role=LegRole.LOWER_INTO_BASKET,
            )
        )
        return legs

    def _here_placed(self) -> Placed:
        """The held object as placed at the current drop spot (disc or rectangle)."""
        axis = None
        if self.half is not None:
            axis = (float(self.approach_xy[0]), float(self.approach_xy[1]))
        return Placed((float(self.spot[0]), float(self.spot[1])), self.radius, self.half, axis)

    def _release_legs(self) -> list[Leg]:
        """Open where the lowering ended, pull the fingers back along the approach, rise."""
        p = self.params
        here = self.rig.arm.tcp_pose()
        back = here.xyz[:2] - self.approach_xy * p.backoff
        z = float(here.xyz[2])
        g = self.rig.gripper

        def still_held() -> None:
            # Partly opened jaws still touching the object (it leans on a finger): open
            # fully before pulling back, or the finger drags it along.
            if g.state().grasp_detected:
                g.move(g.max_width, p.force)

        legs = [self._release(self.open_width)]
        if self.open_width < float(g.max_width):
            legs.append(action_leg(still_held, "open fully if held", until=_not_busy(g)))
        return [
            *legs,
            Leg(
                here.with_position((float(back[0]), float(back[1]), z)),
                p.speed,
                p.accel,
                label="pull back",
            ),
            Leg(
                here.with_position((float(back[0]), float(back[1]), max(z, self.drop_z))),
                p.speed,
                p.accel,
                label="rise",
            ),
        ]

    def update(self) -> Status:
        """Run the carry; check the release."""
        r = self.runner.poll()
        if r is LegOutcome.RUNNING:
            return Status.RUNNING
        if (
            self.stage is DropStage.UPRIGHT
            and r in (LegOutcome.GUARDED, LegOutcome.ERROR)
            and not self.lost
            and self.runner.current is not None
            and self.runner.current.role is LegRole.LOWER_INTO_BASKET
            and float(self.rig.arm.tcp_pose().xyz[2]) > self.place + self.params.stack_tolerance
            and self.spot_tries < 3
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
                and not self.lost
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
        if r is LegOutcome.GUARDED and self.stage is DropStage.UPRIGHT and self.over_basket:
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
            self.emit("info", f"turn over the basket refused ({self.runner.error})")
            self.no_turn = True
            self.runner = self.run_legs(self._spot_legs())
            return Status.RUNNING
        if r is LegOutcome.ERROR and self.stage is DropStage.UPRIGHT:
            # The swing or the line over the basket was refused: carry tool-down instead.
            self.emit("info", f"upright carry refused ({self.runner.error}); carrying tool-down")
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
        self.emit("object_binned", "object released over the basket")
        if r is LegOutcome.ERROR:
            # The jaws opened over the basket and hold nothing: the object was let go
            # there; what failed is the way out (a finger caught on a wall, say).
            self.emit("info", f"after the release: {self.runner.error}")
        self.feedback_message = "object in the basket"
        return Status.SUCCESS


BEHAVIOURS = [TryGraspLattice, DropInBin]
