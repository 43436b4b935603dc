"""Events that behaviours emit (contacts, grasps, failures with their reason).

The runner owns one :class:`EventLog` per run and hands it to every behaviour
at setup; viewers and loggers subscribe to it. Behaviours never print.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["Event", "EventLog", "KINDS"]

#: Event kinds the shipped behaviours use; others are allowed (a user's behaviours may add).
KINDS = (
    "info",
    "skin_contact",
    "ft_contact",
    "object_localized",
    "grasp_attempt",
    "grasp_result",
    "object_binned",
    "failure",
    "fault",
    "envelope",
)


@dataclass(frozen=True)
class Event:
    """Something that happened: rig time, kind, the node that emitted it, a message, data."""

    t: float
    kind: str
    node: str
    message: str
    data: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (numpy values converted to lists and floats)."""
        d = asdict(self)
        d["data"] = _jsonable(d["data"])
        return d


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    return repr(v)


class EventLog:
    """An append-only list of events with subscribers called on each new one."""

    def __init__(self) -> None:
        self.events: list[Event] = []
        self._subscribers: list[Callable[[Event], None]] = []

    def emit(self, event: Event) -> None:
        """Record an event and tell every subscriber."""
        self.events.append(event)
        for fn in self._subscribers:
            fn(event)

    def subscribe(self, fn: Callable[[Event], None]) -> None:
        """Call ``fn(event)`` for every event emitted from now on."""
        self._subscribers.append(fn)

    def of_kind(self, kind: str) -> list[Event]:
        """The events of one kind, in order."""
        return [e for e in self.events if e.kind == kind]
