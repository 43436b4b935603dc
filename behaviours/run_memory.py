"""The plus strategy's run memory, and the behaviours that write it: descents and outcomes.

The memory is one blackboard value (``plus_memory``, a :class:`PlusMemory`)
shared by the behaviours of ``trees/clear_table_plus.yaml`` and created fresh
for each run (docs/plus.md):

* :class:`DescendRecorded` -- the paper's skin descent, plus a memory: every
  contact goes to a history, every descent that found nothing carves the pads'
  footprints into the free space, and a contact on a spot that already failed
  twice is skipped (the sweep moves on instead of searching it again blindly);
* :class:`RecordOutcome` -- books the object as binned (its outline becomes
  free space) or as failed at its place (so the skin will not send the arm
  back there more than ``max_failures`` times).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours import shape_fit as sf
from behaviours.free_space import FreeSpace
from behaviours.sweep import SWEEP_PORT, DescendParams, DescendUntilSkinContact, SweepProgress
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Footprint

__all__ = [
    "PlusMemory",
    "MEMORY_PORT",
    "memory_of",
    "shape_from_json",
    "wrist_up",
    "DescendRecordedParams",
    "DescendRecorded",
    "RecordOutcomeParams",
    "RecordOutcome",
]


@dataclass
class PlusMemory:
    """What the robot has learnt about the table during one run.

    ``free``: regions known empty; ``contacts``: every skin contact (pad, rect,
    time); ``binned``: fitted outlines of the objects put in the basket;
    ``failed``: places where localization or grasping failed, with counts.
    """

    free: FreeSpace = field(default_factory=FreeSpace)
    contacts: list[dict[str, Any]] = field(default_factory=list)
    binned: list[dict[str, Any]] = field(default_factory=list)
    failed: list[dict[str, Any]] = field(default_factory=list)
    skipped: int = 0
    home_quat: tuple[float, float, float, float] | None = None

    def failures_near(self, rect: geo.Rect, radius: float = 0.0) -> dict[str, Any] | None:
        """The failure record whose place lies inside ``rect`` (grown by ``radius``), if any."""
        grown = rect.inflate(radius)
        for rec in self.failed:
            if grown.contains(rec["xy"]):
                return rec
        return None


#: The JSON form of a fitted shape, read back (kept here for the trees and tests that use it).
shape_from_json = sf.shape_from_json


def wrist_up(q: Any, min_cos: float = 0.3) -> bool:
    """Whether a UR arm's wrist 1 sits above the tool in a lateral (horizontal-tool) pose.

    Joints 2-4 of a UR arm are parallel; the wrist's offset to the tool turns
    with their sum, so ``cos(q2 + q3 + q4) > 0`` is the wrist-up branch (the
    one whose links stay above a lateral tool near the table).
    """
    a = np.asarray(q, dtype=float)
    return math.cos(float(a[1] + a[2] + a[3])) > min_cos


def memory_of(behaviour: BlindBehaviour) -> PlusMemory:
    """The run's :class:`PlusMemory` on the behaviour's ``plus_memory`` port (created if absent).

    The runner unsets a tree's blackboard keys before each run, so every run
    starts with an empty memory.
    """
    mem = behaviour.read("plus_memory", None)
    if not isinstance(mem, PlusMemory):
        mem = PlusMemory()
        behaviour.write("plus_memory", mem)
    return mem


MEMORY_PORT = Port("any", "The run's memory (PlusMemory: free space, contacts, outcomes).")


# --------------------------------------------------------------------------- descent


@dataclass(frozen=True)
class DescendRecordedParams(DescendParams):
    """Parameters of :class:`DescendRecorded`: those of DescendUntilSkinContact, and more."""

    max_failures: int = param(
        2, "A contact on a place where this many attempts failed is skipped (FAILURE)."
    )
    max_per_position: int = param(4, "Objects handled at most per sweep position.")


class DescendRecorded(DescendUntilSkinContact):
    """The skin descent of the rough scan, with a memory of contacts and free space.

    The descent itself is :class:`~behaviours.sweep.DescendUntilSkinContact`
    (the paper's). In addition: a descent that reaches the safety height
    carves the footprints of the pads over the table into the free space (no
    object taller than the safety height stands there); a contact is appended
    to the history; and a contact whose footprint holds a place where
    ``max_failures`` attempts already failed is refused (FAILURE, "known
    failure"), as is a contact after ``max_per_position`` objects handled at one
    sweep position, so a loop that resumes the descent at the same position
    (``trees/clear_table_plus.yaml``) always ends.
    """

    NAME = "DescendRecorded"
    Params = DescendRecordedParams
    INPUTS = {"sweep_state": SWEEP_PORT}
    OUTPUTS = {**DescendUntilSkinContact.OUTPUTS, "plus_memory": MEMORY_PORT}

    def on_guarded(self) -> Status:
        """Contact: as the paper's, then the bookkeeping checks; no contact: carve free space."""
        status = super().on_guarded()
        mem = memory_of(self)
        if status != Status.SUCCESS:
            self._carve(mem)
            return status
        fp = self.read("footprint")
        rect = geo.Rect.from_corners(fp.corners)
        st = self.read("sweep_state", None)
        pos = st.index if isinstance(st, SweepProgress) else None
        here = [c for c in mem.contacts if c.get("position") == pos and pos is not None]
        mem.contacts.append(
            {"t": self.now(), "pad": fp.pad, "rect": rect, "min_z": fp.min_z, "position": pos}
        )
        rec = mem.failures_near(rect)
        if rec is not None and rec["count"] >= self.params.max_failures:
            mem.skipped += 1
            return self.fail(
                f"contact at a place where {rec['count']} attempts failed: skipped",
                xy=list(rec["xy"]),
            )
        if len(here) >= self.params.max_per_position:
            return self.fail(f"{len(here)} contacts at this sweep position already: moving on")
        return status

    def on_done(self) -> Status:
        """Lowest posture reached without a contact: carve the free space, FAILURE."""
        self._carve(memory_of(self))
        return super().on_done()

    def _carve(self, mem: PlusMemory) -> None:
        skin = self.rig.skin
        for pad in skin.pads():
            fp = skin.footprint(pad.name)
            if all(self.area.contains(c) for c in fp.corners) and fp.min_z <= self.floor + 0.03:
                mem.free.carve(np.asarray(fp.corners, dtype=float))


# --------------------------------------------------------------------------- bookkeeping


@dataclass(frozen=True)
class RecordOutcomeParams:
    """Parameters of :class:`RecordOutcome`."""

    outcome: str = param("binned", "binned (the object went to the basket) or failed.")


class RecordOutcome(BlindBehaviour):
    """Book the handled object: binned (its outline becomes free space) or failed at its place.

    Always SUCCESS. ``failed`` places are counted; the skin descent refuses a
    contact on a place that failed ``max_failures`` times (DescendRecorded).
    The place is the fitted centre when there is one from this contact, else
    the footprint's centre.
    """

    NAME = "RecordOutcome"
    Params = RecordOutcomeParams
    INPUTS = {
        "shape": Port("FittedOutline", "The fitted outline, if the localization got one."),
        "footprint": Port("Footprint", "The skin contact's footprint."),
    }
    OUTPUTS = {"plus_memory": MEMORY_PORT}

    def update(self) -> Status:
        """Update the memory (one tick)."""
        mem = memory_of(self)
        fp = self.read("footprint", None)
        value = self.read("shape", None)
        outline = sf.as_outline(value) if value is not None else None
        rect = geo.Rect.from_corners(fp.corners) if isinstance(fp, Footprint) else None
        xy = None
        if outline is not None and (rect is None or rect.contains(outline.shape.center)):
            xy = tuple(float(v) for v in outline.shape.center)
        elif rect is not None:
            xy = tuple(float(v) for v in rect.center)
        if xy is None:
            return Status.SUCCESS
        if self.params.outcome == "binned":
            mem.binned.append({"xy": xy, "shape": outline, "t": self.now()})
            if outline is not None:
                mem.free.carve(outline.shape.polygon())
            self.feedback_message = "booked as binned"
            return Status.SUCCESS
        rec = None
        for r in mem.failed:
            if math.dist(r["xy"], xy) < 0.08:
                rec = r
                break
        if rec is None:
            rec = {"xy": xy, "count": 0}
            mem.failed.append(rec)
        rec["count"] += 1
        self.emit(
            EventKind.INFO,
            f"attempt failed at ({xy[0]:.3f}, {xy[1]:.3f}), {rec['count']} time(s)",
            xy=list(xy),
            count=rec["count"],
        )
        self.feedback_message = f"booked as failed ({rec['count']})"
        return Status.SUCCESS
