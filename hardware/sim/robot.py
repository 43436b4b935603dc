"""The simulated UR10e's motion control (its body is :mod:`hardware.sim.robot_model`).

Control. Joints are position controlled with UR10e-like torque caps (330,
330, 150, 56, 56, 56 N m) and pybullet's per-joint velocity caps set to the
UR10e's maximum joint speeds, so contact forces are bounded and a contact the
controller notices late pushes or topples the object. Commands never block:

* ``move_linear``: the TCP follows the straight line to the target with a
  trapezoidal speed profile (orientation slerped). The path is solved with the
  closed-form IK (nearest solution, ``hardware.kinematics.ik``) at knots 5 mm
  apart when the command starts, so an unreachable target, a path that leaves
  the workspace or crosses a singularity is refused before anything moves; the
  set-point is interpolated between knots at every physics substep. The speed
  is scaled down where a joint would exceed its maximum speed.
* ``move_joints``: synchronised joint motion (speed and accel of the leading
  joint, rad/s and rad/s^2).
* ``stop(decel)``: decelerates along the current path (m/s^2 at the TCP, rad/s^2
  for joint moves) and drops the command; ``safe_stop`` holds at once.
* A set-point the arm cannot follow (blocked by an obstacle) ends the command
  with a protective-stop error, and the arm holds where it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware import kinematics as kin
from hardware.interfaces import MotionState, Pose
from hardware.line_path import line_path
from hardware.sim.robot_model import (
    ARM_LINKS,
    FINGER_JOINTS,
    JOINT_TORQUES,
    TOOL,
    TOOL_INV,
    TOOL_LINK,
    RobotModel,
    build_robot,
)

__all__ = [
    "ARM_LINKS",
    "TOOL_LINK",
    "FINGER_JOINTS",
    "JOINT_TORQUES",
    "TOOL",
    "TOOL_INV",
    "RobotModel",
    "build_robot",
    "SimArm",
]

MAX_TCP_SPEED = 1.5
MAX_TCP_ACCEL = 10.0
MAX_JOINT_ACCEL = 10.0
# Tracking error (rad) beyond which the arm is considered blocked.
BLOCKED_ERROR = 0.25
# After the set-point reaches the end of its path the command stays "moving" until every
# joint is within SETTLE_TOL of it; if that takes longer than SETTLE_TIMEOUT the command
# ends with an error: the arm was held back (by an object, the table) short of its target.
SETTLE_TOL = 0.02
SETTLE_TIMEOUT = 0.5


# --------------------------------------------------------------------------- profiles


class _Trapezoid:
    """Rest-to-rest trapezoidal (or triangular) profile over a path of length ``L``."""

    def __init__(self, L: float, v: float, a: float) -> None:
        self.L, self.v, self.a = L, v, a
        if L <= 0:
            self.ta, self.tf, self.T, self.vp = 0.0, 0.0, 0.0, 0.0
        elif L < v * v / a:
            self.vp = math.sqrt(L * a)
            self.ta = self.vp / a
            self.tf = 0.0
            self.T = 2 * self.ta
        else:
            self.vp = v
            self.ta = v / a
            self.tf = (L - v * v / a) / v
            self.T = 2 * self.ta + self.tf

    def at(self, t: float) -> tuple[float, float, bool]:
        """Path position, speed and done flag at ``t`` seconds after the start."""
        if t >= self.T:
            return self.L, 0.0, True
        if t <= 0:
            return 0.0, 0.0, False
        a, ta, vp = self.a, self.ta, self.vp
        if t < ta:
            return 0.5 * a * t * t, a * t, False
        if t < ta + self.tf:
            return 0.5 * a * ta * ta + vp * (t - ta), vp, False
        td = self.T - t
        return self.L - 0.5 * a * td * td, a * td, False


class _Decel:
    """Deceleration from ``(s0, v0)`` at ``a`` to rest, clipped at ``L``."""

    def __init__(self, s0: float, v0: float, a: float, L: float) -> None:
        self.s0, self.v0, self.a, self.L = s0, v0, a, L
        self.T = v0 / a if a > 0 else 0.0

    def at(self, t: float) -> tuple[float, float, bool]:
        """Path position, speed and done flag ``t`` seconds after the stop began."""
        if t >= self.T:
            s = self.s0 + 0.5 * self.v0 * self.T
            return min(s, self.L), 0.0, True
        s = self.s0 + self.v0 * t - 0.5 * self.a * t * t
        if s >= self.L:
            return self.L, 0.0, True
        return s, self.v0 - self.a * t, False


@dataclass
class _Command:
    id: int
    kind: str
    knots: np.ndarray  # (n, 6)
    ds: float
    L: float
    profile: object
    t0: float
    stopping: bool = False
    settle_t0: float | None = None
    #: A stop decided but not yet acting (the controller's latency): (rig time, deceleration).
    stop_at: tuple[float, float] | None = None
    #: The stop decelerates the joints (``stopj``), not along the path (``stopl``).
    stop_joints: bool = False
    #: Once a joint-space stop acts, the command's progress stays where it was.
    progress_at_stop: float | None = None
    #: The deceleration of the stop under way (m/s^2 along the path, or rad/s^2).
    stop_decel: float = 0.0

    def __post_init__(self) -> None:
        # plain lists: the set-point is interpolated at every substep, where numpy's
        # per-call overhead on 6-vectors would dominate
        self.knot_list = self.knots.tolist()
        self.diff_list = np.diff(self.knots, axis=0).tolist()
        self.last = len(self.knot_list) - 2


# --------------------------------------------------------------------------- arm


class SimArm:
    """The simulated arm (implements :class:`hardware.interfaces.Arm`).

    The rig calls :meth:`control` before every physics substep with the rig
    time at the end of that substep, and :meth:`check` now and then to catch a
    blocked arm.
    """

    def __init__(self, p, client: int, model: RobotModel, now, stop_latency: float = 0.0) -> None:
        self._p = p
        self._client = client
        self._m = model
        self._now = now
        #: Seconds from a stop command to the deceleration (fidelity.stop_latency_s).
        self.stop_latency = float(stop_latency)
        self._joints = list(model.arm_joints)
        self._forces = list(JOINT_TORQUES)
        self._kp = [0.2] * 6
        self._kd = [1.0] * 6
        self._next_id = 0
        self.reset()

    def reset(self) -> None:
        """No command; hold the present configuration."""
        self.stepped()
        self._cmd: _Command | None = None
        self._state = MotionState(moving=False, progress=1.0, error=None, command_id=self._next_id)
        self._progress = 1.0
        self._q_sp = self.joint_positions()
        self._hold(self._q_sp)

    # ------------------------------------------------------------------ low level

    def _hold(self, q: np.ndarray) -> None:
        self._p.setJointMotorControlArray(
            self._m.body,
            self._joints,
            self._p.POSITION_CONTROL,
            targetPositions=[float(v) for v in q],
            targetVelocities=[0.0] * 6,
            forces=self._forces,
            positionGains=self._kp,
            velocityGains=self._kd,
            physicsClientId=self._client,
        )

    def stepped(self) -> None:
        """The physics moved (a substep, a reset): the joint and TCP reads are taken afresh.

        The rig calls it after every ``stepSimulation``; between two steps the joints
        cannot change, so each is read from PyBullet (and the TCP solved) once.
        """
        self._q_now: list[float] | None = None
        self._tcp_now: Pose | None = None

    def _joints_now(self) -> list[float]:
        q = self._q_now
        if q is None:
            s = self._p.getJointStates(self._m.body, self._joints, physicsClientId=self._client)
            q = self._q_now = [j[0] for j in s]
        return q

    def joint_positions(self) -> np.ndarray:
        """The six joint angles (rad) from the physics."""
        return np.array(self._joints_now())

    def joint_velocities(self) -> np.ndarray:
        """The six joint speeds (rad/s) from the physics."""
        s = self._p.getJointStates(self._m.body, self._joints, physicsClientId=self._client)
        return np.array([j[1] for j in s])

    def tcp_pose(self) -> Pose:
        """The TCP (between the fingertips) in the base frame, from the measured joints."""
        pose = self._tcp_now
        if pose is None:
            pos, quat = kin.matrix_to_pose(kin.fk(self.joint_positions(), TOOL))
            pose = self._tcp_now = Pose(tuple(pos.tolist()), tuple(quat.tolist()))
        return pose

    def flange_matrix(self) -> np.ndarray:
        """The flange frame (4x4) from the measured joints."""
        return kin.fk(self.joint_positions())

    # ------------------------------------------------------------------ commands

    def _new_id(self) -> int:
        self._next_id += 1
        return self._next_id

    def _refuse(self, cid: int, why: str) -> int:
        if self._cmd is not None:
            self.stop(2.0)
        self._state = MotionState(moving=False, progress=0.0, error=why, command_id=cid)
        return cid

    def reachable(self, target: Pose) -> bool:
        """Whether the TCP pose has an IK solution within the joint limits."""
        try:
            T = kin.pose_to_matrix(target.xyz, target.q) @ TOOL_INV
        except (ValueError, AttributeError, TypeError):
            return False
        return kin.ik(T, q_near=self.joint_positions()) is not None

    def _plan_linear(self, target: Pose, q0: np.ndarray) -> tuple[np.ndarray, float, float] | str:
        """Knots (n, 6), knot spacing and path length for a straight TCP line, or why not."""
        return line_path(q0, target.xyz, target.q, TOOL, TOOL_INV)

    def move_linear(self, target: Pose, speed: float, accel: float) -> int:
        """Start a straight-line TCP motion to ``target``; returns the command id. Never blocks."""
        cid = self._new_id()
        try:
            speed, accel = float(speed), float(accel)
            pos = np.asarray(target.position, dtype=float)
            qv = np.asarray(target.quat, dtype=float)
        except (TypeError, ValueError, AttributeError):
            return self._refuse(
                cid, f"move_linear needs a Pose and numbers (got {target!r}, {speed!r}, {accel!r})"
            )
        if not (math.isfinite(speed) and speed > 0 and math.isfinite(accel) and accel > 0):
            return self._refuse(cid, f"speed and accel must be positive (got {speed}, {accel})")
        if (
            pos.shape != (3,)
            or qv.shape != (4,)
            or not np.all(np.isfinite(pos))
            or not np.all(np.isfinite(qv))
            or np.linalg.norm(qv) < 1e-9
        ):
            return self._refuse(cid, f"invalid target pose {target!r}")
        q0 = self.joint_positions()
        plan = self._plan_linear(Pose(tuple(pos), tuple(qv)), q0)
        if isinstance(plan, str):
            return self._refuse(cid, plan)
        knots, ds, L = plan
        speed = min(speed, MAX_TCP_SPEED)
        accel = min(accel, MAX_TCP_ACCEL)
        if L > 0:
            rate = np.max(np.abs(np.diff(knots, axis=0)), axis=0) / ds  # rad per m, per joint
            with np.errstate(divide="ignore"):
                allowed = np.where(rate > 1e-9, kin.MAX_JOINT_SPEED / rate, np.inf)
            speed = min(speed, 0.97 * float(allowed.min()))
        self._start(
            _Command(cid, "linear", knots, ds, L, _Trapezoid(L, speed, accel), self._now()), q0
        )
        return cid

    def move_joints(self, q: np.ndarray, speed: float, accel: float) -> int:
        """Start a synchronised joint motion (speed rad/s, accel rad/s^2); returns the command id."""
        cid = self._new_id()
        try:
            qt = np.asarray(q, dtype=float).reshape(-1)
            speed, accel = float(speed), float(accel)
        except (TypeError, ValueError):
            return self._refuse(cid, f"move_joints needs 6 joint angles and numbers (got {q!r})")
        if qt.shape != (6,) or not np.all(np.isfinite(qt)):
            return self._refuse(cid, f"move_joints needs 6 finite joint angles (got {q!r})")
        if not (math.isfinite(speed) and speed > 0 and math.isfinite(accel) and accel > 0):
            return self._refuse(cid, f"speed and accel must be positive (got {speed}, {accel})")
        lo, hi = kin.JOINT_LIMITS[:, 0], kin.JOINT_LIMITS[:, 1]
        bad = np.nonzero((qt < lo) | (qt > hi))[0]
        if bad.size:
            j = int(bad[0])
            return self._refuse(
                cid,
                f"joint {j + 1} target {qt[j]:.3f} rad is outside its limits [{lo[j]:.3f}, {hi[j]:.3f}]",
            )
        q0 = self.joint_positions()
        dq = qt - q0
        L = float(np.max(np.abs(dq)))
        if L > 1e-9:
            share = np.abs(dq) / L
            with np.errstate(divide="ignore"):
                allowed = np.where(share > 1e-9, kin.MAX_JOINT_SPEED / share, np.inf)
            speed = min(speed, float(allowed.min()))
        accel = min(accel, MAX_JOINT_ACCEL)
        knots = np.stack([q0, qt])
        self._start(
            _Command(
                cid, "joint", knots, max(L, 1e-9), L, _Trapezoid(L, speed, accel), self._now()
            ),
            q0,
        )
        return cid

    def _start(self, cmd: _Command, q0: np.ndarray) -> None:
        self._cmd = cmd
        self._q_sp = q0.copy()
        self._q_list = q0.tolist()
        self._state = MotionState(moving=True, progress=0.0, error=None, command_id=cmd.id)
        self._progress = 0.0
        if cmd.L <= 0:
            self._finish(cmd.knots[-1])

    def stop(self, decel: float = 2.0, joints: bool = False) -> None:
        """Decelerate along the current path at ``decel`` and drop the command.

        ``joints``: as UR's ``stopj``, every joint decelerates from its present speed to
        rest in the same time, the fastest at ``decel`` (rad/s^2): the set-point goes on
        along the joints' present direction, so a linear move's tool leaves its line a
        little while it stops.

        A stop while one is under way replaces it, as a UR controller's does (ur_rtde's
        script kills its stop thread and runs the new stop): from where the set-point is
        then, at the new deceleration. A second stop like the first changes nothing.
        """
        cmd = self._cmd
        if cmd is None:
            return
        try:
            a = float(decel)
        except (TypeError, ValueError):
            a = 2.0
        if not math.isfinite(a) or a <= 0:
            a = 2.0
        if cmd.stopping and (cmd.stop_decel, cmd.stop_joints) == (a, bool(joints)):
            return
        t = self._now() + self.stop_latency
        if cmd.stop_at is not None:  # the first stop is not acting yet: it acts as this one
            t = cmd.stop_at[0]
        if cmd.profile.at(t - cmd.t0)[2]:
            return
        cmd.stopping = True
        cmd.stop_decel = a
        cmd.stop_at = (t, a)
        cmd.stop_joints = bool(joints)
        if self.stop_latency <= 0:
            self._begin_stop(cmd)

    def _begin_stop(self, cmd: _Command) -> None:
        """Switch a command to its deceleration at the time its stop takes effect."""
        assert cmd.stop_at is not None
        t, a = cmd.stop_at
        cmd.stop_at = None
        s, v, done = cmd.profile.at(t - cmd.t0)
        if done:
            return
        if cmd.stop_joints:
            q0, qd0 = self._setpoint(s, v, cmd)
            v0 = max(abs(x) for x in qd0)
            if cmd.progress_at_stop is None:  # a second stop: the path's progress stays
                cmd.progress_at_stop = min(1.0, s / cmd.L) if cmd.L > 0 else 1.0
            half = 0.5 * v0 / a  # the stop takes v0 / a; each joint covers half its speed x that
            L = max(v0 * half, 1e-12)
            cmd.knots = np.array([q0, [q + qd * half for q, qd in zip(q0, qd0)]])  # noqa: B905
            cmd.__post_init__()
            cmd.ds = L
            cmd.profile = _Decel(0.0, v0, a, L)
            cmd.t0 = t
            return
        cmd.profile = _Decel(s, v, a, cmd.L)
        cmd.t0 = t

    def safe_stop(self) -> None:
        """Hold where the arm is now (an immediate stop); drops any command."""
        q = self.joint_positions()
        if self._cmd is not None:
            self._state = MotionState(
                moving=False, progress=self._progress, error=None, command_id=self._cmd.id
            )
        self._cmd = None
        self._q_sp = q
        self._hold(q)

    def commanded(self) -> bool:
        """Whether a command is running (the set-point may be moving); cheap, for sensors."""
        return self._cmd is not None

    def motion(self) -> MotionState:
        """The latest command's progress, completion and error."""
        cmd = self._cmd
        if cmd is not None:
            return MotionState(moving=True, progress=self._progress, error=None, command_id=cmd.id)
        return self._state

    # ------------------------------------------------------------------ rig side

    def _finish(self, q_end: np.ndarray) -> None:
        cmd = self._cmd
        prog = 1.0
        if cmd is not None and cmd.progress_at_stop is not None:
            prog = cmd.progress_at_stop
        elif cmd is not None and cmd.stopping and cmd.L > 0:
            s, _v, _d = cmd.profile.at(math.inf)
            prog = min(1.0, s / cmd.L)
        self._q_sp = q_end.copy()
        self._hold(q_end)
        self._cmd = None
        cid = cmd.id if cmd is not None else self._state.command_id
        self._state = MotionState(moving=False, progress=prog, error=None, command_id=cid)

    def _setpoint(self, s: float, v: float, cmd: _Command) -> tuple[list[float], list[float]]:
        x = s / cmd.ds
        i = min(int(x), cmd.last)
        f = x - i
        k, d = cmd.knot_list[i], cmd.diff_list[i]
        r = v / cmd.ds
        return [a + f * b for a, b in zip(k, d)], [b * r for b in d]  # noqa: B905 - both 6 long

    def control(self, t_next: float) -> None:
        """Set the joint targets for the substep ending at rig time ``t_next``."""
        cmd = self._cmd
        if cmd is None:
            return
        if cmd.settle_t0 is not None:
            self._settle(cmd, t_next)
            return
        if cmd.stop_at is not None and t_next >= cmd.stop_at[0]:
            self._begin_stop(cmd)
        s, v, done = cmd.profile.at(t_next - cmd.t0)
        q, qd = self._setpoint(s, v, cmd)
        if done:
            cmd.settle_t0 = t_next
            self._q_list = q
            self._hold(np.array(q))
            if cmd.L > 0 and cmd.progress_at_stop is None:
                self._progress = min(1.0, s / cmd.L)
            self._settle(cmd, t_next)
            return
        self._q_list = q
        self._p.setJointMotorControlArray(
            self._m.body,
            self._joints,
            self._p.POSITION_CONTROL,
            targetPositions=q,
            targetVelocities=qd,
            forces=self._forces,
            positionGains=self._kp,
            velocityGains=self._kd,
            physicsClientId=self._client,
        )
        if cmd.L > 0 and cmd.progress_at_stop is None:
            self._progress = min(1.0, s / cmd.L)

    def _settle(self, cmd: _Command, t_next: float) -> None:
        """End a command whose set-point is at rest once the joints have caught up."""
        q_end = np.asarray(self._q_list)
        err = np.abs(q_end - self.joint_positions())
        if float(err.max()) <= SETTLE_TOL:
            self._finish(q_end)
            return
        if t_next - cmd.settle_t0 > SETTLE_TIMEOUT:
            j = int(np.argmax(err))
            q = self.joint_positions()
            self._cmd = None
            self._q_sp = q
            self._hold(q)
            self._state = MotionState(
                moving=False,
                progress=self._progress,
                error=(
                    f"the arm stopped short of its target: joint {j + 1} is {err[j]:.3f} rad "
                    "away (held back by contact?)"
                ),
                command_id=cmd.id,
            )

    def check(self) -> None:
        """Abort the command with a protective stop if the arm cannot follow its set-point."""
        if self._cmd is None or self._cmd.settle_t0 is not None:
            return
        q = self.joint_positions()
        err = np.abs(np.asarray(self._q_list) - q)
        j = int(np.argmax(err))
        if err[j] > BLOCKED_ERROR:
            prog = self._progress
            cid = self._cmd.id
            self._cmd = None
            self._q_sp = q
            self._hold(q)
            self._state = MotionState(
                moving=False,
                progress=prog,
                error=f"protective stop: the arm is blocked (joint {j + 1} is {err[j]:.2f} rad behind its set-point)",
                command_id=cid,
            )
