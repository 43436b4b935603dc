"""Legs and the leg runner: how every moving behaviour drives the arm without blocking.

A :class:`Leg` is one Cartesian-linear or joint move (or an action with a wait),
optionally guarded by a stop condition (F/T contact, skin contact, grasp lost);
:class:`LegRunner` starts them one after the other and watches them tick by tick
with a rig-time watchdog, each planned inside the arm's safety envelope. Nothing
here blocks or raises on a hardware outcome: the runner reports a
:class:`LegOutcome` and the behaviour decides.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from behaviours.force_watch import RestForce
from behaviours.leg_fit import fit_leg
from hardware.interfaces import Pose

__all__ = [
    "TRANSIT_SPEED",
    "TRANSIT_ACCEL",
    "Leg",
    "LegOutcome",
    "LegRole",
    "action_leg",
    "LegRunner",
    "gripper_idle",
    "jaws_leg",
    "PROBE_JAW_FORCE",
    "zeroed_at_rest",
]

#: UR10e-safe defaults (m/s, m/s^2): well inside the robot's 1 m/s TCP limit.
TRANSIT_SPEED = 0.35
TRANSIT_ACCEL = 1.0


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


#: Force (N) of the jaw moves that shape the probe before a scan (closed to a finger pair,
#: or opened so the leading finger probes): no grip, only the fingers' own travel.
PROBE_JAW_FORCE = 40.0

#: Least wait of a jaw motion (rig s) before its end is read from the gripper's busy flag.
JAW_DWELL = 0.05


def jaws_leg(
    gripper: Any, width: float, force: float, label: str, *, dwell: float = JAW_DWELL
) -> Leg:
    """Move the jaws to ``width`` (m) at ``force`` (N) and wait until they stop (at least
    ``dwell`` rig seconds)."""
    return action_leg(
        lambda: gripper.move(width, force), label, until=gripper_idle(gripper), dwell=dwell
    )


def zeroed_at_rest(
    ft: Any, samples: int, settle: float = 0.1, *, zero: bool = True
) -> tuple[RestForce, list[Leg]]:
    """Legs that settle, zero the wrist F/T (unless ``zero`` is False) and read it at rest
    ``samples`` ticks.

    The :class:`~behaviours.force_watch.RestForce` they fill is returned with them:
    a later leg's guard tares its mean off and sets its threshold from its spread
    (with ``samples`` 0 it stays empty, and the guard falls back on its floor).
    Without the zero the mean keeps whatever load the sensor bears.
    """
    at_rest = RestForce()
    legs = [action_leg(None, "settle", dwell=settle)]
    if zero:
        legs.append(action_leg(ft.zero, "zero F/T"))
    if samples > 0:

        def sampled() -> bool:
            at_rest.add(ft.wrench().force)
            return len(at_rest.samples) >= samples

        legs.append(action_leg(None, "measure F/T at rest", until=sampled))
    return at_rest, legs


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

    def within(self, leg: Leg) -> Leg:
        """The leg planned inside the envelope (:func:`~behaviours.leg_fit.fit_leg`); a part
        the slow zone splits off runs next, and each change is said through ``note``."""
        env = self.envelope
        if env is None or (leg.pose is None and leg.joints is None):
            return leg
        q_now = np.asarray(self.arm.joint_positions(), dtype=float)
        here = self.arm.tcp_pose() if leg.joints is None else None
        fit = fit_leg(env, leg, q_now, here)
        for n in fit.notes:
            self._say(n.message, **n.data)
        if fit.then is not None:
            self.legs.insert(self.index + 1, fit.then)
        return fit.leg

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
        """Stop the arm if a leg of this plan is in progress (a behaviour's terminate on
        preemption).

        Only this plan's own command, while it still runs: py_trees also terminates
        a behaviour that already ended (a memory composite invalidates the children
        before the one it resumes), and by then the arm may be running a later
        behaviour's command, which a stop here would cut short.
        """
        leg = self.current
        if (
            self.cmd is not None
            and self.cmd >= 0
            and self.error is None
            and leg is not None
            and (leg.pose is not None or leg.joints is not None)
        ):
            m = self.arm.motion()
            if m.command_id == self.cmd and m.moving:
                self.arm.stop()
        self.cmd = None
