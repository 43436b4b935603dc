"""Motion behaviours the pipeline's trees need: home, move, retreat, gripper, F/T zeroing.

Besides the behaviours, this module holds :class:`LegRunner`, the small
non-blocking executor every moving behaviour of the pipeline uses: a list of
Cartesian-linear legs, each started with ``arm.move_linear`` and watched tick
by tick, optionally guarded by a stop condition (F/T contact, skin contact,
grasp lost), with a rig-time watchdog. Nothing here blocks or raises on a
hardware outcome; every failure path returns FAILURE with a reason.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any, Literal

import numpy as np

from behaviours import geometry as geo
from bt_blind.behaviour import BlindBehaviour, Port, Status
from hardware.interfaces import Pose, quat_slerp

__all__ = [
    "Leg",
    "LegOutcome",
    "LegRole",
    "action_leg",
    "LegRunner",
    "gripper_idle",
    "raised_clear",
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

#: How far above the envelope's slow zone a line that crosses it is split (m).
_ZONE_MARGIN = 0.005

#: UR10e-safe defaults (m/s, m/s^2): well inside the robot's 1 m/s TCP limit.
TRANSIT_SPEED = 0.35
TRANSIT_ACCEL = 1.0


def _doc(default: Any, doc: str) -> Any:
    return field(default=default, metadata={"doc": doc})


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


def gripper_idle(gripper: Any) -> Callable[[], bool]:
    """A leg's ``until``: the gripper has finished its motion (not busy)."""
    return lambda: not gripper.state().busy


class LegOutcome(Enum):
    """What :meth:`LegRunner.poll` says of a plan after one tick."""

    RUNNING = "running"
    #: Every leg finished.
    DONE = "done"
    #: A guard fired; the arm was stopped and has come to rest.
    GUARDED = "guarded"
    #: A leg could not run or was aborted (:attr:`LegRunner.error` says why).
    ERROR = "error"


class LegRole(Enum):
    """What a leg is for, where a behaviour's next step depends on which leg ended.

    The ``label`` names a leg for people (failure reasons, envelope notes); the
    role is what code compares.
    """

    MOVE = "move"
    RISE = "rise"
    SCAN = "scan"
    PROBE_DOWN = "down to probe height"
    HOME = "home"
    HOME_JOINTS = "home joints"
    UNWIND = "unwind"
    OVER = "over"
    REFERENCE_TURN = "reference turn"
    PRE_GRASP_DOWN = "down to pre-grasp"
    OVER_BASKET = "over basket"
    LOWER_INTO_BASKET = "lower into basket"


@dataclass
class Leg:
    """One step of a plan: a linear (or joint) motion, or an action followed by a wait.

    A motion leg has a target ``pose`` (or ``joints``), speed and acceleration;
    ``guard()`` is polled every tick while it runs, and a true value stops the
    arm and ends the plan as *guarded* (contact found). An action leg has
    ``pose=None``: it calls ``action()`` once, then waits at least ``dwell``
    rig seconds and until ``until()`` is true (at most ``timeout``).
    ``label`` names the leg in failure reasons, ``role`` says what it is for
    (:class:`LegRole`, what behaviours compare); an ``optional`` leg that is
    refused or aborted is skipped instead of failing the plan.
    """

    pose: Pose | None
    speed: float = TRANSIT_SPEED
    accel: float = TRANSIT_ACCEL
    guard: Callable[[], bool] | None = None
    label: str = "move"
    joints: np.ndarray | None = None
    action: Callable[[], Any] | None = None
    until: Callable[[], bool] | None = None
    dwell: float = 0.0
    timeout: float = 5.0
    optional: bool = False
    role: LegRole = LegRole.MOVE


def action_leg(
    action: Callable[[], Any] | None,
    label: str,
    *,
    until: Callable[[], bool] | None = None,
    dwell: float = 0.0,
    timeout: float = 5.0,
) -> Leg:
    """A leg that runs ``action`` and waits (``dwell`` seconds, then until ``until()``)."""
    return Leg(None, label=label, action=action, until=until, dwell=dwell, timeout=timeout)


def _along(a: Pose, b: Pose, s: float) -> Pose:
    """The pose a fraction ``s`` of the way along the straight line from ``a`` to ``b``."""
    return Pose(
        tuple(float(v) for v in a.xyz + s * (b.xyz - a.xyz)),
        tuple(float(v) for v in quat_slerp(a.q, b.q, s)),
    )


def raised_clear(envelope: Any, pose: Pose, q_near: np.ndarray | None = None) -> tuple[Pose, float]:
    """``pose`` raised as far as ``envelope`` needs for the body to keep its clearances, and by how much.

    ``q_near``: where the arm comes from in a straight line (None: a pose planned
    ahead, in whichever configuration needs the least lift). Unchanged (lift 0)
    when it is clear already, or when no raise of under 0.5 m helps.
    """
    lift = envelope.lift_to_clear(pose, q_near)
    if not 0.0 < lift < 0.5:
        return pose, 0.0
    return pose.with_position(pose.xyz + [0.0, 0.0, lift]), lift


def _raised_message(raised: Pose, lift: float) -> str:
    return (
        f"raised {1000 * lift:.0f} mm to z = {raised.xyz[2]:.3f} m: lower, the arm would break "
        "its clearance above the table"
    )


class LegRunner:
    """Runs legs one after the other on an arm without blocking, planned inside its envelope.

    Call :meth:`poll` once per tick; it returns a :class:`LegOutcome`: ``RUNNING``,
    ``DONE`` (every leg finished), ``GUARDED`` (a guard fired, the arm was stopped
    and has come to rest; :attr:`guard_pose` is the TCP pose when it fired) or
    ``ERROR`` (:attr:`error` says why: unreachable target, a refused or aborted
    command, a watchdog timeout).

    When the arm has a safety envelope (``arm.envelope``, as the rigs' safety
    layer has), each leg is planned inside it as it starts (:meth:`within`):
    speeds and accelerations above the caps are lowered to them, a line that
    enters the slow zone is split where it crosses it and runs at the slow
    speed below, and a linear target the body cannot reach with its
    clearances is raised until it can. Each change is reported through
    ``note(message, **data)`` (the behaviours turn it into an ``envelope``
    event), never made silently; the safety layer still refuses what is left.

    ``on_guarded(leg, start, end, touched)`` is called when a guarded linear leg
    ends: where it began and where the TCP was when it ended (the guard's pose
    when the guard fired), so a behaviour can report the path it searched.
    """

    def __init__(
        self,
        arm: Any,
        clock: Any,
        legs: list[Leg],
        *,
        timeout_factor: float = 10.0,
        note: Callable[..., Any] | None = None,
        on_guarded: Callable[[Leg, Pose, Pose, bool], Any] | None = None,
    ):
        self.arm = arm
        self.clock = clock
        self.envelope = getattr(arm, "envelope", None)
        self.note = note
        self.on_guarded = on_guarded
        self._leg_start: Pose | None = None
        self._noted: set[str] = set()
        self.legs = list(legs)
        self.index = 0
        self.cmd: int | None = None
        self.started_at = 0.0
        self.deadline = math.inf
        self.stopping = False
        self.timeout_factor = timeout_factor
        self.error: str | None = None
        self.guard_pose: Pose | None = None
        self.guard_leg: Leg | None = None

    @property
    def current(self) -> Leg | None:
        """The leg in progress (None when all are done)."""
        return self.legs[self.index] if self.index < len(self.legs) else None

    def _say(self, message: str, **data: Any) -> None:
        if self.note is not None and message not in self._noted:
            self._noted.add(message)
            self.note(message, **data)

    def _lowered(self, leg: Leg, speed: float, accel: float, unit: str, kind: str) -> None:
        parts = []
        if speed < leg.speed - 1e-9:
            parts.append(f"{kind}speed {leg.speed:.3g} -> {speed:.3g} {unit}")
        if accel < leg.accel - 1e-9:
            parts.append(f"{kind}acceleration {leg.accel:.3g} -> {accel:.3g} {unit}^2")
        if parts:
            self._say(f"{leg.label}: {', '.join(parts)} (the envelope's caps)", label=leg.label)

    def within(self, leg: Leg) -> Leg:
        """The leg planned inside the envelope (the legs after it may gain a split-off part)."""
        env = self.envelope
        if env is None or (leg.pose is None and leg.joints is None):
            return leg
        lim = env.limits
        q_now = np.asarray(self.arm.joint_positions(), dtype=float)
        if leg.joints is not None:
            speed = min(leg.speed, lim.max_joint_speed)
            accel = min(leg.accel, lim.max_joint_accel)
            speed = min(speed, env.tcp_speed_cap(q_now, np.asarray(leg.joints, float), speed))
            self._lowered(leg, speed, accel, "rad/s", "joint ")
            return replace(leg, speed=speed, accel=accel)
        speed = min(leg.speed, lim.max_linear_speed)
        accel = min(leg.accel, lim.max_linear_accel)
        self._lowered(leg, speed, accel, "m/s", "")
        assert leg.pose is not None
        pose, lift = raised_clear(env, leg.pose, q_now)
        if lift > 0.001:
            self._say(f"{leg.label}: {_raised_message(pose, lift)}", label=leg.label, lift=lift)
        here = self.arm.tcp_pose()
        if leg.guard is not None:
            # A guarded leg searches up to its target: where the envelope ends the
            # line first (the tool nearing the base, say), the search ends there.
            reach = env.line_reach(q_now, pose)
            if reach < 1.0:
                pose = _along(here, pose, reach)
                self._say(
                    f"{leg.label}: ends after {100 * reach:.0f} % of the line, at "
                    f"{np.round(pose.xyz, 3).tolist()}: further, the arm would leave the envelope",
                    label=leg.label,
                    reach=reach,
                )
        return self._slow_zone(replace(leg, pose=pose, speed=speed, accel=accel), here)

    def _slow_zone(self, leg: Leg, here: Pose) -> Leg:
        """A line into the slow zone at its speed cap there: split at its edge, or slowed whole."""
        lim = self.envelope.limits
        assert leg.pose is not None
        z0, z1, zs = float(here.xyz[2]), float(leg.pose.xyz[2]), lim.slow_zone_z
        if min(z0, z1) >= zs - 1e-9 or leg.speed <= lim.slow_speed + 1e-12:
            return leg
        slow = replace(leg, speed=lim.slow_speed)
        edge = zs + _ZONE_MARGIN  # a little above the zone: the arm stops within mm of a target
        if max(z0, z1) <= edge:
            self._say(
                f"{leg.label}: {leg.speed:.3g} -> {lim.slow_speed:.3g} m/s in the slow zone "
                f"(below z = {zs:.3f} m)",
                label=leg.label,
            )
            return slow
        cross = _along(here, leg.pose, (edge - z0) / (z1 - z0))
        self._say(
            f"{leg.label}: {lim.slow_speed:.3g} m/s below z = {zs:.3f} m (the slow zone)",
            label=leg.label,
        )
        if z1 < z0:  # down: fast to the zone, slow inside it
            first, second = replace(leg, pose=cross), slow
        else:  # up: slow out of the zone, then fast
            first, second = replace(slow, pose=cross), leg
        self.legs.insert(self.index + 1, second)
        return first

    def _start(self, leg: Leg) -> bool:
        now = self.clock.now()
        self.started_at = now
        leg = self.within(leg)
        self.legs[self.index] = leg
        if leg.pose is None and leg.joints is None:
            if leg.action is not None:
                leg.action()
            self.cmd = -1
            self.deadline = now + leg.timeout
            return True
        if leg.joints is not None:
            self.cmd = self.arm.move_joints(np.asarray(leg.joints, float), leg.speed, leg.accel)
            expected = 10.0
        else:
            if not self.arm.reachable(leg.pose):
                if leg.optional:
                    return self._skip()
                self.error = (
                    f"{leg.label}: pose {np.round(leg.pose.xyz, 3).tolist()} is unreachable"
                )
                return False
            start = self.arm.tcp_pose()
            self._leg_start = start if leg.guard is not None else None
            here = start.xyz
            dist = float(np.linalg.norm(leg.pose.xyz - here))
            here_q = start.q
            turn = 2.0 * math.acos(min(1.0, abs(float(np.dot(here_q, leg.pose.q)))))
            dist = max(dist, 0.1 * turn)  # rotations count as 0.1 m per radian
            expected = dist / max(leg.speed, 1e-6) + 2.0 * leg.speed / max(leg.accel, 1e-6)
            self.cmd = self.arm.move_linear(leg.pose, leg.speed, leg.accel)
        self.deadline = now + self.timeout_factor * expected + 10.0
        return True

    def _guarded_end(self, leg: Leg, end: Pose, touched: bool) -> None:
        start, self._leg_start = self._leg_start, None
        if self.on_guarded is not None and start is not None and leg.guard is not None:
            self.on_guarded(leg, start, end, touched)

    def _skip(self) -> bool:
        self.index += 1
        self.cmd = None
        if self.current is None:
            return True
        return self._start(self.current)

    def _next(self) -> LegOutcome:
        self.index += 1
        self.cmd = None
        if self.current is None:
            return LegOutcome.DONE
        if not self._start(self.current):
            return LegOutcome.ERROR
        return LegOutcome.RUNNING

    def poll(self) -> LegOutcome:
        """Advance the state machine by one tick; see the class docstring for the results."""
        if self.error is not None:
            return LegOutcome.ERROR
        if self.stopping:
            if self.arm.motion().moving and self.clock.now() < self.deadline:
                return LegOutcome.RUNNING
            return LegOutcome.GUARDED
        leg = self.current
        if leg is None:
            return LegOutcome.DONE
        if self.cmd is None:
            if not self._start(leg):
                return LegOutcome.ERROR
            return LegOutcome.RUNNING
        if leg.pose is None and leg.joints is None:
            waited = self.clock.now() - self.started_at
            if waited >= leg.dwell and (leg.until is None or leg.until()):
                return self._next()
            if self.clock.now() > self.deadline:
                self.error = f"{leg.label}: did not finish in {leg.timeout:g} s"
                return LegOutcome.ERROR
            return LegOutcome.RUNNING
        if leg.guard is not None and leg.guard():
            self.guard_pose = self.arm.tcp_pose()
            self.guard_leg = leg
            self._guarded_end(leg, self.guard_pose, True)
            self.arm.stop()
            self.stopping = True
            self.deadline = self.clock.now() + 5.0
            return LegOutcome.RUNNING
        m = self.arm.motion()
        if m.error and m.command_id == self.cmd:
            self._guarded_end(leg, self.arm.tcp_pose(), False)
            if leg.optional:
                return self._next()
            self.error = f"{leg.label}: {m.error}"
            return LegOutcome.ERROR
        if m.command_id == self.cmd and not m.moving:
            self._guarded_end(leg, self.arm.tcp_pose(), False)
            return self._next()
        if self.clock.now() > self.deadline:
            self.arm.stop()
            self.error = f"{leg.label}: motion did not finish in time"
            return LegOutcome.ERROR
        return LegOutcome.RUNNING

    def cancel(self) -> None:
        """Stop the arm if a leg is in progress (a behaviour's terminate on preemption)."""
        leg = self.current
        if (
            self.cmd is not None
            and leg is not None
            and (leg.pose is not None or leg.joints is not None)
        ):
            self.arm.stop()
        self.cmd = None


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
            note=lambda message, **data: self.emit("envelope", message, **data),
            on_guarded=self._scanned,
        )

    def _scanned(self, leg: Leg, start: Pose, end: Pose, touched: bool) -> None:
        if leg.role is not LegRole.SCAN:
            return
        a, b = start.xyz, end.xyz
        self.emit(
            "scan",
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
            self.emit("envelope", f"{what} {_raised_message(raised, lift)}", lift=lift)
        return raised

    def terminate(self, new_status: Status) -> None:
        """Stop the arm when preempted (interrupted while RUNNING)."""
        runner = getattr(self, "runner", None)
        if new_status == Status.INVALID and runner is not None:
            runner.cancel()


class MovingBehaviour(DrivesArm):
    """Base of the behaviours that drive the arm through a :class:`LegRunner`.

    Subclasses implement :meth:`plan` (the legs, or a failure reason as a
    string) and may override :meth:`on_done` / :meth:`on_guarded`.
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
        return self.fail(self.runner.error or "motion failed")

    def on_done(self) -> Status:
        """All legs finished: SUCCESS by default."""
        return Status.SUCCESS

    def on_guarded(self) -> Status:
        """A guard fired: FAILURE by default."""
        return self.fail("motion stopped by a guard")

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

    speed: float = _doc(1.0, "Joint speed (rad/s); the UR10e allows 2.09 on the base.")
    accel: float = _doc(1.5, "Joint acceleration (rad/s^2).")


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

    x: float = _doc(0.0, "Target TCP x (m, lateral).")
    y: float = _doc(0.6, "Target TCP y (m, away from the base).")
    z: float = _doc(0.5, "Target TCP z (m).")
    orientation: Literal["down", "forward", "lateral", "keep"] = _doc(
        "keep", "Tool orientation: down (probe), forward (+y), lateral, or keep the current one."
    )
    yaw_deg: float = _doc(0.0, "Rotation of the orientation about the vertical (deg).")
    speed: float = _doc(TRANSIT_SPEED, "TCP speed (m/s).")
    accel: float = _doc(TRANSIT_ACCEL, "TCP acceleration (m/s^2).")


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

    dx: float = _doc(0.0, "Offset along x (m).")
    dy: float = _doc(0.0, "Offset along y (m).")
    dz: float = _doc(0.1, "Offset along z (m); positive lifts.")
    speed: float = _doc(TRANSIT_SPEED, "TCP speed (m/s).")
    accel: float = _doc(TRANSIT_ACCEL, "TCP acceleration (m/s^2).")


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

    lift: float = _doc(0.08, "First rise straight up by this much (m), where the arm can.")
    speed: float = _doc(1.0, "Joint speed of the return (rad/s).")
    accel: float = _doc(1.5, "Joint acceleration (rad/s^2).")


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

    width: float | None = _doc(None, "Opening (m); default the gripper's max_width.")
    force: float = _doc(40.0, "Force limit (N).")
    timeout: float = _doc(5.0, "Rig seconds to wait for the jaws before failing.")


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

    force: float = _doc(60.0, "Grip force (N); the RG6 allows up to 120.")
    min_width: float = _doc(0.01, "Below this width the jaws are empty (m).")
    timeout: float = _doc(5.0, "Rig seconds to wait for the jaws before failing.")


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

    settle: float = _doc(0.2, "Rig seconds to wait at rest before taking the bias.")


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
