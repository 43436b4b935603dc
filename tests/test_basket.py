"""Basket placement geometry (behaviours.basket): no pybullet, no trees."""

from __future__ import annotations

import numpy as np
import pytest

from behaviours.basket import (
    GripperFootprint,
    Placed,
    _box_distance,
    _gap,
    _polygon_gap,
    _rect,
    drop_spot,
)

CENTER = (0.69, 0.30)
OUTER = (0.30, 0.32)
APPROACH = (0.917, 0.399)  # the sim rig's radial direction to the basket


def _frame(approach):
    e_a = np.asarray(approach, float) / np.linalg.norm(approach)
    return e_a, np.array([-e_a[1], e_a[0]])


def test_empty_basket_takes_the_far_side_inside_the_walls() -> None:
    spot, gap = drop_spot(CENTER, OUTER, APPROACH, 0.055, wall_margin=0.02)
    e_a, _ = _frame(APPROACH)
    assert gap == np.inf
    assert float((spot - CENTER) @ e_a) > 0.08
    # The object disc stays inside the inner walls.
    assert abs(spot[0] - CENTER[0]) + 0.055 <= OUTER[0] / 2 - 0.02 + 1e-9
    assert abs(spot[1] - CENTER[1]) + 0.055 <= OUTER[1] / 2 - 0.02 + 1e-9


@pytest.mark.parametrize("approach", [APPROACH, (0.6, 0.8), (1.0, 0.0), (0.0, -1.0)])
def test_later_drops_keep_the_object_fingers_and_body_off_earlier_ones(approach) -> None:
    grip = GripperFootprint()
    e_a, e_c = _frame(approach)
    placed: list[Placed] = []
    for _ in range(2):
        spot, gap = drop_spot(CENTER, OUTER, approach, 0.055, placed, wall_margin=0.02)
        assert gap >= 0.01
        tcp = spot + e_a * 0.035
        for o in placed:
            assert np.linalg.norm(spot - o.xy) >= 0.055 + o.radius + 0.01 - 1e-9
            local = np.array([(np.asarray(o.xy) - tcp) @ e_a, (np.asarray(o.xy) - tcp) @ e_c])
            for box in grip.boxes():
                assert _box_distance(local, box) >= o.radius + 0.01 - 1e-9
        placed.append(Placed((float(spot[0]), float(spot[1])), 0.055))


def test_three_objects_fit_the_sim_basket_along_the_sim_approach() -> None:
    placed: list[Placed] = []
    for _ in range(3):
        spot, gap = drop_spot(CENTER, OUTER, APPROACH, 0.055, placed, wall_margin=0.02)
        assert gap >= 0.01
        placed.append(Placed((float(spot[0]), float(spot[1])), 0.055))


def test_a_full_basket_still_gets_the_least_bad_spot() -> None:
    placed = [Placed(CENTER, 0.2)]
    spot, gap = drop_spot(CENTER, OUTER, APPROACH, 0.055, placed, wall_margin=0.02)
    assert gap < 0.0
    assert np.all(np.isfinite(spot))


def test_box_distance() -> None:
    box = (-1.0, 1.0, -0.5, 0.5)
    assert _box_distance(np.array([0.0, 0.0]), box) == 0.0
    assert _box_distance(np.array([2.0, 0.0]), box) == pytest.approx(1.0)
    assert _box_distance(np.array([4.0, 4.5]), box) == pytest.approx(5.0)


def test_fill_direction_orders_the_spots_whatever_the_approach() -> None:
    # Two grasps with different approaches both fill from the side away from the robot.
    radial = np.asarray(CENTER) / np.linalg.norm(CENTER)
    for approach in [(0.6, 0.8), (-0.3, 0.95), APPROACH]:
        spot, _ = drop_spot(CENTER, OUTER, approach, 0.055, wall_margin=0.035, fill=CENTER)
        assert float((spot - CENTER) @ radial) > 0.05


def test_a_partly_opened_gripper_leaves_room_for_a_third_object() -> None:
    # Fully opened (15 cm) fingers along the radial approach leave no spot for a
    # third 5.5 cm object 3.5 cm inside the walls; opened to 9 cm they do.
    def third_gap(grip: GripperFootprint) -> float:
        placed: list[Placed] = []
        for _ in range(3):
            spot, gap = drop_spot(
                CENTER, OUTER, APPROACH, 0.055, placed, gripper=grip, wall_margin=0.035, fill=CENTER
            )
            placed.append(Placed((float(spot[0]), float(spot[1])), 0.055))
        return gap

    assert third_gap(GripperFootprint()) < 0.01
    assert third_gap(GripperFootprint(finger_half=0.075)) >= 0.01


def test_polygon_and_disc_gaps() -> None:
    a = _rect(np.array([0.0, 0.0]), np.array([1.0, 0.0]), 0.05, 0.025)
    b = _rect(np.array([0.2, 0.0]), np.array([0.0, 1.0]), 0.05, 0.025)
    # a spans x to 0.05; b (turned 90 deg: its 0.025 half size along x) starts at 0.175
    assert _polygon_gap(a, b) == pytest.approx(0.125)
    c = _rect(np.array([0.06, 0.0]), np.array([1.0, 0.0]), 0.05, 0.025)
    assert _polygon_gap(a, c) == pytest.approx(-0.04)  # overlapping by 4 cm along x
    disc = Placed((0.0, 0.2), 0.05)
    assert _gap(np.zeros(2), 0.0, a, disc) == pytest.approx(0.2 - 0.025 - 0.05)
    rect = Placed((0.2, 0.0), 0.05, (0.05, 0.025), (0.0, 1.0))
    assert _gap(np.zeros(2), 0.0, a, rect) == pytest.approx(0.125)
    assert _gap(np.zeros(2), 0.03, None, rect) == pytest.approx(0.175 - 0.03)


def test_flat_bottles_as_rectangles_leave_room_a_disc_would_not() -> None:
    # 5 x 10 cm bottles held across their 5 cm side, the 10 cm along the approach (+x),
    # fingers fully open: four such rectangles fit with a clear gap, where 5.5 cm discs
    # leave room for two.
    half = (0.055, 0.03)

    def gaps(with_half):
        placed: list[Placed] = []
        out = []
        for _ in range(4):
            spot, g = drop_spot(
                CENTER,
                OUTER,
                (1.0, 0.0),
                0.055,
                placed,
                wall_margin=0.035,
                fill=CENTER,
                half=with_half,
            )
            out.append(g)
            if with_half is not None:
                corners = _rect(spot, np.array([1.0, 0.0]), *half)
                assert np.all(np.abs(corners - CENTER) <= np.asarray(OUTER) / 2 - 0.035 + 1e-9)
            placed.append(Placed((float(spot[0]), float(spot[1])), 0.055, with_half, (1.0, 0.0)))
        return out

    assert min(gaps(half)) >= 0.01
    assert gaps(None)[2] < 0.0
