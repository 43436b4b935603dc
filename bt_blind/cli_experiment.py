"""``bt-blind experiment NAME`` and ``bt-blind report DIR``: the paper's campaigns from the command line.

``experiment`` expands a named campaign, skips the runs DIR already holds,
runs the rest on a local process pool or a Dask cluster and shows a progress
bar (runs done, ETA, running success rate); ``report`` writes DIR/report.md
and the figures. Both are registered into the main CLI by :func:`register`.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from bt_blind.errors import EXIT_FAILURE, EXIT_OK, BtBlindError, UsageError
from bt_blind.rigs import RigKind
from bt_blind.status import EXIT_INTERRUPTED

__all__ = ["register", "cmd_experiment", "cmd_report", "main"]


def _default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def register(subparsers: Any) -> None:
    """Add the ``experiment`` and ``report`` subcommands to an argparse subparsers object."""
    from bt_blind.experiments.shipped import CAMPAIGNS

    p = subparsers.add_parser(
        "experiment",
        help="run a campaign: one of the paper's, or a campaign file (resumable)",
        description="Run a campaign in the simulator: a shipped one by name (the paper's "
        "evaluation) or a campaign file (docs/experiments.md). Results go to DIR/results.jsonl, "
        "one line per run; running the same command again resumes.",
    )
    p.add_argument(
        "name",
        metavar="NAME|FILE.yaml",
        help="shipped campaign (" + ", ".join(CAMPAIGNS) + ") or a campaign file",
    )
    p.add_argument(
        "--reps",
        type=int,
        default=None,
        metavar="N",
        help="repetitions per configuration (default: the campaign's)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: CPU count; 0 = run inline, local only)",
    )
    p.add_argument(
        "--executor",
        choices=("local", "dask"),
        default="local",
        help="local process pool (default) or a Dask cluster",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: a LocalCluster)",
    )
    p.add_argument(
        "--out", metavar="DIR", default=None, help="results directory (default: results/NAME)"
    )
    p.add_argument(
        "--tree",
        metavar="TREE",
        default=None,
        help="tree to run instead of the campaign's (its first, with several; name or path)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        metavar="S",
        help="campaign seed (default: the campaign's, 0 for the shipped ones); each run's "
        "seed derives from it and the run index",
    )
    p.add_argument(
        "--limit",
        type=int,
        default=None,
        metavar="N",
        help="only the first N runs of the campaign (they cover every configuration)",
    )
    p.add_argument(
        "--max-time",
        type=float,
        default=None,
        metavar="S",
        help="rig seconds before a run is stopped (default: the campaign's; 600, baseline 2400)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="K=V",
        dest="set",
        help="override a tree parameter for every run, over the campaign's params (repeatable)",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="K=V",
        dest="fault",
        help="inject a simulator fault in every run, e.g. pad_dropout=0.05, ft_noise=0.8 "
        "(scene 'faults:' keys, docs/sim.md; repeatable)",
    )
    p.add_argument(
        "--logs",
        choices=("none", "failed", "all"),
        default="none",
        help="keep the tick log of every run that did not bin every object (failed) or of "
        "every run (all) in DIR/logs/, for bt-blind plot, replay and the report (default none: "
        "logging costs about a fifth of the run's CPU)",
    )
    p.set_defaults(func=cmd_experiment)

    r = subparsers.add_parser(
        "report",
        help="write DIR/report.md and figures from campaign results",
        description="Make a markdown report with the paper's numbers beside ours, and PNG "
        "figures, from DIR/results.jsonl and DIR/*/results.jsonl.",
    )
    r.add_argument("dir", metavar="DIR", help="a results directory (or a folder of them)")
    r.set_defaults(func=cmd_report)


def _parse_faults(items: list[str]) -> dict[str, Any]:
    """``--fault K=V`` items as a scene faults mapping (numbers; dead_pads a comma list)."""
    from hardware.sim.scene import DEFAULT_FAULTS

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"--fault: expected K=V, got '{item}'")
        if key not in DEFAULT_FAULTS:
            raise UsageError(
                f"--fault: unknown fault '{key}' (known: {', '.join(sorted(DEFAULT_FAULTS))})"
            )
        if key == "dead_pads":
            out[key] = [v.strip() for v in value.split(",") if v.strip()]
            continue
        try:
            num = float(value)
        except ValueError:
            raise UsageError(f"--fault {key}: expected a number, got '{value}'") from None
        if not num >= 0:
            raise UsageError(f"--fault {key}: must be >= 0 (got {value})")
        out[key] = num
    return out


def _parse_sets(items: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set: expected K=V, got '{item}'")
        out[key.strip()] = value.strip()
    return out


def _check_trees(specs: list[Any], overrides: dict[str, str]) -> None:
    """Load each distinct tree once in the parent, so a bad tree fails before any run starts."""
    from bt_blind.loader import load_tree

    for tree in sorted({s.tree for s in specs}):
        load_tree(tree, overrides=overrides or None)


def _check_sim(specs: list[Any]) -> None:
    """The simulator is importable and every run's scene is valid, before any run starts."""
    try:
        import hardware.sim  # noqa: F401
    except ImportError as e:
        raise UsageError(f"the simulated rig is not available ({e})") from None
    from bt_blind.experiments.runone import scene_for
    from hardware.errors import HardwareInputError

    seen: set[str] = set()
    for spec in specs:
        if spec.label in seen:
            continue
        seen.add(spec.label)
        try:
            scene_for(spec)
        except HardwareInputError as e:
            raise UsageError(f"campaign scene: {e}") from None


def _configs_digest(campaign: Any) -> str:
    """A digest of the campaign's configurations (labels, trees, objects, scene settings):
    a results directory made from an edited campaign file is not resumed as if unchanged."""
    import hashlib
    import json

    configs = [
        [c.label, c.tree, [p.to_json() for p in c.objects], c.scene] for c in campaign.configs()
    ]
    text = json.dumps([campaign.tree, campaign.max_time, configs], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cmd_experiment(args: argparse.Namespace) -> int:
    """Run (or resume) a campaign; 0 when every run is recorded, 1 when some errored, 130 on Ctrl-C."""
    from rich.console import Console

    from bt_blind.experiments import get_campaign, run_campaign
    from bt_blind.experiments.executors import make_executor

    console = Console(stderr=True)
    campaign = get_campaign(args.name)
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler is only for --executor dask")
    if args.max_time is not None and args.max_time <= 0:
        raise UsageError(f"--max-time must be positive (got {args.max_time})")
    cli_overrides = _parse_sets(args.set)
    cli_faults = _parse_faults(getattr(args, "fault", []) or [])
    overrides = {**campaign.overrides, **cli_overrides}
    faults = {**campaign.faults, **cli_faults}
    seed = campaign.seed if args.seed is None else args.seed
    specs = campaign.runs(
        reps=args.reps,
        tree=args.tree,
        seed=seed,
        limit=args.limit,
        max_time=args.max_time,
        overrides=overrides,
        faults=faults,
    )
    if campaign.rig == RigKind.SIM:
        _check_sim(specs)
    _check_trees(specs, overrides)
    out = args.out or os.path.join("results", campaign.name)
    logs = getattr(args, "logs", "none")
    if logs != "none":
        from dataclasses import replace

        folder = os.path.abspath(os.path.join(out, "logs"))
        os.makedirs(folder, exist_ok=True)
        specs = [
            replace(s, log=os.path.join(folder, f"{s.run_id}.jsonl"), keep_log=logs) for s in specs
        ]
    workers = _default_workers() if args.workers is None else args.workers
    if workers < 0:
        raise UsageError(f"--workers must be >= 0 (got {workers})")
    manifest = {
        "campaign": campaign.name,
        "configs": _configs_digest(campaign),
        "seed": seed,
        "tree": args.tree or campaign.tree,
        "overrides": overrides,
        "max_time": args.max_time,
        **({"faults": faults} if faults else {}),
    }
    executor = make_executor(args.executor, workers, args.scheduler)
    where = args.scheduler or (f"{workers} local worker(s)" if workers else "this process")
    console.print(
        f"[bold]{campaign.name}[/]: {len(specs)} runs ({campaign.description}) "
        f"on {args.executor} ({where}) -> {out}",
        soft_wrap=True,
    )
    display = _Display(console, campaign.name)
    try:
        with display:
            summary = run_campaign(
                specs, out, executor, manifest=manifest, on_progress=display.update
            )
    except KeyboardInterrupt:
        console.print(
            f"[yellow]interrupted[/]: the finished runs are in {out}/results.jsonl; "
            "run the same command again to resume"
        )
        return EXIT_INTERRUPTED
    rate = "–" if summary.success is None else f"{100 * summary.success:.1f} %"
    console.print(
        f"{summary.skipped + summary.new}/{summary.total} runs recorded "
        f"({summary.new} new, {summary.skipped} already there), success {rate}"
        + (
            f", [red]{summary.errors} errored[/] (see {out}/errors.jsonl; rerun to retry)"
            if summary.errors
            else ""
        )
    )
    console.print(f"report: bt-blind report {out}")
    return EXIT_OK if summary.complete else EXIT_FAILURE


class _Display:
    """A rich progress bar on a terminal, one line per run otherwise (logs, CI)."""

    def __init__(self, console: Any, name: str) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.console = console
        self.live = console.is_terminal
        self.name = name
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("success {task.fields[success]}"),
            TextColumn("errors {task.fields[errors]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
            disable=not self.live,
        )
        self.task: Any = None

    def __enter__(self) -> _Display:
        self.progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.__exit__(*exc)

    def update(self, p: Any) -> None:
        """Called by the driver once at the start and after each run."""
        success = "–" if p.success is None else f"{100 * p.success:.1f} %"
        if self.task is None:
            self.task = self.progress.add_task(
                self.name, total=p.total, completed=p.skipped, success=success, errors=p.errors
            )
            if p.skipped:
                self.console.print(f"resuming: {p.skipped} of {p.total} runs already recorded")
            return
        self.progress.update(self.task, completed=p.done, success=success, errors=p.errors)
        last = p.last
        if last is not None and last.error is not None:
            first = last.error.strip().splitlines()[-1]
            self.console.print(
                f"[red]run {last.spec.run_id} ({last.spec.label}) raised:[/] {first}"
            )
        elif not self.live and last is not None and last.result is not None:
            r = last.result
            n_in, n = r.get("objects_in_bin"), r.get("objects_total")
            self.console.print(
                f"[{p.done:>{len(str(p.total))}}/{p.total}] {r['run_id']} {r.get('label')}: "
                f"{r.get('status')}, {n_in}/{n} binned, {r.get('rig_time_s')} s rig, "
                f"{r.get('wall_time_s')} s wall | success {success}",
                highlight=False,
                soft_wrap=True,
            )


def cmd_report(args: argparse.Namespace) -> int:
    """Write the report of a results directory and say where it is."""
    from bt_blind.experiments.report import write_report

    path = write_report(args.dir)
    figures = sorted(p.name for p in path.parent.glob("*.png"))
    print(f"wrote {path}" + (f" and {', '.join(figures)}" if figures else ""))
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Run ``experiment``/``report`` on their own (the main CLI registers them too)."""
    parser = argparse.ArgumentParser(prog="bt-blind")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except BtBlindError as e:
        print(f"bt-blind: error: {e}", file=sys.stderr)
        return e.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
