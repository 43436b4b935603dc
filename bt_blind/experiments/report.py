"""``bt-blind report DIR``: the paper's tables with our numbers beside them, and plots for a paper.

Reads every ``results.jsonl`` in DIR and in its immediate subfolders (so one
report covers ``results/shapes``, ``results/clutter-2``, ...), groups the rows
by campaign and writes ``DIR/report.md`` plus PNG figures next to it:

* ``position_grid.png``: success over the 16 x 16 position grid (heatmap, as the paper's figure);
* ``shapes.png``: success and mean rig time per object and rotation;
* ``clutter_pairs.png``: the two-object runs as a first-object x second-object matrix;
* ``clutter_triples.png``: success per object and table position in three-object runs;
* ``baseline.png``: rig times of the skin tree against the end-effector-only tree.

Success is the fraction of objects that ended in the basket (the paper's
definition for multi-object runs; 0 or 1 for one object). Confidence
intervals are Wilson 95 % intervals over objects. Times are rig seconds.
"""

from __future__ import annotations

import json
import math
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bt_blind.errors import UsageError
from bt_blind.experiments.campaigns import (
    CLUTTER_POSITIONS,
    GRID_Y,
    OBJECTS,
    ROTATIONS,
)
from bt_blind.experiments.failed_runs import failed_runs_md
from bt_blind.experiments.figures import (
    baseline_groups,
    factor_key,
    plot_baseline,
    plot_pairs,
    plot_position_grid,
    plot_robustness,
    plot_shapes,
    plot_triples,
    robustness_groups,
    shape_groups,
)
from bt_blind.experiments.stats import (
    PAPER,
    PAPER_TIMES,
    LeftBehind,
    left_behind_counts,
    md_table,
    mean_sd,
    mean_sd_str,
    num,
    objects_binned,
    paper_pct,
    pct,
    reason_of,
    rig_times,
    run_failed,
    success_rate,
    wilson,
)
from bt_blind.experiments.store import ERRORS, MANIFEST, RESULTS, read_results

__all__ = ["PAPER", "PAPER_TIMES", "load_results", "write_report", "wilson"]


def load_results(directory: str | Path) -> tuple[dict[str, list[dict]], dict[str, Any]]:
    """Results per campaign from DIR and its subfolders, and what their manifests/error files say.

    Results of one campaign found in several files are never merged (they may
    come from different trees or seeds): the file in a folder named after the
    campaign wins, else DIR's own file, else the most recently written; the
    others are listed in ``meta["ignored"]`` and in the report.
    """
    d = Path(directory)
    if not d.is_dir():
        raise UsageError(f"report: '{d}' is not a directory")
    sets = load_result_sets(d)
    meta: dict[str, Any] = {"files": [], "manifests": {}, "errors": {}, "ignored": [], "sets": sets}
    candidates: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for e in sets:
        candidates[e["campaign"]].append(e)

    def rank(camp: str, f: Path) -> tuple[int, float]:
        named = f.parent.name == camp
        own = f.parent == d
        return (0 if named else 1 if own else 2, -f.stat().st_mtime)

    by_campaign: dict[str, list[dict]] = {}
    for camp, found in candidates.items():
        found.sort(key=lambda e: rank(camp, Path(e["path"])))
        f, rows = Path(found[0]["path"]), found[0]["rows"]
        by_campaign[camp] = rows
        meta["files"].append(str(f))
        meta["ignored"] += [(camp, e["path"], len(e["rows"])) for e in found[1:]]
        if found[0]["manifest"] is not None:
            meta["manifests"][camp] = found[0]["manifest"]
        err = f.parent / ERRORS
        if err.exists():
            done_ids = {r["run_id"] for r in rows}
            open_errors = {
                r["run_id"]
                for r in read_results(err)
                if r["run_id"] not in done_ids and str(r["run_id"]).rsplit("-", 1)[0] == camp
            }
            meta["errors"][camp] = len(open_errors)
    meta["files"] = sorted(set(meta["files"]))
    if not by_campaign:
        raise UsageError(f"report: no {RESULTS} with results in '{d}' or its subfolders")
    return by_campaign, meta


def load_result_sets(directory: str | Path) -> list[dict[str, Any]]:
    """Every results file under DIR (DIR's own and its subfolders'), one entry per campaign in it.

    Unlike :func:`load_results` nothing is chosen: each entry has ``campaign``,
    ``tree`` (the trees of its rows), ``faults`` (the manifest's injected
    faults), ``manifest`` (None when unreadable), ``path`` and ``rows``, so runs of several trees (or fault
    settings) of one campaign can be set side by side.
    """
    d = Path(directory)
    files = [f for f in [d / RESULTS, *sorted(d.glob(f"*/{RESULTS}"))] if f.exists()]
    out: list[dict[str, Any]] = []
    for f in files:
        manifest: dict[str, Any] | None = None
        if (f.parent / MANIFEST).exists():
            try:
                manifest = json.loads((f.parent / MANIFEST).read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError):
                manifest = None
        per: dict[str, list[dict]] = defaultdict(list)
        for row in read_results(f):
            per[str(row.get("campaign", "?"))].append(row)
        for camp, rows in sorted(per.items()):
            trees = sorted({str(r.get("tree", "?")) for r in rows})
            out.append(
                {
                    "campaign": camp,
                    "tree": ", ".join(trees),
                    "faults": dict((manifest or {}).get("faults") or {}),
                    "manifest": manifest,
                    "path": str(f),
                    "rows": rows,
                }
            )
    return out


def _cell_label(r: dict) -> str:
    """The configuration a run belongs to, as the report's cells name it."""
    f = r.get("factors", {})
    if "object" in f:
        rot = f.get("rotation")
        return (
            f"{f['object']} {float(rot):+.0f}°"
            if rot not in (None, 0, 0.0)
            else f"{f['object']} 0°"
        )
    return str(r.get("label", r.get("config", "?")))


def _worst_cell(rows: Sequence[dict]) -> str:
    """The configuration with the lowest success (ties: the first in run order), with its rate."""
    cells: dict[str, list[dict]] = defaultdict(list)
    for r in sorted(rows, key=lambda r: r.get("index", 0)):
        cells[_cell_label(r)].append(r)
    if not cells:
        return "–"
    label, worst = min(cells.items(), key=lambda kv: success_rate(kv[1]) if kv[1] else 1.0)
    k, n = objects_binned(worst)
    return f"{label}: {pct(success_rate(worst), 0)} ({k}/{n})"


def comparison_rows(sets: Sequence[dict[str, Any]]) -> list[list[str]]:
    """One row per results set of the campaigns run with more than one tree or fault setting."""
    by_camp: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for e in sets:
        by_camp[e["campaign"]].append(e)
    out = []
    for camp in sorted(by_camp):
        group = by_camp[camp]
        if len({(e["tree"], json.dumps(e["faults"], sort_keys=True)) for e in group}) < 2:
            continue
        for e in sorted(group, key=lambda e: (bool(e["faults"]), e["tree"])):
            rows = e["rows"]
            k, n = objects_binned(rows)
            lo, hi = wilson(k, n)
            faults = ", ".join(f"{key}={v}" for key, v in sorted(e["faults"].items())) or "–"
            reps = {r.get("rep") for r in rows}
            out.append(
                [
                    camp,
                    f"`{e['tree']}`",
                    faults,
                    str(len(rows)),
                    str(len(reps)),
                    f"{k}/{n}",
                    f"**{pct(k / n if n else None)}**",
                    f"{pct(lo, 0)} – {pct(hi, 0)}",
                    num(mean_sd(rig_times(rows))[0], " s"),
                    _worst_cell(rows),
                ]
            )
    return out


def _reasons(rows: Sequence[dict], top: int = 5) -> list[tuple[str, int]]:
    """The most frequent failure reasons among runs that did not bin every object."""
    c = Counter(reason for r in rows if run_failed(r) and (reason := reason_of(r)))
    return c.most_common(top)


def _summary_rows(by: dict[str, list[dict]]) -> list[list[str]]:
    out = []
    for camp, paper in PAPER.items():
        rows = by.get(camp, [])
        k, n = objects_binned(rows)
        lo, hi = wilson(k, n)
        out.append(
            [
                paper["title"],
                paper["setup"],
                paper_pct(paper["sim"]),
                paper_pct(paper["real"]),
                f"**{pct(k / n)}**" if n else "not run",
                f"{pct(lo)} – {pct(hi)}" if n else "–",
                str(len(rows)),
                mean_sd_str(rig_times(rows)),
            ]
        )
    return out


def _own_campaign_md(camp: str, rows: Sequence[dict]) -> str:
    """A campaign of the user's own (a campaign file): one row per configuration, in run order."""
    by_label: dict[str, list[dict]] = defaultdict(list)
    for r in sorted(rows, key=lambda r: str(r.get("run_id"))):
        by_label[str(r.get("label"))].append(r)
    table = []
    for label, group in by_label.items():
        k, n = objects_binned(group)
        lo, hi = wilson(k, n)
        reasons = _reasons(group, top=1)
        table.append(
            [
                label,
                ", ".join(sorted({str(r.get("tree")) for r in group})),
                str(len(group)),
                f"{k}/{n}",
                pct(k / n) if n else "–",
                f"{pct(lo)} – {pct(hi)}" if n else "–",
                mean_sd_str(rig_times(group)),
                f"{reasons[0][0]} ({reasons[0][1]})" if reasons else "–",
            ]
        )
    k, n = objects_binned(rows)
    head = f"## Campaign {camp}\n\n{len(rows)} runs, {k} of {n} objects binned"
    if n:
        lo, hi = wilson(k, n)
        head += f" ({pct(k / n)}, 95 % CI {pct(lo)} – {pct(hi)})"
    return (
        head
        + ".\n\n"
        + md_table(
            [
                "configuration",
                "tree",
                "runs",
                "objects binned",
                "success",
                "95 % CI",
                "rig s / run",
                "most frequent failure",
            ],
            table,
        )
        + "\n"
    )


def _safety_cell(rows: Sequence[dict]) -> str:
    """Commands the safety envelope refused (in how many runs) and its force stops."""
    known = [r["safety"] for r in rows if isinstance(r.get("safety"), dict)]
    if not known:
        return "not recorded"
    off = sum(1 for s in known if not s.get("enabled", True))
    refused = sum(int(s.get("commands_refused") or 0) for s in known)
    runs = sum(1 for s in known if s.get("commands_refused"))
    stops = sum(int(s.get("force_stops") or 0) for s in known)
    cell = f"{refused} ({runs}) / {stops}"
    if off:
        cell += f", **{off} run(s) without the envelope**"
    if len(known) < len(rows):
        cell += f", {len(rows) - len(known)} not recorded"
    return cell


def write_report(directory: str | Path) -> Path:
    """Write DIR/report.md and the PNG figures for whatever campaigns DIR holds; returns the path."""
    d = Path(directory)
    by, meta = load_results(d)
    parts: list[str] = []
    total = sum(len(v) for v in by.values())
    parts.append("# Experiment report\n")
    parts.append(
        f"Made by `bt-blind report {d}` from {total} runs in "
        f"{len(meta['files'])} results file(s). Success = objects in the basket at the end of a run "
        "(fraction of objects for several objects). Times are rig seconds; the paper's are real "
        "seconds on the robot where marked *real*. Intervals are Wilson 95 % over objects.\n"
    )
    camp_rows = []
    for camp, rows in sorted(by.items()):
        m = meta["manifests"].get(camp, {})
        status = Counter(r.get("status") for r in rows)
        camp_rows.append(
            [
                camp,
                str(len(rows)),
                str(m.get("seed", "–")),
                ", ".join(sorted({r.get("tree", "?") for r in rows})),
                ", ".join(f"{s} {c}" for s, c in sorted(status.items(), key=lambda x: str(x[0]))),
                _safety_cell(rows),
                str(meta["errors"].get(camp, 0)),
            ]
        )
    parts.append(
        md_table(
            [
                "campaign",
                "runs",
                "seed",
                "trees",
                "status",
                "safety: refused (runs) / force stops",
                "errored (to retry)",
            ],
            camp_rows,
        )
        + "\n"
    )
    if meta["ignored"]:
        parts.append(
            "Also found and not merged (another results file of the same campaign):\n\n"
            + "\n".join(f"- {camp}: `{path}` ({n} runs)" for camp, path, n in meta["ignored"])
            + "\n"
        )

    comp = comparison_rows(meta["sets"])
    if comp:
        parts.append("## Trees compared\n")
        parts.append(
            "Every results file of a campaign that was run with more than one tree or fault "
            "setting, side by side (the sections below use one file per campaign).\n"
        )
        parts.append(
            md_table(
                [
                    "campaign",
                    "tree",
                    "faults",
                    "runs",
                    "reps",
                    "objects binned",
                    "success",
                    "95 % CI",
                    "rig s / run",
                    "worst cell",
                ],
                comp,
            )
            + "\n"
        )

    parts.append("## The paper's results beside ours\n")
    parts.append(
        md_table(
            [
                "experiment",
                "setup",
                "paper sim",
                "paper real",
                "ours (sim)",
                "95 % CI",
                "runs",
                "rig time / run",
            ],
            _summary_rows(by),
        )
        + "\n"
    )
    base = by.get("baseline", [])
    groups = baseline_groups(base)
    trows = []
    for table in ("empty", "one object"):
        row = [table]
        for method in ("end-effector only", "skin"):
            t = rig_times(groups.get((table, method), []))
            row += [f"{PAPER_TIMES[(table, method)]:.0f} s", mean_sd_str(t) if t else "not run"]
        trows.append(row)
    parts.append("Timings, mean of the runs (paper: real robot, 5 runs; ours: simulation):\n")
    parts.append(
        md_table(
            [
                "table",
                "baseline paper (real)",
                "baseline ours",
                "with skin paper (real)",
                "with skin ours",
            ],
            trows,
        )
        + "\n"
    )
    parts.append(_other_figures(by) + "\n")
    for camp in sorted(set(by) - set(PAPER) - {"baseline"}):
        parts.append(_own_campaign_md(camp, by[camp]))

    figures: list[str] = []
    if by.get("position-grid"):
        rows = by["position-grid"]
        grid = plot_position_grid(rows, d / "position_grid.png")
        full = int(np.sum(grid >= 99.95))
        zero = int(np.sum(grid <= 0.05))
        covered = int(np.sum(~np.isnan(grid)))
        parts.append("## Position variability\n")
        parts.append(
            f"![success over the position grid](position_grid.png)\n\n"
            f"{pct(success_rate(rows))} of {len(rows)} runs (paper, sim: 83.1 %). {covered} of 256 "
            f"positions run; {full} always succeeded, {zero} never.\n"
        )
        by_y = [
            [
                f"{y:.2f}",
                pct(
                    success_rate(
                        [r for r in rows if factor_key(r["factors"].get("y")) == factor_key(y)]
                    )
                ),
            ]
            for y in GRID_Y
        ]
        parts.append("Success by distance from the robot base (row means):\n")
        parts.append(md_table(["y (m)", "success"], by_y) + "\n")
        parts.append(_reasons_md(rows))
        figures.append("position_grid.png")
    if by.get("shapes"):
        rows = by["shapes"]
        plot_shapes(rows, d / "shapes.png")
        groups_s = shape_groups(rows)
        header = ["object"] + [f"{r:+g}°" if r else "0°" for r in ROTATIONS] + ["all"]
        srows, trows = [], []
        for obj in OBJECTS:
            srow, trow = [obj], [obj]
            for rot in ROTATIONS:
                g = groups_s.get((obj, factor_key(rot)), [])
                srow.append(f"{pct(success_rate(g), 0)} ({len(g)})" if g else "")
                trow.append(mean_sd_str(rig_times(g, True)) if g else "")
            allg = [r for r in rows if r.get("factors", {}).get("object") == obj]
            srow.append(pct(success_rate(allg)))
            trow.append(mean_sd_str(rig_times(allg, True)))
            srows.append(srow)
            trows.append(trow)
        parts.append("## Shape variability\n")
        parts.append(
            f"![success and time per object and rotation](shapes.png)\n\n"
            f"{pct(success_rate(rows))} of {len(rows)} runs (paper: 75.7 % sim, 85.7 % real). "
            "Success per object and rotation (runs):\n"
        )
        parts.append(md_table(header, srows) + "\n")
        parts.append("Mean rig time of the successful runs:\n")
        parts.append(md_table(header, trows) + "\n")
        parts.append(_reasons_md(rows))
        figures.append("shapes.png")
    if by.get("clutter-2"):
        rows = by["clutter-2"]
        m = plot_pairs(rows, d / "clutter_pairs.png")
        parts.append("## Two objects\n")
        parts.append(
            f"![two-object pairs](clutter_pairs.png)\n\n{pct(success_rate(rows))} of the objects of "
            f"{len(rows)} runs binned (paper: 85.5 % sim, 89.0 % real). Rows: object at "
            f"{CLUTTER_POSITIONS[0]}, columns: object at {CLUTTER_POSITIONS[1]}:\n"
        )
        parts.append(
            md_table(
                ["first \\ second", *OBJECTS],
                [
                    [o] + ["" if np.isnan(v) else f"{v:.0f} %" for v in m[i]]
                    for i, o in enumerate(OBJECTS)
                ],
            )
            + "\n"
        )
        parts.append(_reasons_md(rows))
        figures.append("clutter_pairs.png")
    if by.get("clutter-3"):
        rows = by["clutter-3"]
        m = plot_triples(rows, d / "clutter_triples.png")
        parts.append("## Three objects\n")
        parts.append(
            f"![three objects](clutter_triples.png)\n\n{pct(success_rate(rows))} of the objects of "
            f"{len(rows)} runs binned (paper: 81.5 % sim, 88.0 % real). Per object and position:\n"
        )
        parts.append(
            md_table(
                ["object", *[str(p) for p in CLUTTER_POSITIONS]],
                [
                    [o] + ["" if np.isnan(v) else f"{v:.0f} %" for v in m[i]]
                    for i, o in enumerate(OBJECTS)
                ],
            )
            + "\n"
        )
        parts.append(_reasons_md(rows))
        figures.append("clutter_triples.png")
    if by.get("robustness"):
        rows = by["robustness"]
        plot_robustness(rows, d / "robustness.png")
        parts.append("## Robustness\n")
        parts.append(
            "![success and rig time against each factor](robustness.png)\n\n"
            "One setting changed at a time from the default profile; success with its Wilson "
            "95 % interval (runs), median rig time:\n"
        )
        trows = []
        for factor, methods in sorted(robustness_groups(rows).items()):
            for method, by_value in sorted(methods.items()):
                for value, g in sorted(by_value.items()):
                    k, n = objects_binned(g)
                    a, b = wilson(k, n)
                    t = rig_times(g)
                    trows.append(
                        [
                            factor,
                            method,
                            f"{value:g}",
                            f"{pct(k / n if n else math.nan, 0)} [{pct(a, 0)}, {pct(b, 0)}] ({n})",
                            f"{float(np.median(t)):.0f} s" if t else "–",
                        ]
                    )
        parts.append(md_table(["factor", "tree", "value", "success", "rig time"], trows) + "\n")
        figures.append("robustness.png")
    if base:
        plot_baseline(base, d / "baseline.png")
        parts.append("## Baseline: skin against end-effector only\n")
        parts.append("![rig times](baseline.png)\n")
        parts.append(_reasons_md(base))
        figures.append("baseline.png")
    parts.append(failed_runs_md(by, d))
    path = d / "report.md"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def _reasons_md(rows: Sequence[dict]) -> str:
    reasons = _reasons(rows)
    if not reasons:
        return ""
    return (
        "Most frequent failure reasons:\n\n"
        + md_table(["reason", "runs"], [[r.replace("|", "\\|"), str(c)] for r, c in reasons])
        + "\n"
    )


def _other_figures(by: dict[str, list[dict]]) -> str:
    single = by.get("shapes", []) + by.get("position-grid", [])
    attempts = [
        float(r["grasp_attempts"])
        for r in single
        if r.get("success") == 1.0 and isinstance(r.get("grasp_attempts"), int)
    ]
    ok_times = rig_times(single, only_success=True)
    shapes = by.get("shapes", [])
    t0 = rig_times(
        [
            r
            for r in shapes
            if factor_key(r["factors"].get("rotation", 0)) == 0
            and r["factors"].get("object") != "can"
        ],
        True,
    )
    t45 = rig_times(
        [r for r in shapes if abs(factor_key(r["factors"].get("rotation", 0))) == 45], True
    )
    base_one = rig_times(
        baseline_groups(by.get("baseline", [])).get(("one object", "skin"), []), True
    )
    lo, hi = np.percentile(ok_times, [5, 95]) if ok_times else (math.nan, math.nan)
    rows = [
        [
            "grasp attempts per cleared object (one-object runs)",
            "2.2 ± 1.9 (sim), 1.2 ± 0.6 (real)",
            mean_sd_str(attempts, unit="", digits=1),
        ],
        [
            "rig time of successful one-object runs, 5–95 %",
            "220–390 s (sim), 205–235 s (real)",
            f"{num(lo)}–{num(hi)} s" if ok_times else "–",
        ],
        [
            "one object cleared, mean",
            "218 s (real)",
            mean_sd_str(base_one or rig_times(by.get("shapes", []), True)),
        ],
        [
            "time at 0° vs ±45° (block, windex, mustard, bleach)",
            "262 s vs 311 s (sim)",
            f"{mean_sd_str(t0)} vs {mean_sd_str(t45)}",
        ],
    ]
    every = [r for rs in by.values() for r in rs]
    left = left_behind_counts(every)
    rows.append(
        [
            "objects left behind by failed runs",
            "usually fallen over (real)",
            ", ".join(f"{k.value} {left[k]}" for k in LeftBehind if left[k]) or "–",
        ]
    )
    return (
        "Other figures:\n\n"
        + md_table(["figure", "paper", "ours"], rows)
        + "\n\n"
        + _per_object_md(every)
    )


def _per_object_md(rows: Sequence[dict]) -> str:
    """One-object runs by object: binned, grasp attempts per cleared object, what was left."""
    by_obj: dict[str, list[dict]] = {}
    for r in rows:
        objs = r.get("objects") or []
        if len(objs) == 1 and objs[0].get("type"):
            by_obj.setdefault(str(objs[0]["type"]), []).append(r)
    if not by_obj:
        return ""
    table = []
    for name, rs in sorted(by_obj.items()):
        k, n = objects_binned(rs)
        lo, hi = wilson(k, n)
        att = [
            float(r["grasp_attempts"])
            for r in rs
            if r.get("success") == 1.0 and isinstance(r.get("grasp_attempts"), int)
        ]
        left = left_behind_counts(rs)
        table.append(
            [
                name,
                f"{k}/{n} = {pct(k / n if n else None)} [{pct(lo, 0)}, {pct(hi, 0)}]",
                mean_sd_str(att, unit="", digits=1),
                ", ".join(f"{kd.value} {left[kd]}" for kd in LeftBehind if left[kd]) or "–",
            ]
        )
    return (
        "By object (one-object runs):\n\n"
        + md_table(["object", "binned", "grasp attempts (cleared)", "left behind"], table)
        + "\n"
    )
