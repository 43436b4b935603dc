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
* :class:`ProbeShapeFT` -- finds the object inside the footprint with F/T scan
  lines (centre line first, at most one object width apart), then probes it
  from several directions (converging on the running estimate) and fits a
  rectangle or circle (:mod:`behaviours.shape_fit`) with the F/T force
  direction as a surface-normal cue; writes the shape, its centre and height;
* :class:`RankedGrasp` -- lateral grasps along the fitted shape's principal
  axes, best gripper fit first; the jaw width after closing is compared with
  the fitted width across the jaws (a check before lifting, and a measurement
  that is reported);
* :class:`RecordOutcome` -- books the object as binned (its outline becomes
  free space) or as failed at its place (so the skin will not send the arm
  back there more than ``max_failures`` times).

The behaviours live in :mod:`behaviours.run_memory`, :mod:`behaviours.probe_shape`
and :mod:`behaviours.ranked_grasp`; this module is the entry point that registers
them. The memory is one blackboard value (``plus_memory``, a :class:`PlusMemory`)
shared by these behaviours; it is created fresh for each run.
"""

from __future__ import annotations

from behaviours.grasp_checks import BEHAVIOURS as _GRASP_CHECKS
from behaviours.grasp_plan import GraspSession
from behaviours.probe_plan import ProbeKind, ProbeSession
from behaviours.probe_shape import BEHAVIOURS as _PROBE_STEPS
from behaviours.ranked_grasp import BEHAVIOURS as _GRASP_STEPS
from behaviours.run_memory import (
    MEMORY_PORT,
    DescendRecorded,
    DescendRecordedParams,
    PlusMemory,
    RecordOutcome,
    RecordOutcomeParams,
    memory_of,
    shape_from_json,
    wrist_up,
)

__all__ = [
    "PlusMemory",
    "MEMORY_PORT",
    "memory_of",
    "shape_from_json",
    "wrist_up",
    "DescendRecordedParams",
    "DescendRecorded",
    "ProbeKind",
    "ProbeSession",
    "GraspSession",
    "RecordOutcomeParams",
    "RecordOutcome",
    "BEHAVIOURS",
]

BEHAVIOURS = [DescendRecorded, *_PROBE_STEPS, *_GRASP_STEPS, *_GRASP_CHECKS, RecordOutcome]
