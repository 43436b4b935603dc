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

The memory is one blackboard value (``plus_memory``, a :class:`PlusMemory`)
shared by these behaviours; it is created fresh for each run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np

from behaviours import geometry as geo
from behaviours import shape_fit as sf
from behaviours.grasp import GraspPhase, holds_object
from behaviours.motion import (
    TRANSIT_ACCEL,
    DrivesArm,
    Leg,
    LegOutcome,
    LegRole,
    LegRunner,
    _doc,
    action_leg,
)
from behaviours.sweep import DescendParams, DescendUntilSkinContact
from bt_blind.behaviour import BlindBehaviour, Port, Status
from hardware.interfaces import Footprint, Pose, rotation_matrix

__all__ = [
    "PlusMemory",
    "DescendRecorded",
    "ProbeShapeFT",
    "RankedGrasp",
    "RecordOutcome",
    "BEHAVIOURS",
]


# --------------------------------------------------------------------------- memory


class ProbeKind(Enum):
    """What a probe line is for: searching for the object, or one of the rounds around it."""

    SEARCH = "search"
    ROUND1 = "round-1"
    ROUND2 = "round-2"
    ROUND3 = "round-3"


class ProbePhase(Enum):
    """Where a shape probe is: searching for the object, found it, the probe rounds after."""

    SEARCH = "search"
    FOUND = "found"
    ROUND1 = "round1"
    ROUND2 = "round2"
    ROUND3 = "round3"


@dataclass
class PlusMemory:
    """What the robot has learnt about the table during one run.

    ``free``: regions known empty; ``contacts``: every skin contact (pad, rect,
    time); ``binned``: fitted outlines of the objects put in the basket;
    ``failed``: places where localization or grasping failed, with counts.
    """

    free: sf.FreeSpace = field(default_factory=sf.FreeSpace)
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


def shape_from_json(info: dict[str, Any]) -> sf.Shape:
    """A :class:`~behaviours.shape_fit.Shape` from its JSON form (``Shape.to_json``)."""
    return sf.Shape(
        str(info["kind"]),
        (float(info["center"][0]), float(info["center"][1])),
        math.radians(float(info["yaw_deg"])),
        float(info["length"]),
        float(info["width"]),
    )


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


_MEMORY_PORT = Port("any", "The run's memory (PlusMemory: free space, contacts, outcomes).")


# --------------------------------------------------------------------------- descent


@dataclass(frozen=True)
class DescendRecordedParams(DescendParams):
    """Parameters of :class:`DescendRecorded`: those of DescendUntilSkinContact, and more."""

    max_failures: int = _doc(
        2, "A contact on a place where this many attempts failed is skipped (FAILURE)."
    )
    max_per_position: int = _doc(4, "Objects handled at most per sweep position.")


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
    INPUTS = {"sweep_state": Port("any", "SweepStep's progress (which position this is).")}
    OUTPUTS = {**DescendUntilSkinContact.OUTPUTS, "plus_memory": _MEMORY_PORT}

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
        pos = st.get("index") if isinstance(st, dict) else None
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


# --------------------------------------------------------------------------- F/T shape probing


@dataclass(frozen=True)
class ProbeShapeParams:
    """Parameters of :class:`ProbeShapeFT`."""

    probe_height: float = _doc(
        0.05, "Probe this high above the table (m): low, so a touch cannot tip the object."
    )
    transit_above: float = _doc(
        0.15, "Move between probes this far above the pad's lowest point at contact (m)."
    )
    transit_floor: float = _doc(
        0.32,
        "Move between probes at least this high (m): the pad's lowest point says little about "
        "a neighbour's height, and the tallest object (the windex) stands 27 cm.",
    )
    line_spacing: float | None = _doc(
        None, "Spacing of the search lines (m); default probe width + min_object (no gap)."
    )
    min_object: float = _doc(0.045, "Narrowest object side that must not slip between lines (m).")
    start_margin: float = _doc(0.14, "Start search lines this far outside the footprint (m).")
    standoff: float = _doc(0.22, "Converging probes start this far from the estimate (m).")
    overrun: float = _doc(0.07, "Converging probes may run this far past the estimate (m).")
    scan_speed: float = _doc(0.08, "Guarded scan speed (m/s), the paper's.")
    scan_accel: float = _doc(0.5, "Scan acceleration (m/s^2).")
    transit_speed: float = _doc(0.4, "Speed of the moves between probes (m/s).")
    descend_speed: float = _doc(0.2, "Speed of the descent to the probe height (m/s).")
    backoff: float = _doc(0.03, "After a contact, back off this far before rising (m).")
    force_threshold: float = _doc(3.0, "Lateral force (N) that counts as a contact.")
    debounce: int = _doc(3, "Ticks in a row above force_threshold that make a contact.")
    landing_threshold: float = _doc(6.0, "Force (N) that aborts a descent to the probe height.")
    transit_guard: float = _doc(12.0, "Force (N) that stops a transit move (it met something).")
    settle: float = _doc(0.1, "Rig seconds at rest before zeroing the F/T sensor.")
    half_width: float = _doc(
        0.03, "Half the probe's width across the move (m): one finger's face (6 cm)."
    )
    half_depth: float = _doc(
        0.105,
        "How far the probe's front leads the TCP (m): the leading finger's outer face with the "
        "jaws open along the move (7.5 cm + 3 cm finger).",
    )
    body_half_width: float = _doc(
        0.035,
        "The gripper body as a second probe part (m, across the move; 0: none): it meets "
        "objects taller than about 13 cm beside the finger's band.",
    )
    body_half_depth: float = _doc(0.055, "How far the gripper body leads the TCP (m).")
    rounds: int = _doc(
        3, "Probe rounds after the first contact: 1, 2, or 3 (the third only for a poor fit)."
    )
    refine_rms: float = _doc(0.006, "A fit with a larger RMS residual (m) gets the third round.")
    side_cos: float = _doc(
        0.5, "A contact force closer to the move's normal than this (cosine) is a side graze."
    )
    grasp_height: float = _doc(0.065, "Grasp height above the table (m).")
    max_rms: float = _doc(0.02, "A fit with a larger RMS residual (m) is reported as doubtful.")
    min_width: float = _doc(
        0.03, "A fitted outline narrower than this (m) is refused: the localization fails."
    )
    max_length: float = _doc(
        0.2, "An outline longer than this (m) is taken for two objects: contacts are trimmed."
    )
    max_dropped: int = _doc(4, "Drop at most this many unexplained contacts (clutter).")
    cluster_radius: float = _doc(
        0.14, "Contacts this close to the first one belong to its object (m; a long fit)."
    )


class ProbeShapeFT(DrivesArm):
    """F/T localization of the object's centre, orientation and size (rectangle or circle).

    1. Search: guarded scan lines across the skin contact's footprint, towards
       the base as in the paper's Alg. 1, centre line first, spaced so that no
       object of ``min_object`` fits between two probe strips; lines whose
       strip is already known free are skipped.
    2. Probe: from the first contact, probes converge on the estimate from
       the remaining sides (round 1: left, right, front), then from the four
       diagonals through the refined estimate (round 2). Each probe is
       recorded with its start, direction, stop and the F/T force direction.
    3. Fit (:func:`behaviours.shape_fit.fit_shape`): rectangle or circle on
       the exact probe-band model; misses constrain it too.

    Writes ``shape`` (a dict: kind, center, yaw_deg, length, width, rms),
    ``center``, ``grasp_z`` and ``approach`` (the radial direction, for
    trees that feed the paper's lattice instead). FAILURE when no line meets
    anything, or when fewer than three probes touched.
    """

    NAME = "ProbeShapeFT"
    Params = ProbeShapeParams
    NEEDS = ("arm", "ft")
    INPUTS = {
        "footprint": Port("Footprint", "The contacting pad's inflated footprint."),
        "min_z": Port("float", "The pad's lowest point at contact (m)."),
    }
    OUTPUTS = {
        "shape": Port("any", "The fitted outline: kind, center, yaw_deg, length, width, rms."),
        "center": Port("Point2", "The fitted centre (x, y)."),
        "grasp_z": Port("float", "Grasp height (m)."),
        "approach": Port("Vector2", "Radial approach direction (for the paper's lattice)."),
        "plus_memory": _MEMORY_PORT,
    }

    # ------------------------------------------------------------------ planning

    def initialise(self) -> None:
        """Plan the search lines; start the first."""
        self.runner: LegRunner | None = None
        self.error: str | None = None
        self.records: list[sf.ProbeRecord] = []
        self.queue: list[tuple[np.ndarray, np.ndarray, ProbeKind, int]] = []
        self.side_hits: list[sf.ProbeRecord] = []
        self.last_rec: sf.ProbeRecord | None = None
        self.first: tuple[sf.ProbeRecord, bool] | None = None
        p0 = self.params
        self.extra = ((p0.body_half_width, p0.body_half_depth),) if p0.body_half_width > 0 else ()
        self.phase = ProbePhase.SEARCH
        self.notes: list[str] = []
        fp = self.read("footprint", None)
        if not isinstance(fp, Footprint):
            self.error = "no footprint to search (the rough scan found no contact)"
            return
        p = self.params
        ws = self.rig.workspace
        self.mem = memory_of(self)
        if self.mem.home_quat is None:
            # The tool-down orientation the localization starts from (after MoveHome).
            self.mem.home_quat = tuple(float(v) for v in self.rig.arm.tcp_pose().quat)
        self.probe_z = float(ws.table_z + p.probe_height)
        min_z = float(self.read("min_z", fp.min_z))
        self.transit_z = max(
            min_z + p.transit_above, self.probe_z + 0.1, ws.table_z + p.transit_floor
        )
        rect = geo.Rect.from_corners(fp.corners).clip(
            (ws.x_range[0] - 0.05, ws.x_range[1] + 0.05), (ws.y_range[0], ws.y_range[1] + 0.1)
        )
        if rect is None:
            self.error = "the footprint lies outside the workspace"
            return
        self.rect = rect
        spacing = p.line_spacing or (2 * p.half_width + p.min_object)
        n = max(int(math.ceil(rect.width / spacing)), 1)
        xs = [rect.center[0] + (i - (n - 1) / 2.0) * spacing for i in range(n)]
        xs.sort(key=lambda x: abs(x - rect.center[0]))  # centre line first
        for x in xs:
            s = np.array([x, rect.ymax + p.start_margin])
            e = np.array([x, max(rect.ymin - 0.02, ws.y_range[0] - 0.05)])
            band = np.array(
                [
                    [x - p.half_width, e[1]],
                    [x + p.half_width, e[1]],
                    [x + p.half_width, s[1]],
                    [x - p.half_width, s[1]],
                ]
            )
            if self.mem.free.covers(band):
                self.notes.append(f"line x={x:.3f} skipped (known free)")
                continue
            self.queue.append((s, e, ProbeKind.SEARCH, 0))
        self._start_next()

    def _probe_legs(self, start: np.ndarray, end: np.ndarray) -> list[Leg]:
        """Up to transit height, over the start, zero, down to probe height, guarded scan."""
        p = self.params
        d = geo.unit(end - start)
        q = tuple(float(v) for v in geo.probe_down_quat(d))
        here = self.rig.arm.tcp_pose()
        top = max(self.transit_z, float(here.xyz[2]))
        ft = self.rig.ft

        def bumped() -> bool:
            return ft.wrench().force_magnitude > p.transit_guard

        legs: list[Leg] = []
        last = self.last_rec
        if last is not None and last.hit and here.xyz[2] < top - 1e-3:
            # Leave the last contact sideways first: a finger that rose while pressing on
            # the object could catch an overhang (a bottle's head) and drag it along.
            back = here.xyz[:2] - last.d * p.backoff
            here = here.with_position((back[0], back[1], here.xyz[2]))
            legs.append(Leg(here, p.scan_speed, p.scan_accel, label="back off", optional=True))
        if here.xyz[2] < top - 1e-3:
            legs.append(
                Leg(
                    here.with_position((here.xyz[0], here.xyz[1], top)),
                    p.transit_speed,
                    TRANSIT_ACCEL,
                    label="rise",
                    role=LegRole.RISE,
                )
            )
        grip = self.rig.gripper
        if grip is not None and grip.state().width < grip.max_width - 0.005:
            # Jaws open along the move: the leading finger is the probe. Its face meets
            # the object low down, before the gripper body (which would push a tall,
            # light object over near its top).
            legs.append(
                action_leg(
                    lambda: grip.move(grip.max_width, 40.0),
                    "open jaws",
                    until=lambda: not grip.state().busy,
                    dwell=0.05,
                )
            )
        legs += [
            Leg(
                Pose((start[0], start[1], top), q),
                p.transit_speed,
                TRANSIT_ACCEL,
                guard=bumped,
                label="to probe start",
            ),
            action_leg(None, "settle", dwell=p.settle),
            action_leg(ft.zero, "zero F/T"),
            Leg(
                Pose((start[0], start[1], self.probe_z), q),
                p.descend_speed,
                TRANSIT_ACCEL,
                guard=lambda: ft.wrench().force_magnitude > p.landing_threshold,
                label="down to probe height",
                role=LegRole.PROBE_DOWN,
            ),
            Leg(
                Pose((end[0], end[1], self.probe_z), q),
                p.scan_speed,
                p.scan_accel,
                guard=self._touched,
                label="scan",
                role=LegRole.SCAN,
            ),
        ]
        self.streak = 0
        self.streak_pose: Pose | None = None
        return legs

    def _touched(self) -> bool:
        """The scan guard: the lateral force above threshold on ``debounce`` ticks in a row.

        One noisy sample above the threshold is not a contact (with three times
        the F/T noise a single sample crosses 3 N every few ticks); the pose at the
        first tick of the streak is the contact's.
        """
        p = self.params
        if self.rig.ft.wrench().lateral_force > p.force_threshold:
            if self.streak == 0:
                self.streak_pose = self.rig.arm.tcp_pose()
            self.streak += 1
        else:
            self.streak = 0
        return self.streak >= max(p.debounce, 1)

    def _reachable_start(self, s: np.ndarray, e: np.ndarray) -> np.ndarray | None:
        """The probe start, pulled up to 12 cm along the line while the arm cannot reach it.

        A footprint at the table's far end puts the search start beyond the UR10e's
        reach at the transit height; a start a little nearer still begins behind
        the object's far side (the footprint is inflated beyond the object).
        """
        arm = self.rig.arm
        d = geo.unit(e - s)
        q = tuple(float(v) for v in geo.probe_down_quat(d))
        top = max(self.transit_z, float(arm.tcp_pose().xyz[2]))  # as _probe_legs moves
        for pull in np.arange(0.0, 0.1201, 0.02):
            t = s + d * pull
            if arm.reachable(Pose((t[0], t[1], top), q)) and arm.reachable(
                Pose((t[0], t[1], self.probe_z), q)
            ):
                return t
        return None

    def _start_next(self) -> None:
        while self.queue:
            s, e, kind, tries = self.queue.pop(0)
            t = self._reachable_start(s, e)
            if t is None:
                self.notes.append(f"{kind.value} probe start unreachable")
                continue
            if np.linalg.norm(t - s) > 1e-9:
                self.notes.append(
                    f"{kind.value} probe start pulled {np.linalg.norm(t - s) * 100:.0f} cm in"
                )
                s = t
            self.current = (s, e, kind, tries)
            self.runner = self.run_legs(self._probe_legs(s, e))
            return
        self.runner = None

    # ------------------------------------------------------------------ ticking

    def update(self) -> Status:
        """Run the probes; plan the next round on each round's end; fit at the end."""
        if self.error is not None:
            return self.fail(self.error)
        p = self.params
        while True:
            if self.runner is None:
                nxt = self._next_round()
                if nxt is not None:
                    return nxt
                continue
            r = self.runner.poll()
            if r is LegOutcome.RUNNING:
                return Status.RUNNING
            if self.current is None:  # the leaving legs are done (or failed: no matter)
                self.runner = None
                return self._finish()
            s, e, kind, tries = self.current
            leg = self.runner.guard_leg
            if r is LegOutcome.GUARDED and leg is not None and leg.role is LegRole.SCAN:
                first = self.streak_pose or self.runner.guard_pose
                stop = first.xyz[:2].copy()
                f = np.asarray(self.rig.ft.wrench().force[:2], dtype=float)
                normal = tuple(float(v) for v in f / np.linalg.norm(f)) if np.any(f) else None
                rec = sf.ProbeRecord(
                    tuple(map(float, s)), tuple(geo.unit(e - s)), tuple(stop), True, normal
                )
                side = normal is not None and float(np.asarray(normal) @ -rec.d) < p.side_cos
                # A force across the move: the probe's side grazed the object. The fit's
                # band model explains such contacts too (finger and body bands); the
                # flag only changes where the first estimate is put.
                self.records.append(rec)
                if side:
                    self.side_hits.append(rec)
                self.last_rec = rec
                if self.first is None:
                    self.first = (rec, side)
                self.mem.free.carve_band(s, stop, self.params.half_width * 0.8)
                self.emit(
                    "ft_contact",
                    f"{kind.value} probe: contact at ({stop[0]:.3f}, {stop[1]:.3f})",
                    p=stop,
                    v=rec.d,
                    force=float(np.linalg.norm(f)),
                    normal=normal,
                )
                if kind is ProbeKind.SEARCH:
                    self.queue.clear()  # found: converge on it
                    self.phase = ProbePhase.FOUND
            elif r is LegOutcome.DONE:
                rec = sf.ProbeRecord(
                    tuple(map(float, s)), tuple(geo.unit(e - s)), tuple(map(float, e)), False
                )
                self.records.append(rec)
                self.last_rec = rec
                self.mem.free.carve_band(s, e, self.params.half_width * 0.8)
            elif r is LegOutcome.GUARDED and leg is not None and leg.role is LegRole.PROBE_DOWN:
                # Resting on what it landed on: the next move rises straight up; a back off
                # along the last contact's line would drag that object (and tip it).
                self.last_rec = None
                if tries < 2:
                    # Landed on the object: start this probe further out (a search line
                    # by more: the object may reach past the footprint's far side).
                    d = geo.unit(e - s)
                    s2 = s - d * (0.08 if kind is ProbeKind.SEARCH else 0.06)
                    self.queue.insert(0, (s2, e, kind, tries + 1))
                else:
                    self.notes.append(f"{kind.value} probe landed on something")
            elif r is LegOutcome.GUARDED:
                self.last_rec = None
                self.notes.append(f"{kind.value} probe bumped into something on the way")
            else:
                self.notes.append(f"{kind.value} probe: {self.runner.error}")
            self._start_next()

    def _dirs(self, base: float, offsets: list[float]) -> list[float]:
        return [math.degrees(base) + o for o in offsets]

    def _next_round(self) -> Status | None:
        """Plan the next round of probes, or finish (a status)."""
        p = self.params
        if self.phase is ProbePhase.SEARCH:
            extra = f" ({'; '.join(self.notes)})" if self.notes else ""
            return self.fail(f"no F/T contact on the search lines{extra}")
        if self.phase is ProbePhase.FOUND:
            assert self.first is not None
            first, side = self.first
            d1 = first.d
            self.d1 = math.atan2(d1[1], d1[0])
            face = np.asarray(first.stop) + d1 * p.half_depth
            n = np.asarray(first.normal, dtype=float) if first.normal is not None else -d1
            cos_n = float(n @ -d1)
            if side:
                # Grazed with the probe's side: the object lies beside the band, against n.
                c0 = (
                    np.asarray(first.stop) + d1 * (p.half_depth - 0.03) - n * (p.half_width + 0.045)
                )
            elif cos_n < math.cos(math.radians(15.0)):
                c0 = face - n * 0.045  # an inclined face: the centre lies behind its normal
            else:
                c0 = face + d1 * 0.045
            self.guess = c0
            dirs = self._dirs(self.d1, [90.0, -90.0, 180.0])
            self._queue_round(c0, dirs, ProbeKind.ROUND1, p.standoff + 0.05)
            self.phase = ProbePhase.ROUND1
            self._start_next()
            return None
        if self.phase is ProbePhase.ROUND2 and p.rounds >= 3:
            fit = sf.fit_shape(self.records, p.half_width, p.half_depth, extra_parts=self.extra)
            if fit is not None and fit.rms > p.refine_rms:
                # A poor fit: probe square to the fitted faces through its centre, refit.
                c = fit.shape.c
                yaw = math.degrees(fit.shape.yaw)
                self._queue_round(c, [yaw, yaw + 90.0, yaw + 180.0, yaw + 270.0], ProbeKind.ROUND3)
                self.phase = ProbePhase.ROUND3
                self._start_next()
                return None
        if self.phase is ProbePhase.ROUND1 and p.rounds >= 2:
            fit = sf.fit_circle(self.records, p.half_width, p.half_depth, extra_parts=self.extra)
            c1 = fit.shape.c if fit is not None else self.guess
            if np.linalg.norm(c1 - self.guess) > 0.1:
                c1 = self.guess
            self.guess = c1
            dirs = self._dirs(self.d1, [45.0, 135.0, -45.0, -135.0])
            self._queue_round(c1, dirs, ProbeKind.ROUND2)
            self.phase = ProbePhase.ROUND2
            self._start_next()
            return None
        return self._leave()

    def _leave(self) -> Status:
        """Back off the last contact and rise to the transit height, then fit (next tick)."""
        p = self.params
        here = self.rig.arm.tcp_pose()
        legs: list[Leg] = []
        last = self.last_rec
        if last is not None and last.hit:
            back = here.xyz[:2] - last.d * p.backoff
            here = here.with_position((back[0], back[1], here.xyz[2]))
            legs.append(Leg(here, p.scan_speed, p.scan_accel, label="back off", optional=True))
        if here.xyz[2] < self.transit_z - 1e-3:
            up = here.with_position((here.xyz[0], here.xyz[1], self.transit_z))
            legs.append(
                Leg(
                    up,
                    p.transit_speed,
                    TRANSIT_ACCEL,
                    label="rise",
                    optional=True,
                    role=LegRole.RISE,
                )
            )
        self.current = None
        self.runner = self.run_legs(legs)
        return Status.RUNNING

    def _queue_round(
        self, c: np.ndarray, dirs: list[float], kind: ProbeKind, standoff: float | None = None
    ) -> None:
        p = self.params
        so = p.standoff if standoff is None else standoff
        for s, e in sf.probe_plan(c, dirs, standoff=so, overrun=p.overrun):
            self.queue.append((s, e, kind, 0))

    def _trimmed_fit(self) -> sf.FitResult | None:
        """The fit, with contacts that one object cannot explain dropped one by one.

        Two objects under one footprint (clutter) give probes that stop early on
        the other one; a single outline then fits badly or grows too long. The
        worst-explained contact is dropped (never the first, which found this
        object) and the fit redone, while it stays poor and at least five
        contacts remain.
        """
        p = self.params
        recs = list(self.records)
        fit = sf.fit_shape(recs, p.half_width, p.half_depth, extra_parts=self.extra)
        first = self.first[0] if self.first is not None else None
        if fit is not None and fit.shape.length > p.max_length and first is not None:
            # Too long for one object: keep the contacts within one object's size of
            # the first one (the others belong to a neighbour, found by a later descent).
            seed = np.asarray(first.stop) + first.d * p.half_depth
            near = [
                r
                for r in recs
                if not r.hit
                or np.linalg.norm(np.asarray(r.stop) + r.d * p.half_depth - seed)
                <= p.cluster_radius
            ]
            if sum(1 for r in near if r.hit) >= 3 and len(near) < len(recs):
                self.notes.append(f"{len(recs) - len(near)} contact(s) on a neighbour set aside")
                recs = near
                fit = sf.fit_shape(recs, p.half_width, p.half_depth, extra_parts=self.extra)
        dropped = 0
        while (
            fit is not None
            and (fit.rms > p.refine_rms or fit.shape.length > p.max_length)
            and sum(1 for r in recs if r.hit) > 5
            and dropped < p.max_dropped
        ):
            res = list(fit.residuals[: len(recs)])
            worst = max((i for i in range(1, len(recs)) if recs[i].hit), key=lambda i: abs(res[i]))
            recs.pop(worst)
            dropped += 1
            fit = sf.fit_shape(recs, p.half_width, p.half_depth, extra_parts=self.extra)
        if dropped:
            self.notes.append(f"{dropped} contact(s) not explained by one object dropped")
        return fit

    def _finish(self) -> Status:
        p = self.params
        fit = self._trimmed_fit()
        if fit is None:
            hits = sum(1 for r in self.records if r.hit)
            return self.fail(f"only {hits} probe contacts: cannot fit the object's outline")
        shape = fit.shape
        info = fit.to_json()
        doubtful = fit.rms > p.max_rms or not (0.02 <= shape.width <= 0.3)
        info["doubtful"] = bool(doubtful)
        if not p.min_width <= shape.width <= p.max_length:
            # No object of the set is that thin (or that wide): the probes met something
            # the model cannot explain (an object pushed while probed). Grasping such an
            # outline only closes on air; fail, so the tree books it and looks again.
            return self.fail(
                f"fitted outline {shape.length * 100:.1f} x {shape.width * 100:.1f} cm "
                f"(rms {fit.rms * 1000:.1f} mm) is no object: localization refused"
            )
        if fit.rival is not None:
            info["alt"] = fit.rival.to_json()
        ws = self.rig.workspace
        radial = geo.unit(shape.c) if np.linalg.norm(shape.c) > 1e-6 else np.array([0.0, 1.0])
        self.write("shape", info)
        self.write("center", shape.c.copy())
        self.write("grasp_z", float(ws.table_z + p.grasp_height))
        self.write("approach", radial)
        self.emit(
            "object_localized",
            f"fitted {shape.kind} at ({shape.center[0]:.3f}, {shape.center[1]:.3f}), "
            f"yaw {math.degrees(shape.yaw):.0f} deg, {shape.length * 100:.1f} x "
            f"{shape.width * 100:.1f} cm, rms {fit.rms * 1000:.1f} mm"
            + (" (doubtful)" if doubtful else ""),
            shape=info,
            probes=len(self.records),
            notes=list(self.notes),
            records=[
                [list(r.origin), list(r.direction), list(r.stop), r.hit, r.normal]
                for r in self.records
            ],
        )
        self.feedback_message = f"{shape.kind} fitted"
        return Status.SUCCESS


# --------------------------------------------------------------------------- ranked grasps


@dataclass(frozen=True)
class RankedGraspParams:
    """Parameters of :class:`RankedGrasp`."""

    max_attempts: int = _doc(6, "Close the jaws at most this many times.")
    min_clearance: float = _doc(0.012, "Least room per finger around the object, jaws open (m).")
    approach_distance: float = _doc(0.22, "Pre-grasp standoff behind the target (m).")
    approach_speed: float = _doc(0.08, "Final approach speed (m/s).")
    transit_speed: float = _doc(0.4, "Speed of the other moves (m/s).")
    accel: float = _doc(TRANSIT_ACCEL, "Acceleration (m/s^2).")
    clearance: float = _doc(0.30, "Move between attempts at this TCP height (m), above objects.")
    force: float = _doc(60.0, "Grip force (N).")
    min_width: float = _doc(0.01, "A closed width below this means the jaws are empty (m).")
    width_ratio: float = _doc(
        0.55, "Refuse to lift when the closed width is below this fraction of the fitted width."
    )
    lift: float = _doc(0.08, "Lift after closing, to confirm the object comes along (m).")
    free_weight: float = _doc(
        1.0, "Ranking bonus for an approach whose arm corridor is known free (0: off)."
    )
    other_side_tol: float = _doc(
        0.015, "A closed width this close to the fitted length is a face grasp too (m)."
    )
    home_speed: float = _doc(1.2, "Joint speed of the move to the tool-down home (rad/s).")
    unwind_speed: float = _doc(
        2.5, "Joint speed of wrist 3's full turn back towards its home angle (rad/s)."
    )
    basket_margin: float = _doc(
        0.06, "An arm corridor this close to the basket's walls is blocked (m)."
    )
    home_accel: float = _doc(1.5, "Joint acceleration of that move (rad/s^2).")
    max_width_excess: float = _doc(
        0.03, "Refuse to lift when the closed width exceeds the fitted width by this (m)."
    )
    lying_length: float = _doc(
        0.13,
        "A fitted rectangle at least this long (m) is an object lying on its side, too low "
        "for a lateral grasp: grasped from above, jaws across its width, first (0: off).",
    )
    top_z: float = _doc(0.025, "TCP (fingertip) height of a grasp from above (m).")
    top_force: float = _doc(
        15.0, "A grasp from above stops its descent at this force on the wrist F/T (N)."
    )


#: Ranking penalty of an approach whose arm corridor crosses the basket (below every other).
_BASKET_PENALTY = 10.0
#: Ranking penalty of the rival circle's grasps when the fit is a rectangle.
_RIVAL_PENALTY = 5.0

#: Reference approach directions (deg) of the turn into the lateral orientation, in order.
_REF_TURNS_DEG = (180.0, 0.0)


class RankedGrasp(DrivesArm):
    """Lateral grasps along the fitted shape's principal axes, best gripper fit first.

    Candidates come from :func:`behaviours.shape_fit.grasp_candidates`: for a
    rectangle, approaches along both principal axes so the jaws close across
    the other one (dropped when the gripper's 15 cm leave less than
    ``min_clearance`` per finger), ranked by clearance and by how radial the
    approach is; then small sideways shifts and turns. For a circle, the
    radial approach and turns of it. Each attempt: over the pre-grasp at the
    clearance height, down, open, approach, close; the closed width must be at
    least ``width_ratio`` of the fitted width across (else the jaws hold an
    edge, or nothing: open and try the next), then lift and check the grasp
    holds. The measured width is reported with the fitted one. Between
    attempts the arm rises to the clearance height, so it never sweeps the
    object between two approaches.
    """

    NAME = "RankedGrasp"
    Params = RankedGraspParams
    NEEDS = ("arm", "gripper")
    INPUTS = {
        "shape": Port("any", "The fitted outline (ProbeShapeFT's shape)."),
        "grasp_z": Port("float", "Grasp height (m)."),
    }
    OUTPUTS = {
        "grasp_pose": Port("Pose", "The TCP pose of the successful grasp."),
        "grasp_attempts": Port("int", "How many times the jaws closed."),
        "grasp_width": Port("float", "The closed jaw width of the successful grasp (m)."),
        "grasp_depth": Port(
            "float", "The held object's size along the grasp's approach (m), from the outline."
        ),
        "plus_memory": _MEMORY_PORT,
    }

    def initialise(self) -> None:
        """Rank the candidates; plan the first attempt."""
        self.runner: LegRunner | None = None
        self.error: str | None = None
        self.attempts = 0
        self.skipped = 0
        try:
            info = self.read("shape")
            self.z = float(self.read("grasp_z"))
            shape = shape_from_json(info)
            alt = shape_from_json(info["alt"]) if isinstance(info.get("alt"), dict) else None
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            self.error = f"grasp needs a fitted shape and a height ({e})"
            return
        g = self.rig.gripper
        self.shape = shape
        self.cands = []
        for s in (shape, alt):
            if s is None:
                continue
            cands = sf.grasp_candidates(
                s,
                max_opening=float(g.max_width),
                min_clearance=self.params.min_clearance,
                circle_dirs_deg=(45.0, 20.0, 70.0, -10.0, 100.0),
            )
            if s is alt and shape.kind == "rect":
                # The rival circle's grasps close across a rectangle's diagonal at best
                # (measured: the commonest loss in transit); only after the rectangle's.
                cands = [replace(c, score=c.score - _RIVAL_PENALTY) for c in cands]
            self.cands += cands
        self.cands = self._top_candidates(shape) + self._rank_by_free_space(self.cands)
        self.top_added = any(c.kind is sf.GraspKind.TOP for c in self.cands)
        if not self.cands:
            self.error = (
                f"no lateral grasp fits the fitted {shape.kind} "
                f"({shape.length * 100:.1f} x {shape.width * 100:.1f} cm) in the gripper"
            )
            return
        self.index = -1
        self.ref_try = 0
        self._next_attempt()

    def _top_candidates(self, shape: sf.Shape, lying: bool = False) -> list[sf.GraspCandidate]:
        """Grasps from above for an outline too long to stand: jaws across its width.

        A rectangle at least ``lying_length`` long is no standing object of a
        tabletop (none is that long and narrow): it lies on its side, lower than
        the lateral grasp height. The tool points down over the centre, the
        jaws across the width (then turned 15 degrees either way, then 3 cm to
        either side along the length); the ``approach`` of such a candidate is
        the jaw axis. ``lying``: the object is known to lie lower than the
        lateral grasp (the jaws closed on nothing there), whatever its length.
        """
        p = self.params
        g = self.rig.gripper
        if (
            p.lying_length <= 0
            or shape.kind != "rect"
            or (shape.length < p.lying_length and not lying)
            or shape.width > float(g.max_width) - 2 * p.min_clearance
        ):
            return []
        axis = np.asarray(shape.axis, dtype=float)
        out = []
        for off, turn in ((0.0, 0.0), (0.0, 15.0), (0.0, -15.0), (0.03, 0.0), (-0.03, 0.0)):
            a = math.radians(turn)
            ax = np.array(
                [
                    axis[0] * math.cos(a) - axis[1] * math.sin(a),
                    axis[0] * math.sin(a) + axis[1] * math.cos(a),
                ]
            )
            jaw = np.array([-ax[1], ax[0]])
            target = np.asarray(shape.c, dtype=float) + axis * off
            label = (
                "top" + (f" along{off:+.2f}" if off else "") + (f" yaw{turn:+.0f}" if turn else "")
            )
            out.append(
                sf.GraspCandidate(
                    approach=(float(jaw[0]), float(jaw[1])),
                    target=(float(target[0]), float(target[1])),
                    across=float(shape.width),
                    clearance=(float(g.max_width) - float(shape.width)) / 2.0,
                    score=0.0,
                    label=label,
                    center=(float(shape.c[0]), float(shape.c[1])),
                    kind=sf.GraspKind.TOP,
                )
            )
        return out

    def _top_legs(self, c: sf.GraspCandidate) -> tuple[list[Leg], list[Leg], Pose] | None:
        """Over the target tool-down, jaws across; open, descend (F/T-guarded), close."""
        p = self.params
        arm = self.rig.arm
        here = arm.tcp_pose()
        jaw = np.array([*c.approach, 0.0])
        if float(rotation_matrix(here.q)[:, 1] @ jaw) < 0.0:
            jaw = -jaw  # the same grasp with the wrist turned the shorter way
        q = tuple(float(v) for v in geo.tool_quat((0.0, 0.0, -1.0), jaw))
        z = float(self.rig.workspace.table_z) + p.top_z
        top = max(float(here.xyz[2]), p.clearance)
        target = np.asarray(c.target, dtype=float)
        over = self._pose(target, top, q)
        near = self._pose(target, z + 0.1, q)
        grasp = self._pose(target, z, q)
        if not all(arm.reachable(x) for x in (over, near, grasp)):
            return None
        rise = here.with_position((here.xyz[0], here.xyz[1], top))
        unwind = self._unwind(rise)
        legs_over = [
            Leg(rise, p.transit_speed, p.accel, label="rise", role=LegRole.RISE),
            *([unwind] if unwind is not None else []),
            self._to_tool_down(rise, target, top),
            Leg(over, p.transit_speed, p.accel, label="over", role=LegRole.OVER),
        ]
        ft = getattr(self.rig, "ft", None)
        guard = None
        zero: list[Leg] = []
        if ft is not None:
            zero = [action_leg(None, "settle", dwell=0.1), action_leg(ft.zero, "zero F/T")]

            def guard() -> bool:
                return ft.wrench().force_magnitude > p.top_force

        legs_down = [
            Leg(
                near,
                p.transit_speed,
                p.accel,
                label="down to pre-grasp",
                role=LegRole.PRE_GRASP_DOWN,
            ),
            self._jaws_leg("open"),
            *zero,
            Leg(grasp, p.approach_speed, p.accel, guard=guard, label="approach"),
            self._jaws_leg("close"),
        ]
        return legs_over, legs_down, grasp

    def _jaws_leg(self, to: str) -> Leg:
        """Open the jaws fully or close them (``to``: "open" or "close"), until they stop."""
        g = self.rig.gripper
        width = float(g.max_width) if to == "open" else 0.0
        return action_leg(
            lambda: g.move(width, self.params.force),
            to,
            until=lambda: not g.state().busy,
            dwell=0.05,
        )

    def _pose(self, xy: np.ndarray, z: float, q: tuple[float, ...]) -> Pose:
        return self.clear_of_table(Pose((float(xy[0]), float(xy[1]), float(z)), q), "grasp pose")

    def _rank_by_free_space(self, cands: list[sf.GraspCandidate]) -> list[sf.GraspCandidate]:
        """Prefer approaches whose arm corridor is known empty (stable sort).

        With a lateral tool the wrist and forearm reach back along the
        approach, low over the table: behind the pre-grasp they sweep where a
        neighbour may stand. Points of that corridor that are known free (the
        memory's free space: empty descents, probe bands, binned objects) or
        off the table count; an approach from the unexplored side ranks lower.
        """
        mem = memory_of(self)
        ws = self.rig.workspace
        table = geo.Rect(ws.x_range[0], ws.x_range[1], ws.y_range[0], ws.y_range[1])

        bx, by = ws.basket_xy
        hx = ws.basket_size[0] / 2 + self.params.basket_margin
        hy = ws.basket_size[1] / 2 + self.params.basket_margin
        basket = geo.Rect(bx - hx, bx + hx, by - hy, by + hy)

        def known(c: sf.GraspCandidate) -> float:
            d = np.asarray(c.approach, dtype=float)
            pre = np.asarray(c.target, dtype=float) - d * self.params.approach_distance
            pts = [pre - d * t for t in (0.0, 0.1, 0.2, 0.3, 0.4)]
            if any(basket.contains(q) for q in pts):
                return -_BASKET_PENALTY  # the wrist would meet the basket's wall: try last
            ok = [not table.contains(q) or mem.free.contains(q) for q in pts[1:]]
            return sum(ok) / len(ok)

        return sorted(cands, key=lambda c: -(c.score + self.params.free_weight * known(c)))

    def _unwind(self, here: Pose) -> Leg | None:
        """A full turn of wrist 3 back towards its home angle, when the probes wound it up.

        The probes turn the tool about the vertical; after a few rounds wrist 3
        can sit more than half a turn from its home angle, and the straight line
        to the tool-down orientation would then need it past its +-360 degree
        limit (the planner refuses it as a singularity crossing). Turning it a
        whole turn leaves the tool's pose unchanged, high above the objects.
        """
        q = np.asarray(self.rig.arm.joint_positions(), dtype=float)
        home6 = float(self.rig.workspace.home_q[5])
        k = round((home6 - q[5]) / (2 * math.pi))
        if k == 0:
            return None
        q[5] += 2 * math.pi * k
        return Leg(
            here,
            self.params.unwind_speed,
            self.params.home_accel,
            label="unwind",
            joints=q,
            role=LegRole.UNWIND,
        )

    def _home_joints(self, here: Pose) -> Leg:
        """A joint move to the workspace's home posture (tool down, high over the table)."""
        p = self.params
        return Leg(
            here,
            p.home_speed,
            p.home_accel,
            label="home joints",
            role=LegRole.HOME_JOINTS,
            joints=np.asarray(self.rig.workspace.home_q, dtype=float),
        )

    def _to_tool_down(self, here: Pose, pre: np.ndarray, top: float) -> Leg:
        """The move to the tool-down orientation above the pre-grasp, where the turn starts.

        A straight line at the clearance height, in the tool-down orientation the
        localization started from (the home posture's, kept in the run memory): a
        joint move to home from over the table swings the wrist low and can knock
        over a tall neighbour.
        """
        p = self.params
        q_down = memory_of(self).home_quat
        if q_down is None:
            return replace(self._home_joints(here), label="home", role=LegRole.HOME)
        return Leg(
            Pose((float(pre[0]), float(pre[1]), top), q_down),
            p.transit_speed,
            p.accel,
            label="home",
            role=LegRole.HOME,
        )

    def _next_attempt(self, same: bool = False) -> None:
        """Plan the next candidate (or, with ``same``, the current one through the other turn)."""
        p = self.params
        self.home_joints_tried = False
        arm = self.rig.arm
        if same and self.ref_try + 1 < len(_REF_TURNS_DEG):
            self.ref_try += 1
        else:
            same = False
        while not same:
            self.index += 1
            self.ref_try = 0
            if self.index >= len(self.cands) or self.attempts >= p.max_attempts:
                self.runner = None
                return
            c = self.cands[self.index]
            if c.kind is sf.GraspKind.TOP:
                planned = self._top_legs(c)
                if planned is None:
                    self.skipped += 1
                    continue
                self.legs_over, self.legs_down, self.target_pose = planned
                self.cand = c
                self.phase = GraspPhase.OVER
                self.runner = self.run_legs(self.legs_over)
                self._emit_attempt()
                return
            d = np.asarray(c.approach, dtype=float)
            target = np.asarray(c.target, dtype=float)
            q = tuple(float(v) for v in geo.lateral_grasp_quat(d))
            pre = target - d * p.approach_distance
            grasp = self._pose(target, self.z, q)
            pre_low = self._pose(pre, self.z, q)
            high = self._pose(pre, max(p.clearance, self.z + 0.1), q)
            if not (arm.reachable(grasp) and arm.reachable(pre_low) and arm.reachable(high)):
                self.skipped += 1
                continue
            break
        c = self.cands[self.index]
        d = np.asarray(c.approach, dtype=float)
        target = np.asarray(c.target, dtype=float)
        q = tuple(float(v) for v in geo.lateral_grasp_quat(d))
        pre = target - d * p.approach_distance
        grasp = self._pose(target, self.z, q)
        pre_low = self._pose(pre, self.z, q)
        high = self._pose(pre, max(p.clearance, self.z + 0.1), q)
        here = arm.tcp_pose()
        top = max(float(here.xyz[2]), float(high.xyz[2]))
        # From the tool-down home posture, turn into the lateral orientation through a
        # reference approach along -x (else +x), then about the vertical to the
        # candidate's: this keeps a UR arm's wrist above the tool (a direct turn often
        # ends wrist-down, and a wrist-down descent meets the table). Measured over the
        # table in the simulator (docs/plus.md).
        a = math.radians(_REF_TURNS_DEG[self.ref_try])
        q_ref = tuple(float(v) for v in geo.lateral_grasp_quat((math.cos(a), math.sin(a))))
        rise = here.with_position((here.xyz[0], here.xyz[1], top))
        unwind = self._unwind(rise)
        self.legs_over = [
            Leg(rise, p.transit_speed, p.accel, label="rise", role=LegRole.RISE),
            *([unwind] if unwind is not None else []),
            self._to_tool_down(rise, pre, top),
            Leg(
                Pose((float(pre[0]), float(pre[1]), top), q_ref),
                p.transit_speed,
                p.accel,
                label="reference turn",
                role=LegRole.REFERENCE_TURN,
                optional=True,
            ),
            Leg(
                high.with_position((pre[0], pre[1], top)),
                p.transit_speed,
                p.accel,
                label="over",
                role=LegRole.OVER,
            ),
        ]
        legs = self.legs_over
        self.legs_down = [
            Leg(
                pre_low,
                p.transit_speed,
                p.accel,
                label="down to pre-grasp",
                role=LegRole.PRE_GRASP_DOWN,
            ),
            self._jaws_leg("open"),
            Leg(grasp, p.approach_speed, p.accel, label="approach"),
            self._jaws_leg("close"),
        ]
        self.cand = self.cands[self.index]
        self.target_pose = grasp
        self.phase = GraspPhase.OVER
        self.runner = self.run_legs(legs)
        self._emit_attempt()

    def _emit_attempt(self) -> None:
        self.emit(
            "grasp_attempt",
            f"grasp attempt {self.attempts + 1}: {self.cand.label}, "
            f"{self.cand.across * 100:.1f} cm across",
            index=self.attempts,
            pose=[*self.target_pose.position],
            candidate=self.cand.label,
            expected_width=self.cand.across,
        )

    def _replan(self, shape: sf.Shape, *, rank: bool) -> None:
        """Take ``shape`` as the outline; the candidates not tried yet become its (``rank``: by corridor)."""
        tried = {c.label for c in self.cands[: self.index + 1]}
        rest = sf.grasp_candidates(
            shape,
            max_opening=float(self.rig.gripper.max_width),
            min_clearance=self.params.min_clearance,
        )
        rest = [c for c in rest if c.label not in tried]
        self.shape = shape
        self.cands = self.cands[: self.index + 1] + (
            self._rank_by_free_space(rest) if rank else rest
        )

    def _turned_square(self) -> None:
        """The jaws closed across a diagonal: a near-square's faces lie 45 degrees off.

        The width then measures the diagonal, not a side, so the outline keeps
        its size; a near-square outline (sides within 30 %) is turned by 45
        degrees and the candidates not tried yet are ranked for it, so the next
        attempt closes on two faces. A long outline is left as it was.
        """
        s = self.shape
        if s.kind != "rect" or s.length > 1.3 * s.width:
            return
        turned = sf.Shape("rect", s.center, s.yaw + math.pi / 4, s.length, s.width)
        self._replan(turned, rank=True)
        self.emit(
            "info",
            f"jaws across a diagonal: outline turned to yaw {math.degrees(turned.yaw):.0f} deg",
            shape=turned.to_json(),
        )

    def _depth_along(self, approach: Any) -> float:
        """The fitted outline's size along a horizontal direction (m)."""
        s = self.shape
        if s.kind != "rect":
            return float(s.length)
        d = geo.unit(np.asarray(approach, dtype=float))
        u = s.axis
        return abs(float(d @ u)) * s.length + abs(float(d[0] * u[1] - d[1] * u[0])) * s.width

    def _measured(self, width: float) -> None:
        """The jaws closed on the object at ``width``: a measurement of its size across them.

        The shape's dimension across this candidate's jaws becomes the measured
        one and the candidates not tried yet are ranked again for the corrected
        shape (a fit that mistook the object's width is corrected by one touch).
        """
        s = self.shape
        if s.kind != "rect":
            return
        d = np.asarray(self.cand.approach, dtype=float)
        along_long = abs(float(d @ s.axis)) >= abs(float(d @ np.array([-s.axis[1], s.axis[0]])))
        length, width_ = (s.length, width) if along_long else (width, s.width)
        if length < width_:
            length, width_ = width_, length
            yaw = s.yaw + math.pi / 2
        else:
            yaw = s.yaw
        fixed = sf.Shape("rect", s.center, yaw, length, width_)
        self._replan(fixed, rank=False)
        self.emit(
            "info",
            f"jaw width {width * 100:.1f} cm measured: outline now {length * 100:.1f} x "
            f"{width_ * 100:.1f} cm",
            shape=fixed.to_json(),
        )

    def update(self) -> Status:
        """Drive the attempts."""
        if self.error is not None:
            return self.fail(self.error)
        p = self.params
        g = self.rig.gripper
        while True:
            if self.runner is None:
                self.write("grasp_attempts", self.attempts)
                return self.fail(
                    f"empty grasp after {self.attempts} ranked attempts"
                    + (f" ({self.skipped} unreachable skipped)" if self.skipped else "")
                )
            r = self.runner.poll()
            if r is LegOutcome.RUNNING:
                return Status.RUNNING
            if r is LegOutcome.ERROR:
                leg = self.runner.current
                self.emit("info", f"grasp candidate {self.cand.label}: {self.runner.error}")
                if leg is not None and leg.role in (LegRole.OVER, LegRole.REFERENCE_TURN):
                    self._next_attempt(same=True)  # the other reference turn, then the next
                    continue
                if leg is not None and leg.role is LegRole.HOME and not self.home_joints_tried:
                    # The straight line to the tool-down orientation left the workspace
                    # (from a lateral pose near the base): a joint move to the home posture
                    # instead, high above the objects, then the rest of the way over.
                    self.home_joints_tried = True
                    rest = self.runner.legs[self.runner.index + 1 :]
                    self.runner = self.run_legs(
                        [self._home_joints(self.rig.arm.tcp_pose()), *rest],
                    )
                    continue
                if leg is not None and leg.role in (
                    LegRole.RISE,
                    LegRole.UNWIND,
                    LegRole.HOME,
                    LegRole.HOME_JOINTS,
                    LegRole.PRE_GRASP_DOWN,
                ):
                    self.skipped += 1
                    self._next_attempt()
                    continue
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.OVER:
                top = self.cand.kind is sf.GraspKind.TOP
                if not top and not wrist_up(self.rig.arm.joint_positions()):
                    self.emit("info", f"grasp candidate {self.cand.label}: wrist below the tool")
                    self._next_attempt(same=True)
                    continue
                self.phase = GraspPhase.APPROACH
                self.runner = self.run_legs(self.legs_down)
                continue
            if self.phase is GraspPhase.APPROACH:
                self.attempts += 1
                st = g.state()
                expected = self.cand.across
                fits = p.width_ratio * expected <= st.width <= expected + p.max_width_excess
                if self.cand.kind is sf.GraspKind.TOP:
                    # From above the jaws may close across a lying bottle's rounded body at a
                    # slant: anything held short of the full opening is lifted and checked.
                    fits = p.width_ratio * expected <= st.width <= float(g.max_width) - 0.01
                # Closed at the shape's other side instead (the fit swapped its sides):
                # still a grasp across two faces, not across a diagonal.
                fits = fits or abs(st.width - self.shape.length) <= p.other_side_tol
                if holds_object(g, p.min_width) and fits:
                    here = self.rig.arm.tcp_pose()
                    self.closed_width = float(st.width)
                    self.phase = GraspPhase.LIFT
                    self.runner = self.run_legs(
                        [
                            Leg(
                                here.with_position(here.xyz + [0.0, 0.0, p.lift]),
                                p.transit_speed,
                                p.accel,
                                label="lift",
                            )
                        ],
                    )
                    continue
                why = "empty grasp"
                if holds_object(g, p.min_width):
                    why = "jaws on an edge" if st.width < expected else "jaws across a diagonal"
                self.emit(
                    "grasp_result",
                    f"{why}: closed at {st.width * 100:.1f} cm, fitted {expected * 100:.1f} cm",
                    success=False,
                    width=float(st.width),
                    expected_width=expected,
                )
                if self.cand.kind is sf.GraspKind.TOP:
                    pass  # the outline's length is not in question
                elif why == "empty grasp" and not self.top_added:
                    # Closed on nothing at grasp height on a fitted outline: the object
                    # lies lower than the jaws (tipped by a probe, shorter than its outline
                    # says it stands). Grasps from above come next.
                    tops = self._top_candidates(self.shape, lying=True)
                    if tops:
                        self.top_added = True
                        self.cands[self.index + 1 : self.index + 1] = tops
                        self.emit(
                            "info",
                            "closed on nothing at grasp height: grasps from above next",
                        )
                elif why == "jaws across a diagonal":
                    self._turned_square()
                elif holds_object(g, p.min_width):
                    self._measured(float(st.width))
                self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.LIFT:
                if self.runner is not None and r is LegOutcome.DONE:
                    st = g.state()
                    if holds_object(g, p.min_width):
                        self.write("grasp_pose", self.target_pose)
                        self.write("grasp_attempts", self.attempts)
                        self.write("grasp_width", float(st.width))
                        self.write("grasp_depth", self._depth_along(self.cand.approach))
                        self.emit(
                            "grasp_result",
                            f"object grasped ({self.cand.label}): jaws at "
                            f"{st.width * 100:.1f} cm, fitted {self.cand.across * 100:.1f} cm",
                            success=True,
                            width=float(st.width),
                            expected_width=self.cand.across,
                        )
                        self.feedback_message = f"grasped on attempt {self.attempts}"
                        return Status.SUCCESS
                    self.emit(
                        "grasp_result",
                        "object slipped while lifting",
                        success=False,
                        width=float(st.width),
                    )
                    self.phase = GraspPhase.FAILED
                else:
                    r2 = self.runner.poll()
                    if r2 is LegOutcome.RUNNING:
                        return Status.RUNNING
                    if r2 is LegOutcome.DONE:
                        r = LegOutcome.DONE
                        continue
                    self.phase = GraspPhase.FAILED
            if self.phase is GraspPhase.FAILED:
                here = self.rig.arm.tcp_pose()
                d = np.asarray(self.cand.approach, dtype=float)
                back = here.xyz[:2] - d * p.approach_distance
                lift = 0.0
                if self.cand.kind is sf.GraspKind.TOP:
                    back, lift = here.xyz[:2], 0.1  # straight up, off the object
                self.phase = GraspPhase.BACKOUT
                self.runner = self.run_legs(
                    [
                        self._jaws_leg("open"),
                        Leg(
                            here.with_position((back[0], back[1], here.xyz[2] + lift)),
                            p.transit_speed,
                            p.accel,
                            label="back out",
                            optional=True,
                        ),
                    ],
                )
                continue
            if self.phase is GraspPhase.BACKOUT:
                self._next_attempt()
                continue


# --------------------------------------------------------------------------- bookkeeping


@dataclass(frozen=True)
class RecordOutcomeParams:
    """Parameters of :class:`RecordOutcome`."""

    outcome: str = _doc("binned", "binned (the object went to the basket) or failed.")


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
        "shape": Port("any", "The fitted outline, if the localization got one."),
        "footprint": Port("Footprint", "The skin contact's footprint."),
    }
    OUTPUTS = {"plus_memory": _MEMORY_PORT}

    def update(self) -> Status:
        """Update the memory (one tick)."""
        mem = memory_of(self)
        fp = self.read("footprint", None)
        shape = self.read("shape", None)
        rect = geo.Rect.from_corners(fp.corners) if isinstance(fp, Footprint) else None
        xy = None
        if isinstance(shape, dict) and rect is not None and rect.contains(shape["center"]):
            xy = tuple(float(v) for v in shape["center"])
        elif isinstance(shape, dict) and rect is None:
            xy = tuple(float(v) for v in shape["center"])
        elif rect is not None:
            xy = tuple(float(v) for v in rect.center)
        if xy is None:
            return Status.SUCCESS
        if self.params.outcome == "binned":
            mem.binned.append({"xy": xy, "shape": shape, "t": self.now()})
            if isinstance(shape, dict):
                mem.free.carve(shape_from_json(shape).polygon())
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
            "info",
            f"attempt failed at ({xy[0]:.3f}, {xy[1]:.3f}), {rec['count']} time(s)",
            xy=list(xy),
            count=rec["count"],
        )
        self.feedback_message = f"booked as failed ({rec['count']})"
        return Status.SUCCESS


BEHAVIOURS = [DescendRecorded, ProbeShapeFT, RankedGrasp, RecordOutcome]
