"""Behaviours see the rig through its protocols: arm, skin, F/T, gripper, clock, workspace; no truth."""

from __future__ import annotations

import pytest

from bt_blind.behaviour import BlindBehaviour, Status
from bt_blind.rigview import APIS, PartView, RigView
from hardware.sim import Scene, SimRig


class Peek(BlindBehaviour):
    """A behaviour that tries to read where the objects really are."""

    NAME = "Peek"

    def update(self) -> Status:
        self.rig.info()
        return Status.SUCCESS


@pytest.fixture(scope="module")
def rig():
    with SimRig(Scene.default()) as r:
        yield r


def test_a_behaviour_gets_the_parts_and_nothing_else(rig):
    b = Peek(name="peek")
    b.setup(rig=rig)
    view = b.rig
    assert isinstance(view, RigView) and view.name == rig.name
    assert view.workspace is rig.workspace
    # The parts work through their protocols, the safety limits included.
    assert view.arm.tcp_pose().xyz.shape == (3,)
    assert view.arm.envelope is rig.arm.envelope
    assert view.gripper.max_width == rig.gripper.max_width
    assert view.clock.now() == rig.clock.now()
    assert len(view.skin.pads()) == len(rig.skin.pads())
    # Ground truth and the rig's own lifecycle are not there.
    for name in (
        "info",
        "object_poses",
        "truth",
        "placements",
        "render",
        "advance",
        "reset",
        "close",
        "scene",
        "raw_arm",
        "safe_stop",
    ):
        with pytest.raises(AttributeError):
            getattr(view, name)
    with pytest.raises(AttributeError, match="rig gripper has no 'held_object'"):
        view.gripper.held_object()  # the simulator's body-id oracle
    with pytest.raises(AttributeError, match="rig ft has no 'true_wrench'"):
        view.ft.true_wrench()
    with pytest.raises(AttributeError, match="rig skin has no 'true_forces'"):
        view.skin.true_forces()
    with pytest.raises(AttributeError):
        b.tick_once()  # Peek's update reaches for info()


def test_each_part_offers_exactly_its_protocol():
    assert APIS["arm"] == {
        "tcp_pose",
        "joint_positions",
        "move_linear",
        "move_joints",
        "stop",
        "motion",
        "reachable",
        "envelope",
    }
    assert APIS["ft"] == {"wrench", "samples", "zero"}
    assert APIS["gripper"] == {
        "max_width",
        "max_force",
        "effective_width",
        "tcp_offset",
        "move",
        "stop",
        "state",
    }
    assert APIS["skin"] == {"pads", "readings", "contacts", "footprint", "reset_detector"}


def test_a_view_of_a_view_and_a_missing_part():
    class ClockOnly:
        name = "null"
        workspace = None

        class clock:  # noqa: N801 - a stand-in part
            @staticmethod
            def now() -> float:
                return 1.5

    v = RigView(ClockOnly())
    assert v.arm is None and v.clock.now() == 1.5
    again = RigView(v)
    assert again.clock is v.clock and isinstance(again.clock, PartView)


def test_ports_go_through_blackboard_clients_which_are_unregistered_after_a_run():
    """Reads and writes go through py_trees' access checks; a run leaves no clients behind."""
    import py_trees

    from bt_blind.behaviour import Port
    from bt_blind.runner import run_tree

    class Counter(BlindBehaviour):
        NAME = "Counter"
        INPUTS = {"limit": Port("int", "stop here", key="limit")}
        OUTPUTS = {"count": Port("int", "ticks so far", key="count")}

        def update(self) -> Status:
            n = self.read("count", 0) + 1  # an output read back: declared read-write
            self.write("count", n)
            return Status.SUCCESS if n >= self.read("limit", 3) else Status.RUNNING

    py_trees.blackboard.Blackboard.clear()
    b = Counter(name="c")
    with pytest.raises(AttributeError):
        b.bb.set("/limit", 5)  # an input: read-only for this behaviour
    b.setup(rig=None)
    statuses = [b.tick_once() or b.status for _ in range(3)]
    assert statuses == [Status.RUNNING, Status.RUNNING, Status.SUCCESS]
    assert py_trees.blackboard.Blackboard.get("/count") == 3  # read back and written again
    b.shutdown()
    py_trees.blackboard.Blackboard.clear()
    before = set(py_trees.blackboard.Blackboard.clients)
    result = run_tree("examples/hello", rig=None, max_time=5.0)
    assert result.status == "SUCCESS"
    assert set(py_trees.blackboard.Blackboard.clients) == before  # every node's client gone
