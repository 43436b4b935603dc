"""Precise localization on the fake rig: Alg. 1 lines, orthogonal probe, centre estimate."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from pipeline_fakes import Cyl, FakeRig, bb, bb_set, run_behaviour, steps_of
from py_trees.common import Status

from behaviours import geometry as geo
from behaviours.localize import EstimateCenter, EstimateCenterParams
from hardware.interfaces import Footprint


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def _footprint(cx=0.0, cy=0.6, hw=0.12, hd=0.15, min_z=0.14) -> Footprint:
    r = geo.Rect(cx - hw, cx + hw, cy - hd, cy + hd)
    return Footprint("forearm_1", r.corners(), min_z)


def test_linear_scan_finds_p1_on_the_object_and_the_probe_finds_p2() -> None:
    can = Cyl(0.03, 0.6, r=0.05, h=0.14)
    rig = FakeRig(objects=[can])
    bb_set("/footprint", _footprint())
    st, events = run_behaviour(steps_of("LinearScanFT"), rig)
    assert st == Status.SUCCESS
    p1, v1 = bb("/p1"), bb("/v1")
    assert v1 == pytest.approx([0.0, -1.0])
    # Contact on the can's rear: the probe disc touches it.
    assert np.hypot(p1[0] - can.x, p1[1] - can.y) == pytest.approx(0.07, abs=0.01)
    # Probe low (max_probe_height 0.06 above the table), not at the pad's 0.14 - 0.02.
    assert bb("/probe_z") == pytest.approx(0.06)
    assert events.of_kind("ft_contact") and rig.ft.zeros >= 1
    bb_set("/min_z", 0.14)
    st, events = run_behaviour(steps_of("OrthogonalProbe"), rig)
    assert st == Status.SUCCESS
    p2, v2 = bb("/p2"), bb("/v2")
    assert v2 == pytest.approx([1.0, 0.0])
    assert p2[0] < can.x and abs(p2[1] - (p1[1] - 0.07)) < 1e-6
    st, _ = run_behaviour(EstimateCenter(), rig)
    assert st == Status.SUCCESS
    c = bb("/center")
    # The rays' intersection (p1's x, p2's y), kept min_past_p2 beyond the orthogonal
    # contact along v2 = +x.
    assert c[1] == pytest.approx(p2[1])
    assert c[0] == pytest.approx(max(p1[0], p2[0] + 0.055))
    # 8 mm from the centre on this noiseless rig (a sixth of the can's radius).
    assert np.hypot(c[0] - can.x, c[1] - can.y) < 0.2 * can.r
    # min_z 0.14 - grasp_drop 0.03, capped at max_grasp_height 0.10 above the table.
    assert bb("/grasp_z") == pytest.approx(0.10)
    st, _ = run_behaviour(
        EstimateCenter(params=EstimateCenterParams(max_grasp_height=None, min_past_p2=None)), rig
    )
    assert bb("/center") == pytest.approx([p1[0], p2[1]])
    assert bb("/grasp_z") == pytest.approx(0.11)


def test_linear_scan_without_object_fails_after_every_line() -> None:
    rig = FakeRig()
    bb_set("/footprint", _footprint())
    st, events = run_behaviour(steps_of("LinearScanFT", spacing=0.1), rig)
    assert st == Status.FAILURE
    assert "no F/T contact in the footprint's 3 scan lines" in events.of_kind("failure")[0].message


def test_linear_scan_resumes_with_the_next_line_after_a_miss() -> None:
    rig = FakeRig(objects=[Cyl(-0.08, 0.6)])
    fp = _footprint()
    bb_set("/footprint", fp)
    assert run_behaviour(steps_of("LinearScanFT"), rig)[0] == Status.SUCCESS
    assert bb("/scan_state").next == 1
    rig.objects.clear()
    st, _ = run_behaviour(steps_of("LinearScanFT"), rig)
    assert st == Status.FAILURE
    # A new footprint starts from the first line again.
    bb_set("/footprint", _footprint())
    rig.objects.append(Cyl(-0.08, 0.6))
    assert run_behaviour(steps_of("LinearScanFT"), rig)[0] == Status.SUCCESS


def test_missing_inputs_and_unreachable_lines_fail_without_raising() -> None:
    rig = FakeRig()
    st, ev = run_behaviour(steps_of("LinearScanFT"), rig)
    assert st == Status.FAILURE and "no footprint" in ev.of_kind("failure")[0].message
    bb_set("/footprint", _footprint())
    rig.arm.refuse_all = True
    st, ev = run_behaviour(steps_of("LinearScanFT"), rig)
    assert st == Status.FAILURE and "unreachable" in ev.of_kind("failure")[0].message
    st, ev = run_behaviour(steps_of("OrthogonalProbe"), FakeRig())
    assert st == Status.FAILURE and "missing" in ev.of_kind("failure")[0].message


def test_orthogonal_probe_miss_discards_p1() -> None:
    rig = FakeRig()
    bb_set("/footprint", _footprint())
    bb_set("/p1", np.array([0.0, 0.7]))
    bb_set("/v1", np.array([0.0, -1.0]))
    bb_set("/probe_z", 0.12)
    rig.arm.pose = rig.arm.pose.with_position((0.0, 0.7, 0.12))
    st, ev = run_behaviour(steps_of("OrthogonalProbe"), rig)
    assert st == Status.FAILURE and "p1 discarded" in ev.of_kind("failure")[0].message


def test_estimate_center_refuses_parallel_rays() -> None:
    rig = FakeRig()
    bb_set("/p1", np.array([0.0, 0.7]))
    bb_set("/v1", np.array([0.0, -1.0]))
    bb_set("/p2", np.array([0.1, 0.6]))
    bb_set("/v2", np.array([0.02, -1.0]))
    bb_set("/min_z", 0.14)
    st, ev = run_behaviour(EstimateCenter(), rig)
    assert st == Status.FAILURE and "parallel" in ev.of_kind("failure")[0].message


def test_probe_height_is_the_pads_lowest_point_without_the_cap() -> None:
    # Alg. 1 as written: probe_drop below the pad's lowest point; the transit between
    # lines clears the pad's highest point (max_z) when the footprint knows it.
    can = Cyl(0.03, 0.6, r=0.05, h=0.14)
    rig = FakeRig(objects=[can])
    r = geo.Rect(-0.12, 0.12, 0.45, 0.75)
    bb_set("/footprint", Footprint("forearm_1", r.corners(), 0.14, 0.25))
    scan = steps_of("LinearScanFT", max_probe_height=None)
    st, _ = run_behaviour(scan, rig)
    assert st == Status.SUCCESS
    assert bb("/probe_z") == pytest.approx(0.12)
    assert bb("/scan_state").transit_z == pytest.approx(0.25 + 0.03)
