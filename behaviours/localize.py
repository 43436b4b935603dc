"""Precise localization with the wrist F/T sensor: the paper's Alg. 1 and the centre estimate.

Paper, "Object Localization": Cartesian-linear end-effector scans inside the
contacting pad's (inflated) footprint, the probe pointing down at the height
of the pad's lowest point, from the rear-left corner towards the robot base,
lines spaced by the gripper's effective width; on an F/T contact ``p1`` and
``v1`` are recorded, then an orthogonal scan gives ``p2`` and ``v2`` (or ``p1``
is discarded and scanning continues). "Grasping": the centre is the
intersection of the rays ``p_n + s v_n``; the grasp height is the pad's
minimum height.
"""

from dataclasses import dataclass

import numpy as np

from behaviours import geometry as geo
from behaviours.scan_line import BEHAVIOURS as SCAN_LINE
from behaviours.scan_line import SCAN_PORT, ScanHeightParams, ScanLineParams, ScanProgress
from behaviours.scan_steps import BEHAVIOURS as SCAN_STEPS
from behaviours.scan_steps import (
    BackOffFromContactParams,
    NextScanLineParams,
    OrthogonalResult,
    PlanOrthogonalScan,
    PlanOrthogonalScanParams,
    PlanScanLines,
    PlanScanLinesParams,
    ScanResult,
)
from bt_blind.behaviour import BlindBehaviour, Port, Status, StepTree, param, param_of
from bt_blind.events import EventKind
from hardware.interfaces import Footprint

__all__ = [
    "LinearScanFT",
    "OrthogonalProbe",
    "EstimateCenter",
    "WorkspaceArea",
    "ScanExhausted",
    "BEHAVIOURS",
    "ScanSettings",
]


@dataclass(frozen=True)
class ScanSettings:
    """Parameters shared by the two F/T scans (Alg. 1's ScanWithContactDetection), each
    passed on to the step that uses it (:mod:`behaviours.scan_steps`)."""

    spacing: float | None = param_of(ScanHeightParams, "spacing")
    scan_speed: float = param_of(ScanLineParams, "scan_speed")
    scan_accel: float = param_of(ScanLineParams, "scan_accel")
    transit_speed: float = param_of(ScanLineParams, "transit_speed")
    transit_accel: float = param_of(ScanLineParams, "transit_accel")
    force_threshold: float = param_of(ScanLineParams, "force_threshold")
    landing_threshold: float = param_of(ScanLineParams, "landing_threshold")
    probe_drop: float = param_of(ScanHeightParams, "probe_drop")
    min_clearance: float = param_of(ScanHeightParams, "min_clearance")
    max_probe_height: float | None = param_of(ScanHeightParams, "max_probe_height")
    jaws_across: bool = param_of(ScanLineParams, "jaws_across")
    transit_clearance: float = param_of(ScanHeightParams, "transit_clearance")
    top_clearance: float = param_of(ScanHeightParams, "top_clearance")
    settle: float = param_of(ScanLineParams, "settle")
    close_jaws: bool = param_of(ScanLineParams, "close_jaws")


@dataclass(frozen=True)
class LinearScanParams(ScanSettings):
    """Parameters of :class:`LinearScanFT`."""

    start_margin: float = param_of(PlanScanLinesParams, "start_margin")
    landing_backoff: float = param_of(NextScanLineParams, "landing_backoff")
    max_backoffs: int = param_of(NextScanLineParams, "max_backoffs")
    end_margin: float = param_of(PlanScanLinesParams, "end_margin")


class LinearScanFT(StepTree):
    """Alg. 1's scan lines inside the footprint; SUCCESS with ``p1``, ``v1`` on an F/T contact.

    Implements lines 1-3 and 11 of the paper's Alg. 1 (GetStartEnd,
    InsideArea, ScanWithContactDetection): from the rear-left corner of the
    rectangle towards the robot base, probe pointing down at the pad's lowest
    height (``probe_drop`` lower), successive lines ``w`` apart. The progress
    (``scan_state``) is kept per footprint: ticked again after a failed
    orthogonal probe, it resumes with the next line (Alg. 1 would repeat the
    same line, which meets the same contact again). FAILURE ("no F/T contact")
    once the rightmost line is done. A line that cannot be reached, or whose
    descent lands on something (after ``max_backoffs`` restarts further back),
    is skipped. Made of steps: ``trees/steps/linear_scan_ft.yaml``.
    """

    NAME = "LinearScanFT"
    Params = LinearScanParams
    NEEDS = ("arm", "ft")
    STEPS = "steps/linear_scan_ft"
    INPUTS = PlanScanLines.INPUTS
    OUTPUTS = {**ScanResult.OUTPUTS, "scan_state": SCAN_PORT}


@dataclass(frozen=True)
class OrthogonalProbeParams(ScanSettings):
    """Parameters of :class:`OrthogonalProbe`."""

    depth: float = param_of(PlanOrthogonalScanParams, "depth")
    probe_half_depth: float = param_of(PlanOrthogonalScanParams, "probe_half_depth")
    side_clearance: float | None = param_of(PlanOrthogonalScanParams, "side_clearance")
    backoff: float = param_of(BackOffFromContactParams, "backoff")


class OrthogonalProbe(StepTree):
    """The orthogonal scan towards ``p1`` (Alg. 1 lines 5-6); SUCCESS with ``p2``, ``v2``.

    Backs off from ``p1``, then starts beside it (on the previous, free scan
    line), ``depth`` in front of the contact, and scans at the probe height
    orthogonally to ``v1``. FAILURE when nothing is met: Alg. 1 then discards
    ``p1`` and line scanning goes on. Made of steps: ``trees/steps/orthogonal_probe.yaml``.
    """

    NAME = "OrthogonalProbe"
    Params = OrthogonalProbeParams
    NEEDS = ("arm", "ft")
    STEPS = "steps/orthogonal_probe"
    INPUTS = PlanOrthogonalScan.INPUTS
    OUTPUTS = OrthogonalResult.OUTPUTS


@dataclass(frozen=True)
class EstimateCenterParams:
    """Parameters of :class:`EstimateCenter`."""

    min_angle_deg: float = param(10.0, "Rays closer to parallel than this give no centre (deg).")
    grasp_drop: float = param(
        0.03, "Grasp this far below the pad's lowest point (m), to hold the object's body."
    )
    min_clearance: float = param(0.03, "Never grasp lower than this above the table (m).")
    max_grasp_height: float | None = param(
        0.10,
        "Never grasp higher than this above the table (m; None: the pad's height only). A "
        "forearm pad meets a 20 cm block 2 cm below its top; the jaws closing there hold "
        "too little of it, lower they hold the body near its centre of mass.",
    )
    min_past_p2: float | None = param(
        0.055,
        "The centre lies at least this far past p2 along v2 (m): the probe's front half-width "
        "(3 cm) plus the smallest object's half-width; a first contact on a scan line beside "
        "the object (the probe's side grazing it) otherwise puts the centre short of the "
        "object. None: the rays' intersection only.",
    )


class EstimateCenter(BlindBehaviour):
    """The object's centre as the intersection of the rays ``p1 + s v1`` and ``p2 + s v2``.

    Paper, "Grasping": ``c = r1 ∩ r2`` in the table plane; the grasp height is
    the contacting pad's minimum height (``grasp_drop`` lower, not below
    ``min_clearance``). Writes ``center``, ``grasp_z`` and ``approach`` (= v2,
    the initial grasp's approach). (Near-)parallel rays: FAILURE with a reason.
    """

    NAME = "EstimateCenter"
    Params = EstimateCenterParams
    INPUTS = {
        "p1": Port("Point2", "First contact (x, y)."),
        "v1": Port("Vector2", "First scan direction."),
        "p2": Port("Point2", "Orthogonal contact (x, y)."),
        "v2": Port("Vector2", "Orthogonal scan direction."),
        "min_z": Port("float", "The contacting pad's lowest height (m)."),
    }
    OUTPUTS = {
        "center": Port("Point2", "Estimated object centre (x, y)."),
        "grasp_z": Port("float", "Grasp height (m)."),
        "approach": Port("Vector2", "Initial grasp approach direction (v2)."),
    }

    def update(self) -> Status:
        """Compute and write the estimate (one tick)."""
        try:
            p1, v1 = self.read("p1"), self.read("v1")
            p2, v2 = self.read("p2"), self.read("v2")
            min_z = float(self.read("min_z"))
        except KeyError as e:
            return self.fail(f"centre estimate needs {e.args[0]} on the blackboard")
        try:
            c = geo.ray_intersection(p1, v1, p2, v2, min_angle_deg=self.params.min_angle_deg)
        except ValueError as e:
            return self.fail(f"cannot estimate the centre: {e}")
        if c is None:
            return self.fail("contact rays are (nearly) parallel: no centre estimate")
        m = self.params.min_past_p2
        if m is not None:
            d2 = geo.unit(v2)
            past = float((np.asarray(c, dtype=float) - geo.as_xy(p2)) @ d2)
            if past < m:
                c = np.asarray(c, dtype=float) + d2 * (m - past)
        floor = 0.0
        if self.rig is not None:
            floor = self.rig.workspace.table_z
        z = min_z - self.params.grasp_drop
        if self.params.max_grasp_height is not None:
            z = min(z, floor + self.params.max_grasp_height)
        z = max(z, floor + self.params.min_clearance)
        self.write("center", np.asarray(c, dtype=float))
        self.write("grasp_z", float(z))
        self.write("approach", geo.unit(v2))
        self.emit(
            EventKind.OBJECT_LOCALIZED,
            f"centre estimate ({c[0]:.3f}, {c[1]:.3f}), grasp z {z:.3f}",
            center=c,
            z=z,
        )
        self.feedback_message = "centre estimated"
        return Status.SUCCESS


@dataclass(frozen=True)
class WorkspaceAreaParams:
    """Parameters of :class:`WorkspaceArea`."""

    min_z: float = param(
        0.14, "Height the probe works from (m): the scans run probe_drop below it."
    )
    margin: float = param(0.0, "Grow (or, negative, shrink) the workspace rectangle by this (m).")


class WorkspaceArea(BlindBehaviour):
    """The whole table as the area to scan: the paper's end-effector-only baseline.

    Paper, "Baseline Method": without skin, the precise localization's scan
    covers the entire table. Writes a ``footprint`` of the workspace's x and
    y ranges (pad name ``workspace``) and ``min_z``, which LinearScanFT takes as
    it takes a pad's footprint.
    """

    NAME = "WorkspaceArea"
    Params = WorkspaceAreaParams
    OUTPUTS = {
        "footprint": Port("Footprint", "The workspace rectangle."),
        "min_z": Port("float", "The probe reference height (m)."),
    }

    def update(self) -> Status:
        """Write the rectangle (one tick)."""
        ws = self.rig.workspace
        r = geo.Rect(ws.x_range[0], ws.x_range[1], ws.y_range[0], ws.y_range[1])
        r = r.inflate(self.params.margin)
        self.write("footprint", Footprint("workspace", r.corners(), float(self.params.min_z)))
        self.write("min_z", float(self.params.min_z))
        return Status.SUCCESS


class ScanExhausted(BlindBehaviour):
    """SUCCESS when LinearScanFT has done every line of its area, FAILURE otherwise.

    Ends the baseline's loop the way SweepDone ends the skin sweep: the run
    succeeds because the area was fully scanned, not because something failed.
    """

    NAME = "ScanExhausted"
    INPUTS = {"scan_state": Port("ScanProgress", "LinearScanFT's progress.")}

    def update(self) -> Status:
        """Read the progress."""
        st = self.read("scan_state", None)
        if isinstance(st, ScanProgress) and st.done:
            self.feedback_message = "every scan line done"
            return Status.SUCCESS
        return self.fail("the scan loop stopped before the last line")


BEHAVIOURS = [
    LinearScanFT,
    OrthogonalProbe,
    *SCAN_LINE,
    *SCAN_STEPS,
    EstimateCenter,
    WorkspaceArea,
    ScanExhausted,
]
