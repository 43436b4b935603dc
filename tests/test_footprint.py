"""Pad footprints (pure geometry): a pad's rectangle projected on the table and its lowest point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware.footprint import (
    footprint_from_matrix,
    footprint_from_pose,
    pad_box_corners,
    project_box,
    project_boxes,
)
from hardware.interfaces import rotation_matrix


def _T(R: np.ndarray, p: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _sides(corners) -> tuple[float, float]:
    c = np.asarray(corners)
    return float(np.linalg.norm(c[1] - c[0])), float(np.linalg.norm(c[2] - c[1]))


def test_flat_pad_facing_down_gives_its_size() -> None:
    # face down (pad z = -world z), long axis along world y, 2 cm thick, centre 15 cm high
    R = np.column_stack([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    fp = footprint_from_matrix("p", _T(R, (0.1, 0.6, 0.15)), (0.40, 0.15), 0.02)
    assert _sides(fp.corners) == pytest.approx((0.40, 0.15))
    assert fp.min_z == pytest.approx(0.14)
    assert fp.center == pytest.approx([0.1, 0.6])
    xs, ys = zip(*fp.corners, strict=True)
    assert (min(xs), max(xs), min(ys), max(ys)) == pytest.approx((0.025, 0.175, 0.4, 0.8))


def test_corners_are_counter_clockwise() -> None:
    fp = footprint_from_pose("p", (0, 0.5, 0.2), (0, 0, 0, 1), (0.2, 0.1), 0.02)
    c = np.asarray(fp.corners)
    area2 = sum(c[i, 0] * c[(i + 1) % 4, 1] - c[(i + 1) % 4, 0] * c[i, 1] for i in range(4))
    assert area2 == pytest.approx(2 * 0.2 * 0.1)


def test_tilted_pad_covers_its_shadow_and_lowest_corner() -> None:
    # long axis tilted 30 degrees down along +y, rotated 90 degrees about z overall
    a = math.radians(30)
    R = np.column_stack(
        [[0, math.cos(a), -math.sin(a)], [-1, 0, 0], [0, -math.sin(a), -math.cos(a)]]
    )
    assert np.allclose(R.T @ R, np.eye(3))
    T = _T(R, (0.0, 0.5, 0.3))
    rect, min_z = project_box(T, (0.4, 0.15), 0.02)
    corners = pad_box_corners(T, (0.4, 0.15), 0.02)
    along, across = _sides(rect)
    assert along == pytest.approx(0.4 * math.cos(a) + 0.02 * math.sin(a))
    assert across == pytest.approx(0.15)
    assert min_z == pytest.approx(corners[:, 2].min())
    assert min_z == pytest.approx(0.3 - 0.2 * math.sin(a) - 0.01 * math.cos(a))
    lo, hi = corners[:, :2].min(axis=0), corners[:, :2].max(axis=0)
    assert (rect.min(axis=0), rect.max(axis=0)) == (pytest.approx(lo), pytest.approx(hi))


def test_vertical_long_axis_uses_the_other_axis() -> None:
    R = np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]])  # pad x vertical
    rect, _ = project_box(_T(R, (0, 0.5, 0.3)), (0.3, 0.1), 0.02)
    assert sorted(_sides(rect)) == pytest.approx([0.02, 0.1])


def test_invalid_input() -> None:
    with pytest.raises(ValueError):
        pad_box_corners(np.eye(3), (0.1, 0.1), 0.02)
    with pytest.raises(ValueError):
        pad_box_corners(np.eye(4), (0.0, 0.1), 0.02)


def test_all_pads_at_once_equal_one_at_a_time() -> None:
    rng = np.random.default_rng(4)
    Ts, halves = [], []
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        T = np.eye(4)
        T[:3, :3] = rotation_matrix(q)
        T[:3, 3] = rng.uniform(-1, 1, 3)
        Ts.append(T)
        halves.append(rng.uniform(0.01, 0.3, 3))
    T_vertical = np.eye(4)
    T_vertical[:3, :3] = rotation_matrix(np.array([0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)]))
    Ts.append(T_vertical)  # long axis straight down: the width axis is used
    halves.append(np.array([0.2, 0.06, 0.01]))
    rects, low, high = project_boxes(np.stack(Ts), np.stack(halves))
    for T, h, rect, lo, hi in zip(Ts, halves, rects, low, high, strict=True):
        fp = footprint_from_matrix("p", T, (2 * h[0], 2 * h[1]), 2 * h[2])
        assert np.allclose(rect, fp.corners) and lo == pytest.approx(fp.min_z)
        assert hi == pytest.approx(fp.max_z)
