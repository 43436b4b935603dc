"""Run one campaign spec and summarise it as a result dict (one line of results.jsonl).

A worker process keeps one simulated rig for its whole life and calls
``rig.reset(scene)`` per run, so PyBullet is started once per worker, not once
per run. Runs inside one process are serialised by a lock: the py_trees
blackboard is process-global, so two runs must never tick at the same time in
one process (a Dask worker with several threads would otherwise mix them).

The result holds the scene, the success per object, objects in the bin, rig
time, grasp attempts (from the events), the failure reason, seed, tree and
wall time. Only the runner's wall-time figures use the wall clock.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import threading
import time
from collections import Counter
from collections.abc import Iterator
from typing import Any

from bt_blind.events import EventKind
from bt_blind.experiments.campaigns import RunSpec
from bt_blind.rigs import RigKind
from bt_blind.status import RunStatus

__all__ = [
    "run_spec",
    "run_spec_json",
    "scene_for",
    "summarise",
    "close_worker_rigs",
    "RESULT_VERSION",
]

RESULT_VERSION = 1

_LOCK = threading.Lock()
_RIGS: dict[str, Any] = {}


def scene_for(spec: RunSpec) -> Any:
    """The simulator scene of a spec: its objects under its seed, its scene file's settings.

    Without a scene file's settings (grids, permutations) the scene has the
    simulator's default noise, faults and detector; ``spec.faults`` go over them.

    Placements are checked as ``--object`` ones are (off the table, on the
    base, in the basket, overlapping): a HardwareInputError names the run.
    """
    from hardware.sim import ObjectSpec, Scene

    objects = [ObjectSpec(p.type, (p.x, p.y), p.yaw_deg) for p in spec.objects]
    settings = getattr(spec, "scene", None) or {}
    scene = Scene.from_objects(
        objects,
        where=f"{spec.run_id} ({spec.label})",
        seed=spec.seed,
        name=spec.label,
        **settings,
    )
    faults = getattr(spec, "faults", None)
    if faults:
        from dataclasses import replace

        scene = replace(scene, faults={**scene.faults, **faults})
    return scene


def _rig_for(spec: RunSpec) -> Any:
    """The worker's rig for this spec, reset to the spec's scene and seed."""
    if spec.rig == RigKind.NULL:
        from hardware.null import NullRig

        return NullRig()
    if spec.rig != RigKind.SIM:
        raise ValueError(f"campaign runs support the 'sim' and 'null' rigs, not '{spec.rig}'")
    scene = scene_for(spec)
    rig = _RIGS.get(RigKind.SIM)
    if rig is None:
        from hardware.sim import SimRig

        with _quiet_stderr():  # pybullet prints a build banner on connect
            rig = SimRig(scene)
        _RIGS[RigKind.SIM] = rig
    else:
        rig.reset(scene)
    return rig


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Send file descriptor 2 to /dev/null for a moment (native banners, not Python errors)."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real fd 2 (embedded, captured): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _discard_rig(kind: str) -> None:
    rig = _RIGS.pop(kind, None)
    if rig is not None:
        try:
            rig.close()
        except Exception:  # noqa: BLE001 - a broken rig is being thrown away anyway
            pass


def close_worker_rigs() -> None:
    """Close the rigs this process keeps (called at worker shutdown and by tests)."""
    for kind in list(_RIGS):
        _discard_rig(kind)


def _per_object(spec: RunSpec, info: dict[str, Any]) -> list[dict[str, Any]]:
    """Success per object: from the rig's per-object facts when it gives them, else inferred.

    The simulated rig's ``info()["objects"]`` lists each object with ``in_bin``
    and its final pose (``final``: ``xy``, ``z``, ``tilt_deg``), from which the
    report tells a left-behind object that was tipped over from one that slid;
    without it, 0 or all objects in the bin still say which; otherwise None.
    """
    placements = [p.to_json() for p in spec.objects]
    rows = info.get("objects")
    in_bin: list[bool | None] = [None] * len(placements)
    final: list[dict[str, Any] | None] = [None] * len(placements)
    if isinstance(rows, list) and len(rows) == len(placements):
        for i, row in enumerate(rows):
            if isinstance(row, dict) and "in_bin" in row:
                in_bin[i] = bool(row["in_bin"])
            if isinstance(row, dict) and "tilt_deg" in row:
                final[i] = {k: row[k] for k in ("xy", "z", "tilt_deg") if k in row}
    n_in = info.get("objects_in_bin")
    if any(v is None for v in in_bin) and isinstance(n_in, int):
        if n_in == 0:
            in_bin = [False] * len(placements)
        elif n_in == len(placements):
            in_bin = [True] * len(placements)
    return [
        {**p, "in_bin": in_bin[i], **({"final": final[i]} if final[i] else {})}
        for i, p in enumerate(placements)
    ]


def _attempts(events: list[Any]) -> int:
    """Grasp attempts: a candidate the arm could not reach, planned again under the same
    attempt number before any grasp result, is not another attempt."""
    count, last = 0, None
    for e in events:
        if e.kind == EventKind.GRASP_RESULT:
            last = None
        elif e.kind == EventKind.GRASP_ATTEMPT:
            index = e.data.get("index") if isinstance(e.data, dict) else None
            if index is None or index != last:
                count += 1
            last = index
    return count


def _safety_of(info: dict[str, Any]) -> dict[str, Any] | None:
    """The safety layer's account of a run, short: counts, stops and the first refusal."""
    s = info.get("safety")
    if not isinstance(s, dict):
        return None
    violations = s.get("violations") or []
    refusals = [v for v in violations if v.get("command") != "force_guard"]
    return {
        "enabled": bool(s.get("enabled", True)),
        "commands_checked": s.get("commands_checked", 0),
        "commands_refused": s.get("commands_refused", 0),
        "force_stops": sum(1 for v in violations if v.get("command") == "force_guard"),
        "first_refusal": refusals[0].get("message") if refusals else None,
    }


def summarise(spec: RunSpec, run: Any, info: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The result line of a finished run (``run`` is the runner's RunResult)."""
    events = list(getattr(run, "events", []) or [])
    kinds = Counter(e.kind for e in events)
    binned = [e for e in events if e.kind == EventKind.OBJECT_BINNED]
    failures = [e for e in events if e.kind == EventKind.FAILURE]
    total = info.get("objects_total")
    n_in = info.get("objects_in_bin")
    if total is None and spec.rig != RigKind.NULL:
        total = len(spec.objects)
    success = None
    if isinstance(total, int) and total > 0 and isinstance(n_in, int):
        success = n_in / total
    reason = getattr(run, "reason", None)
    if reason is None and failures and run.status != RunStatus.SUCCESS:
        reason = failures[-1].message
    if reason is None and success is not None and success < 1.0:
        # The tree ended (e.g. its sweep reached the end) but left objects behind.
        reason = f"tree ended {run.status} with {total - n_in} of {total} object(s) not binned"
    grasp_results = [e for e in events if e.kind == EventKind.GRASP_RESULT]
    return {
        "version": RESULT_VERSION,
        **spec.identity(),
        "campaign": spec.campaign,
        "index": spec.index,
        "config": spec.config,
        "rep": spec.rep,
        "factors": spec.factors,
        "overrides": spec.overrides,
        "max_time_s": spec.max_time,
        **({"faults": dict(spec.faults)} if getattr(spec, "faults", None) else {}),
        "scene": {
            "objects": [p.to_json() for p in spec.objects],
            **({"settings": spec.scene} if getattr(spec, "scene", None) else {}),
        },
        "status": str(run.status),
        "reason": reason,
        "objects_total": total,
        "objects_in_bin": n_in,
        "success": success,
        "objects": _per_object(spec, info),
        "binned_at_s": [round(e.t, 3) for e in binned],
        "rig_time_s": round(float(run.rig_time_s), 3),
        "ticks": int(run.ticks),
        "wall_time_s": round(wall_s, 3),
        "safety": _safety_of(info),
        "grasp_attempts": _attempts(events),
        "grasps_succeeded": sum(1 for e in grasp_results if e.data.get("success")) or 0,
        "events": dict(sorted(kinds.items())),
        "failures": [e.message for e in failures][-5:],
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def run_spec(spec: RunSpec) -> dict[str, Any]:
    """Run one spec on this process's rig and return its result dict.

    Hardware faults are results (``status`` "FAULT", the rig is rebuilt for
    the next run); any other exception propagates to the executor, which
    records it in errors.jsonl so that the run is retried on resume.
    """
    import py_trees

    from bt_blind.errors import HardwareError
    from bt_blind.loader import load_tree
    from bt_blind.runner import Runner

    with _LOCK:
        py_trees.blackboard.Blackboard.clear()
        t0 = time.perf_counter()
        cpu0 = time.process_time()
        rig = _rig_for(spec)
        loaded = load_tree(spec.tree, overrides=dict(spec.overrides) or None)
        observers = []
        if spec.log:
            from bt_blind.ticklog import TickLogger

            observers.append(TickLogger(spec.log, header_extra={"run_id": spec.run_id}))
        runner = Runner(
            loaded, rig, rate_hz=spec.rate_hz, max_time=spec.max_time, observers=observers
        )
        try:
            run = runner.run()
        except HardwareError as e:
            info = _safe_info(rig)
            _discard_rig(spec.rig)
            run = runner.result if runner.result is not None else _FaultResult(runner, str(e))
            result = summarise(spec, run, info, time.perf_counter() - t0)
            return _with_cpu(_kept_log(spec, result, observers), cpu0)
        finally:
            py_trees.blackboard.Blackboard.clear()
        info = _safe_info(rig)
        if spec.rig == RigKind.NULL:
            rig.close()
        result = summarise(spec, run, info, time.perf_counter() - t0)
        return _with_cpu(_kept_log(spec, result, observers), cpu0)


def _kept_log(spec: RunSpec, result: dict[str, Any], observers: list[Any]) -> dict[str, Any]:
    """Close the run's tick log; keep it (``result["log"]``) when asked, else delete it."""
    if not spec.log:
        return result
    for obs in observers:
        obs.close()
    cleared = result.get("status") == RunStatus.SUCCESS and result.get("success") in (1.0, None)
    if spec.keep_log == "failed" and cleared:
        with contextlib.suppress(OSError):
            os.unlink(spec.log)
        return result
    result["log"] = spec.log
    return result


def _with_cpu(result: dict[str, Any], cpu0: float) -> dict[str, Any]:
    """Add the run's CPU seconds: its cost independent of how loaded the machine was."""
    result["cpu_time_s"] = round(time.process_time() - cpu0, 3)
    return result


def run_spec_json(spec: dict[str, Any]) -> dict[str, Any]:
    """:func:`run_spec` on a JSON spec: what a Dask worker receives (no pickled classes needed)."""
    return run_spec(RunSpec.from_json(spec))


def _safe_info(rig: Any) -> dict[str, Any]:
    try:
        return dict(rig.info())
    except Exception:  # noqa: BLE001 - a faulted rig may not answer; the result says so
        return {}


class _FaultResult:
    """What a run that ended in a hardware fault reports (the runner raised instead of returning)."""

    def __init__(self, runner: Any, message: str) -> None:
        self.status = RunStatus.FAULT
        self.reason = message
        self.ticks = getattr(runner, "tick_count", 0)
        rig = getattr(runner, "rig", None)
        try:
            self.rig_time_s = rig.clock.now() if rig is not None else 0.0
        except Exception:  # noqa: BLE001
            self.rig_time_s = 0.0
        ev = getattr(runner, "events", None)
        self.events = list(getattr(ev, "events", []) or [])
