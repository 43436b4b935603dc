"""Clock-aware decorators: timeouts measured on the rig's clock, blackboard guards."""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import Status

from behaviours.generic import Running, Succeed, Wait
from bt_blind.decorators import Timeout, blackboard_condition, compare
from bt_blind.errors import SetupError
from bt_blind.loader import load_tree_text
from bt_blind.runner import Runner
from hardware.clock import SimClock


def test_a_10_s_timeout_expires_at_10_s_of_rig_time(null_rig):
    tree = load_tree_text("root:\n  timeout: {duration: 10.0, child: {behaviour: Running}}\n")
    result = Runner(tree, null_rig, rate_hz=50, max_time=60).run()
    assert result.status == "FAILURE"
    # entered on the first tick (t = 0.02 s), expired exactly 10 s of rig time later
    assert result.rig_time_s == pytest.approx(10.02, abs=1e-9)
    assert result.ticks == 501
    assert tree.root.feedback_message == "timed out after 10 s of rig time"
    assert tree.root.decorated.status == Status.INVALID  # the child was stopped
    assert [(e.kind, e.node, e.message) for e in result.events] == [
        ("failure", "tree", "timed out after 10 s of rig time")  # the root: named after the tree
    ]
    assert result.reason == "timed out after 10 s of rig time"


def test_timeout_reads_the_clock_given_at_setup():
    clock = SimClock()
    root = Timeout("T", Running(), duration=1.0)
    bt = py_trees.trees.BehaviourTree(root)
    bt.setup(clock=clock)
    for _ in range(10):
        clock.advance(0.099)
        bt.tick()
    assert root.status == Status.RUNNING  # 0.891 s since entry
    clock.advance(0.11)
    bt.tick()
    assert root.status == Status.FAILURE


def test_timeout_passes_a_child_that_finishes_in_time(null_rig):
    tree = load_tree_text(
        "root:\n  timeout: {duration: 1.0, child: {behaviour: Wait, params: {duration: 0.5}}}\n"
    )
    result = Runner(tree, null_rig).run()
    assert result.status == "SUCCESS"
    assert result.rig_time_s == pytest.approx(0.52)


def test_timeout_without_a_clock_is_a_setup_error():
    root = Timeout("T", Succeed(), duration=1.0)
    with pytest.raises(SetupError, match="has no clock"):
        py_trees.trees.BehaviourTree(root).tick()


def test_py_trees_wall_clock_timeout_would_not_expire(null_rig):
    """Why the framework has its own: py_trees' Timeout ignores the rig's clock."""
    root = py_trees.decorators.Timeout("wall", Running(), duration=10.0)
    bt = py_trees.trees.BehaviourTree(root)
    bt.setup(rig=null_rig)
    for _ in range(600):
        null_rig.advance(0.02)
        bt.tick()
    assert root.status == Status.RUNNING  # 12 s of rig time, no timeout


@pytest.mark.parametrize("flag,expected", [(True, "SUCCESS"), (False, "FAILURE")])
def test_eternal_guard_checks_the_blackboard_every_tick(null_rig, flag, expected):
    tree = load_tree_text(
        f"""
root:
  sequence:
    memory: true
    children:
      - {{behaviour: SetBlackboard, params: {{value: {str(flag).lower()}}}, outputs: {{key: go}}}}
      - eternal_guard:
          key: go
          op: truthy
          child: {{behaviour: Wait, params: {{duration: 0.1}}}}
"""
    )
    assert Runner(tree, null_rig).run().status == expected


def test_condition_helpers():
    bb = py_trees.blackboard.Client(name="t")
    bb.register_key("/x", access=py_trees.common.Access.WRITE)
    assert blackboard_condition("/x", "missing", None)(bb) is True
    bb.set("/x", 3)
    assert blackboard_condition("/x", ">=", 3)(bb) is True
    assert blackboard_condition("/x", "exists", None)(bb) is True
    assert blackboard_condition("/x", "<", 2)(bb) is False
    assert compare("<", "a", 1) is False  # incomparable is False, never an exception
    assert compare("falsy", 0, None) is True


def test_wait_measures_rig_time(null_rig):
    w = Wait(params=Wait.Params(duration=0.3))
    w.setup(rig=null_rig)
    ticks = 0
    while w.status != Status.SUCCESS:
        null_rig.advance(0.1)
        w.tick_once()
        ticks += 1
    assert ticks == 4  # entered at 0.1 s, done at 0.4 s


def test_a_repeat_within_tick_runs_its_succeeding_child_again_in_the_same_tick(null_rig):
    """As BT.CPP's Repeat with a synchronous child: three rounds of a child that succeeds
    at once take one tick, where py_trees' Repeat takes three; a RUNNING child ends the tick."""
    from bt_blind.decorators import MAX_REPEATS_PER_TICK, RepeatWithinTick

    counted = []

    class Count(py_trees.behaviour.Behaviour):
        def update(self):
            counted.append(1)
            return Status.SUCCESS

    same = RepeatWithinTick("Loop", Count("c"), num_success=3)
    same.tick_once()
    assert same.status == Status.SUCCESS and len(counted) == 3
    counted.clear()
    plain = py_trees.decorators.Repeat("Loop", Count("c"), num_success=3)
    plain.tick_once()
    assert plain.status == Status.RUNNING and len(counted) == 1
    counted.clear()
    forever = RepeatWithinTick("Loop", Count("c"), num_success=-1)
    forever.tick_once()
    assert forever.status == Status.RUNNING and len(counted) == MAX_REPEATS_PER_TICK
    waiting = RepeatWithinTick("Loop", Running("r"), num_success=-1)
    waiting.tick_once()
    assert waiting.status == Status.RUNNING
    tree = load_tree_text(
        "tree: t\nroot:\n  repeat: {num_success: 2, within_tick: true, child: {behaviour: Succeed}}\n"
    )
    assert isinstance(tree.root, RepeatWithinTick)
