"""Shape-aware F/T localization as steps of a tree: plan the lines, probe one line, fit.

``trees/localize_plus.yaml`` composes them (docs/plus.md):

* :class:`PlanSearchLines` -- the search lines across the skin contact's
  footprint (centre line first, at most one object width apart; lines over
  known free space skipped), in a fresh :class:`~behaviours.probe_plan.ProbeSession`;
* :class:`ProbeLine` -- one guarded F/T scan line from the session's queue,
  recorded with its stop and force direction; FAILURE, quietly, when the queue
  is empty, which ends the tree's loop over the lines;
* :class:`PlanProbeRound` -- the next round of probes converging on the
  running estimate (round 1 from the first contact, round 2 through a circle's
  centre, round 3 square to a poor fit's faces);
* :class:`LeaveProbedObject` -- back off the last contact and rise;
* :class:`FitOutline` -- a rectangle or circle fitted to the records
  (:func:`behaviours.probe_plan.trimmed_fit`): ``shape``, ``center``, ``grasp_z``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from functools import partial
from typing import Literal

import numpy as np

from behaviours import geometry as geo
from behaviours import probe_plan as pp
from behaviours import shape_fit as sf
from behaviours.force_watch import PushCusum, RestNoise, ScanTare, paced_speed, rest_count
from behaviours.legs import (
    PROBE_JAW_FORCE,
    TRANSIT_ACCEL,
    Leg,
    LegOutcome,
    LegRole,
    LegRunner,
    action_leg,
    jaws_leg,
)
from behaviours.motion import DrivesArm, MovingBehaviour
from behaviours.probe_plan import ProbeKind
from behaviours.run_memory import MEMORY_PORT, memory_of
from bt_blind.behaviour import BlindBehaviour, Pending, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Footprint, Pose

__all__ = [
    "SESSION_PORT",
    "PlanSearchLinesParams",
    "PlanSearchLines",
    "ProbeLineParams",
    "ProbeLine",
    "PlanProbeRoundParams",
    "PlanProbeRound",
    "LeaveProbedObjectParams",
    "LeaveProbedObject",
    "FitOutlineParams",
    "FitOutline",
    "BEHAVIOURS",
]

#: The session the probe steps share (a ProbeSession, made by PlanSearchLines).
#: How far a search start the arm cannot reach is pulled in along its line, at most, and
#: in which steps (m): a little nearer still starts behind the object's far side.
START_PULL_MAX, START_PULL_STEP = 0.12, 0.02

#: How many times a probe that landed on its object is started again further out.
LANDED_RETRIES = 2

SESSION_PORT = Port(
    "ProbeSession",
    "The localization's probe session (lines and records); read-write for the steps that "
    "change it.",
)


def _session(b: BlindBehaviour) -> pp.ProbeSession | None:
    s = b.read("probe", None)
    return s if isinstance(s, pp.ProbeSession) else None


# --------------------------------------------------------------------------- search lines


@dataclass(frozen=True)
class PlanSearchLinesParams:
    """Parameters of :class:`PlanSearchLines`."""

    probe_height: float = param(
        0.05, "Probe this high above the table (m): low, so a touch cannot tip the object."
    )
    transit_above: float = param(
        0.15, "Move between probes this far above the pad's lowest point at contact (m)."
    )
    transit_floor: float = param(
        0.32,
        "Move between probes at least this high (m): the pad's lowest point says little about "
        "a neighbour's height, and the tallest object (the windex) stands 27 cm.",
    )
    line_spacing: float | None = param(
        None, "Spacing of the search lines (m); default probe width + min_object (no gap)."
    )
    min_object: float = param(0.045, "Narrowest object side that must not slip between lines (m).")
    start_margin: float = param(0.14, "Start search lines this far outside the footprint (m).")
    half_width: float = param(
        0.03, "Half the probe's width across the move (m): one finger's face (6 cm)."
    )
    half_depth: float = param(
        0.105,
        "How far the probe's front leads the TCP (m): the leading finger's outer face with the "
        "jaws open along the move (7.5 cm + 3 cm finger).",
    )
    body_half_width: float = param(
        0.035,
        "The gripper body as a second probe part (m, across the move; 0: none): it meets "
        "objects taller than about 13 cm beside the finger's band.",
    )
    body_half_depth: float = param(0.055, "How far the gripper body leads the TCP (m).")


class PlanSearchLines(BlindBehaviour):
    """Start a probe session: heights, the probe's geometry and the search lines.

    Search lines run across the skin contact's footprint towards the base, as
    in the paper's Alg. 1, centre line first, spaced so that no object of
    ``min_object`` fits between two probe strips; a line whose strip is
    already known free (the run memory) is skipped. FAILURE without a
    footprint or when it lies outside the workspace.
    """

    NAME = "PlanSearchLines"
    Params = PlanSearchLinesParams
    NEEDS = ("arm",)
    INPUTS = {
        "footprint": Port("Footprint", "The contacting pad's inflated footprint."),
        "min_z": Port("float", "The pad's lowest point at contact (m)."),
    }
    OUTPUTS = {"probe": SESSION_PORT, "plus_memory": MEMORY_PORT}

    def update(self) -> Status:
        """Plan the session; SUCCESS (its queue may be empty: every line known free)."""
        p = self.params
        fp = self.read("footprint", None)
        if not isinstance(fp, Footprint):
            return self.fail("no footprint to search (the rough scan found no contact)")
        ws = self.rig.workspace
        mem = memory_of(self)
        if mem.home_quat is None:
            # The tool-down orientation the localization starts from (after MoveHome).
            mem.home_quat = tuple(float(v) for v in self.rig.arm.tcp_pose().quat)
        probe_z = float(ws.table_z + p.probe_height)
        min_z = float(self.read("min_z", fp.min_z))
        transit_z = max(min_z + p.transit_above, probe_z + 0.1, ws.table_z + p.transit_floor)
        rect = geo.Rect.from_corners(fp.corners).clip(
            (ws.x_range[0] - 0.05, ws.x_range[1] + 0.05), (ws.y_range[0], ws.y_range[1] + 0.1)
        )
        if rect is None:
            return self.fail("the footprint lies outside the workspace")
        extra = ((p.body_half_width, p.body_half_depth),) if p.body_half_width > 0 else ()
        geometry = pp.ProbeGeometry(p.half_width, p.half_depth, extra)
        spacing = p.line_spacing or (2 * p.half_width + p.min_object)
        lines, notes = pp.search_lines(
            rect, ws.y_range[0], spacing, p.half_width, p.start_margin, mem.free
        )
        self.write("probe", pp.ProbeSession(geometry, probe_z, transit_z, lines, notes=notes))
        self.feedback_message = f"{len(lines)} search lines"
        return Status.SUCCESS


# --------------------------------------------------------------------------- one probe line


@dataclass(frozen=True)
class LeaveProbedObjectParams:
    """Parameters of :class:`LeaveProbedObject` (and the moves of :class:`ProbeLine`)."""

    backoff: float = param(0.03, "After a contact, back off this far before rising (m).")
    scan_speed: float = param(0.08, "Guarded scan speed (m/s), the paper's; the back off's too.")
    scan_accel: float = param(0.5, "Scan acceleration (m/s^2).")
    transit_speed: float = param(0.4, "Speed of the moves between probes (m/s).")


@dataclass(frozen=True)
class ProbeLineParams(LeaveProbedObjectParams):
    """Parameters of :class:`ProbeLine`."""

    descend_speed: float = param(0.2, "Speed of the descent to the probe height (m/s).")
    force_threshold: float = param(
        3.0, "Lateral force (N) that counts as a contact (the floor of the measured thresholds)."
    )
    debounce: int = param(
        3, "Ticks in a row above force_threshold that make a contact (rest_samples 0 only)."
    )
    rest_samples: int = param(
        12,
        "Ticks of F/T readings at rest after zeroing: their mean is tared off and their spread "
        "sets the scan's thresholds (0: the fixed force_threshold and debounce).",
    )
    push_drift: float = param(
        2.0,
        "CUSUM drift (N): half the smallest steady push to detect (a light object sliding "
        "away resists with its sliding friction, about 4 N).",
    )
    push_sigmas: float = param(8.0, "The CUSUM's alarm level, in rest standard deviations.")
    guard_sigmas: float = param(
        6.0, "Transit and descent guards: at least this many rest standard deviations of force."
    )
    spike_sigmas: float = param(
        5.0, "One reading's lateral force above this many rest standard deviations is a contact."
    )
    slow_noise: float = param(
        1.5,
        "Above this measured F/T noise (N, rest standard deviation) the scan slows in "
        "proportion, down to min_scan_speed: the CUSUM's alarm level grows with the noise, "
        "and so would the distance an object is pushed before it alarms (0: never).",
    )
    min_scan_speed: float = param(0.02, "The slowest scan the noise may ask for (m/s).")
    max_rest_samples: int = param(
        120,
        "Above slow_noise, up to this many rest readings, so that the tare's error stays what "
        "it is at slow_noise (rest_samples * (noise / slow_noise)^2; rest_samples: never more).",
    )
    scan_tare_lag: int = param(
        50,
        "The scan's readings join the rest readings in its tare once they are this many "
        "ticks old (force_watch.ScanTare; 0: the rest readings alone).",
    )
    landing_threshold: float = param(6.0, "Force (N) that aborts a descent to the probe height.")
    transit_guard: float = param(12.0, "Force (N) that stops a transit move (it met something).")
    settle: float = param(0.1, "Rig seconds at rest before zeroing the F/T sensor.")
    side_cos: float = param(
        0.5, "A contact force closer to the move's normal than this (cosine) is a side graze."
    )
    stop_on_contact: bool = param(
        False, "A contact ends the round: the lines left in the queue are dropped (the search)."
    )
    plan_tolerance: float = param(
        0.01,
        "A line whose moves to its start the envelope ended further than this (m) from the "
        "start or the probe height is not scanned.",
    )

    def scan_guard(self, sigma: float) -> PushCusum:
        """The scan's contact guard for a sensor of measured noise ``sigma`` (N)."""
        return PushCusum(
            drift=self.push_drift,
            limit=max(self.force_threshold, self.push_sigmas * sigma),
            spike=max(self.force_threshold, self.spike_sigmas * sigma),
        )


class ProbeLine(DrivesArm):
    """Run the session's next probe line: rise, over its start, zero, down, guarded scan.

    The line's record (start, direction, stop, hit, the F/T force direction)
    goes to the session and its strip into the run memory's free space. A
    descent that lands on something is queued again further out (twice at
    most); a line whose moves to its start the envelope ended short of it is
    not scanned. SUCCESS after each line, whatever it met; FAILURE, without a failure
    event, when no line is left: the end of the tree's loop over the lines.
    """

    NAME = "ProbeLine"
    Params = ProbeLineParams
    NEEDS = ("arm", "ft")
    OUTPUTS = {"probe": SESSION_PORT, "plus_memory": MEMORY_PORT}

    def initialise(self) -> None:
        """Take the next line with a reachable start; plan its legs."""
        self.runner: LegRunner | None = None
        self.session = _session(self)
        self.line: pp.QueuedLine | None = None
        s = self.session
        while s is not None and s.queue:
            line = s.queue.pop(0)
            t = self._reachable_start(line)
            if t is None:
                s.notes.append(f"{line.kind.value} probe start unreachable")
                continue
            if np.linalg.norm(t - line.start) > 1e-9:
                s.notes.append(
                    f"{line.kind.value} probe start pulled "
                    f"{np.linalg.norm(t - line.start) * 100:.0f} cm in"
                )
                line.start = t
            self.line = line
            self.runner = self.run_legs(self._legs(line))
            return

    def _reachable_start(self, line: pp.QueuedLine) -> np.ndarray | None:
        """The start, pulled up to 12 cm along the line while the arm cannot reach it.

        A footprint at the table's far end puts the search start beyond the UR10e's
        reach at the transit height; a start a little nearer still begins behind
        the object's far side (the footprint is inflated beyond the object).
        """
        arm = self.rig.arm
        s = self.session
        assert s is not None
        d = geo.unit(line.end - line.start)
        q = tuple(float(v) for v in geo.probe_down_quat(d))
        top = max(s.transit_z, float(arm.tcp_pose().xyz[2]))  # as _legs moves
        for pull in np.arange(0.0, START_PULL_MAX + 1e-4, START_PULL_STEP):
            t = line.start + d * pull
            if arm.reachable(Pose((t[0], t[1], top), q)) and arm.reachable(
                Pose((t[0], t[1], s.probe_z), q)
            ):
                return t
        return None

    def _legs(self, line: pp.QueuedLine) -> list[Leg]:
        """Up to transit height, over the start, zero, down to probe height, guarded scan."""
        p = self.params
        s = self.session
        assert s is not None
        start, end = line.start, line.end
        q = tuple(float(v) for v in geo.probe_down_quat(geo.unit(end - start)))
        here = self.rig.arm.tcp_pose()
        top = max(s.transit_z, float(here.xyz[2]))
        legs: list[Leg] = []
        last = s.last
        if last is not None and last.hit and here.xyz[2] < top - 1e-3:
            # Leave the last contact sideways first: a finger that rose while pressing on
            # the object could catch an overhang (a bottle's head) and drag it along.
            back = here.xyz[:2] - last.d * p.backoff
            here = here.with_position((back[0], back[1], here.xyz[2]))
            legs.append(Leg(here, p.scan_speed, p.scan_accel, label="back off", optional=True))
        if here.xyz[2] < top - 1e-3:
            up = here.with_position((here.xyz[0], here.xyz[1], top))
            legs.append(Leg(up, p.transit_speed, TRANSIT_ACCEL, label="rise", role=LegRole.RISE))
        grip = self.rig.gripper
        if grip is not None and grip.state().width < grip.max_width - 0.005:
            # Jaws open along the move: the leading finger is the probe. Its face meets
            # the object low down, before the gripper body (which would push a tall,
            # light object over near its top).
            legs.append(jaws_leg(grip, float(grip.max_width), PROBE_JAW_FORCE, "open jaws"))
        legs += [
            *self._zero_legs(),
            Leg(
                Pose((start[0], start[1], top), q),
                p.transit_speed,
                TRANSIT_ACCEL,
                guard=lambda: self._pressed(p.transit_guard),
                label="to probe start",
            ),
            *self._zero_legs(),
            Leg(
                Pose((start[0], start[1], s.probe_z), q),
                p.descend_speed,
                TRANSIT_ACCEL,
                guard=lambda: self._pressed(p.landing_threshold),
                label="down to probe height",
                role=LegRole.PROBE_DOWN,
            ),
        ]
        self.scan_leg = Leg(
            Pose((end[0], end[1], s.probe_z), q),
            p.scan_speed,
            p.scan_accel,
            guard=self._touched,
            label="scan",
            role=LegRole.SCAN,
        )
        self.scanning = False
        self.streak = 0
        self.streak_pose: Pose | None = None
        self.rest = RestNoise()
        self.cusum: PushCusum | None = None
        self.tare: ScanTare | None = None
        self.poses: deque[Pose] = deque(maxlen=128)
        self.heading = geo.unit(end - start)
        self.scan_end: np.ndarray | None = None
        return legs

    def _scanned(self, leg: Leg, start: Pose, end: Pose, touched: bool) -> None:
        """Keep where the scan actually ended (the envelope may have ended it early)."""
        super()._scanned(leg, start, end, touched)
        if leg.role is LegRole.SCAN:
            self.scan_end = end.xyz[:2].copy()

    def _off_plan(self, line: pp.QueuedLine) -> str | None:
        """Why the arm, at the end of the moves before the scan, is not at the probe's start.

        Near the base the envelope can end the move to the start or the descent
        early. A scan from there would run too high or from elsewhere: into a
        tall bottle's top (tipping it over), and with a contact (or a free band)
        that would tell the fit something false. Such a line is not scanned.
        """
        s = self.session
        assert s is not None
        a = self.rig.arm.tcp_pose().xyz
        if abs(float(a[2]) - s.probe_z) > self.params.plan_tolerance:
            return f"its descent ended at z {a[2]:.3f}, not {s.probe_z:.3f}"
        off = float(np.linalg.norm(a[:2] - line.start))
        if off > self.params.plan_tolerance:
            return f"its moves ended {off * 100:.0f} cm from its start"
        return None

    def _zero_legs(self) -> list[Leg]:
        """Settle, zero the F/T sensor and (``rest_samples`` > 0) measure it at rest."""
        p = self.params
        legs = [
            action_leg(None, "settle", dwell=p.settle),
            action_leg(self.rig.ft.zero, "zero F/T"),
        ]
        if p.rest_samples > 0:
            legs.append(
                action_leg(self._start_rest, "measure F/T at rest", until=self._rest_sampled)
            )
        return legs

    def _pressed(self, threshold: float) -> bool:
        """A transit or descent guard: the force, tared, above ``threshold`` (and, measured at
        rest, above ``guard_sigmas`` standard deviations)."""
        samples = self.rig.ft.samples()  # every reading of the cycle, not the tick's last
        if self.params.rest_samples <= 0:
            return any(w.force_magnitude > threshold for w in samples)
        limit = max(threshold, self.params.guard_sigmas * self._sigma())
        mean = self.rest.mean()
        for w in samples:
            f = np.asarray(w.force, dtype=float)
            f[:2] -= mean
            if float(np.linalg.norm(f)) > limit:
                return True
        return False

    def _start_rest(self) -> None:
        """Begin the rest measurement (after zeroing, before the descent)."""
        self.rest = RestNoise()
        self.cusum = None
        self.tare = None

    def _rest_sampled(self) -> bool:
        """Take one rest reading; True once ``rest_samples`` are in, or above ``slow_noise``
        the more :func:`~behaviours.force_watch.rest_count` asks for."""
        f = self.rig.ft.wrench().force
        self.rest.add(f[0], f[1])
        p = self.params
        n = len(self.rest.samples)
        if n < p.rest_samples:
            return False
        if p.max_rest_samples > p.rest_samples:
            pooled = self.session.ft_noise if self.session is not None else None
            sigma = pooled.sigma_with(self.rest) if pooled is not None else self.rest.sigma()
            if n < rest_count(p.rest_samples, sigma, p.slow_noise, p.max_rest_samples):
                return False
        if self.session is not None:
            self.session.ft_noise.add(self.rest)
        return True

    def _scan_speed(self) -> float:
        """``scan_speed``, slowed for a noisy sensor (:func:`~behaviours.force_watch.paced_speed`)."""
        p = self.params
        if p.rest_samples <= 0:
            return p.scan_speed
        return paced_speed(p.scan_speed, self._sigma(), p.slow_noise, p.min_scan_speed)

    def _sigma(self) -> float:
        """The noise of the wrist force: pooled over the session's rest measurements."""
        if self.session is not None and self.session.ft_noise.dof > 0:
            return self.session.ft_noise.sigma()
        return self.rest.sigma()

    def _touched(self) -> bool:
        """The scan guard (the fixed threshold, or the rest-calibrated CUSUM)."""
        if self.params.rest_samples <= 0:
            return self._touched_fixed()
        if self.cusum is None or self.tare is None:
            self.cusum = self.params.scan_guard(self._sigma())
            self.tare = ScanTare(self.rest, self.params.scan_tare_lag)
        raw = self.rig.ft.wrench().force
        f = self.tare.tared(raw[0], raw[1])
        self.poses.append(self.rig.arm.tcp_pose())
        hit = self.cusum.update(-float(f @ self.heading), float(np.hypot(f[0], f[1])))
        if hit:
            back = min(self.cusum.run_start, len(self.poses) - 1)
            self.streak_pose = self.poses[-1 - back]
        return hit

    def _touched_fixed(self) -> bool:
        """The scan guard: the lateral force above threshold on ``debounce`` ticks in a row
        (in any reading of the tick's cycle).

        One noisy sample above the threshold is not a contact (with three times
        the F/T noise a single sample crosses 3 N every few ticks); the pose at the
        first tick of the streak is the contact's.
        """
        p = self.params
        if max(w.lateral_force for w in self.rig.ft.samples()) > p.force_threshold:
            if self.streak == 0:
                self.streak_pose = self.rig.arm.tcp_pose()
            self.streak += 1
        else:
            self.streak = 0
        return self.streak >= max(p.debounce, 1)

    def update(self) -> Status:
        """Run the line; record what it met; SUCCESS (FAILURE, quietly: no line left)."""
        s, line = self.session, self.line
        if s is None or line is None or self.runner is None:
            self.feedback_message = "no probe line left"
            return Status.FAILURE
        r = self.runner.poll()
        if r is LegOutcome.RUNNING:
            return Status.RUNNING
        if r is LegOutcome.DONE and not self.scanning:
            why = self._off_plan(line)
            if why is None:
                self.scanning = True
                self.runner = self.run_legs([replace(self.scan_leg, speed=self._scan_speed())])
                return Status.RUNNING
            s.last = None
            s.notes.append(f"{line.kind.value} probe not scanned: {why}")
            self.emit(EventKind.INFO, f"{line.kind.value} probe not scanned: {why} (the envelope)")
            self.feedback_message = f"{line.kind.value} line skipped"
            return Status.SUCCESS
        mem = memory_of(self)
        half = s.geometry.half_width * 0.8
        leg = self.runner.guard_leg
        if r is LegOutcome.GUARDED and leg is not None and leg.role is LegRole.SCAN:
            first = self.streak_pose or self.runner.guard_pose
            stop = first.xyz[:2].copy()
            f = np.asarray(self.rig.ft.wrench().force[:2], dtype=float)
            if self.tare is not None:
                f = f - self.tare.tare()  # the zeroing's own reading error is off it
            # A force across the move: the probe's side grazed the object. The fit's
            # band model explains such contacts too (finger and body bands); the
            # flag only changes where the first estimate is put.
            rec, side = pp.contact_record(line, stop, f, self.params.side_cos)
            s.records.append(rec)
            s.last = rec
            if s.first is None:
                s.first = (rec, side)
            mem.free.carve_band(line.start, stop, half)
            self.emit(
                EventKind.FT_CONTACT,
                f"{line.kind.value} probe: contact at ({stop[0]:.3f}, {stop[1]:.3f})",
                p=stop,
                v=rec.d,
                force=float(np.linalg.norm(f)),
                normal=rec.normal,
            )
            if self.params.stop_on_contact:
                s.queue.clear()  # found: converge on it
        elif r is LegOutcome.DONE:
            assert self.scan_end is not None
            end = self.scan_end
            rec = sf.ProbeRecord(
                tuple(map(float, line.start)),
                tuple(geo.unit(line.end - line.start)),
                tuple(map(float, end)),
                False,
            )
            s.records.append(rec)
            s.last = rec
            mem.free.carve_band(line.start, end, half)
        elif r is LegOutcome.GUARDED and leg is not None and leg.role is LegRole.PROBE_DOWN:
            # Resting on what it landed on: the next move rises straight up; a back off
            # along the last contact's line would drag that object (and tip it).
            s.last = None
            if line.tries < LANDED_RETRIES:
                # Landed on the object: start this probe further out (a search line
                # by more: the object may reach past the footprint's far side).
                d = geo.unit(line.end - line.start)
                out = 0.08 if line.kind is ProbeKind.SEARCH else 0.06
                s.queue.insert(
                    0, pp.QueuedLine(line.start - d * out, line.end, line.kind, line.tries + 1)
                )
            else:
                s.notes.append(f"{line.kind.value} probe landed on something")
        elif r is LegOutcome.GUARDED:
            s.last = None
            s.notes.append(f"{line.kind.value} probe bumped into something on the way")
        else:
            s.notes.append(f"{line.kind.value} probe: {self.runner.error}")
        self.feedback_message = f"{line.kind.value} line done"
        return Status.SUCCESS


# --------------------------------------------------------------------------- probe rounds


@dataclass(frozen=True)
class PlanProbeRoundParams:
    """Parameters of :class:`PlanProbeRound`."""

    round: Literal[1, 2, 3] = param(
        1, "Which round (1: from the first contact, 2: diagonals, 3: a poor fit)."
    )
    standoff: float = param(0.22, "Converging probes start this far from the estimate (m).")
    overrun: float = param(0.07, "Converging probes may run this far past the estimate (m).")
    refine_rms: float = param(
        0.006, "Round 3 runs only for a fit with a larger RMS residual than this (m)."
    )


class PlanProbeRound(BlindBehaviour):
    """Queue one round of probes converging on the running estimate of the object's centre.

    1. From the first contact (FAILURE when the search met nothing): left,
       right and back along the first contact's line, 5 cm further out.
    2. The four diagonals through the centre of a circle fitted so far.
    3. Only when the rectangle-or-circle fit is poor (RMS above ``refine_rms``):
       square to the fitted faces through its centre. Otherwise nothing is
       queued and the round's loop ends at once.
    """

    NAME = "PlanProbeRound"
    Params = PlanProbeRoundParams
    OUTPUTS = {"probe": SESSION_PORT}

    def update(self) -> Status:
        """Queue the round; SUCCESS."""
        p = self.params
        s = _session(self)
        if s is None:
            return self.fail("no probe session (PlanSearchLines runs first)")
        kind = pp.ROUNDS[p.round]  # 1, 2 or 3: the tree's loader checked it
        if s.first is None:
            extra = f" ({'; '.join(s.notes)})" if s.notes else ""
            return self.fail(f"no F/T contact on the search lines{extra}")
        g = s.geometry
        if kind is ProbeKind.ROUND1:
            first, side = s.first
            s.d1 = math.atan2(first.d[1], first.d[0])
            s.guess = pp.first_estimate(first, side, g)
            s.queue += pp.round_lines(
                s.guess, s.d1, [90.0, -90.0, 180.0], kind, p.standoff + 0.05, p.overrun
            )
        else:
            fitter = sf.fit_circle if kind is ProbeKind.ROUND2 else sf.fit_shape
            fit = self.off_loop(
                partial(fitter, extra_parts=g.extra), list(s.records), g.half_width, g.half_depth
            )
            if fit is Pending.PENDING:
                self.feedback_message = "fitting the contacts (off the control loop)"
                return Status.RUNNING
        if kind is ProbeKind.ROUND2:
            guess = s.guess if s.guess is not None else np.asarray(s.first[0].stop)
            c1 = fit.shape.c if fit is not None else guess
            if np.linalg.norm(c1 - guess) > 0.1:
                c1 = guess
            s.guess = c1
            s.queue += pp.round_lines(
                c1, s.d1, [45.0, 135.0, -45.0, -135.0], kind, p.standoff, p.overrun
            )
        elif kind is ProbeKind.ROUND3:
            if fit is None or fit.rms <= p.refine_rms:
                self.feedback_message = "fit good enough: no third round"
                return Status.SUCCESS
            yaw = fit.shape.yaw
            s.queue += pp.round_lines(
                fit.shape.c, yaw, [0.0, 90.0, 180.0, 270.0], kind, p.standoff, p.overrun
            )
        self.feedback_message = f"{len(s.queue)} {kind.value} probes"
        return Status.SUCCESS


# --------------------------------------------------------------------------- leave and fit


class LeaveProbedObject(MovingBehaviour):
    """Back off the last probe contact and rise to the session's transit height.

    Both moves are optional (skipped where unreachable): the probes are over,
    what matters next is the fit. SUCCESS.
    """

    NAME = "LeaveProbedObject"
    Params = LeaveProbedObjectParams
    INPUTS = {"probe": SESSION_PORT}

    def plan(self) -> list[Leg] | str:
        """Back off along the last contact's line (if it touched), then up."""
        p = self.params
        s = _session(self)
        if s is None:
            return "no probe session (PlanSearchLines runs first)"
        here = self.tcp()
        legs: list[Leg] = []
        if s.last is not None and s.last.hit:
            back = here.xyz[:2] - s.last.d * p.backoff
            here = here.with_position((back[0], back[1], here.xyz[2]))
            legs.append(Leg(here, p.scan_speed, p.scan_accel, label="back off", optional=True))
        if here.xyz[2] < s.transit_z - 1e-3:
            up = here.with_position((here.xyz[0], here.xyz[1], s.transit_z))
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
        return legs

    def update(self) -> Status:
        """SUCCESS once the moves end, whatever ended them: the probes are over, the fit is next."""
        if self.plan_error is not None:
            return self.fail(self.plan_error)
        assert self.runner is not None
        if self.runner.poll() is LegOutcome.RUNNING:
            return Status.RUNNING
        return Status.SUCCESS


@dataclass(frozen=True)
class FitOutlineParams:
    """Parameters of :class:`FitOutline`."""

    grasp_height: float = param(0.065, "Grasp height above the table (m).")
    max_rms: float = param(0.02, "A fit with a larger RMS residual (m) is reported as doubtful.")
    refine_rms: float = param(
        0.006, "A fit with a larger RMS residual (m) gets its worst contacts dropped."
    )
    min_width: float = param(
        0.03, "A fitted outline narrower than this (m) is refused: the localization fails."
    )
    max_length: float = param(
        0.2, "An outline longer than this (m) is taken for two objects: contacts are trimmed."
    )
    max_dropped: int = param(4, "Drop at most this many unexplained contacts (clutter).")
    cluster_radius: float = param(
        0.14, "Contacts this close to the first one belong to its object (m; a long fit)."
    )
    max_outline: float = param(
        0.30,
        "An outline still longer than this after trimming (m) is refused: no object of the "
        "set is (the windex lying on its side is 27 cm long).",
    )


class FitOutline(BlindBehaviour):
    """Fit a rectangle or circle to the session's probe records: the object's outline.

    Writes ``shape`` (a :class:`~behaviours.shape_fit.FittedOutline`),
    ``center``, ``grasp_z`` and ``approach`` (the radial direction, for trees
    that feed the paper's lattice instead). FAILURE when fewer than three
    probes touched, or when the outline is no object of the set (thinner than
    ``min_width``, wider than ``max_length`` or longer than ``max_outline``).
    """

    NAME = "FitOutline"
    Params = FitOutlineParams
    INPUTS = {"probe": SESSION_PORT}
    OUTPUTS = {
        "shape": Port("FittedOutline", "The fitted outline: shape, fit quality, rival shape."),
        "center": Port("Point2", "The fitted centre (x, y)."),
        "grasp_z": Port("float", "Grasp height (m)."),
        "approach": Port("Vector2", "Radial approach direction (for the paper's lattice)."),
    }

    def update(self) -> Status:
        """Fit, check and write the outline."""
        p = self.params
        s = _session(self)
        if s is None:
            return self.fail("no probe session (PlanSearchLines runs first)")
        answer = self.off_loop(
            partial(
                pp.trimmed_fit,
                refine_rms=p.refine_rms,
                max_length=p.max_length,
                max_dropped=p.max_dropped,
                cluster_radius=p.cluster_radius,
            ),
            list(s.records),
            s.first[0] if s.first is not None else None,
            s.geometry,
        )
        if answer is Pending.PENDING:
            self.feedback_message = "fitting the outline (off the control loop)"
            return Status.RUNNING
        fit, notes = answer
        notes = s.notes + notes
        if fit is None:
            return self.fail(f"only {s.hits} probe contacts: cannot fit the object's outline")
        shape = fit.shape
        doubtful = fit.rms > p.max_rms or not (0.02 <= shape.width <= 0.3)
        if not (p.min_width <= shape.width <= p.max_length and shape.length <= p.max_outline):
            # No object of the set is that thin (that wide, that long): the probes met something
            # the model cannot explain (an object pushed while probed). Grasping such an
            # outline only closes on air; fail, so the tree books it and looks again.
            return self.fail(
                f"fitted outline {shape.length * 100:.1f} x {shape.width * 100:.1f} cm "
                f"(rms {fit.rms * 1000:.1f} mm) is no object: localization refused"
            )
        outline = sf.FittedOutline(
            shape, fit.rms, fit.hits, fit.misses, fit.rival_rms, bool(doubtful), fit.rival
        )
        radial = geo.unit(shape.c) if np.linalg.norm(shape.c) > 1e-6 else np.array([0.0, 1.0])
        self.write("shape", outline)
        self.write("center", shape.c.copy())
        self.write("grasp_z", float(self.rig.workspace.table_z + p.grasp_height))
        self.write("approach", radial)
        self.emit(
            EventKind.OBJECT_LOCALIZED,
            f"fitted {shape.kind} at ({shape.center[0]:.3f}, {shape.center[1]:.3f}), "
            f"yaw {math.degrees(shape.yaw):.0f} deg, {shape.length * 100:.1f} x "
            f"{shape.width * 100:.1f} cm, rms {fit.rms * 1000:.1f} mm"
            + (" (doubtful)" if doubtful else ""),
            shape=outline.to_json(),
            probes=len(s.records),
            notes=notes,
            records=[
                [list(r.origin), list(r.direction), list(r.stop), r.hit, r.normal]
                for r in s.records
            ],
        )
        self.feedback_message = f"{shape.kind} fitted"
        return Status.SUCCESS


BEHAVIOURS = [PlanSearchLines, ProbeLine, PlanProbeRound, LeaveProbedObject, FitOutline]
