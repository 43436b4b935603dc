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
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bt_blind.errors import UsageError
from bt_blind.experiments.campaigns import (
    CLUTTER_POSITIONS,
    GRID_X,
    GRID_Y,
    OBJECTS,
    ROTATIONS,
)
from bt_blind.experiments.store import ERRORS, MANIFEST, RESULTS, read_results

__all__ = ["PAPER", "PAPER_TIMES", "load_results", "write_report", "wilson"]

#: The paper's success rates in percent (FACTS.md, "The paper's results").
PAPER: dict[str, dict[str, Any]] = {
    "position-grid": {
        "title": "position variability",
        "setup": "can on a 60 x 60 cm grid, 4 cm step (256 positions), 5 reps",
        "sim": 83.1,
        "real": None,
    },
    "shapes": {
        "title": "shape variability",
        "setup": "5 objects at (0, 0.6), rotations 90/45/0/-45/-90 deg (can once), 21 configs x 10 reps",
        "sim": 75.7,
        "real": 85.7,
    },
    "clutter-2": {
        "title": "two objects",
        "setup": "(0.25, 0.75) and (-0.2, 0.55), all 20 ordered pairs, 10 reps",
        "sim": 85.5,
        "real": 89.0,
    },
    "clutter-3": {
        "title": "three objects",
        "setup": "the two positions above and (0, 0.6), all 60 ordered triples, 10 reps",
        "sim": 81.5,
        "real": 88.0,
    },
}
#: Mean rig times on the real robot (s), 5 runs each: (table, method) -> seconds.
PAPER_TIMES: dict[tuple[str, str], float] = {
    ("empty", "end-effector only"): 1135.0,
    ("empty", "skin"): 87.0,
    ("one object", "end-effector only"): 1198.0,
    ("one object", "skin"): 197.0,
}
#: Other figures the paper reports (FACTS.md).
PAPER_OTHER = {
    "rotation_time_0": 262.0,
    "rotation_time_45": 311.0,
    "sim_run_range": (220.0, 390.0),
    "real_run_range": (205.0, 235.0),
    "real_one_object_mean": 218.0,
    "grasp_attempts_sim": (2.2, 1.9),
    "grasp_attempts_real": (1.2, 0.6),
}


# --------------------------------------------------------------------------- loading and stats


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
    label, worst = min(cells.items(), key=lambda kv: _rate(kv[1]) if kv[1] else 1.0)
    k, n = _objects(worst)
    return f"{label}: {_pct(_rate(worst), 0)} ({k}/{n})"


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
            k, n = _objects(rows)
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
                    f"**{_pct(k / n if n else None)}**",
                    f"{_pct(lo, 0)} – {_pct(hi, 0)}",
                    _num(_mean_sd(_times(rows))[0], " s"),
                    _worst_cell(rows),
                ]
            )
    return out


def wilson(k: float, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n (as fractions); (nan, nan) for n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _objects(rows: Iterable[dict]) -> tuple[int, int]:
    """(objects binned, objects total) over rows that had objects."""
    k = n = 0
    for r in rows:
        t, b = r.get("objects_total"), r.get("objects_in_bin")
        if isinstance(t, int) and t > 0 and isinstance(b, int):
            n += t
            k += b
    return k, n


def _rate(rows: Iterable[dict]) -> float:
    k, n = _objects(rows)
    return k / n if n else math.nan


def _times(rows: Iterable[dict], only_success: bool = False) -> list[float]:
    out = []
    for r in rows:
        if only_success and r.get("success") != 1.0:
            continue
        t = r.get("rig_time_s")
        if isinstance(t, (int, float)):
            out.append(float(t))
    return out


def _mean_sd(xs: Sequence[float]) -> tuple[float, float]:
    if not xs:
        return (math.nan, math.nan)
    a = np.asarray(xs, dtype=float)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0


def _pct(x: float | None, digits: int = 1) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{100 * x:.{digits}f} %"


def _num(x: float | None, unit: str = "", digits: int = 0) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{digits}f}{unit}"


def _mean_sd_str(xs: Sequence[float], unit: str = " s", digits: int = 0) -> str:
    m, s = _mean_sd(xs)
    if math.isnan(m):
        return "–"
    return f"{m:.{digits}f} ± {s:.{digits}f}{unit}"


def _paper_pct(v: float | None) -> str:
    return "–" if v is None else f"{v:.1f} %"


def _table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _key(v: Any) -> float:
    return round(float(v), 3)


# --------------------------------------------------------------------------- figures


def _figure(w: float, h: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), dpi=150, layout="constrained")


def _cmap() -> Any:
    import matplotlib

    return matplotlib.colormaps["viridis"].with_extremes(bad="#d9d9d9")


def _label_cells(
    ax: Any, m: np.ndarray, xs: Sequence[float], ys: Sequence[float], fontsize: float
) -> None:
    """Write each cell's success (%) at (xs[j], ys[i]); dark cells get white text."""
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            v = m[i, j]
            if not np.isnan(v):
                ax.text(
                    x,
                    y,
                    f"{v:.0f}",
                    ha="center",
                    va="center",
                    fontsize=fontsize,
                    color="white" if v < 60 else "black",
                )


def plot_position_grid(rows: Sequence[dict], path: Path) -> np.ndarray:
    """The heatmap of success (%) over the grid; returns the 16 x 16 matrix (NaN where no run)."""
    cells: dict[tuple[float, float], list[dict]] = defaultdict(list)
    for r in rows:
        f = r.get("factors", {})
        cells[(_key(f.get("x", math.nan)), _key(f.get("y", math.nan)))].append(r)
    grid = np.full((len(GRID_Y), len(GRID_X)), np.nan)
    for iy, y in enumerate(GRID_Y):
        for ix, x in enumerate(GRID_X):
            c = cells.get((_key(x), _key(y)))
            if c:
                grid[iy, ix] = 100 * _rate(c)
    step = 0.04
    xe = np.r_[np.asarray(GRID_X) - step / 2, GRID_X[-1] + step / 2]
    ye = np.r_[np.asarray(GRID_Y) - step / 2, GRID_Y[-1] + step / 2]
    fig = _figure(6.4, 5.6)
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(grid), cmap=_cmap(), vmin=0, vmax=100)
    _label_cells(ax, grid, GRID_X, GRID_Y, fontsize=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), lateral")
    ax.set_ylabel("y (m), distance from the robot base")
    reps = max((len(c) for c in cells.values()), default=0)
    ax.set_title(
        f"Can position variability: {_pct(_rate(rows))} over {len(rows)} runs "
        f"(up to {reps} per position)",
        fontsize=9,
    )
    cb = fig.colorbar(mesh, ax=ax, shrink=0.85)
    cb.set_label("success rate (%)")
    fig.savefig(path)
    return grid


def plot_shapes(rows: Sequence[dict], path: Path) -> None:
    """Grouped bars: success (%) and mean rig time (s, successful runs) per object and rotation."""
    groups = _shape_groups(rows)
    fig = _figure(7.2, 6.0)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    width = 0.16
    colours = _cmap()(np.linspace(0.1, 0.9, len(ROTATIONS)))
    for j, rot in enumerate(ROTATIONS):
        xs, succ, mean, sd = [], [], [], []
        for i, obj in enumerate(OBJECTS):
            g = groups.get((obj, _key(rot)))
            if not g:
                continue
            xs.append(i + (j - 2) * width if obj != "can" else i)
            succ.append(100 * _rate(g))
            m, s = _mean_sd(_times(g, only_success=True))
            mean.append(m)
            sd.append(s)
        if xs:
            ax1.bar(xs, succ, width, color=colours[j], label=f"{rot:+g}°" if rot else "0°")
            ax2.bar(xs, mean, width, yerr=sd, color=colours[j], capsize=2)
    ax1.set_ylabel("success rate (%)")
    ax1.set_ylim(0, 105)
    fig.legend(
        title="rotation about z", fontsize=7, title_fontsize=7, ncols=5, loc="outside lower center"
    )
    fig.suptitle(f"Shape variability: {_pct(_rate(rows))} over {len(rows)} runs", fontsize=9)
    ax2.set_ylabel("mean rig time, successful runs (s)")
    ax2.set_xticks(range(len(OBJECTS)), OBJECTS)
    ax2.set_xlabel("object (the can is rotation-symmetric: one rotation)")
    fig.savefig(path)


def _shape_groups(rows: Sequence[dict]) -> dict[tuple[str, float], list[dict]]:
    groups: dict[tuple[str, float], list[dict]] = defaultdict(list)
    for r in rows:
        f = r.get("factors", {})
        groups[(str(f.get("object")), _key(f.get("rotation", 0.0)))].append(r)
    return groups


def _pair_matrix(rows: Sequence[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Success (%) and run counts for first object (rows) x second object (columns)."""
    idx = {o: i for i, o in enumerate(OBJECTS)}
    cells: dict[tuple[int, int], list[dict]] = defaultdict(list)
    for r in rows:
        objs = r.get("factors", {}).get("objects") or []
        if len(objs) >= 2 and objs[0] in idx and objs[1] in idx:
            cells[(idx[objs[0]], idx[objs[1]])].append(r)
    m = np.full((len(OBJECTS), len(OBJECTS)), np.nan)
    n = np.zeros_like(m)
    for (i, j), c in cells.items():
        m[i, j] = 100 * _rate(c)
        n[i, j] = len(c)
    return m, n


def plot_pairs(rows: Sequence[dict], path: Path) -> np.ndarray:
    """The two-object matrix: success (%) by object at position 1 (rows) and position 2 (columns)."""
    m, _ = _pair_matrix(rows)
    fig = _figure(5.6, 4.8)
    ax = fig.add_subplot()
    im = ax.imshow(np.ma.masked_invalid(m), cmap=_cmap(), vmin=0, vmax=100)
    _label_cells(ax, m, range(len(OBJECTS)), range(len(OBJECTS)), fontsize=8)
    (x1, y1), (x2, y2) = CLUTTER_POSITIONS[:2]
    ax.set_xticks(range(len(OBJECTS)), OBJECTS)
    ax.set_yticks(range(len(OBJECTS)), OBJECTS)
    ax.set_xlabel(f"object at ({x2:g}, {y2:g}) m")
    ax.set_ylabel(f"object at ({x1:g}, {y1:g}) m")
    ax.set_title(
        f"Two objects: {_pct(_rate(rows))} of objects binned, {len(rows)} runs", fontsize=9
    )
    cb = fig.colorbar(im, ax=ax, shrink=0.85)
    cb.set_label("objects in the basket (%)")
    fig.savefig(path)
    return m


def _triple_matrix(rows: Sequence[dict]) -> np.ndarray:
    """Success (%) per object (rows) and table position (columns), from per-object results."""
    idx = {o: i for i, o in enumerate(OBJECTS)}
    k = np.zeros((len(OBJECTS), len(CLUTTER_POSITIONS)))
    n = np.zeros_like(k)
    for r in rows:
        for pos, o in enumerate(r.get("objects") or []):
            if o.get("type") in idx and o.get("in_bin") is not None and pos < n.shape[1]:
                n[idx[o["type"]], pos] += 1
                k[idx[o["type"]], pos] += bool(o["in_bin"])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, 100 * k / np.maximum(n, 1), np.nan)


def plot_triples(rows: Sequence[dict], path: Path) -> np.ndarray:
    """Three objects: success (%) of each object at each of the three positions."""
    m = _triple_matrix(rows)
    fig = _figure(5.2, 4.8)
    ax = fig.add_subplot()
    im = ax.imshow(np.ma.masked_invalid(m), cmap=_cmap(), vmin=0, vmax=100, aspect="auto")
    _label_cells(ax, m, range(m.shape[1]), range(m.shape[0]), fontsize=8)
    ax.set_xticks(range(len(CLUTTER_POSITIONS)), [f"({x:g}, {y:g})" for x, y in CLUTTER_POSITIONS])
    ax.set_yticks(range(len(OBJECTS)), OBJECTS)
    ax.set_xlabel("table position (m)")
    ax.set_ylabel("object")
    ax.set_title(
        f"Three objects: {_pct(_rate(rows))} of objects binned, {len(rows)} runs", fontsize=9
    )
    cb = fig.colorbar(im, ax=ax, shrink=0.85)
    cb.set_label("object in the basket (%)")
    fig.savefig(path)
    return m


def _baseline_groups(rows: Sequence[dict]) -> dict[tuple[str, str], list[dict]]:
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        f = r.get("factors", {})
        table = f.get("scene", f.get("table"))  # "table" in results before campaign files
        groups[(str(table), str(f.get("method")))].append(r)
    return groups


def plot_baseline(rows: Sequence[dict], path: Path) -> None:
    """Bars of mean rig time (± sd) per table and method, the paper's real-robot means as markers."""
    groups = _baseline_groups(rows)
    tables = ["empty", "one object"]
    methods = ["skin", "end-effector only"]
    fig = _figure(6.0, 4.2)
    ax = fig.add_subplot()
    width = 0.36
    colours = _cmap()([0.25, 0.75])
    for j, method in enumerate(methods):
        xs = np.arange(len(tables)) + (j - 0.5) * width
        means, sds = zip(
            *(_mean_sd(_times(groups.get((t, method), []))) for t in tables), strict=True
        )
        ax.bar(
            xs, means, width, yerr=sds, capsize=3, color=colours[j], label=f"{method} (ours, sim)"
        )
        ax.scatter(
            xs,
            [PAPER_TIMES[(t, method)] for t in tables],
            marker="D",
            color="black",
            zorder=3,
            label="paper (real robot)" if j == 0 else None,
        )
    ax.set_xticks(range(len(tables)), tables)
    ax.set_ylabel("rig time per run (s)")
    ax.set_title("Whole-body skin against end-effector-only search", fontsize=9)
    ax.legend(fontsize=7)
    fig.savefig(path)


# --------------------------------------------------------------------------- report


def _reason_of(r: dict) -> str | None:
    """A run's failure reason; for a tree that ended but left objects behind, says so."""
    if r.get("reason"):
        return str(r["reason"])
    if r.get("success") is not None and r["success"] < 1.0:
        return f"tree ended {r.get('status')} with object(s) not binned"
    return None


def _reasons(rows: Sequence[dict], top: int = 5) -> list[tuple[str, int]]:
    """The most frequent failure reasons among runs that did not bin every object."""
    c = Counter(reason for r in rows if _failed(r) and (reason := _reason_of(r)))
    return c.most_common(top)


def _summary_rows(by: dict[str, list[dict]]) -> list[list[str]]:
    out = []
    for camp, paper in PAPER.items():
        rows = by.get(camp, [])
        k, n = _objects(rows)
        lo, hi = wilson(k, n)
        out.append(
            [
                paper["title"],
                paper["setup"],
                _paper_pct(paper["sim"]),
                _paper_pct(paper["real"]),
                f"**{_pct(k / n)}**" if n else "not run",
                f"{_pct(lo)} – {_pct(hi)}" if n else "–",
                str(len(rows)),
                _mean_sd_str(_times(rows)),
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
        k, n = _objects(group)
        lo, hi = wilson(k, n)
        reasons = _reasons(group, top=1)
        table.append(
            [
                label,
                ", ".join(sorted({str(r.get("tree")) for r in group})),
                str(len(group)),
                f"{k}/{n}",
                _pct(k / n) if n else "–",
                f"{_pct(lo)} – {_pct(hi)}" if n else "–",
                _mean_sd_str(_times(group)),
                f"{reasons[0][0]} ({reasons[0][1]})" if reasons else "–",
            ]
        )
    k, n = _objects(rows)
    head = f"## Campaign {camp}\n\n{len(rows)} runs, {k} of {n} objects binned"
    if n:
        lo, hi = wilson(k, n)
        head += f" ({_pct(k / n)}, 95 % CI {_pct(lo)} – {_pct(hi)})"
    return (
        head
        + ".\n\n"
        + _table(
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
        _table(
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
            _table(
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
        _table(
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
    groups = _baseline_groups(base)
    trows = []
    for table in ("empty", "one object"):
        row = [table]
        for method in ("end-effector only", "skin"):
            t = _times(groups.get((table, method), []))
            row += [f"{PAPER_TIMES[(table, method)]:.0f} s", _mean_sd_str(t) if t else "not run"]
        trows.append(row)
    parts.append("Timings, mean of the runs (paper: real robot, 5 runs; ours: simulation):\n")
    parts.append(
        _table(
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
            f"{_pct(_rate(rows))} of {len(rows)} runs (paper, sim: 83.1 %). {covered} of 256 "
            f"positions run; {full} always succeeded, {zero} never.\n"
        )
        by_y = [
            [f"{y:.2f}", _pct(_rate([r for r in rows if _key(r["factors"].get("y")) == _key(y)]))]
            for y in GRID_Y
        ]
        parts.append("Success by distance from the robot base (row means):\n")
        parts.append(_table(["y (m)", "success"], by_y) + "\n")
        parts.append(_reasons_md(rows))
        figures.append("position_grid.png")
    if by.get("shapes"):
        rows = by["shapes"]
        plot_shapes(rows, d / "shapes.png")
        groups_s = _shape_groups(rows)
        header = ["object"] + [f"{r:+g}°" if r else "0°" for r in ROTATIONS] + ["all"]
        srows, trows = [], []
        for obj in OBJECTS:
            srow, trow = [obj], [obj]
            for rot in ROTATIONS:
                g = groups_s.get((obj, _key(rot)), [])
                srow.append(f"{_pct(_rate(g), 0)} ({len(g)})" if g else "")
                trow.append(_mean_sd_str(_times(g, True)) if g else "")
            allg = [r for r in rows if r.get("factors", {}).get("object") == obj]
            srow.append(_pct(_rate(allg)))
            trow.append(_mean_sd_str(_times(allg, True)))
            srows.append(srow)
            trows.append(trow)
        parts.append("## Shape variability\n")
        parts.append(
            f"![success and time per object and rotation](shapes.png)\n\n"
            f"{_pct(_rate(rows))} of {len(rows)} runs (paper: 75.7 % sim, 85.7 % real). "
            "Success per object and rotation (runs):\n"
        )
        parts.append(_table(header, srows) + "\n")
        parts.append("Mean rig time of the successful runs:\n")
        parts.append(_table(header, trows) + "\n")
        parts.append(_reasons_md(rows))
        figures.append("shapes.png")
    if by.get("clutter-2"):
        rows = by["clutter-2"]
        m = plot_pairs(rows, d / "clutter_pairs.png")
        parts.append("## Two objects\n")
        parts.append(
            f"![two-object pairs](clutter_pairs.png)\n\n{_pct(_rate(rows))} of the objects of "
            f"{len(rows)} runs binned (paper: 85.5 % sim, 89.0 % real). Rows: object at "
            f"{CLUTTER_POSITIONS[0]}, columns: object at {CLUTTER_POSITIONS[1]}:\n"
        )
        parts.append(
            _table(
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
            f"![three objects](clutter_triples.png)\n\n{_pct(_rate(rows))} of the objects of "
            f"{len(rows)} runs binned (paper: 81.5 % sim, 88.0 % real). Per object and position:\n"
        )
        parts.append(
            _table(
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
    if base:
        plot_baseline(base, d / "baseline.png")
        parts.append("## Baseline: skin against end-effector only\n")
        parts.append("![rig times](baseline.png)\n")
        parts.append(_reasons_md(base))
        figures.append("baseline.png")
    parts.append(_failed_runs_md(by, d))
    path = d / "report.md"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


#: At most this many failed runs per campaign are listed (and plotted) in the report.
FAILED_LISTED = 20


def _failed(r: dict) -> bool:
    return r.get("status") != "SUCCESS" or (r.get("success") is not None and r["success"] < 1.0)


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


def _failed_runs_md(by: dict[str, list[dict]], d: Path) -> str:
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
        failed = [r for r in sorted(by[camp], key=lambda r: str(r.get("run_id"))) if _failed(r)]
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
            reason = str(_reason_of(r) or "–").replace("|", "\\|")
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
            _table(["run", "configuration", "status", "binned", "reason", "plot"], rows)
            + (f"\n({more} more not listed)\n" if more > 0 else "\n")
        )
    if not any_failed:
        out.append("None.\n")
    return "\n".join(out)


def _reasons_md(rows: Sequence[dict]) -> str:
    reasons = _reasons(rows)
    if not reasons:
        return ""
    return (
        "Most frequent failure reasons:\n\n"
        + _table(["reason", "runs"], [[r.replace("|", "\\|"), str(c)] for r, c in reasons])
        + "\n"
    )


def _other_figures(by: dict[str, list[dict]]) -> str:
    single = by.get("shapes", []) + by.get("position-grid", [])
    attempts = [
        float(r["grasp_attempts"])
        for r in single
        if r.get("success") == 1.0 and isinstance(r.get("grasp_attempts"), int)
    ]
    ok_times = _times(single, only_success=True)
    shapes = by.get("shapes", [])
    t0 = _times(
        [
            r
            for r in shapes
            if _key(r["factors"].get("rotation", 0)) == 0 and r["factors"].get("object") != "can"
        ],
        True,
    )
    t45 = _times([r for r in shapes if abs(_key(r["factors"].get("rotation", 0))) == 45], True)
    base_one = _times(
        _baseline_groups(by.get("baseline", [])).get(("one object", "skin"), []), True
    )
    lo, hi = np.percentile(ok_times, [5, 95]) if ok_times else (math.nan, math.nan)
    rows = [
        [
            "grasp attempts per cleared object (one-object runs)",
            "2.2 ± 1.9 (sim), 1.2 ± 0.6 (real)",
            _mean_sd_str(attempts, unit="", digits=1),
        ],
        [
            "rig time of successful one-object runs, 5–95 %",
            "220–390 s (sim), 205–235 s (real)",
            f"{_num(lo)}–{_num(hi)} s" if ok_times else "–",
        ],
        [
            "one object cleared, mean",
            "218 s (real)",
            _mean_sd_str(base_one or _times(by.get("shapes", []), True)),
        ],
        [
            "time at 0° vs ±45° (block, windex, mustard, bleach)",
            "262 s vs 311 s (sim)",
            f"{_mean_sd_str(t0)} vs {_mean_sd_str(t45)}",
        ],
    ]
    return "Other figures:\n\n" + _table(["figure", "paper", "ours"], rows) + "\n"
