"""Shape-aware F/T localization: find the object in the footprint, probe it, fit its outline.

:class:`ProbeShapeFT` finds the object inside the pad's footprint with F/T
scan lines (centre line first, at most one object width apart), then probes
it from several directions (converging on the running estimate) and fits a
rectangle or circle (:mod:`behaviours.shape_fit`) with the F/T force
direction as a surface-normal cue; it writes the shape, its centre and height
(docs/plus.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from behaviours import geometry as geo
from behaviours import shape_fit as sf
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
from behaviours.run_memory import MEMORY_PORT, memory_of
from bt_blind.behaviour import Port, Status
from hardware.interfaces import Footprint, Pose

__all__ = [
    "ProbeKind",
    "ProbePhase",
    "ProbeShapeParams",
    "ProbeShapeFT",
]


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
        "shape": Port("FittedOutline", "The fitted outline: shape, fit quality, rival shape."),
        "center": Port("Point2", "The fitted centre (x, y)."),
        "grasp_z": Port("float", "Grasp height (m)."),
        "approach": Port("Vector2", "Radial approach direction (for the paper's lattice)."),
        "plus_memory": MEMORY_PORT,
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
        doubtful = fit.rms > p.max_rms or not (0.02 <= shape.width <= 0.3)
        if not p.min_width <= shape.width <= p.max_length:
            # No object of the set is that thin (or that wide): the probes met something
            # the model cannot explain (an object pushed while probed). Grasping such an
            # outline only closes on air; fail, so the tree books it and looks again.
            return self.fail(
                f"fitted outline {shape.length * 100:.1f} x {shape.width * 100:.1f} cm "
                f"(rms {fit.rms * 1000:.1f} mm) is no object: localization refused"
            )
        outline = sf.FittedOutline(
            shape, fit.rms, fit.hits, fit.misses, fit.rival_rms, bool(doubtful), fit.rival
        )
        ws = self.rig.workspace
        radial = geo.unit(shape.c) if np.linalg.norm(shape.c) > 1e-6 else np.array([0.0, 1.0])
        self.write("shape", outline)
        self.write("center", shape.c.copy())
        self.write("grasp_z", float(ws.table_z + p.grasp_height))
        self.write("approach", radial)
        self.emit(
            "object_localized",
            f"fitted {shape.kind} at ({shape.center[0]:.3f}, {shape.center[1]:.3f}), "
            f"yaw {math.degrees(shape.yaw):.0f} deg, {shape.length * 100:.1f} x "
            f"{shape.width * 100:.1f} cm, rms {fit.rms * 1000:.1f} mm"
            + (" (doubtful)" if doubtful else ""),
            shape=outline.to_json(),
            probes=len(self.records),
            notes=list(self.notes),
            records=[
                [list(r.origin), list(r.direction), list(r.stop), r.hit, r.normal]
                for r in self.records
            ],
        )
        self.feedback_message = f"{shape.kind} fitted"
        return Status.SUCCESS
