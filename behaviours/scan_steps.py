"""Alg. 1's F/T scans as steps: plan the lines, take the next, scan one, read the outcome.

Paper, "Object Localization": Cartesian-linear end-effector scans inside the
contacting pad's (inflated) footprint, the probe pointing down at the height of
the pad's lowest point, from the rear-left corner towards the robot base, lines
spaced by the gripper's effective width; on an F/T contact ``p1`` and ``v1``
are recorded, then an orthogonal scan gives ``p2`` and ``v2``.
``trees/steps/linear_scan_ft.yaml`` and ``orthogonal_probe.yaml`` write those
scans as trees of the steps here; a tree names them ``LinearScanFT`` and
``OrthogonalProbe`` (:mod:`behaviours.localize`).

The steps of one scan share one typed blackboard value,
:class:`~behaviours.scan_line.ScanProgress`: the lines, the line in progress and
its outcome. One scan line (its heights, its legs, the step that runs it) is
:mod:`behaviours.scan_line`, the same for both scans.
"""

from __future__ import annotations

from dataclasses import dataclass

from behaviours import geometry as geo
from behaviours.legs import Leg
from behaviours.motion import MovingBehaviour
from behaviours.scan_line import (
    SCAN_PORT,
    LineOutcome,
    ScanHeightParams,
    ScanProgress,
    scan_heights,
    scan_of,
    spacing_of,
)
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Footprint

__all__ = [
    "PlanScanLines",
    "NextScanLine",
    "ScanResult",
    "PlanOrthogonalScan",
    "BackOffFromContact",
    "OrthogonalResult",
    "BEHAVIOURS",
]


def contact_found(b: BlindBehaviour, s: ScanProgress, ports: tuple[str, str], what: str) -> Status:
    """SUCCESS with the scan's contact written (its point and the line's direction on
    ``ports``) and said in an ``ft_contact`` event (``what at (x, y)``)."""
    p = s.contact.xyz[:2].copy()
    v = s.line.direction
    b.write(ports[0], p)
    b.write(ports[1], v)
    b.emit(
        EventKind.FT_CONTACT, f"{what} at ({p[0]:.3f}, {p[1]:.3f})", p=p, v=v, force=s.contact_force
    )
    b.feedback_message = f"{ports[0]} found"
    return Status.SUCCESS


# --------------------------------------------------------------------------- the linear scan


@dataclass(frozen=True)
class PlanScanLinesParams(ScanHeightParams):
    """Parameters of :class:`PlanScanLines`."""

    start_margin: float = param(0.04, "Start each line this far behind the rectangle (m).")
    end_margin: float = param(0.0, "Run each line this far past the rectangle's front (m).")


class PlanScanLines(BlindBehaviour):
    """Alg. 1's lines inside the footprint (GetStartEnd, InsideArea): from the rear-left
    corner towards the base, ``w`` apart, at the pad's probe height.

    Kept per footprint: for the footprint it already scans, the progress is resumed
    (the next line after an orthogonal miss). FAILURE without a footprint or when it
    lies outside the workspace.
    """

    NAME = "PlanScanLines"
    Params = PlanScanLinesParams
    NEEDS = ("arm",)
    INPUTS = {"footprint": Port("Footprint", "The contacting pad's inflated footprint.")}
    OUTPUTS = {"scan_state": SCAN_PORT}

    def update(self) -> Status:
        """Plan (or resume) the lines."""
        fp = self.read("footprint", None)
        if not isinstance(fp, Footprint):
            return self.fail("no footprint to scan (the rough scan found no contact)")
        st = scan_of(self)
        if st is not None and st.footprint is fp:
            st.skipped, st.outcome, st.contact, st.line, st.backoffs = [], None, None, None, 0
            return Status.SUCCESS
        ws = self.rig.workspace
        rect = geo.Rect.from_corners(fp.corners)
        # Objects stand on the table: scan no nearer the base than its y range.
        clipped = rect.clip(
            (ws.x_range[0] - 0.05, ws.x_range[1] + 0.05), (ws.y_range[0], ws.y_range[1] + 0.1)
        )
        if clipped is None:
            return self.fail("the footprint lies outside the workspace")
        p = self.params
        w = spacing_of(p, self.rig.gripper)
        lines = geo.scan_lines(clipped, w, start_margin=p.start_margin, end_margin=p.end_margin)
        probe_z, transit_z = scan_heights(p, ws.table_z, fp.min_z, fp.max_z)
        self.write("scan_state", ScanProgress(fp, lines, probe_z, transit_z))
        return Status.SUCCESS


@dataclass(frozen=True)
class NextScanLineParams:
    """Parameters of :class:`NextScanLine`."""

    landing_backoff: float = param(
        0.08, "A line whose descent lands on something restarts this much further back (m)."
    )
    max_backoffs: int = param(2, "How often one line may be restarted further back.")


class NextScanLine(BlindBehaviour):
    """The line to scan next: the same one further back after a landing, else the next.

    FAILURE, quietly, when the last line found a contact or no line is left: the
    end of the tree's loop over them (:class:`ScanResult` gives the outcome).
    """

    NAME = "NextScanLine"
    Params = NextScanLineParams
    OUTPUTS = {"scan_state": SCAN_PORT}

    def update(self) -> Status:
        """Decide."""
        s = scan_of(self)
        if s is None:
            return self.fail("no scan lines (PlanScanLines runs first)")
        p = self.params
        if s.outcome is LineOutcome.CONTACT:
            s.next += 1  # after an orthogonal miss, go on with the next line
            self.feedback_message = "contact"
            return Status.FAILURE
        if s.outcome is LineOutcome.LANDED and s.line is not None and s.backoffs < p.max_backoffs:
            # Landed on the object at the line's start: it reaches past the rectangle's
            # rear; start this line further back and try again.
            s.backoffs += 1
            d = s.line.direction * p.landing_backoff
            s.line = geo.ScanLine(tuple(s.line.s - d), s.line.end, s.line.index)
            s.outcome = None
            return Status.SUCCESS
        if s.outcome is LineOutcome.LANDED:
            s.skipped.append(f"line {s.next + 1} landed on something")
        elif s.outcome is LineOutcome.REFUSED:
            s.skipped.append(f"line {s.next + 1}: {s.error}")
        if s.outcome is not None:
            s.next += 1
        s.outcome, s.backoffs = None, 0
        if s.next >= len(s.lines):
            s.line = None
            self.feedback_message = "no line left"
            return Status.FAILURE
        s.line = s.lines[s.next]
        self.feedback_message = f"line {s.next + 1} of {len(s.lines)}"
        return Status.SUCCESS


class ScanResult(BlindBehaviour):
    """The linear scan's outcome: SUCCESS with ``p1``, ``v1`` (emits ``ft_contact``), or
    FAILURE "no F/T contact" once every line is done (quietly when ticked again after that)."""

    NAME = "ScanResult"
    NEEDS = ("ft",)
    INPUTS = {"scan_state": SCAN_PORT}
    OUTPUTS = {
        "p1": Port("Point2", "TCP (x, y) at the first contact."),
        "v1": Port("Vector2", "Scan direction at the first contact."),
        "probe_z": Port("float", "Height the probe scanned at (m)."),
        "scan_line": Port("any", "The scan line of the contact (for the orthogonal probe)."),
    }

    def update(self) -> Status:
        """Write the contact, or say why there is none."""
        s = scan_of(self)
        if s is None:
            return self.fail("no scan lines (PlanScanLines runs first)")
        if s.outcome is LineOutcome.CONTACT and s.contact is not None and s.line is not None:
            self.write("probe_z", float(s.probe_z))
            self.write("scan_line", s.line)
            return contact_found(self, s, ("p1", "v1"), f"scan line {s.line.index + 1}: contact")
        already, s.done = s.done, True
        if already:  # ticked again by a retry: fail quietly, the reason was given
            self.feedback_message = "every scan line already done"
            return Status.FAILURE
        extra = f" ({'; '.join(s.skipped)})" if s.skipped else ""
        return self.fail(f"no F/T contact in the footprint's {len(s.lines)} scan lines{extra}")


# --------------------------------------------------------------------------- the orthogonal probe


@dataclass(frozen=True)
class PlanOrthogonalScanParams(ScanHeightParams):
    """Parameters of :class:`PlanOrthogonalScan`."""

    depth: float = param(
        0.04, "Run the orthogonal scan this far beyond the probe's front at p1 (m)."
    )
    probe_half_depth: float = param(
        0.03, "Half the probe's extent along the first scan (m): the closed finger pair's."
    )
    side_clearance: float | None = param(
        None, "Start this far to the side of p1 (m); default w (on the previous, free line)."
    )


class PlanOrthogonalScan(BlindBehaviour):
    """The orthogonal line towards ``p1`` (Alg. 1 lines 5-6, GetOrthStartEnd): beside ``p1``
    on the previous, free scan line, ``depth`` in front of the contact, across ``v1``."""

    NAME = "PlanOrthogonalScan"
    Params = PlanOrthogonalScanParams
    NEEDS = ("arm",)
    INPUTS = {
        "footprint": Port("Footprint", "The contacting pad's inflated footprint."),
        "p1": Port("Point2", "First contact (x, y)."),
        "v1": Port("Vector2", "First scan direction."),
        "probe_z": Port("float", "Probe height (m)."),
    }
    OUTPUTS = {"probe_state": Port("ScanProgress", "The orthogonal line and how it ended.")}

    def update(self) -> Status:
        """Plan the line."""
        try:
            fp = self.read("footprint")
            p1 = geo.as_xy(self.read("p1"))
            v1 = geo.unit(self.read("v1"))
            probe_z = float(self.read("probe_z"))
        except (KeyError, ValueError, TypeError) as e:
            return self.fail(f"missing or bad input for the orthogonal probe ({e})")
        p = self.params
        w = spacing_of(p, self.rig.gripper)
        rect = geo.Rect.from_corners(fp.corners)
        line = geo.ScanLine(tuple(p1 - v1), tuple(p1 + v1))  # direction v1 through p1
        oline = geo.get_orth_start_end(
            rect,
            w,
            line,
            p1,
            depth=p.depth,
            side_clearance=p.side_clearance,
            probe_half_depth=p.probe_half_depth,
        )
        _, transit_z = scan_heights(p, self.rig.workspace.table_z, fp.min_z, fp.max_z)
        self.write("probe_state", ScanProgress(fp, [oline], probe_z, transit_z, line=oline))
        return Status.SUCCESS


@dataclass(frozen=True)
class BackOffFromContactParams:
    """Parameters of :class:`BackOffFromContact`."""

    backoff: float = param(0.02, "First back off from p1 against v1 (m) before rising.")
    speed: float = param(0.08, "Speed (m/s).")
    accel: float = param(0.5, "Acceleration (m/s^2).")


class BackOffFromContact(MovingBehaviour):
    """Back off from the contact against ``v1`` at the probe height, before rising away."""

    NAME = "BackOffFromContact"
    Params = BackOffFromContactParams
    NEEDS = ("arm",)
    INPUTS = {"v1": Port("Vector2", "First scan direction.")}

    def plan(self) -> list[Leg] | str:
        """The one line."""
        try:
            v1 = geo.unit(self.read("v1"))
        except (KeyError, ValueError, TypeError):
            return "missing or bad input for the orthogonal probe (v1)"
        p = self.params
        here = self.rig.arm.tcp_pose()
        back = here.xyz[:2] - v1 * p.backoff
        target = here.with_position((back[0], back[1], here.xyz[2]))
        return [Leg(target, p.speed, p.accel, label="back off")]

    def on_error(self) -> Status:
        """Refused: Alg. 1 discards p1."""
        return self.fail(f"orthogonal probe: {self.runner.error}; p1 discarded")


class OrthogonalResult(BlindBehaviour):
    """The orthogonal probe's outcome: SUCCESS with ``p2``, ``v2`` (emits ``ft_contact``);
    FAILURE when nothing was met, and Alg. 1 discards ``p1``."""

    NAME = "OrthogonalResult"
    NEEDS = ("ft",)
    INPUTS = {"probe_state": Port("ScanProgress", "The orthogonal line and how it ended.")}
    OUTPUTS = {
        "p2": Port("Point2", "TCP (x, y) at the orthogonal contact."),
        "v2": Port("Vector2", "Orthogonal scan direction (the grasp's approach)."),
    }

    def update(self) -> Status:
        """Write the contact, or say why there is none."""
        s = self.read("probe_state", None)
        if not isinstance(s, ScanProgress) or s.line is None:
            return self.fail("no orthogonal line (PlanOrthogonalScan runs first)")
        if s.outcome is LineOutcome.CONTACT and s.contact is not None:
            return contact_found(self, s, ("p2", "v2"), "orthogonal contact")
        if s.outcome is LineOutcome.LANDED:
            return self.fail("orthogonal probe landed on something: p1 discarded")
        if s.outcome is LineOutcome.REFUSED:
            return self.fail(f"orthogonal probe: {s.error}; p1 discarded")
        return self.fail("no contact on the orthogonal scan: p1 discarded")


BEHAVIOURS = [
    PlanScanLines,
    NextScanLine,
    ScanResult,
    PlanOrthogonalScan,
    BackOffFromContact,
    OrthogonalResult,
]
