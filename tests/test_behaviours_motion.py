"""Motion behaviours and the leg runner on the fake rig: success and failure paths."""

from __future__ import annotations

import py_trees
import pytest
from pipeline_fakes import FakeRig, bb_set, run_behaviour
from py_trees.common import Status

from behaviours.motion import (
    MoveHome,
    MoveRelative,
    MoveTo,
    MoveToParams,
    OpenGripper,
    Retreat,
    ZeroForceTorque,
    orientation_quat,
)
from bt_blind.events import EventLog
from hardware.interfaces import Pose, rotation_matrix


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def test_move_to_reaches_the_pose_in_rig_time() -> None:
    rig = FakeRig()
    st, _ = run_behaviour(MoveTo(params=MoveToParams(x=0.2, y=0.6, z=0.45, speed=0.2)), rig)
    assert st == Status.SUCCESS
    assert rig.arm.pose.xyz == pytest.approx([0.2, 0.6, 0.45])
    assert rig.clock.now() == pytest.approx(1.0, abs=0.1)  # 0.2 m at 0.2 m/s


def test_unreachable_pose_fails_with_a_reason() -> None:
    rig = FakeRig()
    st, events = run_behaviour(MoveTo(params=MoveToParams(x=2.0, y=2.0, z=0.4)), rig)
    assert st == Status.FAILURE
    (ev,) = events.of_kind("failure")
    assert "unreachable" in ev.message


def test_retreat_returns_to_the_start_pose_and_needs_one() -> None:
    rig = FakeRig()
    st, events = run_behaviour(Retreat(), rig)
    assert st == Status.FAILURE and "no start posture" in events.of_kind("failure")[0].message
    q = [-1.2, -0.4, 0.1, -2.84, -1.57, 3.14]
    bb_set("/start_q", q)
    rig.arm.pose = Pose((0.0, 0.7, 0.2))
    st, _ = run_behaviour(Retreat(), rig)
    assert st == Status.SUCCESS and rig.arm.q == pytest.approx(q)


def test_move_relative_home_open_and_zero() -> None:
    rig = FakeRig()
    assert run_behaviour(MoveRelative(), rig)[0] == Status.SUCCESS
    assert rig.arm.pose.xyz[2] == pytest.approx(0.55)
    assert run_behaviour(MoveHome(), rig)[0] == Status.SUCCESS
    rig.gripper.width = rig.gripper.target = 0.02
    assert run_behaviour(OpenGripper(), rig)[0] == Status.SUCCESS
    assert rig.gripper.width == pytest.approx(0.15)
    assert run_behaviour(ZeroForceTorque(), rig)[0] == Status.SUCCESS and rig.ft.zeros == 1


def test_behaviour_needing_a_part_is_refused_at_setup() -> None:
    from bt_blind.errors import SetupError
    from hardware.null import NullRig

    tree = py_trees.trees.BehaviourTree(root=MoveHome())
    with pytest.raises(SetupError, match="needs the rig's arm"):
        tree.setup(rig=NullRig(), events=None)


def test_named_orientations() -> None:
    R = rotation_matrix(orientation_quat("down"))
    assert R[:, 2] == pytest.approx([0, 0, -1])  # tool z points down
    R = rotation_matrix(orientation_quat("forward"))
    assert R[:, 2] == pytest.approx([0, 1, 0])
    R = rotation_matrix(orientation_quat("lateral", 90.0))
    assert R[:, 2] == pytest.approx([0, 1, 0], abs=1e-9) and abs(R[2, 1]) < 1e-9
    with pytest.raises(ValueError):
        orientation_quat("sideways")


def test_a_preempted_move_stops_the_arm_but_an_ended_one_leaves_the_next_move_alone() -> None:
    rig = FakeRig()
    move = MoveTo(params=MoveToParams(x=0.2, y=0.6, z=0.3, speed=0.1))
    tree = py_trees.trees.BehaviourTree(root=move)
    tree.setup(rig=rig, events=EventLog())
    for _ in range(5):
        rig.advance(0.02)
        tree.tick()
    assert move.status == Status.RUNNING and rig.arm.motion().moving
    move.stop(Status.INVALID)  # preempted while its leg runs: the arm stops
    assert not rig.arm.motion().moving
    # A move that ended in an error, terminated after a later behaviour commanded the arm
    # (a memory composite invalidates the children before the one it resumes).
    failed = MoveTo(params=MoveToParams(x=0.2, y=0.6, z=0.3, speed=0.1))
    tree = py_trees.trees.BehaviourTree(root=failed)
    tree.setup(rig=rig, events=EventLog())
    rig.advance(0.02)
    tree.tick()
    rig.arm.error = "stopped by the safety layer"
    rig.arm.target = None
    rig.advance(0.02)
    tree.tick()
    assert failed.status == Status.FAILURE
    rig.arm.move_linear(Pose((0.0, 0.6, 0.4), (0.0, 0.0, 0.0, 1.0)), 0.1, 0.5)
    failed.stop(Status.INVALID)
    assert rig.arm.motion().moving  # the later move goes on
