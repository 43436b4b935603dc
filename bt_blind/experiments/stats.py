"""The report's numbers: the paper's figures, success rates with Wilson intervals, rig times,
and how they are written in markdown.

Success is the fraction of objects that ended in the basket (the paper's
definition for multi-object runs; 0 or 1 for one object); intervals are Wilson
95 % intervals over objects; times are rig seconds.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from enum import Enum
from typing import Any

import numpy as np

from bt_blind.status import RunStatus

__all__ = [
    "PAPER",
    "PAPER_TIMES",
    "PAPER_OTHER",
    "wilson",
    "objects_binned",
    "success_rate",
    "rig_times",
    "mean_sd",
    "pct",
    "num",
    "mean_sd_str",
    "paper_pct",
    "md_table",
    "reason_of",
    "run_failed",
    "LeftBehind",
    "left_behind",
    "left_behind_counts",
]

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


def wilson(k: float, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n (as fractions); (nan, nan) for n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def objects_binned(rows: Iterable[dict]) -> tuple[int, int]:
    """(objects binned, objects total) over rows that had objects."""
    k = n = 0
    for r in rows:
        t, b = r.get("objects_total"), r.get("objects_in_bin")
        if isinstance(t, int) and t > 0 and isinstance(b, int):
            n += t
            k += b
    return k, n


def success_rate(rows: Iterable[dict]) -> float:
    """Objects binned over objects placed (nan without objects)."""
    k, n = objects_binned(rows)
    return k / n if n else math.nan


def rig_times(rows: Iterable[dict], only_success: bool = False) -> list[float]:
    """The runs' rig times (s), of the successful runs only if asked."""
    out = []
    for r in rows:
        if only_success and r.get("success") != 1.0:
            continue
        t = r.get("rig_time_s")
        if isinstance(t, (int, float)):
            out.append(float(t))
    return out


def mean_sd(xs: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (nan, nan for none)."""
    if not xs:
        return (math.nan, math.nan)
    a = np.asarray(xs, dtype=float)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0


def pct(x: float | None, digits: int = 1) -> str:
    """A fraction as a percentage, or a dash."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{100 * x:.{digits}f} %"


def num(x: float | None, unit: str = "", digits: int = 0) -> str:
    """A number with its unit, or a dash."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{digits}f}{unit}"


def mean_sd_str(xs: Sequence[float], unit: str = " s", digits: int = 0) -> str:
    """``mean ± sd unit``, or a dash."""
    m, s = mean_sd(xs)
    if math.isnan(m):
        return "–"
    return f"{m:.{digits}f} ± {s:.{digits}f}{unit}"


def paper_pct(v: float | None) -> str:
    """A percentage from the paper, or a dash."""
    return "–" if v is None else f"{v:.1f} %"


def md_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def reason_of(r: dict) -> str | None:
    """A run's failure reason; for a tree that ended but left objects behind, says so."""
    if r.get("reason"):
        return str(r["reason"])
    if r.get("success") is not None and r["success"] < 1.0:
        return f"tree ended {r.get('status')} with object(s) not binned"
    return None


def run_failed(r: dict) -> bool:
    """Whether a run did not bin every object (or its tree did not succeed)."""
    return r.get("status") != RunStatus.SUCCESS or (
        r.get("success") is not None and r["success"] < 1.0
    )


class LeftBehind(Enum):
    """What became of an object a run did not bin (from its final pose in the simulation)."""

    TIPPED = "tipped over"
    SLID = "slid"
    IN_PLACE = "in place"
    OFF_TABLE = "off the table"


#: Tilt from upright past which an object counts as fallen over (deg).
TIPPED_DEG = 30.0
#: Distance from its placement past which an upright object counts as slid (m).
SLID_M = 0.02


def left_behind(obj: dict) -> LeftBehind | None:
    """Classify one object row of a result (``objects[i]``); None if binned or no final pose.

    The paper reports that on the real robot objects usually fell over after a
    failed grasp; this is the figure that checks whether ours do.
    """
    final = obj.get("final")
    if obj.get("in_bin") or not isinstance(final, dict) or "tilt_deg" not in final:
        return None
    if final.get("z", 0.0) < 0.0:
        return LeftBehind.OFF_TABLE
    if final["tilt_deg"] > TIPPED_DEG:
        return LeftBehind.TIPPED
    moved = math.dist(obj.get("xy", final["xy"]), final.get("xy", obj.get("xy")))
    return LeftBehind.SLID if moved > SLID_M else LeftBehind.IN_PLACE


def left_behind_counts(rows: Iterable[dict]) -> Counter[LeftBehind]:
    """How many left-behind objects of these runs were tipped, slid, in place or off the table."""
    out: Counter[LeftBehind] = Counter()
    for r in rows:
        for obj in r.get("objects") or []:
            kind = left_behind(obj)
            if kind is not None:
                out[kind] += 1
    return out
