"""Pad footprints: a skin pad's rectangle projected on the table, in pure numpy.

The paper's rough scan turns "pad P touched something" into "the object is
somewhere under P": the pad is projected on the table as a rectangle (the
upper bound of where the object is), and the pad's lowest point gives the
probe height for the precise localization. Both the simulated and the real rig
compute :class:`~hardware.interfaces.Footprint` with these functions from the
pad's pose (from the arm's joint angles) and its size; nothing here knows
pybullet.

A pad is a thin box: ``size = (length, width)`` along the pad frame's x and y
axes, ``thickness`` along its z axis (the sensitive face is +z). The footprint
is the smallest rectangle aligned with the pad's long axis (as seen from
above) that contains the vertical projection of the whole box, so a pad
lying flat gives exactly its size and a tilted pad gives the area its shadow
covers. ``min_z`` is the lowest of the box's eight corners, ``max_z`` the highest
(an object the pad rests on is no taller).
"""

from __future__ import annotations

import numpy as np

from hardware.interfaces import Footprint, rotation_matrix

__all__ = [
    "pad_box_corners",
    "project_box",
    "project_boxes",
    "box_corners_local",
    "footprint_from_matrix",
    "footprint_from_pose",
]

# Below this (projected length of a pad axis), that axis is treated as vertical.
_VERTICAL_TOL = 1e-6


def pad_box_corners(T_pad: np.ndarray, size: tuple[float, float], thickness: float) -> np.ndarray:
    """The eight corners (8, 3) of a pad box with pose ``T_pad`` (4x4, pad centre frame)."""
    T = np.asarray(T_pad, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_pad must be a 4x4 matrix, got shape {T.shape}")
    length, width = (float(v) for v in size)
    if length <= 0 or width <= 0 or thickness < 0:
        raise ValueError(f"pad size must be positive (got {size}, thickness {thickness})")
    hx, hy, hz = length / 2.0, width / 2.0, thickness / 2.0
    signs = np.array(
        [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float
    )
    local = signs * np.array([hx, hy, hz])
    return local @ T[:3, :3].T + T[:3, 3]


def project_box(
    T_pad: np.ndarray, size: tuple[float, float], thickness: float
) -> tuple[np.ndarray, float]:
    """Footprint rectangle corners (4, 2) in counter-clockwise order, and the lowest z.

    The rectangle's first axis is the pad's long axis (its local x) projected on
    the table; when that axis is vertical, the pad's local y is used instead.
    """
    T = np.asarray(T_pad, dtype=float)
    corners = pad_box_corners(T, size, thickness)
    axes = (T[:2, 0], T[:2, 1])
    u = axes[0] if np.linalg.norm(axes[0]) > _VERTICAL_TOL else axes[1]
    n = float(np.linalg.norm(u))
    if n <= _VERTICAL_TOL:
        # Both in-plane axes vertical cannot happen for a rotation; guard anyway.
        u = np.array([1.0, 0.0])
    else:
        u = u / n
    v = np.array([-u[1], u[0]])
    xy = corners[:, :2]
    a = xy @ u
    b = xy @ v
    a0, a1, b0, b1 = a.min(), a.max(), b.min(), b.max()
    rect = np.array(
        [a0 * u + b0 * v, a1 * u + b0 * v, a1 * u + b1 * v, a0 * u + b1 * v], dtype=float
    )
    return rect, float(corners[:, 2].min())


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def box_corners_local(half: np.ndarray) -> np.ndarray:
    """The eight corners (N, 8, 3) of boxes of half extents ``half`` (N, 3), in their own frames."""
    return _SIGNS[None, :, :] * np.asarray(half, dtype=float)[:, None, :]


def project_boxes(
    T_pads: np.ndarray, half: np.ndarray, local: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`project_box` for many pads at once: rectangles (N, 4, 2), lowest and highest z (N,).

    ``T_pads`` (N, 4, 4) are the pads' centre frames and ``half`` (N, 3) their half
    extents (length / 2, width / 2, thickness / 2). One numpy pass for every pad: the
    simulated skin's footprints, asked for every tick by the descent, cost one call.
    ``local``: the boxes' corners, :func:`box_corners_local` of ``half``, where the caller
    keeps them.
    """
    T = np.asarray(T_pads, dtype=float)
    if local is None:
        local = box_corners_local(half)  # (N, 8, 3)
    corners = np.einsum("nij,nkj->nki", T[:, :3, :3], local) + T[:, None, :3, 3]
    u = T[:, :2, 0].copy()
    nu = np.hypot(u[:, 0], u[:, 1])
    flat = nu <= _VERTICAL_TOL
    if flat.any():  # the pad's x axis vertical: its y axis instead
        u[flat] = T[flat, :2, 1]
        nu = np.hypot(u[:, 0], u[:, 1])
        u = np.where((nu > _VERTICAL_TOL)[:, None], u / np.maximum(nu, 1e-300)[:, None], [1.0, 0.0])
    else:
        u = u / nu[:, None]
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    xy = corners[..., :2]
    a = np.einsum("nki,ni->nk", xy, u)
    b = np.einsum("nki,ni->nk", xy, v)
    a0, a1, b0, b1 = a.min(1), a.max(1), b.min(1), b.max(1)
    # corners (a0, b0), (a1, b0), (a1, b1), (a0, b1) of the rectangle, each a * u + b * v
    A = np.stack([a0, a1, a1, a0], axis=1)[..., None]
    B = np.stack([b0, b0, b1, b1], axis=1)[..., None]
    rect = A * u[:, None, :] + B * v[:, None, :]
    z = corners[..., 2]
    return rect, z.min(1), z.max(1)


def footprint_from_matrix(
    name: str, T_pad: np.ndarray, size: tuple[float, float], thickness: float
) -> Footprint:
    """The :class:`Footprint` of pad ``name`` whose centre frame is ``T_pad`` (4x4)."""
    rect, min_z = project_box(T_pad, size, thickness)
    top = float(pad_box_corners(T_pad, size, thickness)[:, 2].max())
    return Footprint(
        pad=name,
        corners=tuple((float(x), float(y)) for x, y in rect),
        min_z=min_z,
        max_z=top,
    )


def footprint_from_pose(
    name: str,
    position: tuple[float, float, float] | np.ndarray,
    quat: tuple[float, float, float, float] | np.ndarray,
    size: tuple[float, float],
    thickness: float,
) -> Footprint:
    """The :class:`Footprint` of a pad given its centre position and quaternion (x, y, z, w)."""
    T = np.eye(4)
    T[:3, :3] = rotation_matrix(np.asarray(quat, dtype=float))
    T[:3, 3] = np.asarray(position, dtype=float)
    return footprint_from_matrix(name, T, size, thickness)
