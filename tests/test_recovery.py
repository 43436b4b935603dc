"""Recovery from a failed carry (behaviours.recovery) on the fake rig: set down, let go."""

from __future__ import annotations

import re

import numpy as np
import pytest
from pipeline_fakes import Cyl, FakeRig, bb_set, run_behaviour
from py_trees.common import Status

from behaviours.recovery import SetDownHeld
from hardware.interfaces import Pose

DOWN = (1.0, 0.0, 0.0, 0.0)  # tool pointing down: its own axis is -z
GRASP = Pose((0.0, 0.6, 0.08), DOWN)


def _holding(z: float = 0.30, width: float = 0.06, grip: bool = True) -> tuple[FakeRig, Cyl]:
    can = Cyl(0.0, 0.6, r=0.03, h=0.12)
    rig = FakeRig(objects=[can], start=Pose((0.0, 0.6, z), DOWN))
    rig.gripper.width = rig.gripper.target = width
    if grip:
        rig.gripper.held, can.held = can, True
    bb_set("grasp_pose", GRASP)
    bb_set("grasp_width", 0.06)
    return rig, can


def _force_below(rig: FakeRig, z_contact: float, fz: float) -> None:
    """The fake F/T reads ``fz`` (N, up) while the TCP is below ``z_contact``."""
    rig.ft.raw = lambda: np.array([0.0, 0.0, fz if rig.arm.pose.xyz[2] < z_contact else 0.0])


def test_a_held_object_is_set_down_at_its_grasp_height_released_and_left() -> None:
    rig, can = _holding()
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS
    assert not can.held and rig.gripper.width == pytest.approx(rig.gripper.max_width)
    assert rig.arm.pose.xyz[2] == pytest.approx(0.085 + 0.12, abs=1e-3)  # withdrawn up its axis
    assert rig.ft.zeros == 0  # never zeroed: a load would hide from the force guard
    assert events.of_kind("info")[0].message == "held object set down on the table and released"


def test_the_lowering_stops_where_the_table_pushes_back() -> None:
    rig, can = _holding()
    _force_below(rig, 0.12, 30.0)  # it slipped 4 cm down in the jaws: the table meets it higher
    lowest: list[float] = []
    release = rig.gripper.move

    def move(width: float, force: float) -> None:
        lowest.append(float(rig.arm.pose.xyz[2]))
        release(width, force)

    rig.gripper.move = move
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS and not can.held
    assert lowest and 0.115 < lowest[0] < 0.12  # opened there, not pressed on to 8.5 cm
    assert "set down on the table" in events.of_kind("info")[0].message


def test_a_load_coming_off_high_above_the_table_is_not_taken_for_it() -> None:
    rig, can = _holding()
    # A forearm pressing down on the object (-60 N) until the TCP is below 22 cm.
    rig.ft.raw = lambda: np.array([0.0, 0.0, -60.0 if rig.arm.pose.xyz[2] > 0.22 else 0.0])
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS and not can.held
    assert rig.arm.pose.xyz[2] == pytest.approx(0.085 + 0.12, abs=1e-3)  # went on down
    assert "set down on the table" in events.of_kind("info")[0].message


def test_jaws_stopped_on_the_grasped_object_count_as_holding_it_without_the_grip_bit() -> None:
    # The RG6 drops its grip bit while the jaws creep on a slipping object.
    rig, _ = _holding(width=0.058, grip=False)
    assert not rig.gripper.state().grasp_detected
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS and "set down" in events.of_kind("info")[0].message
    assert rig.gripper.width == pytest.approx(rig.gripper.max_width)


@pytest.mark.parametrize("width", [0.0, 0.10])  # slipped out; opened after the last release
def test_jaws_closed_or_opened_past_the_grasp_hold_nothing(width: float) -> None:
    rig, _ = _holding(width=width, grip=False)
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS and not events.of_kind("info")
    assert rig.arm.pose.xyz[2] == pytest.approx(0.30)


def test_an_object_held_away_from_the_table_is_not_set_down() -> None:
    rig, can = _holding()
    rig.arm.pose = Pose((0.65, 0.35, 0.45), DOWN)  # over the basket
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.FAILURE and can.held
    assert "away from the table" in events.of_kind("failure")[0].message


def test_one_instance_sets_down_then_finds_nothing_held() -> None:
    step = SetDownHeld()
    rig, _ = _holding()
    assert run_behaviour(step, rig)[0] == Status.SUCCESS
    empty = FakeRig(start=Pose((0.0, 0.6, 0.30), DOWN))
    st, events = run_behaviour(step, empty)
    assert st == Status.SUCCESS and not events.of_kind("info")
    assert empty.arm.pose.xyz[2] == pytest.approx(0.30)


def test_a_hard_push_up_high_above_the_grasp_height_stops_the_lowering_there() -> None:
    rig, can = _holding()
    _force_below(rig, 0.20, 50.0)  # slipped 12 cm down in the jaws: it stands on the table
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS and not can.held
    assert rig.arm.pose.xyz[2] == pytest.approx(0.20 + 0.12, abs=0.01)  # let go there
    assert re.search(r"released 1[12] cm above its grasp height", events.of_kind("info")[0].message)


def test_a_refused_lowering_lets_go_where_the_jaws_are_and_says_so() -> None:
    rig, can = _holding()
    rig.arm.refuse_all = True  # every pose unreachable: the lowering cannot run
    st, events = run_behaviour(SetDownHeld(), rig)
    assert st == Status.SUCCESS and not can.held
    assert rig.arm.pose.xyz[2] == pytest.approx(0.30)
    message = events.of_kind("info")[0].message
    assert re.match(r"held object released 2[12] cm above its grasp height: set down: ", message)
