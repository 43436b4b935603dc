"""Benchmark of the simulated rig: real-time factor of ``advance()``, memory, reset leaks.

Usage::

    python benchmarks/bench_sim.py            # full: speed + memory + 1000 resets
    python benchmarks/bench_sim.py --quick    # a smoke run (fewer seconds, 100 resets)
    python benchmarks/bench_sim.py --json out.json

Speed is measured in DIRECT mode with every sensor on (skin at 30 Hz, F/T at
the physics rate, gripper contacts), default scene, 50 Hz ticks, in one
process (one core). Three workloads: the arm holding still; the rough scan's
motion (pan steps of the stretched arm and tilt descents that touch the can);
Cartesian-linear probe scans. Each is repeated and the best and the median
real-time factor (rig seconds per wall second) are reported, because the
machine is shared and a single run can be slowed by other processes.

Memory: the resident set size after building one rig, and after 1000 scene
resets in the same process (bodies and RSS must stay flat).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hardware.interfaces import Pose  # noqa: E402
from hardware.sim import STRETCHED_UP_Q, ObjectSpec, Scene, SimRig, stretched_q  # noqa: E402

DT = 0.02


def rss_mb() -> float:
    """Resident set size of this process in MB (Linux /proc)."""
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _run_for(rig: SimRig, seconds: float) -> None:
    """Advance ``seconds`` of rig time in 50 Hz ticks, reading the sensors every tick."""
    for _ in range(round(seconds / DT)):
        rig.advance(DT)
        rig.skin.contacts()
        rig.ft.wrench()


def _timed(rig: SimRig, body) -> tuple[float, float, float]:
    """Run ``body(rig)``; returns (rig seconds, wall seconds, CPU seconds of this process).

    CPU time is what one core spent on the run; on a shared machine the wall
    time also counts the time other processes had the core.
    """
    t_rig0 = rig.clock.now()
    w0, c0 = time.perf_counter(), time.process_time()
    body(rig)
    return rig.clock.now() - t_rig0, time.perf_counter() - w0, time.process_time() - c0


def work_idle(rig: SimRig) -> None:
    """The arm holds still for 10 s."""
    _run_for(rig, 10.0)


def work_sweep(rig: SimRig) -> None:
    """Rough-scan motion: 5 pan steps, each a tilt descent (guarded by the skin) and a return."""
    for pan in np.linspace(0.25, -0.25, 5):
        up = np.array(stretched_q(float(pan), 0.5))
        down = np.array(stretched_q(float(pan), 0.05))
        for target, speed in ((up, 1.0), (down, 0.4), (up, 1.0)):
            rig.arm.move_joints(target, speed, 2.0)
            while rig.arm.motion().moving:
                rig.advance(DT)
                if speed < 1.0 and rig.skin.contacts():
                    rig.arm.stop(3.0)
                rig.ft.wrench()


def work_scan(rig: SimRig) -> None:
    """Precise-localization-like motion: tool down, six 40-cm lines at 0.1 m/s."""
    down = (1.0, 0.0, 0.0, 0.0)
    for i, x in enumerate(np.linspace(-0.15, 0.15, 6)):
        y0, y1 = (0.95, 0.55) if i % 2 == 0 else (0.55, 0.95)
        for target, speed in (((x, y0, 0.25), 0.3), ((x, y1, 0.25), 0.1)):
            rig.arm.move_linear(Pose(target, down), speed, 1.0)
            while rig.arm.motion().moving:
                rig.advance(DT)
                rig.skin.contacts()
                rig.ft.wrench()


WORKLOADS = {"idle": work_idle, "sweep": work_sweep, "scan": work_scan}


def bench_speed(reps: int) -> dict[str, dict[str, float]]:
    """Real-time factors per workload (wall and CPU time): best and median of ``reps`` runs."""
    out: dict[str, dict[str, float]] = {}
    rig = SimRig(
        Scene.default(), limits=None
    )  # the physics alone: bench_pipeline runs the envelope
    try:
        for name, body in WORKLOADS.items():
            wall, cpu = [], []
            rig_s = 0.0
            for _ in range(reps):
                rig.reset()
                if name == "sweep":
                    rig.set_joint_positions(STRETCHED_UP_Q)
                r, w, c = _timed(rig, body)
                rig_s = r
                wall.append(r / w)
                cpu.append(r / c)
            out[name] = {
                "rig_s": round(rig_s, 2),
                "rtf_best": round(max(wall), 1),
                "rtf_median": round(statistics.median(wall), 1),
                "rtf_cpu_median": round(statistics.median(cpu), 1),
            }
    finally:
        rig.close()
    return out


def bench_memory(resets: int) -> dict[str, float]:
    """RSS of one rig, and its growth over ``resets`` scene resets."""
    import pybullet as p

    base = rss_mb()
    rig = SimRig(
        Scene.default(), limits=None
    )  # the physics alone: bench_pipeline runs the envelope
    one = rss_mb()
    bodies0 = p.getNumBodies(physicsClientId=rig._client)
    scenes = [
        Scene.default(),
        Scene(
            objects=[ObjectSpec("block", (0.25, 0.75)), ObjectSpec("mustard", (-0.2, 0.55))], seed=1
        ),
        Scene(
            objects=[
                ObjectSpec("can", (0.25, 0.75)),
                ObjectSpec("bleach", (-0.2, 0.55)),
                ObjectSpec("windex", (0.0, 0.6)),
            ],
            seed=2,
        ),
    ]
    t0 = time.perf_counter()
    marks = {}
    for i in range(resets):
        rig.reset(scenes[i % 3].with_seed(i))
        rig.advance(DT)
        if i + 1 in (10, resets // 2, resets):
            marks[i + 1] = rss_mb()
    wall = time.perf_counter() - t0
    rig.reset(Scene.default())
    bodies1 = p.getNumBodies(physicsClientId=rig._client)
    rig.close()
    return {
        "rss_before_mb": round(base, 1),
        "rss_one_rig_mb": round(one, 1),
        "rig_increment_mb": round(one - base, 1),
        "resets": resets,
        "reset_ms": round(1000 * wall / max(resets, 1), 1),
        "rss_after_10_mb": round(marks.get(10, math.nan), 1),
        "rss_after_half_mb": round(marks.get(resets // 2, math.nan), 1),
        "rss_after_all_mb": round(marks.get(resets, math.nan), 1),
        "bodies_before": bodies0,
        "bodies_after": bodies1,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks and print (and optionally save) the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a short smoke run")
    ap.add_argument("--reps", type=int, default=None, help="repetitions per speed workload")
    ap.add_argument("--resets", type=int, default=None, help="scene resets for the leak check")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    args = ap.parse_args(argv)
    reps = args.reps or (1 if args.quick else 5)
    resets = args.resets or (100 if args.quick else 1000)

    mem = bench_memory(resets)
    speed = bench_speed(reps)
    result = {"speed": speed, "memory": mem, "python": sys.version.split()[0]}
    print("simulated rig, DIRECT, default scene, all sensors on, 50 Hz ticks")
    print(f"{'workload':<8} {'rig s':>7} {'RTF best':>9} {'RTF median':>11} {'RTF CPU':>8}")
    for name, row in speed.items():
        print(
            f"{name:<8} {row['rig_s']:>7.1f} {row['rtf_best']:>9.1f} {row['rtf_median']:>11.1f} "
            f"{row['rtf_cpu_median']:>8.1f}"
        )
    print(
        f"memory: one rig {mem['rig_increment_mb']:.1f} MB over the interpreter "
        f"(process RSS {mem['rss_one_rig_mb']:.1f} MB); after {mem['resets']} resets "
        f"{mem['rss_after_all_mb']:.1f} MB (after 10: {mem['rss_after_10_mb']:.1f} MB); "
        f"bodies {mem['bodies_before']} -> {mem['bodies_after']}; {mem['reset_ms']:.1f} ms per reset"
    )
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    ok = (
        min(max(r["rtf_best"], r["rtf_cpu_median"]) for r in speed.values()) >= 100.0
        and mem["rss_one_rig_mb"] <= 200.0
        and mem["bodies_before"] == mem["bodies_after"]
        and mem["rss_after_all_mb"] - mem["rss_after_10_mb"] < 10.0
    )
    print("targets (RTF >= 100, one rig <= 200 MB, flat resets):", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
