"""Grasp lattice and bin drop on the fake rig: grasped, empty, lost in transit."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from pipeline_fakes import Cyl, EventLog, FakeRig, bb, bb_set, run_behaviour, steps_of
from py_trees.common import Status

from behaviours.basket import Placed, drop_spot
from behaviours.carry import Basket
from behaviours.drop_in_bin import DropInBinParams
from behaviours.motion import orientation_quat
from hardware.interfaces import Pose, rotation_matrix


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def _inputs(center=(0.0, 0.6), z=0.08) -> None:
    bb_set("/center", np.array(center))
    bb_set("/approach", np.array([1.0, 0.0]))
    bb_set("/grasp_z", z)


def _probe_rig(objects) -> FakeRig:
    rig = FakeRig(objects=objects)
    q = tuple(float(v) for v in orientation_quat("down"))
    rig.arm.pose = Pose((-0.1, 0.65, 0.12), q)
    return rig


def test_initial_grasp_on_the_estimate_succeeds() -> None:
    can = Cyl(0.0, 0.6)
    rig = _probe_rig([can])
    _inputs()
    st, events = run_behaviour(steps_of("TryGraspLattice", min_wrist_deg=0), rig)
    assert st == Status.SUCCESS
    assert bb("/grasp_attempts") == 1 and can.held
    assert [e.data["success"] for e in events.of_kind("grasp_result")] == [True]


def test_poses_near_the_wrist_singularity_are_skipped() -> None:
    # In front of the base an approach along +x is tangential: the tool axis would
    # be parallel to the shoulder axes, so the lattice turns the approach instead.
    # The rule is opt-in (min_wrist_deg; off by default, the arm refuses such lines itself).
    can = Cyl(0.0, 0.6)
    rig = _probe_rig([can])
    _inputs()
    st, events = run_behaviour(steps_of("TryGraspLattice", min_wrist_deg=15), rig)
    assert st == Status.SUCCESS and can.held
    assert bb("/grasp_attempts") == 1
    (attempt,) = events.of_kind("grasp_attempt")
    assert abs(attempt.data["offset"][2]) == pytest.approx(30.0)


def test_lattice_recovers_from_an_offset_estimate() -> None:
    can = Cyl(0.0, 0.68)  # 80 mm to the side: outside the open jaws at first
    rig = _probe_rig([can])
    _inputs()
    lattice = steps_of("TryGraspLattice", max_attempts=45)
    st, events = run_behaviour(lattice, rig, max_time=600)
    assert st == Status.SUCCESS and can.held
    assert bb("/grasp_attempts") > 1
    results = [e.data["success"] for e in events.of_kind("grasp_result")]
    assert results[-1] is True and not any(results[:-1])


def test_empty_lattice_fails_after_max_attempts() -> None:
    rig = _probe_rig([])
    _inputs()
    st, events = run_behaviour(steps_of("TryGraspLattice", max_attempts=3), rig)
    assert st == Status.FAILURE
    assert "empty grasp after 3 attempts" in events.of_kind("failure")[0].message
    assert len(events.of_kind("grasp_attempt")) == 3


def test_unreachable_lattice_fails_with_a_reason() -> None:
    rig = _probe_rig([Cyl(0.0, 0.6)])
    rig.arm.refuse_all = True
    _inputs()
    st, events = run_behaviour(steps_of("TryGraspLattice"), rig)
    assert st == Status.FAILURE and "unreachable" in events.of_kind("failure")[0].message


def test_drop_in_bin_and_object_lost_in_transit() -> None:
    can = Cyl(0.0, 0.6)
    rig = _probe_rig([can])
    _inputs()
    assert run_behaviour(steps_of("TryGraspLattice"), rig)[0] == Status.SUCCESS
    st, events = run_behaviour(steps_of("DropInBin"), rig)
    assert st == Status.SUCCESS and not can.held
    assert events.of_kind("object_binned")
    # Upright carry: the tool is still horizontal (the object stood in the jaws), the
    # object was let go at the basket's first drop spot (drop_spot for an empty basket:
    # its side away from the robot) and the fingers were pulled back off it.
    R = rotation_matrix(rig.arm.pose.q)
    assert abs(R[2, 2]) < 1e-6
    ws = rig.workspace
    dp = DropInBinParams()
    spot, _ = drop_spot(
        ws.basket_xy,
        ws.basket_size,
        R[:2, 2],
        dp.object_radius,
        wall_margin=dp.wall_margin,
        fill=ws.basket_xy,
    )
    assert [can.x, can.y] == pytest.approx(spot, abs=0.01)
    ahead = float((np.array([can.x, can.y]) - rig.arm.pose.xyz[:2]) @ R[:2, 2])
    assert ahead > 0.05  # the fingertips are behind the object now

    can1 = Cyl(0.0, 0.6)
    rig = _probe_rig([can1])
    _inputs()
    assert run_behaviour(steps_of("TryGraspLattice"), rig)[0] == Status.SUCCESS
    st, events = run_behaviour(steps_of("DropInBin", carry="tool_down"), rig)
    assert st == Status.SUCCESS and not can1.held
    assert rig.arm.pose.xyz[:2] == pytest.approx(rig.workspace.basket_xy)
    assert rotation_matrix(rig.arm.pose.q)[2, 2] == pytest.approx(-1.0)

    can2 = Cyl(0.0, 0.6)
    rig = _probe_rig([can2])
    _inputs()
    assert run_behaviour(steps_of("TryGraspLattice"), rig)[0] == Status.SUCCESS
    rig.gripper.drop_after = rig.clock.now() + 0.5
    st, events = run_behaviour(steps_of("DropInBin"), rig)
    assert st == Status.FAILURE
    assert "lost in transit" in events.of_kind("failure")[0].message


def _holding_a_can() -> tuple[Cyl, FakeRig]:
    """A fake rig whose gripper holds a can grasped at (0, 0.6)."""
    can = Cyl(0.0, 0.6)
    rig = _probe_rig([can])
    _inputs()
    assert run_behaviour(steps_of("TryGraspLattice"), rig)[0] == Status.SUCCESS
    return can, rig


def test_release_gap_opens_the_jaws_only_that_much_wider_than_the_object() -> None:
    can, rig = _holding_a_can()
    held = rig.gripper.width
    st, _ = run_behaviour(steps_of("DropInBin", release_gap=0.03), rig)
    assert st == Status.SUCCESS and not can.held
    assert rig.gripper.width == pytest.approx(held + 0.03, abs=1e-3)
    # the fingers the drop spot keeps clear: half the opening plus a finger
    carry = bb("/DropInBin/carry")
    assert carry.footprint.finger_half == pytest.approx((held + 0.03) / 2 + 0.03, abs=1e-3)


def _drop_with(rig: FakeRig, drop, placed: list[Placed]) -> tuple[Status, EventLog]:
    """Run ``drop`` once on ``rig`` with ``placed`` already in the basket."""
    bb_set("/basket", Basket(list(placed)))
    return run_behaviour(drop, rig, max_time=400.0)


def test_the_tool_turns_over_the_basket_when_its_own_approach_has_no_room() -> None:
    # A binned object at the basket's near side leaves no clear spot for this grasp's
    # approach; turned 90 degrees about the vertical, the fingers and body clear it.
    ws = FakeRig().workspace
    other = Placed((ws.basket_xy[0] - 0.06, ws.basket_xy[1]), 0.06)
    for turn, turned in ((0.0, False), (90.0, True)):
        can, rig = _holding_a_can()
        st, events = _drop_with(rig, steps_of("DropInBin", max_turn_deg=turn), [other])
        assert st == Status.SUCCESS and not can.held
        carry = bb("/DropInBin/carry")
        a0, a = carry.approach0, carry.approach_xy
        assert (abs(float(a0[0] * a[1] - a0[1] * a[0])) > 0.99) is turned
        crowded = [e for e in events.of_kind("info") if "basket crowded" in e.message]
        assert bool(crowded) is not turned  # the fingers or the body would meet it
        clear = float(np.hypot(can.x - other.xy[0], can.y - other.xy[1])) - can.r - other.radius
        assert clear >= 0.01


def test_a_grasp_depth_makes_the_footprint_a_rectangle() -> None:
    can, rig = _holding_a_can()
    width = rig.gripper.width
    bb_set("/grasp_depth", 0.2)
    assert _drop_with(rig, steps_of("DropInBin"), [])[0] == Status.SUCCESS
    placed = bb("/basket").placed[-1]
    assert placed.half == pytest.approx((0.105, width / 2 + 0.005))
    assert placed.axis == pytest.approx(tuple(bb("/DropInBin/carry").approach_xy))


def test_grasp_needs_its_inputs() -> None:
    st, events = run_behaviour(steps_of("TryGraspLattice"), _probe_rig([]))
    assert st == Status.FAILURE and "needs a centre" in events.of_kind("failure")[0].message


def test_a_second_drop_keeps_clear_of_the_first_object_in_the_basket() -> None:
    # One DropInBin for the whole run, two objects: the second goes where neither it,
    # nor the opened fingers, nor the gripper body come near the first.
    first, second = Cyl(0.0, 0.6), Cyl(0.0, 0.6)
    rig = _probe_rig([first])
    events_tree: py_trees.trees.BehaviourTree | None = None
    drop = steps_of("DropInBin")
    for can in (first, second):
        if can is second:
            rig.objects.append(second)
        _inputs()
        assert run_behaviour(steps_of("TryGraspLattice"), rig)[0] == Status.SUCCESS
        if events_tree is None:
            events_tree = py_trees.trees.BehaviourTree(root=drop)
            events_tree.setup(rig=rig, events=EventLog())
        status = Status.RUNNING
        while rig.clock.now() < 400.0:
            rig.advance(0.02)
            events_tree.tick()
            status = drop.status
            if status != Status.RUNNING:
                break
        assert status == Status.SUCCESS and not can.held
    gap = float(np.hypot(first.x - second.x, first.y - second.y))
    assert gap >= first.r + second.r + 0.01
    assert len(bb("/basket").placed) == 2


def test_a_release_whose_way_out_fails_still_counts_as_binned() -> None:
    """The jaws opened over the basket and hold nothing: the object was let go there, as
    the robot itself can tell; the pull back failing after it is reported, not a lost drop."""
    can = Cyl(0.0, 0.6)
    rig = _probe_rig([can])
    _inputs()
    assert run_behaviour(steps_of("TryGraspLattice"), rig)[0] == Status.SUCCESS
    move = rig.arm.move_linear

    def stuck_after_release(target, speed, accel):
        cmd = move(target, speed, accel)
        if not can.held:  # a finger caught on the basket's wall on the way out
            rig.arm.target, rig.arm.error = None, "stopped by the safety layer: wrist force"
        return cmd

    rig.arm.move_linear = stuck_after_release
    st, events = run_behaviour(steps_of("DropInBin"), rig)
    assert st == Status.SUCCESS and not can.held
    assert len(events.of_kind("object_binned")) == 1
    (note,) = [e for e in events.of_kind("info") if e.message.startswith("after the release")]
    assert "pull back" in note.message and "wrist force" in note.message
    # Still holding it when a leg fails: a failed drop, not a binned object.
    can2 = Cyl(0.0, 0.6)
    rig = _probe_rig([can2])
    _inputs()
    assert run_behaviour(steps_of("TryGraspLattice"), rig)[0] == Status.SUCCESS
    rig.arm.refuse_all = True
    st, events = run_behaviour(steps_of("DropInBin"), rig)
    assert st == Status.FAILURE and can2.held and not events.of_kind("object_binned")


def test_a_spot_whose_f_t_rest_reading_never_ends_falls_back_on_the_tool_down_carry() -> None:
    # The rest reading over the spot cannot finish (more samples than its 5 s allow): the
    # upright carry is refused there and the object goes in tool-down, as a refused swing.
    can, rig = _holding_a_can()
    st, events = run_behaviour(steps_of("DropInBin", rest_samples=1000), rig)
    assert st == Status.SUCCESS and not can.held
    (note,) = [e for e in events.of_kind("info") if "upright carry refused" in e.message]
    assert "measure F/T at rest" in note.message
    assert rotation_matrix(rig.arm.pose.q)[2, 2] == pytest.approx(-1.0)  # tool down
    assert len(events.of_kind("object_binned")) == 1


def test_an_object_that_slips_out_on_the_way_to_another_spot_is_binned() -> None:
    # A tall object fills the basket: the first lowering stops on it high, the place is
    # marked taken; on the way to the next spot the held can slips out (the guard reads
    # the jaws closing on nothing), over the basket: it fell in, and the jaws open as
    # after a drop.
    can, rig = _holding_a_can()
    bx, by = rig.workspace.basket_xy
    rig.objects.append(Cyl(bx, by, r=0.2, h=0.35))
    stop = rig.arm.stop

    def slip_after_the_first_stop() -> None:
        g = rig.gripper
        if g.held is not None:  # the can slips out, the jaws close on nothing
            g.held.held, g.held = False, None
            g.width = g.target = 0.0
        stop()

    rig.arm.stop = slip_after_the_first_stop
    st, events = run_behaviour(steps_of("DropInBin"), rig)
    assert st == Status.SUCCESS, [e.message for e in events.of_kind("failure")]
    assert not events.of_kind("failure") and len(events.of_kind("object_binned")) == 1
    assert bb("/DropInBin/carry").spot_tries == 1  # one place marked taken, then the slip


def test_the_way_out_failing_is_said_after_the_object_is_binned() -> None:
    can, rig = _holding_a_can()
    move = rig.arm.move_linear

    def stuck_after_release(target, speed, accel):
        cmd = move(target, speed, accel)
        if not can.held:
            rig.arm.target, rig.arm.error = None, "stopped by the safety layer: wrist force"
        return cmd

    rig.arm.move_linear = stuck_after_release
    st, events = run_behaviour(steps_of("DropInBin"), rig)
    assert st == Status.SUCCESS
    kinds = [(e.kind, e.message.split(":")[0]) for e in events.events]
    binned = kinds.index(("object_binned", "object released over the basket"))
    assert kinds[binned + 1] == ("info", "after the release")
