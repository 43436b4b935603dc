"""The safety layer between a rig and its arm: every command checked by the envelope first.

:class:`SafeArm` wraps any :class:`~hardware.interfaces.Arm` (the UR10e adapter,
the simulated arm) and implements the same protocol. A command the
:class:`~hardware.safety.Envelope` refuses is not sent: its command id's
:meth:`SafeArm.motion` reports ``error="refused by the safety layer: ..."``
naming the limit, and the refusal is recorded in :attr:`SafeArm.violations`.
It never changes a command. :meth:`SafeArm.poll` is the wrist-force stop.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from hardware.body import BodyModel
from hardware.interfaces import Arm, Clock, ForceTorque, MotionState, Pose
from hardware.safety import Envelope, LimitKind, Problem, SafetyLimits, Violation

__all__ = ["SafeArm"]


class SafeArm:
    """An :class:`~hardware.interfaces.Arm` that checks every command against an :class:`Envelope`.

    ``ft`` (optional) feeds the force guard in :meth:`poll`; ``clock`` stamps the
    violations. Pass ``envelope``, or ``limits`` (with ``tool`` and ``body`` for
    path checks) to build one.

    :attr:`speed_scale` (``bt-blind run --speed-scale``, for first trials) scales
    every command's speed and acceleration before it is checked, on every rig
    alike; it is in :meth:`summary`, so the run's record says it.
    """

    def __init__(
        self,
        arm: Arm,
        limits: SafetyLimits | None = None,
        *,
        envelope: Envelope | None = None,
        ft: ForceTorque | None = None,
        clock: Clock | None = None,
        tool: np.ndarray | None = None,
        body: BodyModel | None = None,
    ) -> None:
        if envelope is None:
            if limits is None:
                raise ValueError("SafeArm needs limits or an envelope")
            envelope = Envelope(limits, tool=tool, body=body)
        self.arm = arm
        self.envelope = envelope
        self.limits = envelope.limits
        self.ft = ft
        self.clock = clock
        self.violations: list[Violation] = []
        self.commands_checked = 0
        self.commands_refused = 0
        self.force_latched = False
        self._last_force = np.zeros(3)
        self._next_id = 0
        self._current_id = 0
        self._inner_id: int | None = None
        self._error: str | None = None
        self.speed_scale = 1.0

    # ------------------------------------------------------------------ bookkeeping

    def _now(self) -> float | None:
        return self.clock.now() if self.clock is not None else None

    def _new_id(self) -> int:
        self._next_id += 1
        self._current_id = self._next_id
        return self._current_id

    def _refuse(
        self, kind: LimitKind, message: str, command: str, target: tuple[float, ...]
    ) -> int:
        self.commands_refused += 1
        self.violations.append(Violation(self._now(), kind, message, command, target))
        cid = self._new_id()
        self._inner_id = None
        self._error = f"refused by the safety layer: {command}: {message}"
        return cid

    def _joints_now(self) -> np.ndarray | None:
        try:
            return np.asarray(self.arm.joint_positions(), dtype=float)
        except Exception:  # an arm without joint feedback: TCP checks only
            return None

    # ------------------------------------------------------------------ checks

    def check_linear(self, start: Pose, target: Pose, speed: float, accel: float) -> Problem | None:
        """A problem if a straight-line move from ``start`` to ``target`` breaks a limit."""
        return self.envelope.check_linear(self._joints_now(), start, target, speed, accel)

    def check_joints(self, q: np.ndarray, speed: float, accel: float) -> Problem | None:
        """A problem if a joint move to ``q`` breaks a limit."""
        return self.envelope.check_joints(self._joints_now(), q, speed, accel)

    # ------------------------------------------------------------------ Arm protocol

    def tcp_pose(self) -> Pose:
        """The wrapped arm's TCP pose."""
        return self.arm.tcp_pose()

    def joint_positions(self) -> np.ndarray:
        """The wrapped arm's joint angles."""
        return self.arm.joint_positions()

    def reachable(self, target: Pose) -> bool:
        """Whether the wrapped arm can reach ``target`` with the body inside the envelope."""
        if self.limits.check_point(np.asarray(target.position, dtype=float)) is not None:
            return False
        if self.envelope.lift_to_clear(target, margin=0.0) > 0.0:
            return False  # no configuration of the arm there keeps the body clear
        return self.arm.reachable(target)

    def move_linear(self, target: Pose, speed: float, accel: float) -> int:
        """Check, then start a straight-line move; a refused one reports its reason in :meth:`motion`."""
        self.commands_checked += 1
        speed, accel = speed * self.speed_scale, accel * self.speed_scale
        start = self.arm.tcp_pose()
        tgt = tuple(float(v) for v in target.position)
        problem = self.check_linear(start, target, speed, accel)
        if problem is None and self.force_latched:
            d = np.asarray(target.position, dtype=float) - start.xyz
            f = self._last_force
            nd, nf = float(np.linalg.norm(d)), float(np.linalg.norm(f))
            if nd < 1e-9 or nf < 1e-9 or float(np.dot(d, f)) < 0.1 * nd * nf:
                problem = (
                    LimitKind.FORCE,
                    f"the wrist force {nf:.1f} N is still above the limit; only a motion out "
                    "of the contact (with a part along the reaction force) is allowed",
                )
        if problem is not None:
            return self._refuse(problem[0], problem[1], "move_linear", tgt)
        inner = self.arm.move_linear(target, speed, accel)
        cid = self._new_id()
        self._inner_id = inner
        self._error = None
        return cid

    def move_joints(self, q: np.ndarray, speed: float, accel: float) -> int:
        """Check, then start a joint move; refused while the force guard holds."""
        self.commands_checked += 1
        speed, accel = speed * self.speed_scale, accel * self.speed_scale
        qa = tuple(float(v) for v in np.asarray(q, dtype=float).reshape(-1))
        problem = self.check_joints(np.asarray(q, dtype=float), speed, accel)
        if problem is None and self.force_latched:
            problem = (
                LimitKind.FORCE,
                "the wrist force is still above the limit; joint moves are refused",
            )
        if problem is not None:
            return self._refuse(problem[0], problem[1], "move_joints", qa)
        inner = self.arm.move_joints(np.asarray(q, dtype=float), speed, accel)
        cid = self._new_id()
        self._inner_id = inner
        self._error = None
        return cid

    def stop(self, decel: float = 2.0) -> None:
        """Stop the wrapped arm (never refused)."""
        self.arm.stop(decel)

    def motion(self) -> MotionState:
        """The current command's state, with the refusal or safety stop as its error."""
        if self._inner_id is None:
            if self._current_id == 0:
                return MotionState(moving=False, progress=1.0, error=None, command_id=0)
            return MotionState(
                moving=False, progress=0.0, error=self._error, command_id=self._current_id
            )
        inner = self.arm.motion()
        if self._error is not None:
            return MotionState(
                moving=inner.moving,
                progress=inner.progress,
                error=self._error,
                command_id=self._current_id,
            )
        return replace(inner, command_id=self._current_id)

    # ------------------------------------------------------------------ force guard

    def poll(self) -> None:
        """Check the wrist force; above the limit, stop the arm and abort the current command."""
        if self.ft is None:
            return
        # every reading of the cycle (the sensor runs faster than the ticks), the largest
        mag, fx, fy, fz = max(
            (math.sqrt(x * x + y * y + z * z), x, y, z)  # floats, not a numpy norm
            for x, y, z in (w.force for w in self.ft.samples())
        )
        lim = self.limits.force_limit
        if not self.force_latched and mag <= lim:
            return  # the common case; the force is kept only while the guard holds
        f = np.array((fx, fy, fz), dtype=float)
        self._last_force = f
        if not self.force_latched and mag > lim:
            self.force_latched = True
            moving = self._inner_id is not None and self.arm.motion().moving
            msg = f"wrist force {mag:.1f} N above the limit {lim:.1f} N: arm stopped"
            self.violations.append(
                Violation(self._now(), LimitKind.FORCE, msg, "force_guard", tuple(f))
            )
            if moving:
                self._error = f"stopped by the safety layer: {msg}"
            self.arm.stop(self.limits.stop_decel)
        elif self.force_latched and mag < 0.8 * lim:
            self.force_latched = False

    def summary(self) -> dict:
        """Counts and violations, for the rig's ``info()``."""
        return {
            "commands_checked": self.commands_checked,
            "commands_refused": self.commands_refused,
            "speed_scale": self.speed_scale,
            "violations": [v.to_json() for v in self.violations],
        }
