"""Events that behaviours emit (contacts, grasps, failures with their reason).

The runner owns one :class:`EventLog` per run and hands it to every behaviour
at setup; viewers and loggers subscribe to it. Behaviours never print.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from bt_blind.errors import SetupError
from bt_blind.status import TextEnum

__all__ = [
    "Event",
    "EventKind",
    "EventKindError",
    "EventLog",
    "checked_kind",
    "register_event_kind",
]


class EventKind(TextEnum):
    """What an event says happened: the kinds the shipped behaviours and the runner emit.

    A ``str`` whose value is what the tick log writes, so a kind read back from a log
    compares equal to its member. A user's behaviours may add kinds of their own
    (:func:`register_event_kind`); any other kind is refused where it is emitted.
    """

    INFO = "info"
    SKIN_CONTACT = "skin_contact"
    #: A guarded scan line that ended (its start, its end, whether the F/T stopped it).
    SCAN = "scan"
    FT_CONTACT = "ft_contact"
    OBJECT_LOCALIZED = "object_localized"
    GRASP_ATTEMPT = "grasp_attempt"
    GRASP_RESULT = "grasp_result"
    OBJECT_BINNED = "object_binned"
    #: How a motion was planned inside the safety envelope.
    ENVELOPE = "envelope"
    #: A behaviour's (or the goal's) reason for failing.
    FAILURE = "failure"
    #: A rig fault that ended the run.
    FAULT = "fault"


class EventKindError(SetupError, ValueError):
    """An event of a kind neither shipped nor registered: a mistake in the behaviour that
    emits it, reported as the CLI reports a tree that cannot run (exit 2, no traceback;
    the runner stops the rig first). A ``ValueError`` too, so a parameter check that
    raises it is a located load error."""


_SHIPPED = frozenset(k.value for k in EventKind)
_REGISTERED: set[str] = set()


def register_event_kind(name: str) -> str:
    """Allow ``name`` (a lowercase identifier) as the kind of a user's own events; returns it.

    Call it where the behaviour that emits the kind is defined, so the kind is known
    wherever the behaviour is.
    """
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name):
        raise ValueError(f"an event kind is a lowercase identifier (got {name!r})")
    _REGISTERED.add(name)
    return name


def checked_kind(kind: EventKind | str) -> str:
    """``kind`` as the tick log writes it; :class:`EventKindError`, with a did-you-mean, for
    a kind that is neither a shipped one (:class:`EventKind`) nor registered."""
    if isinstance(kind, EventKind):
        return kind.value
    if kind in _SHIPPED or kind in _REGISTERED:
        return str(kind)
    known = sorted(_SHIPPED | _REGISTERED)
    close = difflib.get_close_matches(str(kind), known, n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    raise EventKindError(
        f"unknown event kind {kind!r}{hint} (kinds: {', '.join(known)}; a behaviour's own "
        "kind is registered with bt_blind.events.register_event_kind)"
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
        """Record an event and tell every subscriber; :class:`EventKindError` for an unknown
        kind (:func:`checked_kind`), a mistake in the behaviour that emitted it."""
        kind = checked_kind(event.kind)
        if kind is not event.kind:
            event = replace(event, kind=kind)
        self.events.append(event)
        for fn in self._subscribers:
            fn(event)

    def subscribe(self, fn: Callable[[Event], None]) -> None:
        """Call ``fn(event)`` for every event emitted from now on."""
        self._subscribers.append(fn)

    def of_kind(self, kind: EventKind | str) -> list[Event]:
        """The events of one kind, in order."""
        return [e for e in self.events if e.kind == kind]
