"""The report's "Failed runs": why each run failed, with its plot or the command that reruns it.

A run whose tick log was kept (``bt-blind experiment ... --logs failed``) is
drawn with :func:`bt_blind.plot.plot_run`; the others get the ``bt-blind run``
command that runs them again, tick for tick, with a log.
"""

from __future__ import annotations

from pathlib import Path

from bt_blind.experiments.stats import md_table, reason_of, run_failed

__all__ = ["FAILED_LISTED", "reproduce_command", "failed_runs_md"]


#: At most this many failed runs per campaign are listed (and plotted) in the report.
FAILED_LISTED = 20


def _log_of(r: dict, d: Path) -> Path | None:
    """The run's kept tick log: where the worker wrote it, else DIR/**/logs/RUN_ID.jsonl."""
    if r.get("log") and Path(r["log"]).is_file():
        return Path(r["log"])
    for found in sorted(d.glob(f"**/logs/{r.get('run_id')}.jsonl")):
        return found
    return None


def reproduce_command(r: dict) -> str | None:
    """The ``bt-blind run`` command that runs this campaign run again, tick for tick, with a log.

    None when the run had scene settings or faults that the command line cannot give.
    """
    scene = r.get("scene") or {}
    if scene.get("settings") or r.get("faults"):
        return None
    args = ["bt-blind", "run", str(r.get("tree"))]
    for o in scene.get("objects", []):
        x, y = o["xy"]
        yaw = float(o.get("yaw_deg", 0.0))
        args += ["--object", f"{o['type']}:{float(x)!r},{float(y)!r},{yaw!r}"]
    if not scene.get("objects"):
        empty = Path(__file__).resolve().parents[2] / "scenes" / "empty.yaml"
        if not empty.is_file():  # an installed copy without the repository's scenes/
            return None
        args += ["--scene", str(empty)]
    args += ["--seed", str(r.get("seed")), "--max-time", f"{float(r.get('max_time_s', 600)):g}"]
    for k, v in sorted((r.get("overrides") or {}).items()):
        args += ["--set", f"{k}={v}"]
    args += ["--log", f"{r.get('run_id')}.jsonl"]
    return " ".join(args)


def failed_runs_md(by: dict[str, list[dict]], d: Path) -> str:
    """Each campaign's failed runs: why, and its plot (a kept log) or the command to get one."""
    from bt_blind.errors import BtBlindError
    from bt_blind.plot import plot_run
    from bt_blind.ticklog import read_log

    out = ["## Failed runs\n"]
    out.append(
        "Runs that did not bin every object. A run whose tick log was kept "
        "(`bt-blind experiment ... --logs failed`) links to its plot (`bt-blind plot`: contacts, "
        "scans, estimates, grasps and the objects' true outlines); the others give the command "
        "that runs them again, tick for tick, with a log.\n"
    )
    any_failed = False
    for camp in sorted(by):
        failed = [r for r in sorted(by[camp], key=lambda r: str(r.get("run_id"))) if run_failed(r)]
        if not failed:
            continue
        any_failed = True
        rows = []
        for r in failed[:FAILED_LISTED]:
            log = _log_of(r, d)
            if log is not None:
                png = d / "plots" / f"{r['run_id']}.png"
                try:
                    if not png.exists() or png.stat().st_mtime < log.stat().st_mtime:
                        png.parent.mkdir(exist_ok=True)
                        plot_run(read_log(log), png)
                    where = f"[plot](plots/{png.name})"
                except BtBlindError as e:
                    where = f"log unreadable: {e}"
            else:
                cmd = reproduce_command(r)
                where = f"`{cmd}`" if cmd else "rerun the campaign with `--logs failed`"
            reason = str(reason_of(r) or "–").replace("|", "\\|")
            rows.append(
                [
                    str(r.get("run_id")),
                    str(r.get("label")),
                    str(r.get("status")),
                    f"{r.get('objects_in_bin')}/{r.get('objects_total')}",
                    reason[:100],
                    where,
                ]
            )
        more = len(failed) - FAILED_LISTED
        out.append(f"### {camp}: {len(failed)} of {len(by[camp])} runs\n")
        out.append(
            md_table(["run", "configuration", "status", "binned", "reason", "plot"], rows)
            + (f"\n({more} more not listed)\n" if more > 0 else "\n")
        )
    if not any_failed:
        out.append("None.\n")
    return "\n".join(out)
