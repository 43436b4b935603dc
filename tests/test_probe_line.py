"""One probe line (behaviours.probe_shape.ProbeLine) on the fake rig: its tare and contact."""

from __future__ import annotations

import numpy as np
import pytest
from pipeline_fakes import Cyl, FakeRig, bb, bb_set, run_behaviour
from py_trees.common import Status

from behaviours import probe_plan as pp
from behaviours.probe_plan import ProbeKind
from behaviours.probe_shape import ProbeLine, ProbeLineParams


def _one_search_line(rig: FakeRig) -> None:
    session = pp.ProbeSession(pp.ProbeGeometry(0.01, 0.0), probe_z=0.05, transit_z=0.3)
    session.queue.append(
        pp.QueuedLine(np.array([0.0, 0.80]), np.array([0.0, 0.30]), ProbeKind.SEARCH)
    )
    bb_set("probe", session)


def _offset_after_zero(rig: FakeRig, offset: tuple[float, float, float]) -> None:
    """Each zero leaves ``offset`` (N) on the readings, as a zero that keeps a noisy reading."""
    zero = rig.ft.zero

    def noisy_zero() -> None:
        zero()
        rig.ft.bias = rig.ft.bias - np.asarray(offset)

    rig.ft.zero = noisy_zero


def test_a_probe_line_tares_its_scan_and_its_contact_force_with_its_own_readings() -> None:
    # The scan runs along -y into a cylinder, whose spring pushes straight back along +y.
    rig = FakeRig(objects=[Cyl(0.0, 0.5, r=0.04, h=0.14)])
    _offset_after_zero(rig, (5.0, 0.0, 0.0))
    _one_search_line(rig)
    probe = ProbeLine()
    st, events = run_behaviour(probe, rig)
    assert st == Status.SUCCESS and events.of_kind("ft_contact")
    (rec,) = bb("probe").records
    assert rec.hit and rec.normal == pytest.approx((0.0, 1.0), abs=0.05)  # the offset is off it
    assert rec.stop[1] == pytest.approx(0.5 + 0.04 + 0.03, abs=0.01)  # the disc meets the side
    assert probe.tare is not None and probe.tare.count > ProbeLineParams().rest_samples
    assert probe.tare.tare() == pytest.approx([5.0, 0.0], abs=1e-6)


def test_with_no_tare_lag_the_scan_tares_with_the_rest_readings_alone() -> None:
    rig = FakeRig(objects=[Cyl(0.0, 0.5, r=0.04, h=0.14)])
    _one_search_line(rig)
    probe = ProbeLine(params=ProbeLineParams(scan_tare_lag=0))
    st, _ = run_behaviour(probe, rig)
    assert st == Status.SUCCESS
    assert probe.tare is not None and probe.tare.count == ProbeLineParams().rest_samples
