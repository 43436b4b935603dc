"""Campaign throughput: runs per minute with N local workers (default: the `shapes` campaign, 2 workers).

The target: the whole `shapes` campaign (210 runs) within 5 minutes on a
2-core machine with 2 workers. Usage::

    python benchmarks/bench_campaign.py                      # the full shapes campaign, 2 workers
    python benchmarks/bench_campaign.py --limit 42 --workers 2
    python benchmarks/bench_campaign.py --campaign clutter-2 --limit 20 --out /tmp/c2

Results go to a fresh temporary directory unless ``--out`` is given (an
existing one resumes, which measures nothing: use a new one). Prints one JSON
object: runs, wall seconds, runs per minute, mean rig and wall seconds per run,
the real-time factor per worker, and the projected time of the full campaign.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from bt_blind.experiments import get_campaign, run_campaign
from bt_blind.experiments.executors import LocalExecutor

TARGET_S = 5 * 60


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", default="shapes")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--limit", type=int, default=None, help="first N runs only")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tree", default=None)
    ap.add_argument("--out", default=None, help="results directory (default: a temporary one)")
    args = ap.parse_args(argv)

    campaign = get_campaign(args.campaign)
    specs = campaign.runs(seed=args.seed, limit=args.limit, tree=args.tree)
    full = len(campaign.runs())
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_campaign_"))
    manifest = {
        "campaign": campaign.name,
        "seed": args.seed,
        "tree": args.tree or campaign.tree,
        "overrides": {},
        "max_time": None,
    }
    done = []

    def progress(p) -> None:
        if p.last is not None and p.last.result is not None:
            done.append(p.last.result)
            print(f"\r{p.done}/{p.total} runs", end="", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    summary = run_campaign(
        specs, out, LocalExecutor(args.workers), manifest=manifest, on_progress=progress
    )
    wall = time.perf_counter() - t0
    print(file=sys.stderr)
    n = max(1, summary.new)
    rig = sum(r["rig_time_s"] for r in done)
    run_wall = sum(r["wall_time_s"] for r in done)
    cpu = [r["cpu_time_s"] for r in done if r.get("cpu_time_s") is not None]
    mean_cpu = sum(cpu) / len(cpu) if cpu else None
    per_min = 60.0 * summary.new / wall if wall > 0 else 0.0
    projected = full / per_min * 60.0 if per_min else float("inf")
    figures = {
        "campaign": campaign.name,
        "workers": args.workers,
        "runs": summary.new,
        "errors": summary.errors,
        "wall_s": round(wall, 1),
        "runs_per_minute": round(per_min, 2),
        "mean_rig_s_per_run": round(rig / n, 1),
        "mean_wall_s_per_run": round(run_wall / n, 2),
        "real_time_factor_per_worker": round(rig / run_wall, 1) if run_wall else None,
        # Per run, what a worker spends outside the tick loop: the rig's reset to the run's
        # scene, loading the tree, writing the result (the workers keep one simulator each).
        "overhead_s_per_run": round(max(0.0, wall * args.workers - run_wall) / n, 3),
        "mean_cpu_s_per_run": None if mean_cpu is None else round(mean_cpu, 2),
        # What the full campaign costs on `workers` otherwise idle cores (CPU-bound estimate).
        "projected_full_campaign_cpu_bound_s": None
        if mean_cpu is None
        else round(full * mean_cpu / args.workers, 0),
        "success": summary.success,
        "full_campaign_runs": full,
        "projected_full_campaign_s": round(projected, 0),
        "target_s": TARGET_S,
        "meets_target": projected <= TARGET_S,
        "out": str(out),
    }
    print(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
