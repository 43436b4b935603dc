"""Decorators that measure time on the rig's clock, and the blackboard condition of eternal guards.

py_trees' own :class:`py_trees.decorators.Timeout` reads ``time.monotonic``,
which is wrong for a simulation running many times faster than real time.
:class:`Timeout` here has the same semantics but reads the clock of the rig
handed to ``setup(rig=...)`` (or an explicit ``clock=``), so a 10 s timeout
expires after 10 s of rig time however fast the simulation runs.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.common import Status

from bt_blind.errors import SetupError
from bt_blind.events import Event, EventKind

__all__ = ["Timeout", "RepeatWithinTick", "CONDITION_OPS", "compare", "blackboard_condition"]

#: Successes of its child a :class:`RepeatWithinTick` takes in one tick at most: a child
#: that succeeds at once, every time, still lets the tree's tick end.
MAX_REPEATS_PER_TICK = 100


class RepeatWithinTick(py_trees.decorators.Repeat):
    """py_trees' :class:`~py_trees.decorators.Repeat`, but a child that succeeds runs again
    in the same tick, as BT.CPP's ``Repeat`` runs a synchronous child.

    A loop written in the tree (the next scan line, the next grasp pose) then starts its
    next round on the tick the last one ended, as a loop inside one behaviour would,
    instead of a tick later. At most :data:`MAX_REPEATS_PER_TICK` rounds run in one tick.
    """

    def tick(self) -> Any:
        """Tick the child until it is RUNNING or FAILED, or ``num_success`` is reached."""
        if self.status != Status.RUNNING:
            self.initialise()
        new_status = Status.RUNNING
        for _ in range(MAX_REPEATS_PER_TICK):
            yield from self.decorated.tick()
            new_status = self.update()
            if new_status not in list(Status):  # as py_trees' Decorator.tick
                new_status = Status.INVALID
            if new_status != Status.RUNNING or self.decorated.status != Status.SUCCESS:
                break
        if new_status != Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self


class Timeout(py_trees.decorators.Decorator):
    """Run the child for at most ``duration`` seconds of rig time, then stop it and fail.

    The clock comes from ``setup(rig=...)`` (its ``rig.clock``) or ``setup(clock=...)``
    or the constructor's ``clock``; ticking without one is a :class:`SetupError`.
    The timer starts when the decorator is entered (``initialise``) and expires
    on the first tick at which ``duration`` seconds have elapsed while the child
    is still RUNNING.
    """

    def __init__(
        self,
        name: str,
        child: py_trees.behaviour.Behaviour,
        duration: float = 5.0,
        clock: Any = None,
    ) -> None:
        """Decorate ``child``; ``clock`` is any object with ``now() -> float`` (optional here)."""
        super().__init__(name=name, child=child)
        self.duration = float(duration)
        self.clock = clock
        self.start_time = 0.0
        self.finish_time = 0.0
        self.events: Any = None

    def setup(self, **kwargs: Any) -> None:
        """Take the rig's clock (``rig=``) or an explicit ``clock=``, and the run's event log."""
        clock = kwargs.get("clock")
        rig = kwargs.get("rig")
        if clock is None and rig is not None:
            clock = getattr(rig, "clock", None)
        if clock is not None:
            self.clock = clock
        self.events = kwargs.get("events", self.events)

    def _now(self) -> float:
        if self.clock is None:
            raise SetupError(
                f"timeout '{self.name}' has no clock: call tree.setup(rig=...) before ticking"
            )
        return float(self.clock.now())

    def initialise(self) -> None:
        """Start the timer on entry."""
        self.start_time = self._now()
        self.finish_time = self.start_time + self.duration
        self.feedback_message = ""

    def update(self) -> Status:
        """Fail (stopping the child) once the duration has elapsed; else reflect the child."""
        now = self._now()
        if self.decorated.status == Status.RUNNING and now - self.start_time >= self.duration:
            self.feedback_message = f"timed out after {self.duration:g} s of rig time"
            self.decorated.stop(Status.INVALID)
            if self.events is not None:  # the run's failure reason, like a behaviour's fail()
                self.events.emit(
                    Event(
                        now,
                        EventKind.FAILURE,
                        self.name,
                        self.feedback_message,
                        {"duration": self.duration},
                    )
                )
            return Status.FAILURE
        if self.decorated.status == Status.RUNNING:
            self.feedback_message = f"{self.finish_time - now:.2f} s left"
        else:
            self.feedback_message = "child finished before the timeout"
        return self.decorated.status


def _truthy(actual: Any, _value: Any) -> bool:
    return bool(actual)


def _falsy(actual: Any, _value: Any) -> bool:
    return not actual


#: Comparison operators of CheckBlackboard-like conditions (``exists`` is handled by the caller).
CONDITION_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "truthy": _truthy,
    "falsy": _falsy,
}


def compare(op: str, actual: Any, value: Any) -> bool:
    """Apply a condition operator; incomparable values (``<`` on str and int) are False."""
    try:
        return bool(CONDITION_OPS[op](actual, value))
    except TypeError:
        return False


def blackboard_condition(key: str, op: str, value: Any) -> Callable[..., bool]:
    """A condition for py_trees' EternalGuard: compare the value under ``key``.

    ``op`` is one of :data:`CONDITION_OPS` or ``exists`` / ``missing``; a key
    that is not set makes every comparison False (and ``missing`` True).
    """

    def condition(blackboard: Any) -> bool:
        try:
            actual = blackboard.get(key)
        except KeyError:
            return op == "missing"
        if op == "exists":
            return True
        if op == "missing":
            return False
        return compare(op, actual, value)

    return condition
