"""UR10e kinematics in pure numpy: forward, closed-form inverse, Jacobian.

The simulated rig places its link bodies and skin pads with :func:`fk_all` and
drives Cartesian motions through :func:`ik`; behaviours and experiments may use
the same functions for geometry. Nothing here imports pybullet, so the maths is
tested alone and is shared by the simulated and the real rig.

Frames follow Universal Robots' standard DH convention ("Parameters for
calculations of kinematics and dynamics"): frame 0 is the robot base (the
controller's ``base`` frame, z up), frame 6 the tool flange (z out of the
flange). The project mounts the base at the origin with the table along +y, so
the base frame is the world frame. Each DH link transform is
``Rz(theta) Tz(d) Tx(a) Rx(alpha)``.

All functions accept one configuration ``q`` of shape (6,) or a batch of shape
(N, 6); poses are 4x4 homogeneous matrices (or (N, 4, 4) batches).

Example:
    >>> import numpy as np
    >>> q = np.array([0.3, -1.2, 1.4, -1.7, -1.57, 0.2])
    >>> T = fk(q)
    >>> bool(np.allclose(fk(ik(T, q_near=q)), T))
    True
"""

from __future__ import annotations

import math

import numpy as np

from hardware.transforms import matrix_to_quat, pose_matrix

__all__ = [
    "D1",
    "A2",
    "A3",
    "D4",
    "D5",
    "D6",
    "DH",
    "DH_A",
    "DH_D",
    "DH_ALPHA",
    "LINK_MASSES",
    "JOINT_LIMITS",
    "MAX_JOINT_SPEED",
    "REACH",
    "dh_matrix",
    "fk",
    "fk_all",
    "ik_all",
    "ik",
    "nearest_equivalent",
    "jacobian",
    "pose_to_matrix",
    "matrix_to_pose",
]

# --------------------------------------------------------------------------- constants

D1 = 0.1807
A2 = -0.6127
A3 = -0.57155
D4 = 0.17415
D5 = 0.11985
D6 = 0.11655

#: Standard DH parameters per joint, arrays of shape (6,).
DH_A = np.array([0.0, A2, A3, 0.0, 0.0, 0.0])
DH_D = np.array([D1, 0.0, 0.0, D4, D5, D6])
DH_ALPHA = np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0])

#: The DH table as rows (a, d, alpha), one per joint.
DH: tuple[tuple[float, float, float], ...] = tuple(
    (float(a), float(d), float(al)) for a, d, al in zip(DH_A, DH_D, DH_ALPHA, strict=True)
)

#: Link masses in kg (base-shoulder link .. wrist 3), from UR's published table.
LINK_MASSES = np.array([7.369, 13.051, 3.989, 2.1, 1.98, 0.615])

#: Joint limits in rad, shape (6, 2) of (lower, upper): +-360 degrees on every joint.
JOINT_LIMITS = np.tile(np.array([-2.0 * math.pi, 2.0 * math.pi]), (6, 1))

#: Maximum joint speeds in rad/s: 120 deg/s base and shoulder, 180 deg/s elbow and wrists.
MAX_JOINT_SPEED = np.radians([120.0, 120.0, 180.0, 180.0, 180.0, 180.0])

#: Nominal reach in m (UR datasheet).
REACH = 1.3

_SA = np.sin(DH_ALPHA)
_CA = np.cos(DH_ALPHA)
# Exact zeros/ones for the right-angle twists, so q = 0 gives clean frames.
_SA[np.abs(_SA) < 1e-15] = 0.0
_CA[np.abs(_CA) < 1e-15] = 0.0

# Tolerances of the closed-form solver.
_ARG_TOL = 1e-9  # how far past +-1 an acos argument may be and still count as reachable
_SING_TOL = 1e-10  # |sin(theta5)| below this: wrist singular, theta6 is free
_VERIFY_TOL = 1e-7  # a solution must reproduce the target to this (m and matrix entries)


# --------------------------------------------------------------------------- forward


def _as_q(q: np.ndarray, name: str = "q") -> np.ndarray:
    """``q`` as a float array of shape (..., 6), with a clear error otherwise."""
    arr = np.asarray(q, dtype=float)
    if arr.shape[-1:] != (6,):
        raise ValueError(f"{name} must have 6 joint values in its last axis, got shape {arr.shape}")
    return arr


def _dh_parts(joint: int) -> np.ndarray:
    """Constant matrices (Kc, Ks, K1) with ``A(theta) = cos(theta) Kc + sin(theta) Ks + K1``."""
    K = np.array(
        [
            [1.0, 0.0, 0.0, DH_A[joint]],
            [0.0, _CA[joint], -_SA[joint], 0.0],
            [0.0, _SA[joint], _CA[joint], DH_D[joint]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )  # Tz(d) Tx(a) Rx(alpha)
    Pc = np.diag([1.0, 1.0, 0.0, 0.0])
    Ps = np.zeros((4, 4))
    Ps[0, 1], Ps[1, 0] = -1.0, 1.0
    Pz = np.diag([0.0, 0.0, 1.0, 1.0])
    return np.stack([Pc @ K, Ps @ K, Pz @ K])


_DH_PARTS = [_dh_parts(j) for j in range(6)]
_DH_KC, _DH_KS, _DH_K1 = (np.stack([P[i] for P in _DH_PARTS]) for i in range(3))  # (6, 4, 4)


def _link_matrices(q: np.ndarray) -> np.ndarray:
    """All six DH link transforms at once: shape ``q.shape[:-1] + (6, 4, 4)``."""
    th = q[..., None, None]
    return np.cos(th) * _DH_KC + np.sin(th) * _DH_KS + _DH_K1


def dh_matrix(theta: np.ndarray | float, joint: int) -> np.ndarray:
    """The DH link transform of ``joint`` (0..5) at angle(s) ``theta``.

    Returns ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` with shape ``theta.shape + (4, 4)``.
    """
    th = np.asarray(theta, dtype=float)[..., None, None]
    Kc, Ks, K1 = _DH_PARTS[joint]
    return np.cos(th) * Kc + np.sin(th) * Ks + K1


def _inv_h(T: np.ndarray) -> np.ndarray:
    """Inverse of (a batch of) rigid homogeneous transforms."""
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _check_h(T: np.ndarray, name: str) -> np.ndarray:
    """``T`` as a float 4x4 matrix, with a clear error otherwise."""
    arr = np.asarray(T, dtype=float)
    if arr.shape != (4, 4):
        raise ValueError(f"{name} must be a 4x4 homogeneous matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values")
    return arr


def fk(q: np.ndarray, tool: np.ndarray | None = None) -> np.ndarray:
    """Forward kinematics: the flange pose (or ``flange @ tool``, the TCP) in the base frame.

    ``q`` has shape (6,) or (N, 6); the result is (4, 4) or (N, 4, 4).
    """
    A = _link_matrices(_as_q(q))
    T = A[..., 0, :, :]
    for j in range(1, 6):
        T = T @ A[..., j, :, :]
    if tool is not None:
        T = T @ _check_h(tool, "tool")
    return T


def fk_all(q: np.ndarray, tool: np.ndarray | None = None) -> list[np.ndarray]:
    """All DH frames 0..6 (base, after joint 1, ..., flange) in the base frame.

    Frame ``i`` (i >= 1) moves with link ``i``; joint ``i + 1`` rotates about the z axis
    of frame ``i``. With ``tool`` the TCP frame (``flange @ tool``) is appended as an
    eighth entry. Batched ``q`` (N, 6) gives (N, 4, 4) arrays.
    """
    qa = _as_q(q)
    A = _link_matrices(qa)
    frames = [np.broadcast_to(np.eye(4), qa.shape[:-1] + (4, 4)).copy()]
    T = A[..., 0, :, :]
    frames.append(T)
    for j in range(1, 6):
        T = T @ A[..., j, :, :]
        frames.append(T)
    if tool is not None:
        frames.append(T @ _check_h(tool, "tool"))
    return frames


def jacobian(q: np.ndarray, tool: np.ndarray | None = None) -> np.ndarray:
    """The 6x6 geometric Jacobian at ``q``, in the base frame.

    Rows 0..2 map joint rates to the linear velocity of the flange origin (or of the
    TCP with ``tool``), rows 3..5 to the angular velocity: ``[v; w] = J @ qdot``.
    """
    qa = _as_q(q)
    if qa.ndim != 1:
        raise ValueError(f"jacobian takes one configuration of shape (6,), got {qa.shape}")
    frames = np.stack(fk_all(qa, tool))
    z = frames[:6, :3, 2]  # joint axes, (6, 3)
    J = np.empty((6, 6))
    J[:3] = np.cross(z, frames[-1, :3, 3] - frames[:6, :3, 3]).T
    J[3:] = z.T
    return J


# --------------------------------------------------------------------------- inverse


_TWO_PI = 2.0 * math.pi


def _wrap_pi(x: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(x) + math.pi) % _TWO_PI - math.pi


def _wrap1(x: float) -> float:
    """One angle wrapped into [-pi, pi)."""
    return (x + math.pi) % _TWO_PI - math.pi


def ik_all(
    T: np.ndarray,
    tool: np.ndarray | None = None,
    *,
    q6_default: float = 0.0,
) -> list[np.ndarray]:
    """All closed-form inverse-kinematics solutions (up to 8) for a flange/TCP pose.

    ``T`` is the target 4x4 pose of the flange, or of the TCP when ``tool`` (flange to
    TCP) is given. Solutions come in [-pi, pi) per joint (always inside the +-2 pi joint
    limits); each one is verified by forward kinematics, so near-reach-boundary
    round-off never yields a wrong configuration. The order is shoulder branch x wrist
    branch x elbow branch. An empty list means the pose is unreachable.

    At a wrist singularity (sin(theta5) ~ 0) joints 4 and 6 are coaxial and theta6 is
    arbitrary: it is set to ``q6_default`` (``ik`` passes the current theta6), and the
    duplicate branches are removed.

    Method (Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10
    arms", 2013): the wrist centre fixes theta1 (two shoulder branches); theta5 (two
    wrist branches) and theta6 follow from the flange position and orientation; the
    frame-4 pose, seen from frame 1, gives the planar 3-link chain theta2..4 (two elbow
    branches). Scalar ``math`` is used: far faster than numpy on 3-vectors.
    """
    Tt = _check_h(T, "T")
    if tool is not None:
        Tt = Tt @ _inv_h(_check_h(tool, "tool"))
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = Tt[:3].tolist()

    # theta1: the wrist centre p05 lies at distance d4 from the arm's plane.
    wx, wy = px - D6 * r02, py - D6 * r12
    r = math.hypot(wx, wy)
    if r == 0.0 or D4 > r * (1.0 + _ARG_TOL):
        return []
    phi = math.acos(min(1.0, D4 / r))
    psi = math.atan2(wy, wx)
    sols: list[list[float]] = []
    for t1 in (psi + phi + math.pi / 2, psi - phi + math.pi / 2):
        s1, c1 = math.sin(t1), math.cos(t1)
        c5 = (px * s1 - py * c1 - D4) / D6
        if abs(c5) > 1.0 + _ARG_TOL:
            continue
        a5 = math.acos(max(-1.0, min(1.0, c5)))
        for t5 in (a5, -a5):
            s5 = math.sin(t5)
            c5 = math.cos(t5)
            if abs(s5) < _SING_TOL:
                t6 = q6_default
            else:
                # the base x and y axes seen in the flange frame give theta6
                t6 = math.atan2(
                    (-r01 * s1 + r11 * c1) / s5,
                    (r00 * s1 - r10 * c1) / s5,
                )
            s6, c6 = math.sin(t6), math.cos(t6)
            # x axis of frame 4 (in frame 6: (c5 c6, -c5 s6, -s5)) and origin of frame 4
            v0, v1, v2 = c5 * c6, -c5 * s6, -s5
            x4x = r00 * v0 + r01 * v1 + r02 * v2
            x4y = r10 * v0 + r11 * v1 + r12 * v2
            x4z = r20 * v0 + r21 * v1 + r22 * v2
            o4x = px + D5 * (s6 * r00 + c6 * r01) - D6 * r02
            o4y = py + D5 * (s6 * r10 + c6 * r11) - D6 * r12
            o4z = pz + D5 * (s6 * r20 + c6 * r21) - D6 * r22
            # the planar chain in frame 1: x = c1 X + s1 Y, y = Z - d1
            t234 = math.atan2(x4z, c1 * x4x + s1 * x4y)
            qx = c1 * o4x + s1 * o4y
            qy = o4z - D1
            c3 = (qx * qx + qy * qy - A2 * A2 - A3 * A3) / (2.0 * A2 * A3)
            if abs(c3) > 1.0 + _ARG_TOL:
                continue
            a3 = math.acos(max(-1.0, min(1.0, c3)))
            for t3 in (a3, -a3):
                t2 = math.atan2(qy, qx) - math.atan2(A3 * math.sin(t3), A2 + A3 * math.cos(t3))
                t4 = t234 - t2 - t3
                sols.append(
                    [_wrap1(t1), _wrap1(t2), _wrap1(t3), _wrap1(t4), _wrap1(t5), _wrap1(t6)]
                )
    if not sols:
        return []
    arr = np.array(sols)
    # Verify by FK: drops branches that the clipping above made approximate.
    err = np.abs(fk(arr) - Tt).reshape(len(arr), -1).max(axis=1)
    arr = arr[err < _VERIFY_TOL]
    if len(arr) > 1:
        # Remove duplicates (singular and boundary cases produce coincident branches).
        diff = np.abs(_wrap_pi(arr[:, None, :] - arr[None, :, :])).max(axis=2)
        arr = arr[~np.tril(diff <= 1e-9, k=-1).any(axis=1)]
    return list(arr)


def _nearest_1(q: list[float], q_near: list[float], lims: list[list[float]]) -> list[float] | None:
    """Scalar core of :func:`nearest_equivalent` for one configuration."""
    out = []
    for x, n, (lo, hi) in zip(q, q_near, lims, strict=True):
        k = round((n - x) / _TWO_PI)  # nearest equivalent, limits aside
        if x + k * _TWO_PI > hi:
            k -= 1
        elif x + k * _TWO_PI < lo:
            k += 1
        c = x + k * _TWO_PI if k else x
        if c < lo - 1e-12 or c > hi + 1e-12:
            return None
        out.append(min(hi, max(lo, c)))
    return out


def nearest_equivalent(
    q: np.ndarray,
    q_near: np.ndarray,
    q_limits: np.ndarray = JOINT_LIMITS,
) -> np.ndarray | None:
    """``q`` shifted joint-wise by multiples of 2 pi to lie nearest ``q_near`` within limits.

    Every joint is a full revolute joint, so ``q[j] + 2 pi k`` is the same pose; this
    picks, per joint, the equivalent inside ``q_limits`` (shape (6, 2)) closest to
    ``q_near[j]``. Returns None when some joint has no equivalent inside its limits.
    """
    qa, qn = _as_q(q), _as_q(q_near, "q_near")
    if qa.shape != (6,) or qn.shape != (6,):
        raise ValueError(f"q and q_near must have shape (6,), got {qa.shape} and {qn.shape}")
    res = _nearest_1(qa.tolist(), qn.tolist(), np.asarray(q_limits, dtype=float).tolist())
    return None if res is None else np.array(res)


def ik(
    T: np.ndarray,
    q_near: np.ndarray | None = None,
    tool: np.ndarray | None = None,
    q_limits: np.ndarray = JOINT_LIMITS,
    weights: np.ndarray | None = None,
) -> np.ndarray | None:
    """The inverse-kinematics solution nearest ``q_near``, or None if the pose is unreachable.

    Every closed-form solution is moved by multiples of 2 pi (per joint) to its
    equivalent inside ``q_limits`` (shape (6, 2)) closest to ``q_near``; the one with
    the smallest (optionally ``weights``-scaled) Euclidean joint-space distance wins.
    ``q_near`` defaults to all zeros. At a wrist singularity theta6 keeps ``q_near``'s
    value. ``tool`` (flange to TCP) makes ``T`` a TCP pose. None also when no solution
    fits the limits.
    """
    qn = np.zeros(6) if q_near is None else _as_q(q_near, "q_near")
    if qn.shape != (6,):
        raise ValueError(f"q_near must have shape (6,), got {qn.shape}")
    qn_l = qn.tolist()
    lims = np.asarray(q_limits, dtype=float).tolist()
    w = [1.0] * 6 if weights is None else np.asarray(weights, dtype=float).tolist()
    best: list[float] | None = None
    best_d = math.inf
    for sol in ik_all(T, tool, q6_default=float(qn[5])):
        c = _nearest_1(sol.tolist(), qn_l, lims)
        if c is None:
            continue
        d = sum((wi * (ci - ni)) ** 2 for wi, ci, ni in zip(w, c, qn_l, strict=True))
        if d < best_d:
            best, best_d = c, d
    return None if best is None else np.array(best)


# --------------------------------------------------------------------------- poses


def pose_to_matrix(position: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """A 4x4 homogeneous matrix from a position and a quaternion (x, y, z, w).

    The quaternion is normalised first; a zero quaternion is an error.
    """
    p = np.asarray(position, dtype=float)
    qv = np.asarray(quat_xyzw, dtype=float)
    if p.shape != (3,) or qv.shape != (4,):
        raise ValueError(
            f"position must have 3 values and quat 4 (x, y, z, w), got {p.shape} and {qv.shape}"
        )
    n = float(np.linalg.norm(qv))
    if n < 1e-12:
        raise ValueError("quat_xyzw must not be zero")
    return pose_matrix(p, qv / n)


def matrix_to_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) and unit quaternion (x, y, z, w) with w >= 0 of a 4x4 pose.

    Uses Shepperd's method (the largest diagonal term), stable for every rotation.
    """
    M = _check_h(T, "T")
    qa = matrix_to_quat(M[:3, :3])
    return M[:3, 3].copy(), qa
