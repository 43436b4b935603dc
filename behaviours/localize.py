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
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours.legs import Leg, LegOutcome, LegRole, LegRunner, action_leg
from behaviours.motion import DrivesArm
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Footprint, Pose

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
    """Parameters shared by the two F/T scans (Alg. 1's ScanWithContactDetection)."""

    spacing: float | None = param(
        None, "Line spacing w (m); default the gripper's effective width (Alg. 1's w)."
    )
    scan_speed: float = param(
        0.08, "Scan speed (m/s): slow, so the F/T contact stops the arm before the object moves."
    )
    scan_accel: float = param(0.5, "Scan acceleration (m/s^2).")
    transit_speed: float = param(0.3, "Speed between scan lines, above the object (m/s).")
    transit_accel: float = param(1.0, "Acceleration between scan lines (m/s^2).")
    force_threshold: float = param(3.0, "Lateral force (N) above which the F/T reports contact.")
    landing_threshold: float = param(
        6.0, "Force (N) that aborts the descent to the probe height (landed on something)."
    )
    probe_drop: float = param(
        0.02, "Probe this far below the pad's lowest point (m), to meet the object's side."
    )
    min_clearance: float = param(0.02, "Never probe lower than this above the table (m).")
    max_probe_height: float | None = param(
        0.06,
        "Never probe higher than this above the table (m; None: Alg. 1's pad height only). A "
        "push low on a tall, narrow object slides it instead of toppling it, and the fingers, "
        "not the wider gripper body above them, meet it.",
    )
    jaws_across: bool = param(
        True,
        "Probe with the jaw axis across the scan direction: the closed fingers then lead the "
        "gripper body (with the jaws along it, the body's long side juts ahead of the fingers "
        "and meets tall objects high up).",
    )
    transit_clearance: float = param(
        0.06, "Move between lines this far above the pad's lowest point (m)."
    )
    top_clearance: float = param(
        0.03,
        "And this far above the pad's highest point at contact (m): the touched object is no "
        "taller, so the moves between lines pass over it instead of knocking it over.",
    )
    settle: float = param(0.1, "Rig seconds at rest before zeroing the F/T sensor.")
    close_jaws: bool = param(
        True, "Close the jaws before scanning: the finger pair is then a compact probe."
    )


def _lateral_contact(rig: Any, threshold: float) -> bool:
    # every reading of the cycle: the can's push stands above the threshold only briefly
    return any(w.lateral_force > threshold for w in rig.ft.samples())


def _any_contact(rig: Any, threshold: float) -> bool:
    return any(w.force_magnitude > threshold for w in rig.ft.samples())


class _ScanBehaviour(DrivesArm):
    """Shared machinery: probe height, spacing and the legs of one guarded scan line."""

    NEEDS = ("arm", "ft")

    def spacing(self) -> float:
        """Alg. 1's w: the parameter, else the gripper's effective width."""
        p = self.params
        if p.spacing is not None:
            return float(p.spacing)
        g = self.rig.gripper
        return float(getattr(g, "effective_width", 0.1)) if g is not None else 0.1

    def heights(self, min_z: float, max_z: float | None = None) -> tuple[float, float]:
        """Probe and transit heights for a pad whose lowest (highest) point is ``min_z`` (``max_z``).

        The probe runs ``probe_drop`` below the lowest point (Alg. 1). A tilted
        pad can touch an object's top well above its lowest point, so the
        transit between lines also clears the pad's highest point when known.
        """
        p = self.params
        floor = self.rig.workspace.table_z + p.min_clearance
        probe = min_z - p.probe_drop
        if p.max_probe_height is not None:
            probe = min(probe, self.rig.workspace.table_z + p.max_probe_height)
        probe = max(probe, floor)
        transit = max(min_z + p.transit_clearance, probe + 0.03)
        if max_z is not None:
            transit = max(transit, float(max_z) + p.top_clearance)
        return probe, transit

    def line_legs(self, line: geo.ScanLine, probe_z: float, transit_z: float) -> list[Leg]:
        """Up to transit height, over S, zero the F/T, down to the probe height, scan S -> G."""
        p = self.params
        here = self.rig.arm.tcp_pose()
        q = tuple(float(v) for v in geo.probe_down_quat(line.direction, p.jaws_across))
        top = max(transit_z, float(here.xyz[2]))
        s, g = line.s, line.g
        legs: list[Leg] = []
        if here.xyz[2] < transit_z - 1e-3:
            legs.append(
                Leg(
                    here.with_position((here.xyz[0], here.xyz[1], transit_z)),
                    p.transit_speed,
                    p.transit_accel,
                    label="rise",
                )
            )
        grip = self.rig.gripper
        if p.close_jaws and grip is not None and grip.state().width > 0.005:
            legs.append(
                action_leg(
                    lambda: grip.move(0.0, 40.0),
                    "close jaws",
                    until=lambda: not grip.state().busy,
                    dwell=0.05,
                )
            )
        legs += [
            Leg(
                Pose((s[0], s[1], top), q), p.transit_speed, p.transit_accel, label="to scan start"
            ),
            action_leg(None, "settle", dwell=p.settle),
            action_leg(self.rig.ft.zero, "zero F/T"),
            Leg(
                Pose((s[0], s[1], probe_z), q),
                p.transit_speed,
                p.transit_accel,
                guard=lambda: _any_contact(self.rig, p.landing_threshold),
                label="down to probe height",
                role=LegRole.PROBE_DOWN,
            ),
            Leg(
                Pose((g[0], g[1], probe_z), q),
                p.scan_speed,
                p.scan_accel,
                guard=lambda: _lateral_contact(self.rig, p.force_threshold),
                label="scan",
                role=LegRole.SCAN,
            ),
        ]
        return legs


@dataclass(frozen=True)
class LinearScanParams(ScanSettings):
    """Parameters of :class:`LinearScanFT`."""

    start_margin: float = param(0.04, "Start each line this far behind the rectangle (m).")
    landing_backoff: float = param(
        0.08, "A line whose descent lands on something restarts this much further back (m)."
    )
    max_backoffs: int = param(2, "How often one line may be restarted further back.")
    end_margin: float = param(0.0, "Run each line this far past the rectangle's front (m).")


class LinearScanFT(_ScanBehaviour):
    """Alg. 1's scan lines inside the footprint; SUCCESS with ``p1``, ``v1`` on an F/T contact.

    Implements lines 1-3 and 11 of the paper's Alg. 1 (GetStartEnd,
    InsideArea, ScanWithContactDetection): from the rear-left corner of the
    rectangle towards the robot base, probe pointing down at the pad's lowest
    height (``probe_drop`` lower), successive lines ``w`` apart. The progress
    (``scan_state``) is kept per footprint: ticked again after a failed
    orthogonal probe, it resumes with the next line (Alg. 1 would repeat the
    same line, which meets the same contact again). FAILURE ("no F/T contact")
    once the rightmost line is done. A line that cannot be reached, or whose
    descent lands on something, is skipped.
    """

    NAME = "LinearScanFT"
    Params = LinearScanParams
    INPUTS = {"footprint": Port("Footprint", "The contacting pad's inflated footprint.")}
    OUTPUTS = {
        "p1": Port("Point2", "TCP (x, y) at the first contact."),
        "v1": Port("Vector2", "Scan direction at the first contact."),
        "probe_z": Port("float", "Height the probe scanned at (m)."),
        "scan_line": Port("any", "The scan line of the contact (for the orthogonal probe)."),
        "scan_state": Port("any", "Progress per footprint: which line comes next."),
    }

    def initialise(self) -> None:
        """Resume (or start) the footprint's line sequence."""
        self.runner: LegRunner | None = None
        self.error: str | None = None
        self.skipped: list[str] = []
        fp = self.read("footprint", None)
        if not isinstance(fp, Footprint):
            self.error = "no footprint to scan (the rough scan found no contact)"
            return
        self.fp = fp
        ws = self.rig.workspace
        rect = geo.Rect.from_corners(fp.corners)
        # Objects stand on the table: scan no nearer the base than its y range.
        clipped = rect.clip(
            (ws.x_range[0] - 0.05, ws.x_range[1] + 0.05), (ws.y_range[0], ws.y_range[1] + 0.1)
        )
        if clipped is None:
            self.error = "the footprint lies outside the workspace"
            return
        p = self.params
        self.lines = geo.scan_lines(
            clipped, self.spacing(), start_margin=p.start_margin, end_margin=p.end_margin
        )
        self.probe_z, self.transit_z = self.heights(fp.min_z, fp.max_z)
        st = self.read("scan_state", None)
        if not isinstance(st, dict) or st.get("footprint") is not fp:
            st = {"footprint": fp, "next": 0, "lines": len(self.lines), "done": False}
        self.state = st
        self._start_line()

    def _start_line(self) -> None:
        i = self.state["next"]
        self.runner = None
        if i >= len(self.lines):
            return
        self.line = self.lines[i]
        self.backoffs = 0
        self.runner = self.run_legs(self.line_legs(self.line, self.probe_z, self.transit_z))

    def update(self) -> Status:
        """Run lines until a scan contact or the last line."""
        if self.error is not None:
            return self.fail(self.error)
        while True:
            if self.runner is None:
                already = self.state.get("done", False)
                self.state["done"] = True
                self.write("scan_state", self.state)
                if already:  # ticked again by a retry: fail quietly, the reason was given
                    self.feedback_message = "every scan line already done"
                    return Status.FAILURE
                extra = f" ({'; '.join(self.skipped)})" if self.skipped else ""
                return self.fail(
                    f"no F/T contact in the footprint's {len(self.lines)} scan lines{extra}"
                )
            r = self.runner.poll()
            if r is LegOutcome.RUNNING:
                return Status.RUNNING
            leg = self.runner.guard_leg
            if r is LegOutcome.GUARDED and leg is not None and leg.role is LegRole.SCAN:
                return self._contact(self.runner.guard_pose)
            if r is LegOutcome.GUARDED and self.backoffs < self.params.max_backoffs:
                # Landed on the object at the line's start: it reaches past the
                # rectangle's rear; start this line further back and try again.
                self.backoffs += 1
                d = self.line.direction * self.params.landing_backoff
                self.line = geo.ScanLine(tuple(self.line.s - d), self.line.end, self.line.index)
                self.runner = self.run_legs(
                    self.line_legs(self.line, self.probe_z, self.transit_z),
                )
                return Status.RUNNING
            if r is LegOutcome.GUARDED:
                self.skipped.append(f"line {self.state['next'] + 1} landed on something")
            elif r is LegOutcome.ERROR:
                self.skipped.append(f"line {self.state['next'] + 1}: {self.runner.error}")
            self.state["next"] += 1
            self._start_line()
            if self.runner is not None:
                return Status.RUNNING

    def _contact(self, pose: Pose) -> Status:
        p1 = pose.xyz[:2].copy()
        v1 = self.line.direction
        self.state["next"] += 1  # after an orthogonal miss, go on with the next line
        self.write("scan_state", self.state)
        self.write("p1", p1)
        self.write("v1", v1)
        self.write("probe_z", float(self.probe_z))
        self.write("scan_line", self.line)
        force = self.rig.ft.wrench().lateral_force
        self.emit(
            EventKind.FT_CONTACT,
            f"scan line {self.line.index + 1}: contact at ({p1[0]:.3f}, {p1[1]:.3f})",
            p=p1,
            v=v1,
            force=force,
        )
        self.feedback_message = "p1 found"
        return Status.SUCCESS


@dataclass(frozen=True)
class OrthogonalProbeParams(ScanSettings):
    """Parameters of :class:`OrthogonalProbe`."""

    depth: float = param(
        0.04, "Run the orthogonal scan this far beyond the probe's front at p1 (m)."
    )
    probe_half_depth: float = param(
        0.03, "Half the probe's extent along the first scan (m): the closed finger pair's."
    )
    side_clearance: float | None = param(
        None, "Start this far to the side of p1 (m); default w (on the previous, free line)."
    )
    backoff: float = param(0.02, "First back off from p1 against v1 (m) before rising.")


class OrthogonalProbe(_ScanBehaviour):
    """The orthogonal scan towards ``p1`` (Alg. 1 lines 5-6); SUCCESS with ``p2``, ``v2``.

    Starts beside ``p1`` (on the previous, free scan line), ``depth`` in front of
    the contact, and scans at the probe height orthogonally to ``v1``. FAILURE
    when nothing is met: Alg. 1 then discards ``p1`` and line scanning goes on.
    """

    NAME = "OrthogonalProbe"
    Params = OrthogonalProbeParams
    INPUTS = {
        "footprint": Port("Footprint", "The contacting pad's inflated footprint."),
        "p1": Port("Point2", "First contact (x, y)."),
        "v1": Port("Vector2", "First scan direction."),
        "probe_z": Port("float", "Probe height (m)."),
    }
    OUTPUTS = {
        "p2": Port("Point2", "TCP (x, y) at the orthogonal contact."),
        "v2": Port("Vector2", "Orthogonal scan direction (the grasp's approach)."),
    }

    def initialise(self) -> None:
        """Plan: back off, rise, over S_o, zero, down, scan S_o -> G_o."""
        self.runner: LegRunner | None = None
        self.error: str | None = None
        try:
            fp = self.read("footprint")
            p1 = geo.as_xy(self.read("p1"))
            v1 = geo.unit(self.read("v1"))
            probe_z = float(self.read("probe_z"))
        except (KeyError, ValueError, TypeError) as e:
            self.error = f"missing or bad input for the orthogonal probe ({e})"
            return
        p = self.params
        w = self.spacing()
        rect = geo.Rect.from_corners(fp.corners)
        line = geo.ScanLine(tuple(p1 - v1), tuple(p1 + v1))  # direction v1 through p1
        self.oline = geo.get_orth_start_end(
            rect,
            w,
            line,
            p1,
            depth=p.depth,
            side_clearance=p.side_clearance,
            probe_half_depth=p.probe_half_depth,
        )
        _, transit_z = self.heights(fp.min_z, getattr(fp, "max_z", None))
        here = self.rig.arm.tcp_pose()
        back = here.xyz[:2] - v1 * p.backoff
        legs = [
            Leg(
                here.with_position((back[0], back[1], here.xyz[2])),
                p.scan_speed,
                p.scan_accel,
                label="back off",
            )
        ]
        self.runner = self.run_legs(legs)
        self.pending = (transit_z, probe_z)

    def update(self) -> Status:
        """Run the legs; the scan's contact gives p2, v2."""
        if self.error is not None:
            return self.fail(self.error)
        assert self.runner is not None
        r = self.runner.poll()
        if r is LegOutcome.RUNNING:
            return Status.RUNNING
        if r is LegOutcome.DONE and self.pending is not None:
            transit_z, probe_z = self.pending
            self.pending = None
            self.runner = self.run_legs(self.line_legs(self.oline, probe_z, transit_z))
            return Status.RUNNING
        if (
            r is LegOutcome.GUARDED
            and self.runner.guard_leg is not None
            and self.runner.guard_leg.role is LegRole.SCAN
        ):
            p2 = self.runner.guard_pose.xyz[:2].copy()
            v2 = self.oline.direction
            self.write("p2", p2)
            self.write("v2", v2)
            self.emit(
                EventKind.FT_CONTACT,
                f"orthogonal contact at ({p2[0]:.3f}, {p2[1]:.3f})",
                p=p2,
                v=v2,
                force=self.rig.ft.wrench().lateral_force,
            )
            self.feedback_message = "p2 found"
            return Status.SUCCESS
        if r is LegOutcome.GUARDED:
            return self.fail("orthogonal probe landed on something: p1 discarded")
        if r is LegOutcome.ERROR:
            return self.fail(f"orthogonal probe: {self.runner.error}; p1 discarded")
        return self.fail("no contact on the orthogonal scan: p1 discarded")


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
    INPUTS = {"scan_state": Port("any", "LinearScanFT's progress.")}

    def update(self) -> Status:
        """Read the progress."""
        st = self.read("scan_state", None)
        if isinstance(st, dict) and st.get("done"):
            self.feedback_message = "every scan line done"
            return Status.SUCCESS
        return self.fail("the scan loop stopped before the last line")


BEHAVIOURS = [LinearScanFT, OrthogonalProbe, EstimateCenter, WorkspaceArea, ScanExhausted]
