"""The runner: tick a loaded tree against a rig until it ends, and say how it went.

Each cycle lets ``1/rate_hz`` seconds of rig time pass (``rig.advance``) and
then ticks the tree once. The run ends when the root succeeds or fails, after
``max_time`` seconds of *rig* time (TIMEOUT), when :meth:`Runner.request_stop`
is called or on Ctrl-C (INTERRUPTED). Whatever the ending, the running
behaviours are stopped (their ``terminate`` cancels motions) and the rig is
told to ``safe_stop()``; a :class:`~hardware.errors.RigFault` stops the rig
first and is then raised as :class:`~bt_blind.errors.HardwareError` (exit 3).

Each run starts with the tree's blackboard keys unset and, after the first
run of a LoadedTree, on a freshly built tree, so one tree can be run many
times in a process (experiments do).

Observers (viewers, tick loggers, timing) are duck-typed; each method is
optional: ``on_setup(runner)``, ``on_tick(runner)`` after every tick (it may
block, e.g. single-stepping), ``on_event(runner, event)``,
``on_finish(runner, result)``.
"""

from __future__ import annotations

import math
import os
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import Status

from bt_blind.account import account_of, goal_problem
from bt_blind.errors import HardwareError, UsageError
from bt_blind.events import Event, EventKind, EventLog, _jsonable
from bt_blind.loader import LoadedTree, NodeInfo, load_tree
from bt_blind.status import RunStatus
from hardware.interfaces import RigFault

__all__ = [
    "Runner",
    "RunResult",
    "RunStatus",
    "run_tree",
    "fault_device",
]

#: The devices a rig fault's message may start with ("arm: ...", "gripper at IP:PORT: ...").
_DEVICES = ("arm", "skin", "gripper", "watchdog")


def fault_device(message: str) -> str | None:
    """The device a rig fault's message names first (``arm``, ``skin``, ``gripper``,
    ``watchdog``), or None."""
    words = message.split(":", 1)[0].split()
    return words[0] if words and words[0] in _DEVICES else None


@dataclass
class RunResult:
    """How a run ended.

    ``status`` is a :class:`RunStatus` (``FAULT`` only seen by observers: the runner
    raises HardwareError). Times are seconds; the
    real-time factor is rig time over wall time (None if too short to measure).
    ``objects_*`` come from ``rig.info()`` (None on the null rig).
    """

    status: RunStatus
    ticks: int
    rig_time_s: float
    wall_time_s: float
    real_time_factor: float | None
    objects_total: int | None
    objects_in_bin: int | None
    events: list[Event] = field(default_factory=list)
    reason: str | None = None
    info: dict[str, Any] = field(default_factory=dict)
    tree: str = ""
    goal: str = "tree"

    @property
    def exit_code(self) -> int:
        """The CLI's exit code for this result."""
        return self.status.exit_code

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object: status, ticks, times, objects, reason, event counts, rig info."""
        kinds = Counter(e.kind for e in self.events)
        return {
            "status": self.status.value,
            "ticks": self.ticks,
            "rig_time_s": round(self.rig_time_s, 6),
            "wall_time_s": round(self.wall_time_s, 6),
            "real_time_factor": None
            if self.real_time_factor is None
            else round(self.real_time_factor, 3),
            "objects_total": self.objects_total,
            "objects_in_bin": self.objects_in_bin,
            "reason": self.reason,
            "events_count": len(self.events),
            "events_by_kind": dict(sorted(kinds.items())),
            "tree": self.tree,
            "goal": self.goal,
            "account": account_of(self.events).to_json(),
            "rig": self.info.get("rig"),
            "exit_code": self.exit_code,
            "info": _jsonable(self.info),
        }


class _Tree(py_trees.trees.BehaviourTree):
    """py_trees' BehaviourTree, whose tick skips the walk over every node for visitors
    when it has no visitors and no tick handlers (the usual run: a walk of the whole
    tree per tick that does nothing); otherwise py_trees' own tick."""

    def tick(
        self,
        pre_tick_handler: Any = None,
        post_tick_handler: Any = None,
    ) -> None:
        """Tick the tree once (see :meth:`py_trees.trees.BehaviourTree.tick`)."""
        if (
            self.visitors
            or self.pre_tick_handlers
            or self.post_tick_handlers
            or pre_tick_handler is not None
            or post_tick_handler is not None
        ):
            super().tick(pre_tick_handler, post_tick_handler)
            return
        for _node in self.root.tick():
            pass
        self.count += 1


class Runner:
    """Ticks one loaded tree on one rig; see the module docstring for the cycle and endings."""

    def __init__(
        self,
        tree: LoadedTree,
        rig: Any,
        *,
        rate_hz: float = 50.0,
        max_time: float = 600.0,
        observers: Sequence[Any] = (),
    ) -> None:
        """Prepare a run; nothing moves until :meth:`run`. Bad rate or max_time: UsageError."""
        if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
            raise UsageError(
                f"--rate must be a positive number of ticks per second (got {rate_hz})"
            )
        if not (isinstance(max_time, (int, float)) and max_time > 0):
            raise UsageError(f"--max-time must be a positive number of seconds (got {max_time})")
        self.loaded = tree
        self.rig = rig
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.max_time = float(max_time)
        self.observers = list(observers)
        self.events = EventLog()
        self.events.subscribe(lambda e: self._notify("on_event", e))
        self.root, self.nodes = tree.take_root()
        self.nodes: list[NodeInfo]
        self.tree = _Tree(self.root)
        self.tick_count = 0
        self.wall_start: float | None = None
        self.rig_start: float = 0.0
        self.result: RunResult | None = None
        self._stop_reason: str | None = None

    # ------------------------------------------------------------------ control

    def request_stop(self, reason: str = "stop requested") -> None:
        """Stop before the next tick (status INTERRUPTED); safe to call from an observer."""
        if self._stop_reason is None:
            self._stop_reason = reason

    def rig_time(self) -> float:
        """Rig seconds since the run started."""
        return float(self.rig.clock.now()) - self.rig_start

    def wall_time(self) -> float:
        """Wall seconds since the run started."""
        return 0.0 if self.wall_start is None else time.perf_counter() - self.wall_start

    def real_time_factor(self) -> float | None:
        """Rig time over wall time so far (None before a measurable wall time)."""
        wall = self.wall_time()
        return self.rig_time() / wall if wall > 1e-6 else None

    # ------------------------------------------------------------------ running

    def _notify(self, method: str, *args: Any) -> None:
        for obs in self.observers:
            fn = getattr(obs, method, None)
            if fn is not None:
                fn(self, *args)

    def _reset_blackboard(self) -> None:
        for key in self.loaded.keys:
            py_trees.blackboard.Blackboard.unset(key)

    def _stop_tree(self) -> None:
        """Invalidate whatever still runs, so behaviours cancel their commands."""
        if self.root.status == Status.RUNNING:
            try:
                self.root.stop(Status.INVALID)
            except RigFault:
                pass

    def _shutdown_tree(self) -> None:
        """Shut every node down (behaviours unregister their blackboard clients)."""
        try:
            self.tree.shutdown()
        except RigFault:
            pass

    def _safe_stop(self) -> None:
        try:
            self.rig.safe_stop()
        except Exception:  # safe_stop must never mask the real outcome
            pass

    def _doing(self) -> str | None:
        """The path of the behaviour that ran when the run stopped (the tree's tip), or None."""
        try:
            node = self.root.tip()
        except Exception:  # a report on the way out: never in the fault's way
            return None
        names = []
        while node is not None:
            names.append(node.name)
            node = node.parent
        return "/".join(reversed(names)) or None

    def _reason(self, status: RunStatus) -> str | None:
        if status is RunStatus.FAILURE:
            failures = self.events.of_kind(EventKind.FAILURE)
            if failures:
                return failures[-1].message
            tip = self.root.tip()
            return (tip.feedback_message if tip is not None else "") or "the tree failed"
        if status is RunStatus.TIMEOUT:
            return f"max time of {self.max_time:g} s of rig time reached"
        if status is RunStatus.INTERRUPTED:
            return self._stop_reason or "interrupted (Ctrl-C)"
        return None

    def _result(self, status: RunStatus, reason: str | None = None) -> RunResult:
        try:
            info = (
                dict(self.rig.info())
                if status is not RunStatus.FAULT
                else {"rig": getattr(self.rig, "name", None)}
            )
        except Exception:
            info = {"rig": getattr(self.rig, "name", None)}
        wall = self.wall_time()
        rig_t = self.rig_time()
        return RunResult(
            status=status,
            ticks=self.tick_count,
            rig_time_s=rig_t,
            wall_time_s=wall,
            real_time_factor=rig_t / wall if wall > 1e-6 else None,
            objects_total=info.get("objects_total"),
            objects_in_bin=info.get("objects_in_bin"),
            events=list(self.events.events),
            reason=reason if reason is not None else self._reason(status),
            info=info,
            tree=self.loaded.name,
            goal=self.loaded.goal.value,
        )

    def run(self) -> RunResult:
        """Set the tree up on the rig and tick it until it ends; returns the RunResult."""
        self._reset_blackboard()
        self.wall_start = time.perf_counter()
        self.rig_start = float(self.rig.clock.now())
        status: RunStatus
        try:
            try:
                self.tree.setup(rig=self.rig, events=self.events)
                self._notify("on_setup")
                while True:
                    if self._stop_reason is not None:
                        status = RunStatus.INTERRUPTED
                        break
                    if self.rig_time() >= self.max_time - 1e-9:
                        status = RunStatus.TIMEOUT
                        break
                    self.rig.advance(self.dt)
                    self.tree.tick()
                    self.tick_count += 1
                    self._notify("on_tick")
                    if self.root.status in (Status.SUCCESS, Status.FAILURE):
                        status = RunStatus(self.root.status.name)
                        break
                check = getattr(self.rig, "check", None)
                if check is not None:
                    check()  # a device fault that ended the tree is a fault, not its outcome
            except KeyboardInterrupt as e:
                self._safe_stop()  # the arm first: the behaviours' own stops may wait on a mute link
                status = RunStatus.INTERRUPTED
                self.request_stop(str(e) or "interrupted (Ctrl-C)")
        except RigFault as e:
            self._safe_stop()
            message = str(e) or type(e).__name__
            doing = self._doing()
            self.events.emit(
                Event(self.rig_time() + self.rig_start, EventKind.FAULT, "runner", message, {})
            )
            self._stop_tree()
            self._safe_stop()
            self._shutdown_tree()
            self.result = self._result(RunStatus.FAULT, f"rig fault: {message}")
            self.result.info["fault"] = {
                "device": fault_device(message),
                "message": message,
                "doing": doing,
            }
            self._notify("on_finish", self.result)
            # how the rig's stop went (a real rig says; a simulated arm always stops)
            how = getattr(self.rig, "stopped_how", None) or "the arm was stopped"
            suffix = "" if e.stopped is not None else f" ({how})"
            raise HardwareError(f"rig fault: {message}{suffix}") from e
        except BaseException:
            self._safe_stop()
            raise
        self._stop_tree()
        self._safe_stop()
        self._shutdown_tree()
        goal_reason = None
        if status is RunStatus.SUCCESS:
            goal_reason = goal_problem(self.loaded.goal, account_of(self.events.events))
            if goal_reason is not None:
                status = RunStatus.FAILURE
                self.events.emit(
                    Event(self.rig.clock.now(), EventKind.FAILURE, "goal", goal_reason, {})
                )
        self.result = self._result(status, goal_reason)
        self._notify("on_finish", self.result)
        return self.result


def run_tree(
    source: str | os.PathLike[str] | LoadedTree,
    rig: Any = None,
    overrides: Mapping[str, Any] | None = None,
    **runner_kwargs: Any,
) -> RunResult:
    """Load (unless given a LoadedTree) and run a tree; a null rig when ``rig`` is None.

    A rig made here is closed afterwards; a rig passed in is left open.
    """
    tree = source if isinstance(source, LoadedTree) else load_tree(source, overrides)
    own = rig is None
    if own:
        from hardware.null import NullRig

        rig = NullRig()
    try:
        return Runner(tree, rig, **runner_kwargs).run()
    finally:
        if own:
            rig.close()
