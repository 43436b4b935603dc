"""The base every bt_blind behaviour derives from: typed parameters, typed ports, rig access.

A behaviour declares

* ``NAME``: the name a tree file uses (``LinearScanFT``);
* ``Params``: a frozen dataclass whose fields are the YAML parameters, with
  defaults and types (the loader type-checks against the annotations);
* ``INPUTS`` / ``OUTPUTS``: ports, each a :class:`Port` with a type name and a
  one-line doc; a tree remaps a port to a blackboard key;
* ``NEEDS``: the rig parts it drives (``"arm"``, ``"skin"``, ``"ft"``,
  ``"gripper"``), checked at setup so a tree that cannot run on a rig is
  refused before it moves anything.

Lifecycle, as in py_trees: ``__init__`` holds configuration only (no hardware,
so trees load, render and validate offline); ``setup(rig=..., events=...)``
receives the rig; ``initialise()`` starts work; ``update()`` polls without
blocking; ``terminate()`` cancels. Time is always ``self.now()``, the rig's
clock, never the wall clock.

Example::

    @dataclass(frozen=True)
    class WaitParams:
        duration: float = 1.0
        "Seconds of rig time to wait."

    class Wait(BlindBehaviour):
        NAME = "Wait"
        Params = WaitParams
        ...
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, ClassVar, TypeVar

import py_trees
from py_trees.common import Access, Status

from bt_blind.errors import SetupError
from bt_blind.events import Event, EventKind, EventLog
from bt_blind.rigview import RigView

__all__ = [
    "Port",
    "NoParams",
    "BlindBehaviour",
    "StepTree",
    "Status",
    "Pending",
    "param",
    "param_of",
]

T = TypeVar("T")


def param(default: Any, doc: str) -> Any:
    """A field of a behaviour's ``Params`` dataclass with its default and its doc (what
    ``bt-blind behaviours``, the JSON Schema and the docs show for it)."""
    return field(default=default, metadata={"doc": doc})


def param_of(params_cls: type, name: str, doc: str = "") -> Any:
    """A field with the default (and the doc, unless given) of ``params_cls``'s field
    ``name``: a :class:`StepTree`'s params are its steps', their defaults written once."""
    f = next(f for f in dataclasses.fields(params_cls) if f.name == name)
    return param(f.default, doc or str(f.metadata.get("doc", "")))


_MISSING = object()


@dataclass(frozen=True)
class Port:
    """A typed blackboard port.

    ``type`` is a type name (``"float"``, ``"Pose"``, ``"Footprint"``,
    ``"Vector2"``, ... or ``"any"``); two ports remapped to one key must have
    equal types unless one is ``"any"``. ``key`` is the blackboard key used
    when the tree does not remap the port (defaults to the port's name).
    """

    type: str = "any"
    doc: str = ""
    key: str | None = None


@dataclass(frozen=True)
class NoParams:
    """A behaviour without parameters."""


class Pending(Enum):
    """What :meth:`BlindBehaviour.off_loop` returns while its computation runs."""

    PENDING = "pending"


class StepTree:
    """A behaviour a tree names like any other, made of a bundled subtree of single steps.

    It declares what a behaviour declares (``NAME``, ``Params``, ``INPUTS``,
    ``OUTPUTS``, ``NEEDS``) and ``STEPS``, the bundled tree that does the work
    (``"steps/try_grasp_lattice"``: one motion or one decision per node, its
    retries and fallbacks as tree nodes). Where a tree writes
    ``behaviour: TryGraspLattice``, the loader checks the params and ports
    against this declaration and puts the steps in its place, in a namespace of
    the node's name, the params as the steps tree's ``${...}`` values and the
    ports remapped to the keys the tree gave. So the viewer, the tick log and
    the BT.CPP export show every step, and a user can copy the steps file to
    change a retry or a fallback in YAML.
    """

    NAME: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    INPUTS: ClassVar[dict[str, Port]] = {}
    OUTPUTS: ClassVar[dict[str, Port]] = {}
    NEEDS: ClassVar[tuple[str, ...]] = ()
    STEPS: ClassVar[str] = ""


#: The one thread that runs planners off the tick loop on a real-time rig.
_PLANNER = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="bt-planner")


class BlindBehaviour(py_trees.behaviour.Behaviour):
    """A py_trees behaviour with declared parameters, typed ports and the rig at hand."""

    NAME: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    INPUTS: ClassVar[dict[str, Port]] = {}
    OUTPUTS: ClassVar[dict[str, Port]] = {}
    NEEDS: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        name: str | None = None,
        params: Any = None,
        ports: dict[str, str] | None = None,
    ) -> None:
        """Configure only: ``params`` is a ``Params`` instance (defaults if None);
        ``ports`` maps port names to absolute blackboard keys (``/ns/key``)."""
        super().__init__(name=name or self.NAME or type(self).__name__)
        self.params = params if params is not None else self.Params()
        self.keys: dict[str, str] = {}
        for port_name, port in {**self.INPUTS, **self.OUTPUTS}.items():
            key = (ports or {}).get(port_name) or port.key or port_name
            self.keys[port_name] = key if key.startswith("/") else "/" + key
        self.bb = self.attach_blackboard_client(name=self.name)
        for port_name in self.INPUTS:
            self.bb.register_key(key=self.keys[port_name], access=Access.READ)
        for port_name in self.OUTPUTS:
            # An output is read back by the behaviour that writes it (a run's memory,
            # a retry's progress): declared read-write.
            self.bb.register_key(key=self.keys[port_name], access=Access.WRITE)
            self.bb.register_key(key=self.keys[port_name], access=Access.READ)
        self.rig: Any = None
        self.events: EventLog | None = None
        self._off_loop: concurrent.futures.Future | None = None

    # ------------------------------------------------------------------ lifecycle

    def setup(self, **kwargs: Any) -> None:
        """Receive the rig (as a :class:`~bt_blind.rigview.RigView`: its parts, never its
        ground truth) and the event log; refuse a rig that lacks a needed part."""
        rig = kwargs.get("rig")
        self.rig = rig if rig is None or isinstance(rig, RigView) else RigView(rig)
        self.events = kwargs.get("events")
        for part in self.NEEDS:
            if self.rig is None or getattr(self.rig, part, None) is None:
                rig_name = getattr(self.rig, "name", "none")
                raise SetupError(
                    f"behaviour '{self.name}' ({self.NAME}) needs the rig's {part}; "
                    f"the '{rig_name}' rig has none (try --rig sim)"
                )

    # ------------------------------------------------------------------ helpers

    def now(self) -> float:
        """Rig time in seconds (0.0 before setup)."""
        if self.rig is None:
            return 0.0
        return self.rig.clock.now()

    def read(self, port: str, default: Any = _MISSING) -> Any:
        """The value on an input (or output) port's key; ``default`` if unset.

        Through the behaviour's blackboard client, so py_trees' access checks hold:
        a key the behaviour did not declare cannot be read.
        """
        try:
            return self.bb.get(self.keys[port])
        except KeyError:
            if default is _MISSING:
                raise
            return default

    def has(self, port: str) -> bool:
        """Whether the port's key holds a value."""
        return self.bb.exists(self.keys[port])

    def shutdown(self) -> None:
        """Unregister the blackboard client (the runner shuts the tree down after a run),
        so a process that runs many trees (a campaign worker) does not keep them all.

        Each key once: py_trees' own ``unregister`` visits a key that is both read and
        written twice and raises on the second visit.
        """
        bb = self.bb
        if bb.unique_identifier not in py_trees.blackboard.Blackboard.clients:
            return
        for key in set(bb.read) | set(bb.write) | set(bb.exclusive):
            bb.unregister_key(key=key, clear=False, update_namespace_cache=False)
        del py_trees.blackboard.Blackboard.clients[bb.unique_identifier]

    def read_as(self, port: str, cls: type[T]) -> T | None:
        """The value on ``port`` if it is a ``cls`` (a step's typed state), else None."""
        v = self.read(port, None)
        return v if isinstance(v, cls) else None

    def write(self, port: str, value: Any) -> None:
        """Set an output port's key."""
        self.bb.set(self.keys[port], value, overwrite=True)

    def emit(self, kind: EventKind | str, message: str, **data: Any) -> None:
        """Record an event (:class:`~bt_blind.events.EventKind`, or a kind registered with
        :func:`~bt_blind.events.register_event_kind`) at the current rig time."""
        if self.events is not None:
            self.events.emit(Event(self.now(), kind, self.name, message, data))

    def off_loop(self, fn: Callable[..., T], *args: Any) -> T | Pending:
        """``fn(*args)``, a pure planner, without holding the control loop.

        On a rig in rig time (the simulation) it runs at once: the clock waits
        for it and the run is what it always was. On a real-time rig it runs on
        the planner thread and this returns :attr:`Pending.PENDING` each tick
        until its answer is there (the behaviour returns RUNNING meanwhile), so
        no tick holds the loop that kicks the controller's watchdog. A
        computation left by an interrupted activation is dropped: the arguments
        are taken when it starts, and an update after a tick that did not end
        RUNNING starts afresh.
        """
        if not getattr(self.rig, "realtime", False):
            return fn(*args)
        if self._off_loop is None or self.status != Status.RUNNING:
            self._off_loop = _PLANNER.submit(fn, *args)
            return Pending.PENDING
        if not self._off_loop.done():
            return Pending.PENDING
        future, self._off_loop = self._off_loop, None
        return future.result()

    def fail(self, reason: str, **data: Any) -> Status:
        """Emit a ``failure`` event with ``reason`` and return FAILURE: every failure path's exit."""
        self.feedback_message = reason
        self.emit(EventKind.FAILURE, reason, **data)
        return Status.FAILURE
