"""``bt-blind plot RUN.jsonl``: a top-down picture of a run, from its tick log.

What the robot sensed and decided, drawn over the table: the contacting pad's
footprint, the scan lines it ran (green where the F/T stopped it), the F/T
contacts with their directions (``p1/v1``, ``p2/v2``, ...), the fitted
outlines and centre estimates, every grasp attempt (filled where it held),
the basket and the robot's base. In simulation the log also holds the
simulator's ground truth (``truth`` lines): the objects' true outlines at the
start (dotted), where the robot touched them (dashed) and at the end (solid),
so a failed run shows at a glance where the estimate and the object parted.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from bt_blind.events import EventKind
from bt_blind.ticklog import TickLog

__all__ = ["plot_run", "draw_run", "run_items"]

_COLOURS = {
    "footprint": "#4a90d9",
    "scan": "#9aa0a6",
    "scan_hit": "#2e9d4f",
    "contact": "#d93025",
    "estimate": "#a142f4",
    "grasp_ok": "#188038",
    "grasp_fail": "#e37400",
    "truth": "#202124",
}


def _events(log: TickLog) -> Iterable[dict[str, Any]]:
    for line in log.ticks:
        yield from line.get("events") or ()
    if log.end:
        yield from log.end.get("events") or ()


def run_items(log: TickLog) -> dict[str, list[dict[str, Any]]]:
    """What the plot draws, read from the log's events and truth lines (pure, for tests).

    Keys: ``footprints``, ``scans``, ``contacts``, ``shapes``, ``centres``,
    ``grasps`` (each with ``success`` from the result that followed, or None)
    and ``truth`` (the truth lines as logged).
    """
    out: dict[str, list[dict[str, Any]]] = {
        k: [] for k in ("footprints", "scans", "contacts", "shapes", "centres", "grasps")
    }
    for e in _events(log):
        kind, data = e.get("kind"), e.get("data") or {}
        if kind == EventKind.SKIN_CONTACT and data.get("footprint"):
            out["footprints"].append({"pad": data.get("pad"), "corners": data["footprint"]})
        elif kind == EventKind.SCAN and data.get("start") and data.get("end"):
            out["scans"].append(data)
        elif kind == EventKind.FT_CONTACT and data.get("p") is not None:
            out["contacts"].append(data)
        elif kind == EventKind.OBJECT_LOCALIZED:
            if isinstance(data.get("shape"), dict):
                out["shapes"].append(data["shape"])
                out["centres"].append({"center": data["shape"].get("center")})
            elif data.get("center") is not None:
                out["centres"].append({"center": data["center"]})
        elif kind == EventKind.GRASP_ATTEMPT and data.get("pose") is not None:
            out["grasps"].append(
                {"pose": data["pose"], "success": None, "index": data.get("index")}
            )
        elif (
            kind == EventKind.GRASP_RESULT
            and out["grasps"]
            and out["grasps"][-1]["success"] is None
        ):
            out["grasps"][-1]["success"] = bool(data.get("success"))
    out["truth"] = list(log.truth)
    return out


def _polygon(ax: Any, pts: Sequence[Sequence[float]], **kw: Any) -> None:
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon([(float(x), float(y)) for x, y, *_ in pts], closed=True, **kw))


def _shape_outline(shape: dict[str, Any]) -> list[tuple[float, float]]:
    """A fitted shape's outline: a circle (diameter ``length``) or a rectangle turned by ``yaw_deg``."""
    cx, cy = shape["center"]
    if shape.get("kind") == "circle":
        r = float(shape.get("length", 0.0)) / 2.0
        return [
            (cx + r * math.cos(2 * math.pi * k / 48), cy + r * math.sin(2 * math.pi * k / 48))
            for k in range(48)
        ]
    a = math.radians(float(shape.get("yaw_deg", 0.0)))
    hl, hw = float(shape.get("length", 0.0)) / 2.0, float(shape.get("width", 0.0)) / 2.0
    ux, uy, vx, vy = math.cos(a), math.sin(a), -math.sin(a), math.cos(a)
    return [
        (cx + sl * hl * ux + sw * hw * vx, cy + sl * hl * uy + sw * hw * vy)
        for sl, sw in ((1, 1), (-1, 1), (-1, -1), (1, -1))
    ]


def _title(log: TickLog) -> str:
    tree = (log.header.get("tree") or {}).get("name", "?")
    scene = log.header.get("scene")
    end = log.end or {}
    status = end.get("status", "no end line (the run was killed)")
    parts = [f"{tree}" + (f" on {scene}" if scene else ""), str(status)]
    if end.get("rig_time_s") is not None:
        parts.append(f"{float(end['rig_time_s']):.1f} s rig time")
    if end.get("objects_total") is not None:
        parts.append(f"{end.get('objects_in_bin')}/{end['objects_total']} binned")
    return ", ".join(parts)


def plot_run(log: TickLog, path: str | Path, *, dpi: int = 150) -> Path:
    """Draw the run of ``log`` as a PNG at ``path``; returns the path."""
    import matplotlib.pyplot as plt

    fig = draw_run(log, dpi=dpi)
    out = Path(path)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def draw_run(log: TickLog, *, dpi: int = 150) -> Any:
    """The matplotlib Figure of the run of ``log`` (what :func:`plot_run` saves): its axes
    hold one artist per footprint, scan, contact, estimate, grasp and true outline, so a
    test can check the marks against the log's data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Rectangle

    items = run_items(log)
    arena = (log.header.get("rig") or {}).get("arena") or {}
    fig, ax = plt.subplots(figsize=(7.5, 7.5), dpi=dpi)
    legend: list[Any] = []
    table = arena.get("table")
    if table:
        (x0, x1), (y0, y1) = table["x_range"], table["y_range"]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc="#f1f3f4", ec="#bdc1c6", lw=1))
    basket = arena.get("basket")
    if basket:
        (cx, cy), (w, h) = basket["center"], basket["inner"]
        ax.add_patch(
            Rectangle((cx - w / 2, cy - h / 2), w, h, fc="none", ec="#5f6368", lw=1.5, hatch="..")
        )
        ax.annotate("basket", (cx, cy + h / 2 + 0.01), ha="center", fontsize=7, color="#5f6368")
    radius = float(arena.get("base_radius", 0.095))
    ax.add_patch(Circle((0.0, 0.0), radius, fc="#dadce0", ec="#5f6368"))
    ax.annotate("base", (0.0, 0.0), ha="center", va="center", fontsize=7)

    for fp in items["footprints"]:
        _polygon(ax, fp["corners"], fc=_COLOURS["footprint"], ec=_COLOURS["footprint"], alpha=0.18)
        x, y = fp["corners"][0][:2]
        ax.annotate(str(fp.get("pad")), (x, y), fontsize=6, color=_COLOURS["footprint"])
    if items["footprints"]:
        legend.append(
            Rectangle((0, 0), 1, 1, fc=_COLOURS["footprint"], alpha=0.3, label="pad footprint")
        )
    for sc in items["scans"]:
        (xa, ya), (xb, yb) = sc["start"][:2], sc["end"][:2]
        colour = _COLOURS["scan_hit"] if sc.get("touched") else _COLOURS["scan"]
        ax.annotate(
            "", (xb, yb), (xa, ya), arrowprops={"arrowstyle": "->", "color": colour, "lw": 0.8}
        )
    if items["scans"]:
        legend.append(Line2D([], [], color=_COLOURS["scan"], lw=1, label="scan line"))
        legend.append(Line2D([], [], color=_COLOURS["scan_hit"], lw=1, label="scan, F/T stop"))
    for i, c in enumerate(items["contacts"], start=1):
        (px, py), v = c["p"][:2], c.get("v") or (0.0, 0.0)
        ax.plot(px, py, "o", ms=4, color=_COLOURS["contact"])
        ax.annotate(
            "",
            (px + 0.04 * v[0], py + 0.04 * v[1]),
            (px, py),
            arrowprops={"arrowstyle": "->", "color": _COLOURS["contact"], "lw": 1.2},
        )
        ax.annotate(
            f"p{i}",
            (px, py),
            xytext=(3, 3),
            textcoords="offset points",
            fontsize=7,
            color=_COLOURS["contact"],
        )
    if items["contacts"]:
        legend.append(
            Line2D(
                [], [], color=_COLOURS["contact"], marker="o", ms=4, lw=1, label="F/T contact, v"
            )
        )
    for shape in items["shapes"]:
        _polygon(ax, _shape_outline(shape), fc="none", ec=_COLOURS["estimate"], lw=1.2)
    if items["shapes"]:
        legend.append(Line2D([], [], color=_COLOURS["estimate"], lw=1.2, label="fitted outline"))
    for c in items["centres"]:
        if c.get("center") is not None:
            ax.plot(*c["center"][:2], "x", ms=8, mew=2, color=_COLOURS["estimate"])
    if items["centres"]:
        legend.append(
            Line2D(
                [],
                [],
                color=_COLOURS["estimate"],
                marker="x",
                ls="",
                mew=2,
                label="centre estimate",
            )
        )
    for n, g in enumerate(items["grasps"], start=1):
        colour = _COLOURS["grasp_ok"] if g["success"] else _COLOURS["grasp_fail"]
        x, y = g["pose"][:2]
        ax.plot(x, y, "^", ms=7, mfc=colour if g["success"] else "none", mec=colour, mew=1.5)
        ax.annotate(
            f"g{n}", (x, y), xytext=(4, -8), textcoords="offset points", fontsize=7, color=colour
        )
    if items["grasps"]:
        legend.append(
            Line2D([], [], color=_COLOURS["grasp_ok"], marker="^", ls="", label="grasp held")
        )
        legend.append(
            Line2D(
                [],
                [],
                color=_COLOURS["grasp_fail"],
                marker="^",
                ls="",
                mfc="none",
                label="grasp attempt, not held",
            )
        )
    styles = {"start": ":", "touched": "--", "end": "-"}
    drawn = set()
    for line in items["truth"]:
        why = line.get("why", "end")
        for obj in line.get("objects") or ():
            outline = obj.get("outline")
            if not outline:
                continue
            key = (why, obj.get("type"), tuple(map(tuple, outline)))
            if key in drawn:
                continue
            drawn.add(key)
            lw = 1.4 if why == "end" else 0.7
            _polygon(
                ax,
                outline,
                fc="none",
                ec=_COLOURS["truth"],
                ls=styles.get(why, "-"),
                lw=lw,
                alpha=1.0 if why == "end" else 0.6,
            )
            if why == "end":
                ax.annotate(
                    str(obj.get("type")),
                    obj["xy"],
                    ha="center",
                    va="center",
                    fontsize=6,
                    color=_COLOURS["truth"],
                )
    if items["truth"]:
        for why, label in (
            ("start", "true outline, start"),
            ("touched", "when touched"),
            ("end", "at the end"),
        ):
            legend.append(Line2D([], [], color=_COLOURS["truth"], ls=styles[why], label=label))

    ax.set_aspect("equal")
    ax.autoscale_view()
    if table:
        (x0, x1), (y0, y1) = table["x_range"], table["y_range"]
        ax.set_xlim(min(x0, -0.15) - 0.05, max(x1, 0.85) + 0.05)
        ax.set_ylim(min(y0, -0.15) - 0.05, y1 + 0.05)
    ax.set_xlabel("x (m, robot base frame)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(log), fontsize=9)
    ax.grid(True, lw=0.3, alpha=0.5)
    if legend:
        ax.legend(handles=legend, loc="upper left", fontsize=6, framealpha=0.9)
    return fig
