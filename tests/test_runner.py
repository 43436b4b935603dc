"""The runner: endings (success, failure, timeout, stop, Ctrl-C, rig fault), observers, results."""

from __future__ import annotations

import json

import pytest
from py_trees.common import Status

from behaviours import generic
from bt_blind.behaviour import BlindBehaviour
from bt_blind.errors import HardwareError, SetupError, TreeLoadErrors, UsageError
from bt_blind.loader import load_tree_text
from bt_blind.registry import Registry
from bt_blind.runner import Runner, RunResult, run_tree
from bt_blind.status import RunStatus, exit_code_for
from hardware.interfaces import RigFault
from hardware.null import NullRig


class Recorder:
    """An observer that records every call."""

    def __init__(self) -> None:
        self.calls: list[str] = []
        self.events: list = []
        self.result: RunResult | None = None

    def on_setup(self, runner) -> None:
        self.calls.append("setup")

    def on_tick(self, runner) -> None:
        self.calls.append("tick")

    def on_event(self, runner, event) -> None:
        self.events.append(event)

    def on_finish(self, runner, result) -> None:
        self.calls.append("finish")
        self.result = result


def tree(text: str, **kw):
    return load_tree_text(text, **kw)


SEQ = """
root:
  sequence:
    memory: true
    children:
      - {behaviour: Log, params: {message: start}}
      - {behaviour: Wait, params: {duration: 1.0}}
      - {behaviour: Event, params: {kind: object_binned, message: done, data: {n: 1}}}
"""


def test_success_result_and_observers(null_rig):
    rec = Recorder()
    result = Runner(tree(SEQ), null_rig, rate_hz=10, observers=[rec]).run()
    assert result.status == "SUCCESS" and result.exit_code == 0
    assert result.ticks == 11 and result.rig_time_s == pytest.approx(1.1)
    assert result.objects_total is None and result.objects_in_bin is None
    assert [e.kind for e in result.events] == ["info", "object_binned"]
    assert result.events[1].data == {"n": 1} and result.events[1].t == pytest.approx(1.1)
    assert rec.calls == ["setup"] + ["tick"] * 11 + ["finish"]
    assert rec.events == result.events and rec.result is result
    j = result.to_json()
    for key in (
        "status",
        "ticks",
        "rig_time_s",
        "wall_time_s",
        "real_time_factor",
        "objects_total",
        "objects_in_bin",
        "reason",
        "events_count",
    ):
        assert key in j
    assert j["events_count"] == 2 and j["events_by_kind"] == {"info": 1, "object_binned": 1}
    json.dumps(j)  # serialisable


def test_failure_reports_the_reason(null_rig):
    t = tree(
        "root:\n  sequence:\n    memory: true\n    children:\n      - {behaviour: Fail, params: {reason: no object found}}\n"
    )
    result = Runner(t, null_rig).run()
    assert result.status == "FAILURE" and result.exit_code == 1
    assert result.reason == "no object found"
    assert result.events[0].kind == "failure" and result.events[0].node == "Fail"


def test_timeout_at_max_rig_time_stops_the_rig(null_rig):
    t = tree("root: {behaviour: Running}\n")
    result = Runner(t, null_rig, rate_hz=50, max_time=2.0).run()
    assert result.status == "TIMEOUT" and result.exit_code == 1
    assert result.ticks == 100 and result.rig_time_s == pytest.approx(2.0)
    assert result.reason == "max time of 2 s of rig time reached"
    assert null_rig.stopped
    assert t.root.status == Status.INVALID  # the running behaviour was stopped


def test_a_run_status_is_an_enum_that_reads_and_writes_as_its_name(null_rig):
    result = Runner(tree("root: {behaviour: Running}\n"), null_rig, max_time=0.1).run()
    assert result.status is RunStatus.TIMEOUT
    assert json.loads(json.dumps(result.to_json()))["status"] == "TIMEOUT"
    assert f"{result.status} ({result.ticks} ticks)" == "TIMEOUT (5 ticks)"
    # a status read back from a result file compares equal to its member
    assert RunStatus("FAULT") is RunStatus.FAULT and "SUCCESS" == RunStatus.SUCCESS
    codes = {s: exit_code_for(s.value) for s in RunStatus}
    assert codes == {
        RunStatus.SUCCESS: 0,
        RunStatus.FAILURE: 1,
        RunStatus.TIMEOUT: 1,
        RunStatus.INTERRUPTED: 130,
        RunStatus.FAULT: 3,
    }
    assert exit_code_for("no such status") == 1


def test_request_stop_from_an_observer(null_rig):
    class StopAt5:
        def on_tick(self, runner):
            if runner.tick_count == 5:
                runner.request_stop("seen enough")

    result = Runner(tree("root: {behaviour: Running}\n"), null_rig, observers=[StopAt5()]).run()
    assert result.status == "INTERRUPTED" and result.ticks == 5
    assert result.reason == "seen enough" and result.exit_code == 130


def test_ctrl_c_stops_safely_and_finishes_observers(null_rig):
    class CtrlC:
        def on_tick(self, runner):
            if runner.tick_count == 3:
                raise KeyboardInterrupt

    rec = Recorder()
    t = tree("root: {behaviour: Running}\n")
    result = Runner(t, null_rig, observers=[CtrlC(), rec]).run()
    assert result.status == "INTERRUPTED" and result.reason == "interrupted (Ctrl-C)"
    assert null_rig.stopped and t.root.status == Status.INVALID
    assert rec.calls[-1] == "finish" and rec.result is result


class FaultyRig(NullRig):
    """Faults on the n-th advance; records the order of calls."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n
        self.log: list[str] = []

    def advance(self, dt: float) -> None:
        self.n -= 1
        if self.n == 0:
            self.log.append("fault")
            raise RigFault("protective stop")
        super().advance(dt)

    def safe_stop(self) -> None:
        self.log.append("safe_stop")
        super().safe_stop()


def test_rig_fault_stops_first_then_raises_hardware_error():
    rig = FaultyRig(4)
    rec = Recorder()
    with pytest.raises(HardwareError, match="protective stop") as ei:
        Runner(tree("root: {behaviour: Running}\n"), rig, observers=[rec]).run()
    assert ei.value.exit_code == 3
    assert rig.log[:2] == ["fault", "safe_stop"]
    assert rec.result is not None and rec.result.status == "FAULT"
    assert rec.events[-1].kind == "fault"


class FaultSeenLate(NullRig):
    """Its device fault shows only when asked (``check``), as a real rig's protective
    stop between two cycles does: the tree fails on it first."""

    def __init__(self) -> None:
        super().__init__()
        self.log: list[str] = []

    def check(self) -> None:
        self.log.append("check")
        raise RigFault("arm: the robot is in a protective stop (the arm was stopped)")

    def safe_stop(self) -> None:
        self.log.append("safe_stop")
        super().safe_stop()


def test_a_device_fault_that_ended_the_tree_is_reported_as_the_fault():
    rig = FaultSeenLate()
    rec = Recorder()
    with pytest.raises(HardwareError, match="protective stop") as ei:
        Runner(tree("root: {behaviour: Fail}\n"), rig, observers=[rec]).run()
    assert ei.value.exit_code == 3
    assert rig.log[:2] == ["check", "safe_stop"]
    assert rec.result is not None and rec.result.status == "FAULT"


def test_a_behaviour_needing_hardware_is_refused_at_setup(null_rig):
    class NeedsArm(BlindBehaviour):
        NAME = "NeedsArm"
        NEEDS = ("arm",)

        def update(self) -> Status:
            return Status.SUCCESS

    reg = Registry([NeedsArm, generic.Succeed])
    t = load_tree_text("root: {behaviour: NeedsArm}\n", registry=reg)
    with pytest.raises(SetupError, match="needs the rig's arm; the 'null' rig has none"):
        Runner(t, null_rig).run()


def test_a_behaviour_that_cannot_be_built_is_a_located_error():
    class Broken(BlindBehaviour):
        NAME = "Broken"

    reg = Registry([Broken])
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree_text("root:\n  behaviour: Broken\n", registry=reg)
    assert str(ei.value).startswith("<string>:2:3: Broken 'tree' could not be built: TypeError")


def test_bad_rate_or_max_time_is_a_usage_error(null_rig):
    t = tree("root: {behaviour: Succeed}\n")
    with pytest.raises(UsageError, match="--rate"):
        Runner(t, null_rig, rate_hz=0)
    with pytest.raises(UsageError, match="--max-time"):
        Runner(t, null_rig, max_time=-1)


def test_blackboard_is_reset_between_runs_of_one_tree(null_rig):
    t = tree(
        """
root:
  sequence:
    memory: true
    children:
      - {behaviour: CheckBlackboard, params: {op: missing}, inputs: {key: seen}}
      - {behaviour: SetBlackboard, params: {value: 1}, outputs: {key: seen}}
"""
    )
    assert Runner(t, null_rig).run().status == "SUCCESS"
    assert Runner(t, null_rig).run().status == "SUCCESS"


def test_run_tree_by_bundled_name_with_overrides():
    result = run_tree("examples/hello", overrides={"pause": "1.0"})
    assert result.status == "SUCCESS"
    assert result.rig_time_s == pytest.approx(1.02)
    assert [e.message for e in result.events] == ["hello, world", "waited 1.0 s"]
