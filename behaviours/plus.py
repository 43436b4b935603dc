"""Beyond the paper: shape-aware F/T localization, ranked grasps, resumable descents, bookkeeping.

The paper's pipeline (behaviours.sweep / localize / grasp) finds an object
with the skin, takes two F/T contacts, intersects their rays and grasps along
the second one, then tries a fixed lattice. Two contacts say nothing about the
object's orientation or size, so rotated and boxy objects fail (the paper's
own limits). The behaviours here, used by ``trees/clear_table_plus.yaml``
(docs/plus.md):

* :class:`DescendRecorded` -- the paper's skin descent, plus a memory: every
  contact goes to a history, every descent that found nothing carves the pads'
  footprints into the free space, and a contact on a spot that already failed
  twice is skipped (the sweep moves on instead of searching it again blindly);
* the localization steps of :mod:`behaviours.probe_shape` (``localize_plus.yaml``)
  -- F/T search lines across the footprint, probe rounds converging on the
  running estimate, and a rectangle or circle fitted to them;
* the grasp steps of :mod:`behaviours.ranked_grasp` and :mod:`behaviours.grasp_checks`
  (``grasp_plus.yaml``) -- candidates along the fitted shape's axes, best
  gripper fit first, each checked by the closed jaw width before lifting;
* :class:`SetDownHeld` (:mod:`behaviours.recovery`) -- after a failed carry, what
  the jaws still hold is set down on the table and let go (a sweep that went on
  holding it would end there);
* :class:`RecordOutcome` -- books the object as binned (its outline becomes
  free space) or as failed at its place (so the skin will not send the arm
  back there more than ``max_failures`` times).

The behaviours live in :mod:`behaviours.run_memory`, :mod:`behaviours.probe_shape`
and :mod:`behaviours.ranked_grasp`; this module is the entry point that registers
them (and nothing else: import a behaviour from its own module). The memory is one
blackboard value (``plus_memory``, a :class:`~behaviours.run_memory.PlusMemory`) shared
by these behaviours; it is created fresh for each run.
"""

from __future__ import annotations

from behaviours.grasp_checks import BEHAVIOURS as _GRASP_CHECKS
from behaviours.probe_shape import BEHAVIOURS as _PROBE_STEPS
from behaviours.ranked_grasp import BEHAVIOURS as _GRASP_STEPS
from behaviours.recovery import SetDownHeld
from behaviours.run_memory import DescendRecorded, RecordOutcome

__all__ = ["BEHAVIOURS"]

BEHAVIOURS = [
    DescendRecorded,
    *_PROBE_STEPS,
    *_GRASP_STEPS,
    *_GRASP_CHECKS,
    RecordOutcome,
    SetDownHeld,
]
