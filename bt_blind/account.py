"""The task's own account of a run, from what the robot itself sensed, and a tree's goal.

A clearing tree whose sweep completes has "succeeded" as a tree even when it found an
object and could not grasp it. The runner therefore checks the goal a tree file states
(``goal:``) on the robot's own account, built from the events the behaviours emit:

* ``touched``: skin contacts (``skin_contact``);
* ``localized``: objects localized (``object_localized``: a centre estimate or a fitted
  outline); a localization within ``same_object`` of an object still held open counts as
  that object found again, not a new one;
* ``grasped``: grasps that held (``grasp_result`` with ``success``);
* ``binned``: releases over the basket (``object_binned``); each closes the object
  localized last that is still open.

Nothing here reads the simulator's ground truth: the account is what a run on the real
robot can report too. The simulator's own count (``objects_in_bin``) stays beside it in
the result.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from enum import Enum
from typing import Any

from bt_blind.events import EventKind

__all__ = ["Goal", "Account", "account_of", "goal_problem", "GOAL_DOCS"]


class Goal(Enum):
    """What success means for a tree's task (its file's ``goal:``)."""

    TREE = "tree"
    ALL_LOCALIZED_BINNED = "all_localized_binned"
    ANY_LOCALIZED = "any_localized"


#: The goals a tree file may state, with what each means.
GOAL_DOCS = {
    Goal.TREE: "the root's own status (the default)",
    Goal.ALL_LOCALIZED_BINNED: "every object the robot localized ends in the basket",
    Goal.ANY_LOCALIZED: "the robot localized at least one object",
}


@dataclass
class Account:
    """What the robot itself knows of a run; ``open`` lists the (x, y) of localized, unbinned objects."""

    touched: int = 0
    localized: int = 0
    grasped: int = 0
    binned: int = 0
    open: list[tuple[float, float]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        d = asdict(self)
        d["open"] = [[round(x, 3), round(y, 3)] for x, y in self.open]
        return d


def _where(data: dict[str, Any]) -> tuple[float, float] | None:
    c = data.get("center")
    if c is None and isinstance(data.get("shape"), dict):
        c = data["shape"].get("center")
    try:
        return float(c[0]), float(c[1])
    except (TypeError, ValueError, IndexError):
        return None


def account_of(events: Iterable[Any], same_object: float = 0.10) -> Account:
    """The account of a run's events (objects with ``kind`` and ``data``, in order)."""
    a = Account()
    for e in events:
        if e.kind == EventKind.SKIN_CONTACT:
            a.touched += 1
        elif e.kind == EventKind.OBJECT_LOCALIZED:
            xy = _where(e.data) or (math.nan, math.nan)
            near = [i for i, o in enumerate(a.open) if math.dist(o, xy) <= same_object]
            if near:
                a.open[near[0]] = xy  # found again, perhaps moved
            else:
                a.localized += 1
                a.open.append(xy)
        elif e.kind == EventKind.GRASP_RESULT and e.data.get("success"):
            a.grasped += 1
        elif e.kind == EventKind.OBJECT_BINNED:
            a.binned += 1
            if a.open:
                a.open.pop()
    return a


def goal_problem(goal: Goal, account: Account) -> str | None:
    """Why a tree that ended SUCCESS did not reach its ``goal`` (None when it did)."""
    if goal is Goal.ALL_LOCALIZED_BINNED and account.open:
        n = len(account.open)
        where = ", ".join(f"({x:.2f}, {y:.2f})" for x, y in account.open)
        return (
            f"the tree ended but {n} of the {account.localized} object(s) it localized "
            f"did not end in the basket (at {where})"
        )
    if goal is Goal.ANY_LOCALIZED and account.localized == 0:
        return "the tree ended without localizing any object"
    return None
