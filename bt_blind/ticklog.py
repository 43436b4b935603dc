"""The JSONL tick log: a header, then one line per tick, each flushed as it is written.

:class:`TickLogger` is a runner observer (``--log run.jsonl``); :func:`read_log`
reads a log back, including the prefix a killed run left behind. The schema is
documented in ``docs/tick-log.md``; its version is :data:`SCHEMA_VERSION`.

Lines::

    {"type": "header", "schema": "bt_blind.ticklog", "version": 1, "tree": {...}, ...}
    {"type": "truth", "tick": 0, "t": 0.0, "why": "start", "objects": [...]}   (simulation only)
    {"type": "tick", "tick": 1, "t": 0.02, "w": 0.0011, "status": {"0": "RUNNING"}, ...}
    ...
    {"type": "end", "status": "SUCCESS", "ticks": 812, ...}

``truth`` lines hold the simulator's ground truth (objects' poses and outlines)
at the start, after each tick on which the robot sensed or handled an object,
and at the end. They are for the person reading the log, beside what the robot
knew; they never reach the blackboard.

Node ids are pre-order positions in the header's ``tree.nodes``.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import IO, Any

from bt_blind.errors import BtBlindError, Location, UsageError
from bt_blind.viz.model import BlackboardTracker, TreeSpec, TreeTracker, to_jsonable

__all__ = [
    "SCHEMA",
    "SCHEMA_VERSION",
    "MIN_READABLE_VERSION",
    "TickLogger",
    "TickLog",
    "TickLogError",
    "read_log",
    "package_versions",
]

SCHEMA = "bt_blind.ticklog"
#: The version this bt_blind writes (2: ``truth`` lines).
SCHEMA_VERSION = 2
#: The oldest version this bt_blind reads (older ones are refused with a message).
MIN_READABLE_VERSION = 1

#: Upgraders from version N to N + 1, applied to each line of an older log when read.
#: Version 2 only added ``truth`` lines, so a version-1 line reads unchanged.
UPGRADERS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {1: lambda line: line}
#: Event kinds after which a ``truth`` line records where the objects really are.
TRUTH_AFTER = frozenset(
    {
        "skin_contact",
        "ft_contact",
        "object_localized",
        "grasp_attempt",
        "grasp_result",
        "object_binned",
    }
)

_PACKAGES = ("bt-blind", "py-trees", "numpy", "pybullet", "rich", "pyyaml", "ur-rtde", "pymodbus")


class TickLogError(BtBlindError):
    """A tick log that cannot be read: not JSON, not a tick log, or an unreadable version."""


def package_versions() -> dict[str, str | None]:
    """Python and the versions of the packages a run depends on (None if not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


class TickLogger:
    """Writes the tick log of a run (a runner observer); every line is flushed.

    ``header_extra`` adds fields to the header (the CLI puts its arguments
    there); ``timing`` is a :class:`~bt_blind.timing.TimingObserver` whose totals
    go in the end line.
    """

    def __init__(
        self,
        path: str | Path,
        header_extra: dict[str, Any] | None = None,
        *,
        timing: Any = None,
    ) -> None:
        """Open ``path`` for writing now, so a bad path is reported before the run starts."""
        self.path = Path(path)
        self.header_extra = dict(header_extra or {})
        self.timing = timing
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file: IO[str] | None = self.path.open("w", encoding="utf-8")
        except OSError as e:
            raise UsageError(f"--log {path}: cannot write the tick log ({e.strerror or e})") from e
        self._events: list[dict[str, Any]] = []
        self.tracker: TreeTracker | None = None
        self.bb: BlackboardTracker | None = None
        self._wall0 = 0.0
        self._ticks = 0
        self.lines = 0

    def _write(self, obj: dict[str, Any]) -> None:
        if self._file is None:
            return
        self._file.write(json.dumps(obj, separators=(",", ":")) + "\n")
        self._file.flush()
        self.lines += 1

    def on_setup(self, runner: Any) -> None:
        """Write the header: tree structure, params, rig facts, scene, seed, versions."""
        loaded = getattr(runner, "loaded", None)
        self.tracker = TreeTracker.of_runner(runner)
        spec = self.tracker.spec
        self.bb = BlackboardTracker(spec.keys)
        try:
            info = to_jsonable(runner.rig.info())
        except Exception as e:  # a rig's info is for the record only
            info = {"error": repr(e)}
        status = self.tracker.changes()
        bb, _ = self.bb.changes()
        header: dict[str, Any] = {
            "type": "header",
            "schema": SCHEMA,
            "version": SCHEMA_VERSION,
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "tree": spec.to_json(),
            "params": to_jsonable(dict(getattr(loaded, "params", None) or {})),
            "includes": [str(p) for p in (getattr(loaded, "includes", None) or [])],
            "rig": info,
            "scene": info.get("scene") if isinstance(info, dict) else None,
            "seed": info.get("seed") if isinstance(info, dict) else None,
            "rate_hz": getattr(runner, "rate_hz", None),
            "max_time": getattr(runner, "max_time", None),
            "versions": package_versions(),
            "argv": list(sys.argv),
            "initial": {
                "t": _rig_time(runner),
                "status": {str(i): s for i, s in status.items()},
                "bb": bb,
            },
        }
        header.update(to_jsonable(self.header_extra))
        self._wall0 = time.perf_counter()
        self._write(header)
        self._truth(runner, 0, "start")

    def _truth(self, runner: Any, tick: int, why: str) -> None:
        """A ``truth`` line, when the rig has a ground truth (the simulator does)."""
        fn = getattr(runner.rig, "truth", None)
        if not callable(fn):
            return
        try:
            objects = to_jsonable(fn())
        except Exception:  # the record must not end the run (a closed simulator, say)
            return
        self._write(
            {"type": "truth", "tick": tick, "t": _rig_time(runner), "why": why, "objects": objects}
        )

    def on_event(self, runner: Any, event: Any) -> None:
        """Keep the event for the current tick's line."""
        self._events.append(event.to_json() if hasattr(event, "to_json") else dict(event))

    def on_tick(self, runner: Any) -> None:
        """One line: status changes, blackboard changes, events, rig and wall time."""
        if self.tracker is None or self.bb is None:
            return
        self._ticks += 1
        tick = getattr(runner, "tick_count", None)
        line: dict[str, Any] = {
            "type": "tick",
            "tick": int(tick) if isinstance(tick, int) else self._ticks,
            "t": _rig_time(runner),
            "w": round(time.perf_counter() - self._wall0, 6),
        }
        changes = self.tracker.changes()
        if changes:
            line["status"] = {str(i): s for i, s in changes.items()}
        bb, unset = self.bb.changes()
        if bb:
            line["bb"] = bb
        if unset:
            line["unset"] = unset
        touched = any(e.get("kind") in TRUTH_AFTER for e in self._events)
        if self._events:
            line["events"] = self._events
            self._events = []
        self._write(line)
        if touched:
            self._truth(runner, line["tick"], "touched")

    def on_finish(self, runner: Any, result: Any) -> None:
        """The end line (result, leftover events, timing) and close the file."""
        if self._file is None:
            return
        end: dict[str, Any] = {"type": "end"}
        for name in (
            "status",
            "ticks",
            "rig_time_s",
            "wall_time_s",
            "real_time_factor",
            "objects_total",
            "objects_in_bin",
            "reason",
        ):
            if hasattr(result, name):
                end[name] = to_jsonable(getattr(result, name))
        if self.tracker is not None:
            changes = self.tracker.changes()
            if changes:  # statuses that changed after the last tick (a stop, a halt)
                end["status_changes"] = {str(i): s for i, s in changes.items()}
        if self._events:
            end["events"] = self._events
            self._events = []
        if self.timing is not None and getattr(self.timing, "timing", None):
            end["timing"] = {str(i): t for i, t in self.timing.stats().items()}
        self._truth(runner, self._ticks, "end")
        self._write(end)
        self.close()

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._file is not None:
            self._file.close()
            self._file = None


# --------------------------------------------------------------------------- reading


@dataclass
class TickLog:
    """A tick log read back: header, tree, tick lines, the end line (None if the run died)."""

    path: str
    header: dict[str, Any]
    spec: TreeSpec
    ticks: list[dict[str, Any]] = field(default_factory=list)
    end: dict[str, Any] | None = None
    #: The simulator's ground-truth lines (``why``: start, touched, end), in order.
    truth: list[dict[str, Any]] = field(default_factory=list)
    truncated: bool = False
    version: int = SCHEMA_VERSION

    @property
    def complete(self) -> bool:
        """Whether the run finished and wrote its end line."""
        return self.end is not None


def _err(path: str, msg: str, line: int | None = None, col: int | None = None) -> TickLogError:
    return TickLogError(msg, Location(path, line, col))


def _check_header(path: str, header: Any) -> int:
    if not isinstance(header, dict) or header.get("type") != "header":
        raise _err(path, "not a bt_blind tick log: the first line is not a header", 1, 1)
    if header.get("schema") != SCHEMA:
        raise _err(
            path,
            f"not a bt_blind tick log: schema {header.get('schema')!r}, expected {SCHEMA!r}",
            1,
            1,
        )
    version = header.get("version")
    if not isinstance(version, int):
        raise _err(path, f"tick log header has no integer version (got {version!r})", 1, 1)
    if version > SCHEMA_VERSION:
        raise _err(
            path,
            f"tick log schema version {version} is newer than this bt_blind reads "
            f"({MIN_READABLE_VERSION}..{SCHEMA_VERSION}); upgrade bt_blind to replay it",
            1,
            1,
        )
    if version < MIN_READABLE_VERSION:
        raise _err(
            path,
            f"tick log schema version {version} is too old: this bt_blind reads versions "
            f"{MIN_READABLE_VERSION}..{SCHEMA_VERSION}; replay it with the bt_blind that wrote "
            f"it ({(header.get('versions') or {}).get('bt-blind') or 'unknown version'})",
            1,
            1,
        )
    return version


def _upgrade(obj: dict[str, Any], version: int) -> dict[str, Any]:
    while version < SCHEMA_VERSION:
        obj = UPGRADERS[version](obj)
        version += 1
    return obj


def read_log(path: str | Path) -> TickLog:
    """Read a tick log; a last line cut short (a killed run) is dropped and ``truncated`` set.

    Raises :class:`TickLogError` with ``path:line:col`` for anything else wrong.
    """
    p = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _err(p, "no such tick log") from None
    except OSError as e:
        raise _err(p, f"cannot read the tick log ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        raise _err(p, f"not a text file (byte {e.start} is not UTF-8)") from None
    if not text.strip():
        raise _err(p, "empty tick log (the run wrote nothing)", 1, 1)
    raw = text.split("\n")
    ends_clean = text.endswith("\n")
    if ends_clean:
        raw = raw[:-1]
    log: TickLog | None = None
    version = SCHEMA_VERSION
    for n, line in enumerate(raw, start=1):
        last = n == len(raw)
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as e:
            if last and not ends_clean and log is not None:
                log.truncated = True  # the line the run was writing when it died
                break
            raise _err(p, f"not valid JSON: {e.msg}", n, e.colno) from None
        if n == 1:
            version = _check_header(p, obj)
            obj = _upgrade(obj, version)
            try:
                spec = TreeSpec.from_json(obj["tree"])
            except (KeyError, TypeError, ValueError) as e:
                raise _err(p, f"tick log header has a malformed tree ({e!r})", 1, 1) from None
            log = TickLog(path=p, header=obj, spec=spec, version=version)
            continue
        assert log is not None
        if not isinstance(obj, dict) or obj.get("type") not in ("tick", "end", "truth"):
            raise _err(p, f"expected a tick, truth or end line, got {str(obj)[:40]!r}", n, 1)
        obj = _upgrade(obj, version)
        if obj["type"] == "end":
            log.end = obj
        elif obj["type"] == "truth":
            if not isinstance(obj.get("objects"), list):
                raise _err(p, "truth line without a list of 'objects'", n, 1)
            log.truth.append(obj)
        else:
            if not isinstance(obj.get("tick"), int) or not isinstance(obj.get("t"), (int, float)):
                raise _err(p, "tick line without an integer 'tick' and a number 't'", n, 1)
            log.ticks.append(obj)
    assert log is not None
    return log


def _rig_time(runner: Any) -> float:
    """Rig seconds since the run started (the runner's count, else the rig clock's)."""
    fn = getattr(runner, "rig_time", None)
    return float(fn()) if callable(fn) else float(runner.rig.clock.now())
