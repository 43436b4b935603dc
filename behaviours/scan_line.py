"""One F/T scan line of Alg. 1 (ScanWithContactDetection), the scans' shared state.

The heights a scan runs at (:func:`scan_heights`, pure), one line's legs
(:func:`line_legs`), the step that runs them (:class:`ScanAlongLine`) and the typed
blackboard value the steps of a scan share (:class:`ScanProgress`), for both the
linear scan and the orthogonal probe (:mod:`behaviours.scan_steps`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from behaviours import geometry as geo
from behaviours.legs import PROBE_JAW_FORCE, Leg, LegRole, action_leg, jaws_leg
from behaviours.motion import MovingBehaviour
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from hardware.interfaces import Footprint, Pose

__all__ = [
    "LineOutcome",
    "ScanProgress",
    "SCAN_PORT",
    "scan_of",
    "scan_heights",
    "spacing_of",
    "line_legs",
    "ScanHeightParams",
    "ScanLineParams",
    "ScanAlongLine",
    "BEHAVIOURS",
]


class LineOutcome(Enum):
    """How one scan line ended."""

    CONTACT = "contact"
    NO_CONTACT = "no contact"
    #: The descent to the probe height met something (the object reaches past the line's start).
    LANDED = "landed"
    #: A leg could not run (unreachable, refused by the safety layer).
    REFUSED = "refused"


@dataclass
class ScanProgress:
    """A scan's lines and where it is: the one blackboard value its steps share.

    Kept per footprint: the linear scan ticked again (after an orthogonal miss)
    resumes with the next line. ``line`` is the line in progress (moved back
    after a landing), ``outcome`` how it ended (written by :class:`ScanAlongLine`
    alone), ``contact`` the TCP pose where the guard fired.
    """

    footprint: Footprint | None
    lines: list[geo.ScanLine]
    probe_z: float
    transit_z: float
    next: int = 0
    done: bool = False
    line: geo.ScanLine | None = None
    backoffs: int = 0
    outcome: LineOutcome | None = None
    contact: Pose | None = None
    contact_force: float = 0.0
    error: str | None = None
    skipped: list[str] = field(default_factory=list)

    def blackboard_view(self) -> dict[str, object]:
        """What the viewer and the tick log show of it."""
        return {
            "line": None if self.line is None else self.line.index + 1,
            "of": len(self.lines),
            "next": self.next,
            "outcome": None if self.outcome is None else self.outcome.value,
            "done": self.done,
        }


SCAN_PORT = Port("ScanProgress", "The scan's lines and where it is.")


def scan_of(b: BlindBehaviour) -> ScanProgress | None:
    """The scan on the behaviour's ``scan_state`` port (None if there is none)."""
    return b.read_as("scan_state", ScanProgress)


@dataclass(frozen=True)
class ScanHeightParams:
    """Where a scan runs: its line spacing and heights (Alg. 1's w and probe height)."""

    spacing: float | None = param(
        None, "Line spacing w (m); default the gripper's effective width (Alg. 1's w)."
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
    transit_clearance: float = param(
        0.06, "Move between lines this far above the pad's lowest point (m)."
    )
    top_clearance: float = param(
        0.03,
        "And this far above the pad's highest point at contact (m): the touched object is no "
        "taller, so the moves between lines pass over it instead of knocking it over.",
    )


def scan_heights(
    p: ScanHeightParams, table_z: float, min_z: float, max_z: float | None = None
) -> tuple[float, float]:
    """Probe and transit heights for a pad whose lowest (highest) point is ``min_z`` (``max_z``).

    The probe runs ``probe_drop`` below the lowest point (Alg. 1), capped
    ``max_probe_height`` above the table and never lower than ``min_clearance``. A
    tilted pad can touch an object's top well above its lowest point, so the
    transit between lines also clears the pad's highest point when known.
    """
    floor = table_z + p.min_clearance
    probe = min_z - p.probe_drop
    if p.max_probe_height is not None:
        probe = min(probe, table_z + p.max_probe_height)
    probe = max(probe, floor)
    transit = max(min_z + p.transit_clearance, probe + 0.03)
    if max_z is not None:
        transit = max(transit, float(max_z) + p.top_clearance)
    return probe, transit


def spacing_of(p: ScanHeightParams, gripper: Any) -> float:
    """Alg. 1's w: the parameter, else the gripper's effective width."""
    if p.spacing is not None:
        return float(p.spacing)
    return float(getattr(gripper, "effective_width", 0.1)) if gripper is not None else 0.1


@dataclass(frozen=True)
class ScanLineParams:
    """How one scan line runs (Alg. 1's ScanWithContactDetection)."""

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
    jaws_across: bool = param(
        True,
        "Probe with the jaw axis across the scan direction: the closed fingers then lead the "
        "gripper body (with the jaws along it, the body's long side juts ahead of the fingers "
        "and meets tall objects high up).",
    )
    settle: float = param(0.1, "Rig seconds at rest before zeroing the F/T sensor.")
    close_jaws: bool = param(
        True, "Close the jaws before scanning: the finger pair is then a compact probe."
    )


def line_legs(
    rig: Any, p: ScanLineParams, line: geo.ScanLine, probe_z: float, transit_z: float
) -> list[Leg]:
    """Up to transit height, (close the jaws,) over S, settle, zero the F/T, down to the probe
    height (guarded: it lands on something), scan S -> G (guarded: a lateral contact)."""
    here = rig.arm.tcp_pose()
    q = tuple(float(v) for v in geo.probe_down_quat(line.direction, p.jaws_across))
    top = max(transit_z, float(here.xyz[2]))
    s, g = line.s, line.g
    legs: list[Leg] = []
    if here.xyz[2] < transit_z - 1e-3:
        up = here.with_position((here.xyz[0], here.xyz[1], transit_z))
        legs.append(Leg(up, p.transit_speed, p.transit_accel, label="rise"))
    grip = rig.gripper
    if p.close_jaws and grip is not None and grip.state().width > 0.005:
        legs.append(jaws_leg(grip, 0.0, PROBE_JAW_FORCE, "close jaws"))
    ft = rig.ft

    def landed() -> bool:
        return any(w.force_magnitude > p.landing_threshold for w in ft.samples())

    def touched() -> bool:
        # every reading of the cycle: the can's push stands above the threshold only briefly
        return any(w.lateral_force > p.force_threshold for w in ft.samples())

    legs += [
        Leg(Pose((s[0], s[1], top), q), p.transit_speed, p.transit_accel, label="to scan start"),
        action_leg(None, "settle", dwell=p.settle),
        action_leg(ft.zero, "zero F/T"),
        Leg(
            Pose((s[0], s[1], probe_z), q),
            p.transit_speed,
            p.transit_accel,
            guard=landed,
            label="down to probe height",
            role=LegRole.PROBE_DOWN,
        ),
        Leg(
            Pose((g[0], g[1], probe_z), q),
            p.scan_speed,
            p.scan_accel,
            guard=touched,
            label="scan",
            role=LegRole.SCAN,
        ),
    ]
    return legs


class ScanAlongLine(MovingBehaviour):
    """One scan line (Alg. 1's ScanWithContactDetection): over its start, zero the F/T,
    down to the probe height, scan to its end. SUCCESS on a lateral contact, with the pose
    in ``scan_state``; FAILURE, quietly, otherwise (the outcome says why)."""

    NAME = "ScanAlongLine"
    Params = ScanLineParams
    NEEDS = ("arm", "ft")
    OUTPUTS = {"scan_state": SCAN_PORT}

    def plan(self) -> list[Leg] | str:
        """The line's legs."""
        s = self.state = scan_of(self)
        if s is None or s.line is None:
            return "no scan line in progress"
        return line_legs(self.rig, self.params, s.line, s.probe_z, s.transit_z)

    def _ended(self, outcome: LineOutcome) -> Status:
        self.state.outcome = outcome
        self.feedback_message = outcome.value
        return Status.FAILURE

    def on_done(self) -> Status:
        """The whole line without a contact."""
        return self._ended(LineOutcome.NO_CONTACT)

    def on_guarded(self) -> Status:
        """The scan's guard: a contact; the descent's: it landed on something."""
        s, leg = self.state, self.runner.guard_leg
        if leg is not None and leg.role is LegRole.SCAN:
            s.outcome, s.contact = LineOutcome.CONTACT, self.runner.guard_pose
            s.contact_force = float(self.rig.ft.wrench().lateral_force)
            return Status.SUCCESS
        return self._ended(LineOutcome.LANDED)

    def on_error(self) -> Status:
        """A leg refused (unreachable, the safety layer)."""
        self.state.error = self.runner.error
        return self._ended(LineOutcome.REFUSED)


BEHAVIOURS = [ScanAlongLine]
