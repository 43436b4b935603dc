"""Recovery from a failed carry (behaviours.recovery) on the fake rig: set down, let go."""

from __future__ import annotations

import pytest
from pipeline_fakes import Cyl, FakeRig, bb_set, run_behaviour
from py_trees.common import Status

from behaviours.recovery import SetDownHeld
from hardware.interfaces import Pose

DOWN = (1.0, 0.0, 0.0, 0.0)  # tool pointing down


def test_a_held_object_is_set_down_at_its_grasp_height_and_released() -> None:
    can = Cyl(0.0, 0.6, r=0.03, h=0.12)
    rig = FakeRig(objects=[can], start=Pose((0.0, 0.6, 0.30), DOWN))
    rig.gripper.held, can.held, rig.gripper.width = can, True, 0.06
    rig.gripper.target = 0.06
    bb_set("grasp_pose", Pose((0.0, 0.6, 0.08), DOWN))
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS
    assert rig.arm.pose.xyz[2] == pytest.approx(0.085 + 0.08, abs=1e-3)  # withdrawn up its axis
    assert not can.held and rig.gripper.width == pytest.approx(rig.gripper.max_width)
    assert "set down" in events.of_kind("info")[0].message
    empty = FakeRig(start=Pose((0.0, 0.6, 0.30), DOWN))
    st, events = run_behaviour(SetDownHeld(), empty)
    assert st == Status.SUCCESS and empty.arm.pose.xyz[2] == pytest.approx(0.30)
    assert not events.of_kind("info")


def test_jaws_stopped_on_something_count_as_holding_it_without_the_grip_bit() -> None:
    # The RG6 drops its grip bit while the jaws creep on a slipping object.
    rig = FakeRig(start=Pose((0.0, 0.6, 0.30), DOWN))
    rig.gripper.width = rig.gripper.target = 0.06
    assert not rig.gripper.state().grasp_detected
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS and "set down" in events.of_kind("info")[0].message
    assert rig.gripper.width == pytest.approx(rig.gripper.max_width)
    closed = FakeRig(start=Pose((0.0, 0.6, 0.30), DOWN))
    closed.gripper.width = closed.gripper.target = 0.0  # it slipped out: nothing to set down
    st, events = run_behaviour(SetDownHeld(), closed)
    assert st == Status.SUCCESS and not events.of_kind("info")
    assert closed.arm.pose.xyz[2] == pytest.approx(0.30)
