"""Generic behaviours that need no hardware: waits, blackboard access, events, fixed outcomes.

They make trees of pure logic runnable on the null rig (and in tests) and
are the glue of real trees: wait a little, set a flag, branch on a value, log
a milestone. Time is the rig's clock (``self.now()``).
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from typing import Any, Literal

from bt_blind.behaviour import BlindBehaviour, Port, Status
from bt_blind.events import Event, EventKind, checked_kind

__all__ = [
    "Wait",
    "SetBlackboard",
    "CheckBlackboard",
    "Log",
    "EmitEvent",
    "Succeed",
    "Fail",
    "Running",
]


@dataclass(frozen=True)
class WaitParams:
    """Parameters of :class:`Wait`."""

    duration: float = field(default=1.0, metadata={"doc": "seconds of rig time to wait"})

    def __post_init__(self) -> None:
        if not self.duration >= 0:
            raise ValueError(f"duration must be >= 0 seconds (got {self.duration})")


class Wait(BlindBehaviour):
    """Stay RUNNING for a duration of rig time, then succeed."""

    NAME = "Wait"
    Params = WaitParams

    def initialise(self) -> None:
        """Start the wait now."""
        self.start = self.now()

    def update(self) -> Status:
        """SUCCESS once ``duration`` rig seconds have passed since entry."""
        elapsed = self.now() - self.start
        if elapsed >= self.params.duration:
            self.feedback_message = f"waited {elapsed:.2f} s"
            return Status.SUCCESS
        self.feedback_message = f"{self.params.duration - elapsed:.2f} s left"
        return Status.RUNNING


@dataclass(frozen=True)
class SetParams:
    """Parameters of :class:`SetBlackboard`."""

    value: Any = field(default=None, metadata={"doc": "value written (any YAML value)"})
    overwrite: bool = field(default=True, metadata={"doc": "replace a value already set"})


class SetBlackboard(BlindBehaviour):
    """Write a value to a blackboard key (remap the 'key' output port), then succeed."""

    NAME = "SetBlackboard"
    Params = SetParams
    OUTPUTS = {"key": Port("any", "the key written")}

    def update(self) -> Status:
        """Write and succeed (leave an existing value when overwrite is false)."""
        if self.params.overwrite or not self.has("key"):
            self.write("key", self.params.value)
        return Status.SUCCESS


_OPS = {
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}


@dataclass(frozen=True)
class CheckParams:
    """Parameters of :class:`CheckBlackboard`."""

    op: Literal["==", "!=", "<", "<=", ">", ">=", "exists", "missing", "truthy", "falsy"] = field(
        default="==", metadata={"doc": "comparison of the key's value with 'value'"}
    )
    value: Any = field(default=None, metadata={"doc": "value compared against"})
    wait: bool = field(
        default=False, metadata={"doc": "stay RUNNING until the check holds instead of failing"}
    )


class CheckBlackboard(BlindBehaviour):
    """Succeed if a blackboard value passes a comparison, else fail (or keep waiting)."""

    NAME = "CheckBlackboard"
    Params = CheckParams
    INPUTS = {"key": Port("any", "the key checked")}

    def _holds(self) -> bool:
        op = self.params.op
        if not self.has("key"):
            return op == "missing"
        if op == "exists":
            return True
        if op == "missing":
            return False
        actual = self.read("key")
        if op == "truthy":
            return bool(actual)
        if op == "falsy":
            return not actual
        try:
            return bool(_OPS[op](actual, self.params.value))
        except TypeError:
            return False

    def update(self) -> Status:
        """SUCCESS when the check holds; FAILURE (or RUNNING with wait) otherwise."""
        if self._holds():
            self.feedback_message = "condition holds"
            return Status.SUCCESS
        what = f"{self.keys['key']} {self.params.op} {self.params.value!r}"
        if self.params.wait:
            self.feedback_message = f"waiting for {what}"
            return Status.RUNNING
        return self.fail(f"check failed: {what}")


@dataclass(frozen=True)
class LogParams:
    """Parameters of :class:`Log`."""

    message: str = field(default="", metadata={"doc": "text of the info event"})


class Log(BlindBehaviour):
    """Emit an 'info' event with a message, then succeed."""

    NAME = "Log"
    Params = LogParams

    def update(self) -> Status:
        """Emit and succeed."""
        self.emit(EventKind.INFO, self.params.message)
        self.feedback_message = self.params.message
        return Status.SUCCESS


@dataclass(frozen=True)
class EventParams:
    """Parameters of :class:`EmitEvent`."""

    kind: str = field(
        default="info",
        metadata={"doc": "event kind (info, object_binned, ...; see docs/tick-log.md)"},
    )
    message: str = field(default="", metadata={"doc": "event message"})
    data: Any = field(default=None, metadata={"doc": "optional mapping of extra data"})

    def __post_init__(self) -> None:
        checked_kind(self.kind)  # a misspelt kind is a load error, not an uncounted event


class EmitEvent(BlindBehaviour):
    """Emit an event of any kind with optional data, then succeed."""

    NAME = "Event"
    Params = EventParams

    def update(self) -> Status:
        """Emit and succeed."""
        data = self.params.data if isinstance(self.params.data, dict) else {}
        if self.params.data is not None and not isinstance(self.params.data, dict):
            data = {"value": self.params.data}
        if self.events is not None:
            data = {str(k): v for k, v in data.items()}
            self.events.emit(
                Event(self.now(), self.params.kind, self.name, self.params.message, data)
            )
        return Status.SUCCESS


class Succeed(BlindBehaviour):
    """Always succeed (tests and placeholders)."""

    NAME = "Succeed"

    def update(self) -> Status:
        """SUCCESS."""
        return Status.SUCCESS


@dataclass(frozen=True)
class FailParams:
    """Parameters of :class:`Fail`."""

    reason: str = field(default="failed on purpose", metadata={"doc": "failure reason reported"})


class Fail(BlindBehaviour):
    """Always fail with a reason (tests and placeholders)."""

    NAME = "Fail"
    Params = FailParams

    def update(self) -> Status:
        """FAILURE with the reason as a failure event."""
        return self.fail(self.params.reason)


class Running(BlindBehaviour):
    """Stay RUNNING forever (tests; pair with a timeout)."""

    NAME = "Running"

    def update(self) -> Status:
        """RUNNING."""
        return Status.RUNNING
