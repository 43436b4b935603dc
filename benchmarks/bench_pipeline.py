"""Benchmark of whole simulated runs: wall time, real-time factor, and where the time goes.

Usage::

    python benchmarks/bench_pipeline.py                                  # the three shipped trees
    python benchmarks/bench_pipeline.py --tree clear_table --repeat 5
    python benchmarks/bench_pipeline.py --tree clear_table_plus --scene scenes/two_objects.yaml
    python benchmarks/bench_pipeline.py --json bench.json --min-rtf 25   # exit 1 below 25x

Each run is a ``bt-blind run`` on the simulated rig behind its safety envelope (the
default), one process, no viewer unless ``--viz plain``. The breakdown splits the wall
time of a run into:

* ``physics``: ``stepSimulation`` and the contact queries after it;
* ``sensors``: the skin, F/T and gripper reading the contacts, and the arm's set-point
  interpolation, at every substep;
* ``safety``: the envelope's checks of every command and its force guard;
* ``behaviours``: the leaves' own ``initialise``/``update``/``terminate`` (their planning
  included, minus the safety checks they call);
* ``tree``: the rest of ``tree.tick()`` (composites, decorators, blackboard);
* ``viewer``: the observers (none by default);
* ``other``: the rest (the runner's loop, the rig's own bookkeeping).

The timers add about 1 µs per wrapped call, a few per cent of the run. The figures are
medians over ``--repeat`` runs. Speed targets live here, not in the tests.

``x bare`` is the figure that does not depend on the machine: the run's wall time over
the wall time of stepping the same world bare (a fresh rig on the same scene, nothing
but ``stepSimulation``) for the same rig time, measured in the same process right
before the run. ``--timers off`` runs without the breakdown's timers, for that ratio
alone. Targets (issue: speed): at most 3x for ``clear_table`` and 4x for
``clear_table_plus``; ``--max-bare`` exits 1 above a ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import py_trees  # noqa: E402

from bt_blind.behaviour import BlindBehaviour  # noqa: E402
from bt_blind.loader import load_tree  # noqa: E402
from bt_blind.rigs import load_scene  # noqa: E402
from bt_blind.runner import Runner  # noqa: E402
from hardware.sim import Scene, SimRig  # noqa: E402

TREES = ("clear_table", "clear_table_plus", "baseline_ee_only")
PARTS = ("physics", "sensors", "safety", "behaviours", "tree", "viewer", "other")


class Clocks:
    """Accumulated wall seconds per part; ``wrap`` times a callable into one of them."""

    def __init__(self) -> None:
        self.t: dict[str, float] = defaultdict(float)
        self.stack: list[str] = []

    def wrap(self, fn: Any, part: str) -> Any:
        t, perf = self.t, time.perf_counter

        def timed(*a: Any, **k: Any) -> Any:
            t0 = perf()
            try:
                return fn(*a, **k)
            finally:
                t[part] += perf() - t0

        return timed


class _TimedPybullet:
    """The pybullet module with its per-substep calls timed as physics."""

    def __init__(self, p: Any, clocks: Clocks) -> None:
        self._p = p
        self.stepSimulation = clocks.wrap(p.stepSimulation, "physics")
        self.getContactPoints = clocks.wrap(p.getContactPoints, "physics")

    def __getattr__(self, name: str) -> Any:
        return getattr(self._p, name)


class _Viewer:
    """The plain viewer, timed (``--viz plain``)."""

    def __init__(self, clocks: Clocks) -> None:
        from rich.console import Console

        from bt_blind.viz.plain import PlainView

        self.sink = open("/dev/null", "w")  # noqa: SIM115 - open for the whole run
        self.inner = PlainView(Console(file=self.sink, width=120, color_system=None))
        for name in ("on_setup", "on_tick", "on_event", "on_finish"):
            fn = getattr(self.inner, name, None)
            if fn is not None:
                setattr(self, name, clocks.wrap(fn, "viewer"))


class _TimeLeaves:
    """At setup: time every leaf's own work, and the safety checks inside it."""

    def __init__(self, clocks: Clocks, rig: SimRig) -> None:
        self.clocks = clocks
        self.rig = rig

    def on_setup(self, runner: Runner) -> None:
        c = self.clocks
        for node in runner.root.iterate():
            if isinstance(node, BlindBehaviour):
                for name in ("initialise", "update", "terminate"):
                    setattr(node, name, c.wrap(getattr(node, name), "behaviours+"))
        arm = self.rig.arm
        if arm is not self.rig.raw_arm:
            for name in ("move_linear", "move_joints", "reachable", "poll"):
                setattr(arm, name, c.wrap(getattr(arm, name), "safety"))


def bare_physics_s(scene: Scene, rig_time_s: float) -> float:
    """Wall seconds of stepping ``scene``'s world bare for ``rig_time_s`` of rig time.

    A fresh rig on the same scene (arm at home, objects at rest), then nothing but
    ``stepSimulation`` at the scene's physics rate: the cost of the physics alone,
    the denominator of the ``x bare`` ratio.
    """
    rig = SimRig(scene)
    try:
        p, c = rig._p, rig._client
        n = int(round(rig_time_s * float(scene.rates["physics_hz"])))
        t0 = time.perf_counter()
        for _ in range(n):
            p.stepSimulation(physicsClientId=c)
        return time.perf_counter() - t0
    finally:
        rig.close()


def run_once(
    tree: str, scene: Scene, viz: bool, timers: bool = True, rig_time_hint: float = 130.0
) -> dict[str, Any]:
    """One timed run; the breakdown in seconds, the run's outcome and its ``x bare`` ratio.

    The bare physics is stepped first for ``rig_time_hint`` (the previous run's rig
    time, or a guess) and scaled to this run's rig time, so both are measured on the
    same warm process a moment apart.
    """
    bare = bare_physics_s(scene, rig_time_hint)
    clocks = Clocks()
    rig = SimRig(scene)
    try:
        if not timers:
            loaded = load_tree(tree)
            py_trees.blackboard.Blackboard.clear()
            result = Runner(loaded, rig, max_time=900.0).run()
            info = rig.info()
            return _outcome(result, info, {p: 0.0 for p in PARTS}, bare, rig_time_hint)
        rig._p = _TimedPybullet(rig._p, clocks)
        for comp in (rig.skin, rig.ft):
            for name in ("accumulate", "sample"):
                setattr(comp, name, clocks.wrap(getattr(comp, name), "sensors"))
        rig.gripper.update = clocks.wrap(rig.gripper.update, "sensors")
        rig.raw_arm.control = clocks.wrap(rig.raw_arm.control, "sensors")
        loaded = load_tree(tree)
        observers: list[Any] = [_TimeLeaves(clocks, rig)]
        if viz:
            observers.append(_Viewer(clocks))
        py_trees.blackboard.Blackboard.clear()
        runner = Runner(loaded, rig, observers=observers, max_time=900.0)
        runner.tree.tick = clocks.wrap(runner.tree.tick, "tick")
        rig.advance = clocks.wrap(rig.advance, "advance")
        result = runner.run()
        info = rig.info()
    finally:
        rig.close()
    t = clocks.t
    wall = result.wall_time_s
    parts = {
        "physics": t["physics"],
        "sensors": t["sensors"],
        "safety": t["safety"],
        "behaviours": max(0.0, t["behaviours+"] - t["safety"]),
        "tree": max(0.0, t["tick"] - t["behaviours+"]),
        "viewer": t["viewer"],
    }
    parts["other"] = max(0.0, wall - sum(parts.values()))
    return _outcome(result, info, parts, bare, rig_time_hint)


def _outcome(
    result: Any, info: dict[str, Any], parts: dict[str, float], bare: float, hint: float
) -> dict[str, Any]:
    wall = result.wall_time_s
    bare_same = bare * result.rig_time_s / max(hint, 1e-9)
    return {
        "status": result.status,
        "objects_in_bin": info.get("objects_in_bin"),
        "objects_total": info.get("objects_total"),
        "commands_refused": info["safety"]["commands_refused"],
        "rig_time_s": result.rig_time_s,
        "wall_time_s": wall,
        "real_time_factor": result.rig_time_s / wall,
        "bare_physics_s": bare_same,
        "x_bare": wall / max(bare_same, 1e-9),
        "seconds": parts,
    }


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over repeats; the breakdown as medians of seconds and of fractions of wall."""
    med = statistics.median
    return {
        "runs": len(runs),
        "status": sorted({r["status"] for r in runs}),
        "objects_in_bin": [r["objects_in_bin"] for r in runs],
        "commands_refused": [r["commands_refused"] for r in runs],
        "rig_time_s": med(r["rig_time_s"] for r in runs),
        "wall_time_s": med(r["wall_time_s"] for r in runs),
        "real_time_factor": med(r["real_time_factor"] for r in runs),
        "bare_physics_s": med(r["bare_physics_s"] for r in runs),
        "x_bare": med(r["x_bare"] for r in runs),
        "seconds": {p: med(r["seconds"][p] for r in runs) for p in PARTS},
        "share": {p: med(r["seconds"][p] / r["wall_time_s"] for r in runs) for p in PARTS},
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; exit 1 when a tree's median real-time factor is below --min-rtf."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", action="append", help="tree to run (repeatable; default: all three)")
    ap.add_argument("--scene", metavar="FILE", help="scene file (default: the default scene)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per tree (default 3)")
    ap.add_argument("--viz", choices=["none", "plain"], default="none")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    ap.add_argument("--min-rtf", type=float, default=None, help="target real-time factor")
    ap.add_argument(
        "--max-bare",
        type=float,
        default=None,
        help="target: at most this many times the bare physics",
    )
    ap.add_argument(
        "--timers",
        choices=["on", "off"],
        default="on",
        help="off: no breakdown, only the wall time and its x bare ratio (default on)",
    )
    args = ap.parse_args(argv)
    scene = load_scene(args.scene) if args.scene else Scene.default()
    trees = args.tree or list(TREES)
    out: dict[str, Any] = {"scene": args.scene or "default", "trees": {}}
    for tree in trees:
        runs: list[dict[str, Any]] = []
        hint = 130.0
        for _ in range(args.repeat):
            runs.append(run_once(tree, scene, args.viz == "plain", args.timers == "on", hint))
            hint = runs[-1]["rig_time_s"]
        out["trees"][tree] = summarise(runs)
    head = ["tree", "status", "binned", "refused", "rig s", "wall s", "bare s", "x bare"]
    head += ["x real time"]
    print(" | ".join(head + [f"{p} %" for p in PARTS]))
    for tree, s in out["trees"].items():
        cells = [
            tree,
            "/".join(s["status"]),
            ",".join(str(b) for b in s["objects_in_bin"]),
            ",".join(str(b) for b in s["commands_refused"]),
            f"{s['rig_time_s']:.1f}",
            f"{s['wall_time_s']:.2f}",
            f"{s['bare_physics_s']:.2f}",
            f"{s['x_bare']:.2f}",
            f"{s['real_time_factor']:.1f}",
        ]
        cells += [f"{100 * s['share'][p]:.0f}" for p in PARTS]
        print(" | ".join(cells))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    if args.max_bare is not None:
        dear = [t for t, s in out["trees"].items() if s["x_bare"] > args.max_bare]
        if dear:
            print(f"above {args.max_bare:g}x the bare physics: {', '.join(dear)}", file=sys.stderr)
            return 1
    if args.min_rtf is not None:
        slow = [t for t, s in out["trees"].items() if s["real_time_factor"] < args.min_rtf]
        if slow:
            print(f"below {args.min_rtf:g}x real time: {', '.join(slow)}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
