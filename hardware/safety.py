"""The safety envelope: every commanded motion, simulated or real, is checked before it moves.

Safety belongs to the rig, not to trees. :class:`Envelope` is the robot cell's
safety configuration as a UR integrator would write it (docs/real-robot.md,
"The safety envelope"), checked along the planned path of every command, not
only at its end:

* **the cell**: the TCP stays inside the workspace box;
* **the table plane**: every link and skin pad (:class:`~hardware.body.BodyModel`,
  zone ``ARM``) stays ``arm_clearance`` above the table, wrist 3, the gripper
  and the fingertips (zone ``TOOL``) ``tool_clearance``;
* **the robot's own base**: the tool stays ``base_radius`` away from the base's axis;
* **the slow zone**: with the TCP below ``slow_zone_height`` above the table, its
  speed is capped at ``slow_speed`` (UR's reduced mode, triggered by a plane);
* **speed and acceleration caps**, Cartesian and joint; finite numbers, six
  joints inside +-360 deg;
* **a wrist-force stop** (:meth:`hardware.safe_arm.SafeArm.poll`): above ``force_limit`` the arm
  stops; until the force falls below 80 % of it only motions out of the
  contact (at least 10 % of their length along the reaction force) are accepted.

:class:`hardware.safe_arm.SafeArm` wraps any :class:`~hardware.interfaces.Arm` (the
UR10e adapter, the simulated arm), checks every command against the envelope and
refuses what breaks it.
The layer refuses; it never changes a command. Planning inside the envelope is
the behaviours' job, and the envelope offers them the queries for it
(:meth:`Envelope.lift_to_clear`, :meth:`Envelope.joint_reach`,
:meth:`Envelope.tcp_speed_cap`).

Pure numpy; nothing here talks to hardware directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from hardware import kinematics as kin
from hardware.body import BodyModel, Zone
from hardware.interfaces import Pose, quat_slerp
from hardware.line_path import line_path

__all__ = [
    "SafetyLimits",
    "LimitKind",
    "Violation",
    "Envelope",
    "JOINT_LIMIT",
    "tool_matrix",
]

#: UR10e joint range, every joint: +-360 degrees.
JOINT_LIMIT = 2.0 * math.pi

# Path sampling: a linear path every 2 cm (and 0.1 rad of turn), a joint path every 0.05 rad.
_LINE_STEP = 0.02
_TURN_STEP = 0.1
_JOINT_STEP = 0.05
_MAX_SAMPLES = 96


class LimitKind(str, Enum):
    """Which limit a refused command or a safety stop broke."""

    BOX = "box"
    CLEARANCE = "clearance"
    BASE = "base"
    SLOW_ZONE = "slow_zone"
    SPEED = "speed"
    ACCEL = "accel"
    JOINTS = "joints"
    PATH = "path"
    NONFINITE = "nonfinite"
    FORCE = "force"


Problem = tuple[LimitKind, str]


@dataclass(frozen=True)
class SafetyLimits:
    """The limits every commanded motion must respect (the rig config's ``safety`` section).

    The defaults are the shipped ``configs/ur10e_airskin.yaml`` (a test keeps them equal).
    """

    box_min: tuple[float, float, float] = (-1.35, 0.10, 0.0)
    "Lower corner (x, y, z) of the cell the TCP must stay in, base frame, m."
    box_max: tuple[float, float, float] = (1.35, 1.60, 1.20)
    "Upper corner (x, y, z) of that cell, m."
    table_z: float = 0.0
    "Height of the table surface in the base frame, m."
    arm_clearance: float = 0.02
    "Least height of every link and skin pad above the table plane, m."
    tool_clearance: float = 0.01
    "Least height of wrist 3, the gripper and the fingertips above the table plane, m."
    base_radius: float = 0.12
    "The tool stays this far (horizontally) from the base's axis, m (base housing 9.5 cm)."
    slow_zone_height: float = 0.15
    "Below this height of the TCP above the table the speed cap is slow_speed, m."
    slow_speed: float = 0.10
    "TCP speed cap in the slow zone, m/s (the scan speeds)."
    max_linear_speed: float = 0.5
    "Cap on Cartesian TCP speed, m/s."
    max_linear_accel: float = 1.5
    "Cap on Cartesian TCP acceleration, m/s^2."
    max_joint_speed: float = 1.05
    "Cap on the leading joint's speed, rad/s (the UR10e allows 2.09 on the base joints)."
    max_joint_accel: float = 1.5
    "Cap on the leading joint's acceleration, rad/s^2."
    force_limit: float = 100.0
    "Wrist force (N) above which the arm is stopped."
    stop_decel: float = 3.0
    "Deceleration (m/s^2) of the stop the force guard commands."

    def __post_init__(self) -> None:
        for lo, hi, axis in zip(self.box_min, self.box_max, "xyz", strict=True):
            if not lo < hi:
                raise ValueError(
                    f"workspace box {axis}: lower bound {lo} must be below upper bound {hi}"
                )
        for name in (
            "arm_clearance",
            "tool_clearance",
            "base_radius",
            "slow_zone_height",
            "slow_speed",
            "max_linear_speed",
            "max_linear_accel",
            "max_joint_speed",
            "max_joint_accel",
            "force_limit",
            "stop_decel",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(
                    f"safety limit {name} must be positive (got {getattr(self, name)})"
                )

    @property
    def slow_zone_z(self) -> float:
        """The height below which the TCP moves at slow_speed at most."""
        return self.table_z + self.slow_zone_height

    def clearance(self, zone: Zone) -> float:
        """The least height above the table of a body part in ``zone``."""
        return self.arm_clearance if zone is Zone.ARM else self.tool_clearance

    def check_point(self, p: np.ndarray, what: str = "target") -> Problem | None:
        """A problem if a TCP position is not finite or leaves the cell's box, else None."""
        if not np.all(np.isfinite(p)):
            return LimitKind.NONFINITE, f"{what} position {tuple(p)} is not a finite number"
        for i, axis in enumerate("xyz"):
            lo, hi = self.box_min[i], self.box_max[i]
            if not lo <= p[i] <= hi:
                return (
                    LimitKind.BOX,
                    f"{what} {_fmt(p)} is outside the workspace box: {axis} = {p[i]:.3f} m "
                    f"not in [{lo:.3f}, {hi:.3f}]",
                )
        if p[2] < self.table_z + self.tool_clearance - 1e-9:
            return (
                LimitKind.CLEARANCE,
                f"{what} z = {p[2]:.3f} m is below the tool clearance "
                f"{self.table_z + self.tool_clearance:.3f} m",
            )
        return None


@dataclass(frozen=True)
class Violation:
    """A refused command or a safety stop: when (rig seconds), what kind, and why."""

    t: float | None
    kind: LimitKind
    message: str
    command: str
    target: tuple[float, ...] = field(default=())

    def to_json(self) -> dict:
        """A JSON-ready dict."""
        return {
            "t": self.t,
            "kind": self.kind.value,
            "message": self.message,
            "command": self.command,
            "target": list(self.target),
        }


def _fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(v):.3f}" for v in p) + ")"


def tool_matrix(tcp_offset: tuple[float, ...] | float) -> np.ndarray:
    """The flange-to-TCP transform of a UR tool offset (pose vector, or a distance along z)."""
    if isinstance(tcp_offset, (int, float)):
        T = np.eye(4)
        T[2, 3] = float(tcp_offset)
        return T
    tool = Pose.from_ur(list(tcp_offset))
    return kin.pose_to_matrix(tool.xyz, tool.q)


class Envelope:
    """The limits plus the robot's body: checks along paths, and queries for planning inside.

    ``tool`` is the flange-to-TCP transform and ``body`` the collision model; without
    them (a test arm with no kinematics) only the TCP box and the caps are checked.
    """

    def __init__(
        self,
        limits: SafetyLimits,
        *,
        tool: np.ndarray | None = None,
        body: BodyModel | None = None,
    ) -> None:
        self.limits = limits
        self.tool = None if tool is None else np.asarray(tool, dtype=float)
        self.tool_inv = None if tool is None else np.linalg.inv(self.tool)
        self.body = body
        self._last_line: tuple[tuple, np.ndarray | str] | None = None
        if body is not None:
            self._floor = np.array([limits.table_z + limits.clearance(z) for z in body.zones])
            self._tool_zone = body.zones == Zone.TOOL
            self._names = body.names()

    # ------------------------------------------------------------------ geometry

    def tcp(self, q: np.ndarray) -> np.ndarray:
        """TCP poses (N, 4, 4) of joint configurations (N, 6)."""
        T = kin.fk(np.atleast_2d(q))
        return T @ self.tool if self.tool is not None else T

    def line_configs(self, q0: np.ndarray, target: Pose) -> np.ndarray | str:
        """Joint configurations (N, 6) along the straight TCP line from ``q0`` to ``target``.

        Solved as the controller does (nearest IK solution, sample by sample);
        a string says why the line cannot be followed. The last line is kept: a
        planner's question about a leg and the check of the same command share it.
        """
        key = (np.asarray(q0, dtype=float).tobytes(), tuple(target.position), tuple(target.quat))
        if self._last_line is not None and self._last_line[0] == key:
            return self._last_line[1]
        path = self._solve_line(q0, target)
        self._last_line = (key, path)
        return path

    def _solve_line(self, q0: np.ndarray, target: Pose) -> np.ndarray | str:
        assert self.tool_inv is not None
        T0 = self.tcp(q0)[0]
        p0, quat0 = kin.matrix_to_pose(T0)
        p1 = np.asarray(target.position, dtype=float)
        quat1 = np.asarray(target.quat, dtype=float)
        length = float(np.linalg.norm(p1 - p0))
        turn = 2.0 * math.acos(min(1.0, abs(float(np.dot(quat0, quat1)))))
        n = int(min(_MAX_SAMPLES, max(2, math.ceil(max(length / _LINE_STEP, turn / _TURN_STEP)))))
        qs = [np.asarray(q0, dtype=float)]
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            T = kin.pose_to_matrix(p0 + s * (p1 - p0), quat_slerp(quat0, quat1, float(s)))
            q = kin.ik(T @ self.tool_inv, q_near=qs[-1])
            if q is None:
                return f"no joint solution at {100 * s:.0f} % of the line to {_fmt(p1)}"
            qs.append(q)
        return np.array(qs)

    def _body_problem(self, Q: np.ndarray, what: str) -> Problem | None:
        """The first sample of ``Q`` whose body breaks the table plane or enters the base."""
        if self.body is None:
            return None
        lim = self.limits
        low = self.body.lowest_z(Q)
        start = low[0]
        # a part already below its clearance may move, but never lower
        bad = (low < self._floor - 1e-9) & (low < start - 1e-6)
        if bad.any():
            i, k = np.argwhere(bad)[0]
            return (
                LimitKind.CLEARANCE,
                f"{what}: {self._names[k]} would be {low[i, k] - lim.table_z:.3f} m above the "
                f"table, below its clearance {self._floor[k] - lim.table_z:.3f} m",
            )
        dist = self.body.base_distance(Q)[:, self._tool_zone]
        bad = (dist < lim.base_radius - 1e-9) & (dist < dist[0] - 1e-6)
        if bad.any():
            i, k = np.argwhere(bad)[0]
            name = [n for n, t in zip(self._names, self._tool_zone, strict=True) if t][k]
            return (
                LimitKind.BASE,
                f"{what}: {name} would come {dist[i, k]:.3f} m from the base's axis "
                f"(the tool keeps {lim.base_radius:.3f} m away)",
            )
        return None

    # ------------------------------------------------------------------ checks

    def check_linear(
        self, q0: np.ndarray | None, start: Pose, target: Pose, speed: float, accel: float
    ) -> Problem | None:
        """A problem if a straight-line move from ``start`` (joints ``q0``) breaks a limit."""
        lim = self.limits
        problem = _check_rate(speed, lim.max_linear_speed, "speed", "m/s")
        problem = problem or _check_rate(accel, lim.max_linear_accel, "acceleration", "m/s^2")
        if problem is not None:
            return problem
        q = np.asarray(target.quat, dtype=float)
        if not np.all(np.isfinite(q)) or abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
            return (
                LimitKind.NONFINITE,
                f"target orientation {tuple(target.quat)} is not a unit quaternion",
            )
        p1 = np.asarray(target.position, dtype=float)
        p0 = np.asarray(start.position, dtype=float)
        problem = lim.check_point(p1)
        if problem is not None and not _recovering(problem, p0, p1, lim):
            return problem
        low_z = min(p0[2], p1[2])
        if low_z < lim.slow_zone_z - 1e-9 and speed > lim.slow_speed + 1e-12:
            return (
                LimitKind.SLOW_ZONE,
                f"speed {speed:.3f} m/s with the TCP at z = {low_z:.3f} m: below "
                f"{lim.slow_zone_z:.3f} m the cap is {lim.slow_speed:.3f} m/s",
            )
        if self.tool is None or q0 is None:
            return None
        followed = line_path(q0, target.xyz, target.q, self.tool, self.tool_inv)
        if isinstance(followed, str):  # the arm would refuse it, or stop its program
            return LimitKind.PATH, followed
        # the body along the knots the controller follows (1 cm apart or finer): no
        # second inverse-kinematics sweep of the same line
        return self._body_problem(followed[0], "on the line")

    def check_joints(
        self, q0: np.ndarray | None, q: np.ndarray, speed: float, accel: float
    ) -> Problem | None:
        """A problem if a joint move from ``q0`` to ``q`` breaks a limit."""
        lim = self.limits
        qa = np.asarray(q, dtype=float).reshape(-1)
        if qa.shape != (6,):
            return LimitKind.JOINTS, f"a joint target needs 6 angles (got {qa.size})"
        if not np.all(np.isfinite(qa)):
            return LimitKind.NONFINITE, f"joint target {tuple(qa)} is not finite"
        bad = np.nonzero(np.abs(qa) > JOINT_LIMIT)[0]
        if bad.size:
            j = int(bad[0])
            return (
                LimitKind.JOINTS,
                f"joint {j + 1} target {qa[j]:.3f} rad is outside +-{JOINT_LIMIT:.3f} rad",
            )
        problem = _check_rate(speed, lim.max_joint_speed, "joint speed", "rad/s")
        problem = problem or _check_rate(
            accel, lim.max_joint_accel, "joint acceleration", "rad/s^2"
        )
        if problem is not None or self.tool is None or q0 is None:
            return problem
        Q = self.joint_path(q0, qa)
        P = self.tcp(Q)[:, :3, 3]
        for i, p in enumerate(P[1:], start=1):
            what = "joint path TCP" if i < len(P) - 1 else "joint target TCP"
            problem = lim.check_point(p, what)
            if problem is not None and not _recovering(problem, P[0], p, lim):
                return problem
        cap = self.tcp_speed_cap(q0, qa, speed)
        if cap < speed - 1e-9:
            return (
                LimitKind.SLOW_ZONE,
                f"joint speed {speed:.3f} rad/s moves the TCP faster than "
                f"{lim.slow_speed:.3f} m/s below {lim.slow_zone_z:.3f} m "
                f"(at most {cap:.3f} rad/s there)",
            )
        return self._body_problem(Q, "on the joint path")

    # ------------------------------------------------------------------ planning

    def joint_path(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """Samples (N, 6) of the synchronised joint move from ``q0`` to ``q1``, ends included."""
        q0 = np.asarray(q0, dtype=float)
        q1 = np.asarray(q1, dtype=float)
        span = float(np.max(np.abs(q1 - q0)))
        n = int(min(_MAX_SAMPLES, max(2, math.ceil(span / _JOINT_STEP))))
        s = np.linspace(0.0, 1.0, n + 1)[:, None]
        return q0 + s * (q1 - q0)

    def tcp_speed_cap(self, q0: np.ndarray, q1: np.ndarray, speed: float) -> float:
        """The largest leading-joint speed (<= ``speed``) that keeps the slow zone's TCP cap."""
        if self.tool is None:
            return speed
        lim = self.limits
        q0 = np.asarray(q0, dtype=float)
        dq = np.asarray(q1, dtype=float) - q0
        lead = float(np.max(np.abs(dq)))
        if lead < 1e-9:
            return speed
        Q = self.joint_path(q0, q0 + dq)
        z = self.tcp(Q)[:, 2, 3]
        cap = speed
        for q, zi in zip(Q, z, strict=True):
            if zi < lim.slow_zone_z:
                v = float(np.linalg.norm(kin.jacobian(q, self.tool)[:3] @ (dq / lead)))
                if v * cap > lim.slow_speed:
                    cap = lim.slow_speed / v
        return cap

    def joint_reach(self, q0: np.ndarray, q1: np.ndarray, margin: float = 0.005) -> float:
        """How far (0..1) along the joint move ``q0 -> q1`` the body keeps its clearances.

        ``margin`` (m) is kept on top of them, for the distance a stop takes.
        """
        if self.body is None:
            return 1.0
        ok = self._clear_samples(self.joint_path(q0, q1), margin)
        if ok.all():
            return 1.0
        return max(0.0, (int(np.argmin(ok)) - 1) / (len(ok) - 1))

    def _clear_samples(self, Q: np.ndarray, margin: float) -> np.ndarray:
        """Per sample of ``Q``: whether the body keeps its clearances (plus ``margin``)."""
        assert self.body is not None
        low = self.body.lowest_z(Q)
        ok = np.all((low >= self._floor + margin) | (low >= low[0] - 1e-6), axis=1)
        dist = self.body.base_distance(Q)[:, self._tool_zone]
        r = self.limits.base_radius + margin
        return ok & np.all((dist >= r) | (dist >= dist[0] - 1e-6), axis=1)

    def line_reach(self, q0: np.ndarray, target: Pose, margin: float = 0.005) -> float:
        """How far (0..1) along the straight line to ``target`` the body keeps its clearances."""
        if self.body is None or self.tool is None:
            return 1.0
        path = self.line_configs(q0, target)
        if isinstance(path, str):
            return 1.0  # the arm itself refuses the line, with its own reason
        ok = self._clear_samples(path, margin)
        if ok.all():
            return 1.0
        return max(0.0, (int(np.argmin(ok)) - 1) / (len(ok) - 1))

    def lift_to_clear(
        self, target: Pose, q_near: np.ndarray | None = None, margin: float = 0.002
    ) -> float:
        """How much higher (m, 0 if none) ``target`` must be for the body to keep its clearances.

        With ``q_near`` the body is the one at the target's joint solution nearest
        it (where a straight move from ``q_near`` ends); without, the least lift over
        every solution (planning a pose the arm is not yet near: the arm can come to
        it in the configuration that needs the least). ``inf`` when the target has no
        solution.
        """
        if self.body is None or self.tool_inv is None:
            return 0.0
        F = kin.pose_to_matrix(target.xyz, target.q) @ self.tool_inv
        if q_near is not None:
            q = kin.ik(F, q_near=np.asarray(q_near, dtype=float))
            solutions = [] if q is None else [q]
        else:
            solutions = kin.ik_all(F)
        if not solutions:
            return math.inf
        low = self.body.lowest_z(np.stack(solutions))
        deficit = float(np.min(np.max(self._floor + margin - low, axis=1)))
        tcp_floor = self.limits.table_z + self.limits.tool_clearance + margin
        return max(0.0, deficit, tcp_floor - float(target.xyz[2]))


def _check_rate(value: float, cap: float, what: str, unit: str) -> Problem | None:
    kind = LimitKind.ACCEL if "acceleration" in what else LimitKind.SPEED
    if not (math.isfinite(value) and value > 0):
        return kind, f"{what} must be a positive number of {unit} (got {value})"
    if value > cap + 1e-12:
        return kind, f"{what} {value:.3f} {unit} exceeds the cap {cap:.3f} {unit}"
    return None


def _recovering(problem: Problem, p0: np.ndarray, p1: np.ndarray, lim: SafetyLimits) -> bool:
    """A TCP below its clearance may rise straight up out of it."""
    return (
        problem[0] is LimitKind.CLEARANCE
        and p1[2] > p0[2]
        and float(np.hypot(*(p1[:2] - p0[:2]))) < 0.01
        and lim.check_point(np.array([p1[0], p1[1], lim.table_z + lim.tool_clearance])) is None
    )
