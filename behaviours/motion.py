"""Motion behaviours the pipeline's trees need: home, move, retreat, gripper, F/T zeroing.

Also the bases of every moving behaviour (:class:`DrivesArm`,
:class:`MovingBehaviour`), which drive the arm through the legs of
:mod:`behaviours.legs` (re-exported here: ``Leg``, ``LegRunner``, ...). Nothing
here blocks or raises on a hardware outcome; every failure path returns
FAILURE with a reason.
"""

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from behaviours import geometry as geo
from behaviours.leg_fit import raised_clear, raised_message
from behaviours.legs import (
    TRANSIT_ACCEL,
    TRANSIT_SPEED,
    Leg,
    LegOutcome,
    LegRole,
    LegRunner,
)
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Pose

__all__ = [
    "DrivesArm",
    "MovingBehaviour",
    "MoveHome",
    "MoveTo",
    "MoveRelative",
    "Retreat",
    "OpenGripper",
    "CloseGripper",
    "ZeroForceTorque",
    "BEHAVIOURS",
    "orientation_quat",
]


def orientation_quat(name: str, yaw_deg: float = 0.0) -> np.ndarray:
    """A named TCP orientation: ``down`` (probe), ``forward`` (+y, the stretched arm), ``lateral``.

    ``yaw_deg`` turns it about the vertical axis (counter-clockwise from above).
    """
    yaw = math.radians(yaw_deg)
    d = np.array([math.cos(yaw), math.sin(yaw)])
    if name == "down":
        return geo.probe_down_quat((d[1], -d[0]))  # yaw 0: scanning towards the base
    if name == "forward":
        f = np.array([-math.sin(yaw), math.cos(yaw)])  # yaw 0: +y
        return geo.tool_quat((f[0], f[1], 0.0), (0.0, 0.0, 1.0))
    if name == "lateral":
        return geo.lateral_grasp_quat(d)
    raise ValueError(f"unknown orientation {name!r} (expected down, forward or lateral)")


class DrivesArm(BlindBehaviour):
    """Base of the behaviours that move the arm through ``self.runner`` (a :class:`LegRunner`).

    When the tree preempts one while it is RUNNING, its motion is cancelled, so a
    behaviour interrupted by a parent never leaves the arm moving.
    """

    def run_legs(self, legs: list[Leg]) -> LegRunner:
        """A :class:`LegRunner` for ``legs`` on the rig's arm.

        Its envelope notes become ``envelope`` events, and each guarded leg
        with the role ``SCAN`` a ``scan`` event (the path searched, for the tick log
        and ``bt-blind plot``).
        """
        return LegRunner(
            self.rig.arm,
            self.rig.clock,
            legs,
            note=lambda message, **data: self.emit(EventKind.ENVELOPE, message, **data),
            on_guarded=self._scanned,
        )

    def _scanned(self, leg: Leg, start: Pose, end: Pose, touched: bool) -> None:
        if leg.role is not LegRole.SCAN:
            return
        a, b = start.xyz, end.xyz
        self.emit(
            EventKind.SCAN,
            f"scanned ({a[0]:.3f}, {a[1]:.3f}) -> ({b[0]:.3f}, {b[1]:.3f}) at z {b[2]:.3f}: "
            + ("contact" if touched else "no contact"),
            start=[float(v) for v in a],
            end=[float(v) for v in b],
            touched=touched,
        )

    def setup(self, **kwargs: Any) -> None:
        """Receive the rig; the envelope notes said so far are forgotten."""
        super().setup(**kwargs)
        self._envelope_said: set[tuple[str, float]] = set()

    def clear_of_table(self, pose: Pose, what: str = "target") -> Pose:
        """``pose`` raised as far as the safety envelope needs for the arm to keep its clearance.

        A lateral grasp at a pad's lowest point can put the wrist below the
        envelope's table clearance; the grasp then runs that much higher,
        said in an ``envelope`` event. Unchanged without an envelope.
        """
        envelope = getattr(self.rig.arm, "envelope", None)
        if envelope is None:
            return pose
        raised, lift = raised_clear(envelope, pose)  # planned ahead of the arm's path there
        key = (what, round(lift, 2))
        if lift > 0.0 and key not in self._envelope_said:
            self._envelope_said.add(key)
            self.emit(EventKind.ENVELOPE, f"{what} {raised_message(raised, lift)}", lift=lift)
        return raised

    def terminate(self, new_status: Status) -> None:
        """Stop the arm when preempted (interrupted while RUNNING)."""
        runner = getattr(self, "runner", None)
        if new_status == Status.INVALID and runner is not None:
            runner.cancel()


class MovingBehaviour(DrivesArm):
    """Base of the behaviours that drive the arm through a :class:`LegRunner`.

    Subclasses implement :meth:`plan` (the legs, or a failure reason as a
    string) and may override :meth:`on_done` / :meth:`on_guarded` / :meth:`on_error`
    (each may start new legs on ``self.runner`` and return RUNNING).
    """

    NEEDS: tuple[str, ...] = ("arm",)

    def initialise(self) -> None:
        """Plan the legs and start the first on the next update."""
        self.runner: LegRunner | None = None
        self.plan_error: str | None = None
        try:
            plan = self.plan()
        except KeyError as e:
            plan = f"input {e.args[0]!s} is not set on the blackboard"
        if isinstance(plan, str):
            self.plan_error = plan
        else:
            self.runner = self.run_legs(plan)

    def plan(self) -> list[Leg] | str:
        """The legs to run, or a reason to fail."""
        raise NotImplementedError

    def update(self) -> Status:
        """Poll the legs; SUCCESS when done, FAILURE with a reason on an error."""
        if self.plan_error is not None:
            return self.fail(self.plan_error)
        assert self.runner is not None
        r = self.runner.poll()
        if r is LegOutcome.RUNNING:
            return Status.RUNNING
        if r is LegOutcome.DONE:
            return self.on_done()
        if r is LegOutcome.GUARDED:
            return self.on_guarded()
        return self.on_error()

    def on_done(self) -> Status:
        """All legs finished: SUCCESS by default."""
        return Status.SUCCESS

    def on_guarded(self) -> Status:
        """A guard fired: FAILURE by default."""
        return self.fail("motion stopped by a guard")

    def on_error(self) -> Status:
        """A leg could not run or was aborted: FAILURE with the runner's reason by default."""
        assert self.runner is not None
        return self.fail(self.runner.error or "motion failed")

    def tcp(self) -> Pose:
        """The current TCP pose."""
        return self.rig.arm.tcp_pose()

    def lift_leg(self, z: float, speed: float = TRANSIT_SPEED, accel: float = TRANSIT_ACCEL) -> Leg:
        """A vertical leg from the current position to height ``z`` (orientation kept)."""
        here = self.tcp()
        return Leg(here.with_position((here.xyz[0], here.xyz[1], z)), speed, accel, label="lift")


# --------------------------------------------------------------------------- behaviours


@dataclass(frozen=True)
class MoveHomeParams:
    """Parameters of :class:`MoveHome`."""

    speed: float = param(1.0, "Joint speed (rad/s); the UR10e allows 2.09 on the base.")
    accel: float = param(1.5, "Joint acceleration (rad/s^2).")


class MoveHome(MovingBehaviour):
    """Joint move to the workspace's home configuration (``rig.workspace.home_q``).

    Not a step of the paper itself: the safe start and end pose of a run.
    """

    NAME = "MoveHome"
    Params = MoveHomeParams

    def plan(self) -> list[Leg] | str:
        """One joint-space leg to home."""
        q = np.asarray(self.rig.workspace.home_q, dtype=float)
        p = self.params
        return [Leg(self.tcp(), p.speed, p.accel, label="home", joints=q, role=LegRole.HOME)]


@dataclass(frozen=True)
class MoveToParams:
    """Parameters of :class:`MoveTo`."""

    x: float = param(0.0, "Target TCP x (m, lateral).")
    y: float = param(0.6, "Target TCP y (m, away from the base).")
    z: float = param(0.5, "Target TCP z (m).")
    orientation: Literal["down", "forward", "lateral", "keep"] = param(
        "keep", "Tool orientation: down (probe), forward (+y), lateral, or keep the current one."
    )
    yaw_deg: float = param(0.0, "Rotation of the orientation about the vertical (deg).")
    speed: float = param(TRANSIT_SPEED, "TCP speed (m/s).")
    accel: float = param(TRANSIT_ACCEL, "TCP acceleration (m/s^2).")


class MoveTo(MovingBehaviour):
    """Cartesian-linear move of the TCP to a fixed pose given as parameters."""

    NAME = "MoveTo"
    Params = MoveToParams

    def plan(self) -> list[Leg] | str:
        """One linear leg to the configured pose."""
        p = self.params
        here = self.tcp()
        q = here.quat if p.orientation == "keep" else orientation_quat(p.orientation, p.yaw_deg)
        return [
            Leg(
                Pose((p.x, p.y, p.z), tuple(float(v) for v in q)), p.speed, p.accel, label="move to"
            )
        ]


@dataclass(frozen=True)
class MoveRelativeParams:
    """Parameters of :class:`MoveRelative`."""

    dx: float = param(0.0, "Offset along x (m).")
    dy: float = param(0.0, "Offset along y (m).")
    dz: float = param(0.1, "Offset along z (m); positive lifts.")
    speed: float = param(TRANSIT_SPEED, "TCP speed (m/s).")
    accel: float = param(TRANSIT_ACCEL, "TCP acceleration (m/s^2).")


class MoveRelative(MovingBehaviour):
    """Cartesian-linear move of the TCP by an offset in the base frame (e.g. lift off a contact)."""

    NAME = "MoveRelative"
    Params = MoveRelativeParams

    def plan(self) -> list[Leg] | str:
        """One linear leg by (dx, dy, dz)."""
        p = self.params
        here = self.tcp()
        return [
            Leg(here.with_position(here.xyz + [p.dx, p.dy, p.dz]), p.speed, p.accel, label="offset")
        ]


@dataclass(frozen=True)
class RetreatParams:
    """Parameters of :class:`Retreat`."""

    lift: float = param(0.08, "First rise straight up by this much (m), where the arm can.")
    speed: float = param(1.0, "Joint speed of the return (rad/s).")
    accel: float = param(1.5, "Joint acceleration (rad/s^2).")


class Retreat(MovingBehaviour):
    """Return to the posture the descent started from (the paper's "returns upwards").

    Implements the last step of the rough-scan loop: after the localization and
    grasp, or when the descent found nothing, the arm goes back to the raised
    sweep posture so the sweep continues with the next step sideways. It
    first rises straight up by ``lift`` where a linear rise is possible (so a
    probe or the pads leave the object before anything swings), then moves in
    joint space to ``start_q``.
    """

    NAME = "Retreat"
    Params = RetreatParams
    INPUTS = {"start_q": Port("list", "Joint angles to return to (written by the descent).")}

    def plan(self) -> list[Leg] | str:
        """Up (optional), then a joint move to the start posture."""
        target = self.read("start_q", None)
        if target is None:
            return "no start posture to retreat to (the descent did not run)"
        p = self.params
        here = self.tcp()
        q_now = np.asarray(self.rig.arm.joint_positions(), dtype=float)
        q_t = np.asarray(target, dtype=float)
        if float(np.max(np.abs(q_now - q_t))) < 1e-3:
            return []
        legs = []
        if p.lift > 0:
            up = here.with_position((here.xyz[0], here.xyz[1], here.xyz[2] + p.lift))
            legs.append(Leg(up, TRANSIT_SPEED, TRANSIT_ACCEL, label="retreat up", optional=True))
        legs.append(Leg(here, p.speed, p.accel, label="retreat", joints=q_t))
        return legs


@dataclass(frozen=True)
class OpenGripperParams:
    """Parameters of :class:`OpenGripper`."""

    width: float | None = param(None, "Opening (m); default the gripper's max_width.")
    force: float = param(40.0, "Force limit (N).")
    timeout: float = param(5.0, "Rig seconds to wait for the jaws before failing.")


class OpenGripper(BlindBehaviour):
    """Open the gripper and wait (rig time) until the jaws stop."""

    NAME = "OpenGripper"
    Params = OpenGripperParams
    NEEDS = ("gripper",)

    def initialise(self) -> None:
        """Command the jaws."""
        g = self.rig.gripper
        width = self.params.width if self.params.width is not None else g.max_width
        g.move(float(width), float(self.params.force))
        self.t0 = self.now()
        self.ticks = 0

    def update(self) -> Status:
        """SUCCESS once the jaws are at rest; FAILURE after the timeout."""
        self.ticks += 1
        st = self.rig.gripper.state()
        if self.ticks > 1 and not st.busy:
            return Status.SUCCESS
        if self.now() - self.t0 > self.params.timeout:
            return self.fail("gripper did not finish opening")
        return Status.RUNNING


@dataclass(frozen=True)
class CloseGripperParams:
    """Parameters of :class:`CloseGripper`."""

    force: float = param(60.0, "Grip force (N); the RG6 allows up to 120.")
    min_width: float = param(0.01, "Below this width the jaws are empty (m).")
    timeout: float = param(5.0, "Rig seconds to wait for the jaws before failing.")


class CloseGripper(BlindBehaviour):
    """Close the gripper; SUCCESS when it reports a grasp (width above ``min_width``), else FAILURE."""

    NAME = "CloseGripper"
    Params = CloseGripperParams
    NEEDS = ("gripper",)

    def initialise(self) -> None:
        """Command the jaws closed."""
        self.rig.gripper.move(0.0, float(self.params.force))
        self.t0 = self.now()
        self.ticks = 0

    def update(self) -> Status:
        """Wait for the jaws, then check the grasp."""
        self.ticks += 1
        st = self.rig.gripper.state()
        if self.ticks > 1 and not st.busy:
            if st.grasp_detected and st.width > self.params.min_width:
                return Status.SUCCESS
            return self.fail("empty grasp", width=st.width)
        if self.now() - self.t0 > self.params.timeout:
            return self.fail("gripper did not finish closing")
        return Status.RUNNING


@dataclass(frozen=True)
class ZeroForceTorqueParams:
    """Parameters of :class:`ZeroForceTorque`."""

    settle: float = param(0.2, "Rig seconds to wait at rest before taking the bias.")


class ZeroForceTorque(BlindBehaviour):
    """Zero the wrist F/T sensor at rest, so a later scan sees only contact forces.

    The paper's precise localization detects contact from the F/T reading; a
    bias (gravity of the gripper, drift) is removed first, as ``zeroFtSensor``
    does on the UR10e.
    """

    NAME = "ZeroForceTorque"
    Params = ZeroForceTorqueParams
    NEEDS = ("ft",)

    def initialise(self) -> None:
        """Start the settling wait."""
        self.t0 = self.now()

    def update(self) -> Status:
        """Once settled and the arm is at rest, zero the sensor: SUCCESS."""
        arm = self.rig.arm
        if self.now() - self.t0 < self.params.settle or (arm is not None and arm.motion().moving):
            return Status.RUNNING
        self.rig.ft.zero()
        return Status.SUCCESS


BEHAVIOURS = [MoveHome, MoveTo, MoveRelative, Retreat, OpenGripper, CloseGripper, ZeroForceTorque]
