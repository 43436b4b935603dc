"""The rig's protocols and value types, shared by the simulated and the real rig.

Behaviours are typed against these protocols only, never against a concrete
driver, so one tree runs unchanged in PyBullet and on the UR10e. Everything
here is plain Python and numpy: no pybullet, no py_trees, no network.

Frames and units: the robot base is the origin, the table extends along +y,
x is lateral, z is up. Metres, seconds, newtons, radians throughout.
Quaternions are (x, y, z, w), as in pybullet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = [
    "Pose",
    "Wrench",
    "PadGeometry",
    "PadReading",
    "Footprint",
    "GraspState",
    "MotionState",
    "Clock",
    "Arm",
    "Skin",
    "ForceTorque",
    "Gripper",
    "Rig",
    "RigFault",
    "Workspace",
    "quat_from_rotvec",
    "rotvec_from_quat",
    "quat_from_euler",
    "quat_multiply",
    "quat_slerp",
    "rotation_matrix",
]


class RigFault(RuntimeError):
    """A hardware or simulator fault: protective stop, lost connection, physics error.

    The rig stops the robot before raising it; the CLI maps it to exit code 3.
    ``stopped`` says how the rig stopped it, in words, when the message already
    says so (the real rig's faults); None leaves that to whoever reports it.
    """

    def __init__(self, message: str = "", *, stopped: str | None = None) -> None:
        super().__init__(message)
        self.stopped = stopped


# --------------------------------------------------------------------------- rotations


def quat_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w) of an axis-angle vector, the UR pose convention."""
    v = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = v / angle
    s = np.sin(angle / 2.0)
    return np.array([axis[0] * s, axis[1] * s, axis[2] * s, np.cos(angle / 2.0)])


def rotvec_from_quat(quat: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a quaternion (x, y, z, w), angle in [0, pi]."""
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    s = float(np.linalg.norm(q[:3]))
    if s < 1e-12:
        return np.zeros(3)
    angle = 2.0 * np.arctan2(s, q[3])
    return q[:3] / s * angle


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion of extrinsic x-y-z rotations (roll, pitch, yaw), as pybullet's."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of two (x, y, z, w) quaternions (apply b, then a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quat_slerp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """Spherical linear interpolation between two unit quaternions, t in [0, 1]."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    dot = float(np.dot(a, b))
    if dot < 0.0:
        b, dot = -b, -dot
    if dot > 0.9995:
        q = a + t * (b - a)
        return q / np.linalg.norm(q)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    return (np.sin((1 - t) * theta) * a + np.sin(t * theta) * b) / np.sin(theta)


def rotation_matrix(quat: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion (x, y, z, w) (:func:`hardware.transforms.quat_to_matrix`)."""
    from hardware.transforms import quat_to_matrix

    return quat_to_matrix(quat)


# --------------------------------------------------------------------------- value types


@dataclass(frozen=True)
class Pose:
    """A rigid pose in the base frame: position (m) and orientation quaternion (x, y, z, w)."""

    position: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @property
    def xyz(self) -> np.ndarray:
        """The position as a numpy array."""
        return np.asarray(self.position, dtype=float)

    @property
    def q(self) -> np.ndarray:
        """The orientation as a numpy quaternion."""
        return np.asarray(self.quat, dtype=float)

    @classmethod
    def from_ur(cls, pose: list[float] | np.ndarray) -> Pose:
        """From a UR pose vector [x, y, z, rx, ry, rz] (axis-angle)."""
        p = [float(v) for v in pose]
        return cls(tuple(p[:3]), tuple(float(v) for v in quat_from_rotvec(np.array(p[3:]))))

    def to_ur(self) -> list[float]:
        """As a UR pose vector [x, y, z, rx, ry, rz] (axis-angle)."""
        return [*map(float, self.position), *map(float, rotvec_from_quat(self.q))]

    def with_position(self, xyz: np.ndarray | tuple[float, float, float]) -> Pose:
        """The same orientation at another position."""
        return Pose(tuple(float(v) for v in xyz), self.quat)


@dataclass(frozen=True)
class Wrench:
    """Force (N) and torque (N m) in the base frame, as measured at the flange."""

    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def force_magnitude(self) -> float:
        """Euclidean norm of the force."""
        f = self.force
        return math.hypot(float(f[0]), float(f[1]), float(f[2]))  # floats: guards ask per sample

    @property
    def lateral_force(self) -> float:
        """Norm of the force in the table plane (x, y): what a lateral probe feels."""
        return math.hypot(float(self.force[0]), float(self.force[1]))


@dataclass(frozen=True)
class PadGeometry:
    """One skin pad: which link carries it, where, and how large it is.

    ``offset`` is the pad centre in the link frame and ``quat`` the pad frame in
    the link frame; the pad's sensitive face is its local +z side, ``size`` is
    (length along local x, width along local y) in metres.
    """

    name: str
    link: str
    offset: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    size: tuple[float, float]
    thickness: float = 0.02


@dataclass(frozen=True)
class PadReading:
    """One pad's latest sample: pressure (arbitrary units, 0 at rest) and contact flag."""

    name: str
    pressure: float
    contact: bool
    stamp: float


@dataclass(frozen=True)
class Footprint:
    """A pad projected on the table: the rectangle's four corners (x, y) and the pad's lowest z.

    The corners run around the rectangle in order. ``min_z`` is the height of
    the pad's lowest point above the base frame's origin, the probe height of
    the paper's precise localization.
    """

    pad: str
    corners: tuple[tuple[float, float], ...]
    min_z: float
    #: Height of the pad's highest point (an object it touched is no taller); None if unknown.
    max_z: float | None = None

    @property
    def center(self) -> np.ndarray:
        """Mean of the corners."""
        return np.mean(np.asarray(self.corners, dtype=float), axis=0)


@dataclass(frozen=True)
class GraspState:
    """The gripper's state: jaw opening, whether it moves, and whether it holds something."""

    width: float
    busy: bool
    grasp_detected: bool
    force: float = 0.0


@dataclass(frozen=True)
class MotionState:
    """Progress of the arm's current command.

    ``progress`` is the fraction of the path done (0..1); ``error`` is set when
    the command was refused or aborted (unreachable pose, joint limit, fault).
    """

    moving: bool
    progress: float = 1.0
    error: str | None = None
    command_id: int = 0


@dataclass
class Workspace:
    """Geometry of the task the trees need: table, basket, safety clearance, scan area.

    Provided by the rig (``rig.workspace``); the real rig reads it from its config.
    """

    table_z: float = 0.0
    safety_clearance: float = 0.10
    x_range: tuple[float, float] = (-0.40, 0.40)
    y_range: tuple[float, float] = (0.25, 0.95)
    basket_xy: tuple[float, float] = (0.65, 0.35)
    basket_drop_z: float = 0.45
    basket_size: tuple[float, float] = (0.30, 0.32)
    "Outer x/y size of the basket, centred on ``basket_xy``: an obstacle for low arm moves."
    home_q: tuple[float, ...] = field(default_factory=lambda: (0.0, -1.57, 1.57, -1.57, -1.57, 0.0))


# --------------------------------------------------------------------------- protocols


@runtime_checkable
class Clock(Protocol):
    """The rig's time: simulated seconds in the sim, monotonic seconds on hardware."""

    def now(self) -> float:
        """Seconds since the rig started."""
        ...


@runtime_checkable
class Arm(Protocol):
    """A 6-axis arm with non-blocking Cartesian-linear and joint motions."""

    def tcp_pose(self) -> Pose:
        """The tool centre point in the base frame."""
        ...

    def joint_positions(self) -> np.ndarray:
        """The six joint angles (rad)."""
        ...

    def move_linear(self, target: Pose, speed: float, accel: float) -> int:
        """Start a straight-line TCP motion; returns a command id. Never blocks."""
        ...

    def move_joints(self, q: np.ndarray, speed: float, accel: float) -> int:
        """Start a joint-space motion (speed in rad/s); returns a command id. Never blocks."""
        ...

    def stop(self, decel: float = 2.0) -> None:
        """Decelerate to rest (m/s^2 at the TCP) and drop the current command."""
        ...

    def motion(self) -> MotionState:
        """The current command's progress, completion and error."""
        ...

    def reachable(self, target: Pose) -> bool:
        """Whether inverse kinematics has a solution within the joint limits."""
        ...


@runtime_checkable
class Skin(Protocol):
    """Whole-body pressure-sensitive pads with a per-pad touch detector."""

    def pads(self) -> list[PadGeometry]:
        """Every pad's geometry."""
        ...

    def readings(self) -> list[PadReading]:
        """The latest sample of every pad (refreshed at the skin's own rate)."""
        ...

    def contacts(self) -> list[str]:
        """Names of the pads whose touch detector fires now."""
        ...

    def footprint(self, pad: str) -> Footprint:
        """The pad's rectangle projected on the table at the current arm pose."""
        ...

    def reset_detector(self) -> None:
        """Restart the touch detectors' baselines (after a contact was handled)."""
        ...


@runtime_checkable
class ForceTorque(Protocol):
    """The wrist force/torque sensor."""

    def wrench(self) -> Wrench:
        """The latest wrench in the base frame, bias removed since the last zero()."""
        ...

    def samples(self) -> Sequence[Wrench]:
        """Every reading since the rig's previous control cycle began, oldest first, the
        latest last (never empty; none from before the last zero()).

        The sensor runs faster than the tree ticks (the UR10e's at 500 Hz): a guard on
        a threshold looks at every reading, or it misses a contact's transient that
        falls between two ticks (a light object that slides away under the probe
        pushes above the threshold only while it starts to move).
        """
        ...

    def zero(self) -> None:
        """Take the current reading as the bias (the arm should be at rest, free)."""
        ...


@runtime_checkable
class Gripper(Protocol):
    """A parallel gripper (OnRobot RG6-like)."""

    max_width: float
    max_force: float
    effective_width: float
    tcp_offset: float

    def move(self, width: float, force: float) -> None:
        """Start moving the jaws to ``width`` (m) with at most ``force`` (N). Never blocks."""
        ...

    def stop(self) -> None:
        """Stop the jaws where they are."""
        ...

    def state(self) -> GraspState:
        """Width, busy flag and grasp detection."""
        ...


@runtime_checkable
class Rig(Protocol):
    """Everything a tree may drive, bundled: the one object handed to behaviours at setup.

    Parts a rig does not have are ``None`` (the null rig has only a clock). The
    simulated and the real rig's ``arm`` is the safety layer
    (:class:`hardware.safe_arm.SafeArm`); its ``envelope`` answers the planning
    questions behaviours ask to stay inside the limits (``behaviours.motion.LegRunner``).
    """

    name: str
    clock: Clock
    arm: Arm | None
    skin: Skin | None
    ft: ForceTorque | None
    gripper: Gripper | None
    workspace: Workspace

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds of rig time pass: step physics, or wait and poll drivers."""
        ...

    def safe_stop(self) -> None:
        """Stop every actuator now. Idempotent, never raises."""
        ...

    def close(self) -> None:
        """Release the rig's resources (physics client, sockets)."""
        ...

    def info(self) -> dict:
        """Facts for results and logs: ``objects_total`` and ``objects_in_bin`` (or None), scene, seed."""
        ...
