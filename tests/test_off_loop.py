"""``BlindBehaviour.off_loop``: planners run off the tick loop on a real-time rig only."""

from __future__ import annotations

import threading

from py_trees.common import Status

from bt_blind.behaviour import BlindBehaviour, Pending
from hardware.null import NullRig


class _Plan(BlindBehaviour):
    """Plans with ``compute`` through off_loop; SUCCESS with its answer in ``answer``."""

    NAME = "Plan"

    def __init__(self, compute) -> None:
        super().__init__()
        self.compute = compute
        self.answer = None

    def update(self) -> Status:
        got = self.off_loop(self.compute, 21)
        if got is Pending.PENDING:
            return Status.RUNNING
        self.answer = got
        return Status.SUCCESS


class _RealTime(NullRig):
    realtime = True


def test_in_rig_time_the_planner_runs_within_the_tick() -> None:
    calls = []
    b = _Plan(lambda x: calls.append(threading.current_thread()) or 2 * x)
    b.setup(rig=NullRig())
    b.tick_once()
    assert b.status == Status.SUCCESS and b.answer == 42
    assert calls == [threading.main_thread()]


def test_on_a_real_time_rig_the_tick_returns_while_the_planner_runs() -> None:
    release, started = threading.Event(), threading.Event()

    def slow(x: int) -> int:
        started.set()
        assert release.wait(30)  # held until the test has seen the ticks return
        return 2 * x

    b = _Plan(slow)
    b.setup(rig=_RealTime())
    b.tick_once()
    assert started.wait(30) and b.status == Status.RUNNING
    b.tick_once()
    assert b.status == Status.RUNNING and b.answer is None  # the tick did not wait
    release.set()
    for _ in range(3000):  # the planner answers; each tick asks once
        b.tick_once()
        if b.status != Status.RUNNING:
            break
        threading.Event().wait(0.01)
    assert b.status == Status.SUCCESS and b.answer == 42


def test_a_planner_left_by_an_interrupted_activation_is_dropped() -> None:
    release = threading.Event()
    answers = iter([1, 2])

    def plan(_x: int) -> int:
        release.wait(30)
        return next(answers)

    b = _Plan(plan)
    b.setup(rig=_RealTime())
    b.tick_once()
    b.stop(Status.INVALID)  # preempted while planning
    release.set()
    b.tick_once()  # a fresh activation: a fresh computation
    for _ in range(3000):
        b.tick_once()
        if b.status != Status.RUNNING:
            break
        threading.Event().wait(0.01)
    assert b.answer == 2
