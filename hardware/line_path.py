"""A straight TCP line in joint space: the knots a controller follows, or why it cannot.

:func:`line_path` solves inverse kinematics at knots along the line (the
nearest solution to the previous knot, as a UR controller moves for
``movel``), refining the knots where a joint jumps between two of them. A
jump that does not shrink as the knots get finer is a singularity crossing,
and the line is refused with the place and the size of the jump; a knot with
no solution means the line leaves the reachable workspace.

One rule on every rig: the simulated arm follows these knots
(:class:`hardware.sim.robot.SimArm`), and the safety envelope
(:class:`hardware.safety.Envelope`) refuses every line they refuse, so a line
the real controller would stop its program on (``movel`` through a
singularity) is a refusal the tree can recover from. The last few answers are
kept: the envelope's check and the arm's motion ask about the same line
within one command.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from hardware import kinematics as kin
from hardware.transforms import quat_to_matrix

__all__ = [
    "line_path",
    "ROT_RADIUS",
    "KNOT_SPACING",
    "KNOT_REFINEMENTS",
    "MAX_KNOTS",
    "MAX_KNOT_JUMP",
]

#: Linear speed of the set-point per radian for pure rotations (UR-like: 0.1 m/s ~ 1 rad/s).
ROT_RADIUS = 0.1
KNOT_SPACING = 0.01
#: Finer knots tried (halving the spacing each time) when a joint jumps between knots.
KNOT_REFINEMENTS = 3
MAX_KNOTS = 2000
#: Largest joint change (rad) between two knots before the path counts as crossing a singularity.
MAX_KNOT_JUMP = 0.35
#: Answers kept (the envelope's check and the arm's motion of one command share one).
_CACHE_SIZE = 4

Plan = tuple[np.ndarray, float, float]
_cache: OrderedDict[bytes, Plan | str] = OrderedDict()


def line_path(
    q0: np.ndarray,
    position: np.ndarray,
    quat: np.ndarray,
    tool: np.ndarray,
    tool_inv: np.ndarray,
) -> Plan | str:
    """Knots (n, 6), knot spacing and path length of the straight line of the TCP (``tool``
    on the flange) from joints ``q0`` to the pose ``position``/``quat``; or why not."""
    q0 = np.asarray(q0, dtype=float)
    position = np.asarray(position, dtype=float)
    quat = np.asarray(quat, dtype=float)
    key = b"".join(a.tobytes() for a in (q0, position, quat, tool))
    hit = _cache.get(key)
    if hit is not None:
        _cache.move_to_end(key)
        return hit
    plan = _solve(q0, position, quat, tool, tool_inv)
    if not isinstance(plan, str):
        plan[0].setflags(write=False)  # shared by every asker of this line
    _cache[key] = plan
    if len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return plan


def _solve(
    q0: np.ndarray, p1: np.ndarray, quat: np.ndarray, tool: np.ndarray, tool_inv: np.ndarray
) -> Plan | str:
    F0 = kin.fk(q0)
    T0 = F0 @ tool
    p0, quat0 = kin.matrix_to_pose(T0)
    quat1 = quat / np.linalg.norm(quat)
    if np.dot(quat0, quat1) < 0:
        quat1 = -quat1
    lin = float(np.linalg.norm(p1 - p0))
    ang = 2.0 * math.acos(min(1.0, abs(float(np.dot(quat0, quat1)))))
    L = max(lin, ang * ROT_RADIUS)
    where = tuple(round(float(v), 3) for v in p1)
    q_end = kin.ik(kin.pose_to_matrix(p1, quat1) @ tool_inv, q_near=q0)
    if q_end is None:
        return f"target {where} is unreachable (no IK solution within the joint limits)"
    if L < 1e-6:
        return np.stack([q0, q0]), 1.0, 0.0
    spacing, last_jump = KNOT_SPACING, math.inf
    for _ in range(KNOT_REFINEMENTS + 1):
        res = _knots(p0, quat0, p1, quat1, q0, L, spacing, tool_inv)
        if isinstance(res, float):
            return (
                f"the line to {where} leaves the reachable workspace at {100 * res:.0f} % "
                "of the way"
            )
        knots, jump, at = res
        if jump <= MAX_KNOT_JUMP:
            return knots, L / (len(knots) - 1), L
        if jump > 0.7 * last_jump:
            break  # the jump does not shrink with the spacing: not a smooth path
        last_jump = jump
        spacing /= 2.0
    # Near a wrist singularity some joints turn fast but continuously: finer knots show
    # it (the jump halves with the spacing). A jump that stays is a singularity crossing.
    return (
        f"the line to {where} passes through a singularity at {100 * at:.0f} % "
        f"of the way (a joint would jump {jump:.2f} rad)"
    )


def _knots(
    p0: np.ndarray,
    quat0: np.ndarray,
    p1: np.ndarray,
    quat1: np.ndarray,
    q0: np.ndarray,
    L: float,
    spacing: float,
    tool_inv: np.ndarray,
) -> tuple[np.ndarray, float, float] | float:
    """IK at knots ``spacing`` apart along the line: (knots, largest joint jump, where).

    A float instead is the path fraction where the line leaves the workspace.
    """
    n = int(min(MAX_KNOTS, max(2, math.ceil(L / spacing)))) + 1
    f = np.linspace(0.0, 1.0, n)
    pos = p0 + f[:, None] * (p1 - p0)
    R = _slerp_matrices(quat0, quat1, f)
    knots = np.empty((n, 6))
    knots[0] = q0
    q_prev = q0
    T = np.eye(4)
    worst, at = 0.0, 0.0
    for i in range(1, n):
        T[:3, :3] = R[i]
        T[:3, 3] = pos[i]
        q = kin.ik(T @ tool_inv, q_near=q_prev)
        if q is None:
            return float(f[i])
        jump = float(np.max(np.abs(q - q_prev)))
        if jump > worst:
            worst, at = jump, float(f[i])
        knots[i] = q
        q_prev = q
    return knots, worst, at


def _slerp_matrices(q0: np.ndarray, q1: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) along the slerp from ``q0`` to ``q1`` at fractions ``f``."""
    dot = float(np.clip(np.dot(q0, q1), -1.0, 1.0))
    theta = math.acos(dot)
    if theta < 1e-6:
        q = np.repeat(q0[None, :], len(f), axis=0)
    else:
        s = math.sin(theta)
        q = (np.sin((1 - f) * theta) / s)[:, None] * q0 + (np.sin(f * theta) / s)[:, None] * q1
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return quat_to_matrix(q)
