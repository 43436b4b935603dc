"""The rough scan with the whole-body skin: lateral sweep steps and guarded vertical descents.

Paper, "Blind Localization and Grasping" and Fig. 2: the arm starts fully
stretched forward at the right end of the table, raised above the objects,
steps sideways (right to left) with a fixed step and at each step descends
until a skin pad reports contact or the safety height is reached; it then
returns up and continues. Execution stops at the leftmost position.
"""

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from behaviours import geometry as geo
from behaviours.legs import Leg
from behaviours.motion import MovingBehaviour
from bt_blind.behaviour import BlindBehaviour, Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import Footprint

__all__ = [
    "SweepProgress",
    "SWEEP_PORT",
    "SweepStep",
    "SweepDone",
    "DescendUntilSkinContact",
    "BEHAVIOURS",
    "derive_step",
    "derive_pan_step",
    "stretched_posture",
]


def _rects(footprints: list[Footprint]) -> list[geo.Rect]:
    return [geo.Rect.from_corners(fp.corners) for fp in footprints]


def derive_step(
    footprints: list[Footprint],
    y_range: tuple[float, float],
    object_size: float,
    band: float = 0.15,
) -> float:
    """The default sweep step: no gap between the strips the leading pads sense on one descent.

    The leading pads are those whose lowest point is within ``band`` of the
    lowest pad's (they meet an object first). The strip one descent senses is
    the narrowest lateral extent they cover over their own span in y (inside
    the table's ``y_range``); the step is that plus ``object_size`` (less a 10 %
    margin, :func:`geometry.no_gap_step`), so no object of that size fits between
    two strips.
    """
    if not footprints:
        return geo.no_gap_step(0.0, object_size)
    low = min(fp.min_z for fp in footprints)
    leading = [fp for fp in footprints if fp.min_z <= low + band]
    rects = _rects(leading)
    y0 = max(min(r.ymin for r in rects), y_range[0])
    y1 = min(max(r.ymax for r in rects), y_range[1])
    width = geo.covered_width(rects, (y0, y1)) if y1 > y0 else max(r.width for r in rects)
    return geo.no_gap_step(width, object_size)


def stretched_posture(pan: float, tilt: float, elbow: float) -> np.ndarray:
    """UR joint angles of the rough scan's stretched posture (paper: "fully stretched forward").

    The arm points along +y turned by ``pan`` (rad, counter-clockwise from
    above, so a negative pan points to the right), the upper arm is raised by
    ``tilt`` (rad above horizontal), the elbow bends by ``elbow`` (slightly, off
    the straight-arm singularity), the wrist continues the forearm's line and
    the tool points forward with the jaw axis vertical. The same joint layout
    as the simulated rig's ``stretched_q`` (docs/sim.md); only UR-type joint
    geometry is assumed.
    """
    return np.array(
        [-math.pi / 2 + pan, -tilt, elbow, tilt - elbow - math.pi, -math.pi / 2, math.pi]
    )


def _rotate(points: np.ndarray, angle: float) -> np.ndarray:
    c, s_ = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s_], [-s_, c]])


def derive_pan_step(
    footprints: list[Footprint],
    pan: float,
    workspace: Any,
    object_size: float,
) -> float:
    """The default pan step (rad): no gap between two descents' sensed strips anywhere on the table.

    The footprints are taken at pan ``pan`` and turned back into the arm's own
    frame; the strip one descent senses is :func:`derive_step`'s width there.
    Two descents ``dp`` apart are ``r * dp`` apart at distance ``r`` from the
    base, so the step is that width (plus ``object_size``, less 10 %) over the
    table's farthest corner distance.
    """
    turned = [
        Footprint(
            fp.pad,
            tuple(map(tuple, _rotate(np.asarray(fp.corners, float), -pan))),
            fp.min_z,
            fp.max_z,
        )
        for fp in footprints
    ]
    on_table = [
        fp for fp in turned if geo.Rect.from_corners(fp.corners).ymax >= workspace.y_range[0]
    ]
    gap_free = derive_step(on_table or turned, tuple(workspace.y_range), object_size)
    xs, ys = workspace.x_range, workspace.y_range
    r_far = max(math.hypot(x, y) for x in xs for y in ys)
    return gap_free / r_far


@dataclass(frozen=True)
class SweepStepParams:
    """Parameters of :class:`SweepStep`."""

    pan_min_deg: float = param(-48.0, "Rightmost pan of the stretched arm (deg, negative = right).")
    pan_max_deg: float = param(48.0, "Leftmost pan (deg).")
    step_deg: float | None = param(
        None, "Pan step (deg); default derived from the pad footprints and object_size."
    )
    tilt_deg: float = param(28.6, "Raised posture: upper arm this far above horizontal (deg).")
    elbow_deg: float = param(5.7, "Elbow bend of the stretched arm (deg), off the singularity.")
    object_size: float = param(
        0.05, "Smallest object width (m) that must not fit between two sensed strips."
    )
    direction: Literal["right_to_left", "left_to_right"] = param(
        "right_to_left", "Sweep direction; the paper goes right (+x) to left."
    )
    speed: float = param(1.0, "Joint speed of the step (rad/s; the UR10e allows 2.09 on the base).")
    accel: float = param(1.5, "Joint acceleration (rad/s^2).")


@dataclass
class SweepProgress:
    """Where the sweep is: its positions' pan angles (rad; None until planned), the index of
    the position the arm is at (-1 before the first) and the pan step (rad; None until
    derived from the pad footprints)."""

    index: int = -1
    pans: list[float] | None = None
    step: float | None = None

    def blackboard_view(self) -> dict[str, object]:
        """What the viewer and the tick log show of it."""
        n = None if self.pans is None else len(self.pans)
        return {"position": self.index + 1, "of": n}


#: The sweep's progress, kept between its steps.
SWEEP_PORT = Port("SweepProgress", "Sweep progress: pans, index (kept between steps).")


class SweepStep(MovingBehaviour):
    """The next lateral step of the rough scan, the arm stretched forward and raised.

    Paper: "The exploration starts with the robot being fully stretched in the
    start position -- in our case on a right side of a table -- raised above
    the objects. The robot then moves to the other side of the table with a
    fixed step." The stretched arm pans about the base (the sideways step of a
    fixed-base arm); the sweep's progress lives on the blackboard
    (``sweep_state``), so after an object was localized and binned the sweep
    resumes where it stopped. Each tick-through moves to the next position and
    returns SUCCESS (``sweep_pose``, ``sweep_q``); once the end position has
    been visited it returns FAILURE at once, without moving, and sets
    ``sweep_done`` -- a loop ``repeat(SweepStep ...)`` ends there and
    :class:`SweepDone` turns it into the run's SUCCESS. The default step is
    derived from the pad footprints at the first position
    (:func:`derive_pan_step`).
    """

    NAME = "SweepStep"
    Params = SweepStepParams
    OUTPUTS = {
        "sweep_state": SWEEP_PORT,
        "sweep_pose": Port("Pose", "The TCP pose of the current sweep position."),
        "sweep_q": Port("list", "The joint angles of the current sweep position."),
        "sweep_done": Port("bool", "True once the end position has been visited."),
    }

    def setup(self, **kwargs: Any) -> None:
        """A fresh sweep for every run (the blackboard outlives runs in one process)."""
        super().setup(**kwargs)
        self._own_state: SweepProgress | None = None

    def _state(self) -> SweepProgress:
        # The sweep's progress is the state object this behaviour made in this run; any
        # other value on the key (a previous run's) starts the sweep afresh.
        st = self.read("sweep_state", None)
        if st is None or st is not getattr(self, "_own_state", None):
            st = SweepProgress()
            self._own_state = st
            self.write("sweep_state", st)
            self.write("sweep_done", False)
        return st

    def _range(self) -> tuple[float, float]:
        return math.radians(self.params.pan_min_deg), math.radians(self.params.pan_max_deg)

    def _pans(self, step: float) -> list[float]:
        lo, hi = self._range()
        # right_to_left starts at the most negative pan (right); geometry's
        # right_to_left runs from hi to lo, so mirror the angles.
        xs = geo.sweep_positions(-hi, -lo, step, direction=self.params.direction)
        return [-x for x in xs]

    def _q(self, pan: float) -> np.ndarray:
        p = self.params
        return stretched_posture(pan, math.radians(p.tilt_deg), math.radians(p.elbow_deg))

    def plan(self) -> list[Leg] | str:
        """The leg to the next position (the first one: the start end of the sweep)."""
        st = self._state()
        self.done_now = False
        lo, hi = self._range()
        if hi < lo:
            return f"sweep range out of order (pan_min_deg {self.params.pan_min_deg} > pan_max_deg {self.params.pan_max_deg})"
        if st.pans is None:
            if self.params.step_deg is not None:
                if self.params.step_deg <= 0:
                    return f"sweep step must be positive (got {self.params.step_deg} deg)"
                st.step = math.radians(self.params.step_deg)
                st.pans = self._pans(st.step)
            else:
                st.pans = [lo if self.params.direction == "right_to_left" else hi]
        nxt = st.index + 1
        if nxt >= len(st.pans):
            self.done_now = True
            return []
        self.target_index = nxt
        p = self.params
        q = self._q(st.pans[nxt])
        return [Leg(self.tcp(), p.speed, p.accel, label="sweep step", joints=q)]

    def update(self) -> Status:
        """Run the step; at the end of the sweep: FAILURE with sweep_done set."""
        if getattr(self, "done_now", False):
            self.write("sweep_done", True)
            self.feedback_message = "sweep reached its end position"
            return Status.FAILURE
        return super().update()

    def on_done(self) -> Status:
        """Arrived: record the index, derive the step on the first arrival if needed."""
        st = self._state()
        st.index = self.target_index
        if st.step is None:
            step = self._derived_step(st.pans[0])
            st.step = step
            st.pans = self._pans(step)
            self.emit(
                EventKind.INFO,
                f"sweep step {math.degrees(step):.1f} deg ({len(st.pans)} positions) "
                "derived from the pad footprints",
                step_deg=math.degrees(step),
            )
        self.write("sweep_state", st)
        self.write("sweep_pose", self.tcp())
        self.write("sweep_q", [float(v) for v in self.rig.arm.joint_positions()])
        self.feedback_message = f"sweep position {st.index + 1}/{len(st.pans)}"
        return Status.SUCCESS

    def _derived_step(self, pan: float) -> float:
        skin = self.rig.skin
        fps = [skin.footprint(p.name) for p in skin.pads()] if skin is not None else []
        return derive_pan_step(fps, pan, self.rig.workspace, self.params.object_size)


class SweepDone(BlindBehaviour):
    """SUCCESS when the sweep has visited its end position, FAILURE (with a reason) otherwise.

    Placed after the sweep loop in a selector, it tells "the loop ended because
    the sweep is complete" (the paper's "execution stops when the robot reaches
    the leftmost position") from a loop that failed for another reason.
    """

    NAME = "SweepDone"
    INPUTS = {"sweep_done": Port("bool", "Set by SweepStep at the end of the sweep.")}

    def update(self) -> Status:
        """Read the flag."""
        if self.read("sweep_done", False):
            self.feedback_message = "sweep complete"
            return Status.SUCCESS
        return self.fail("the sweep loop stopped before the end position")


@dataclass(frozen=True)
class DescendParams:
    """Parameters of :class:`DescendUntilSkinContact`."""

    mode: Literal["tilt", "vertical"] = param(
        "tilt",
        "tilt: lower the stretched arm about the shoulder (its underside approaches the "
        "table); vertical: move the TCP straight down.",
    )
    speed: float = param(
        0.15,
        "Descent speed (m/s) of the arm's far end: slow enough that the pad stops before pushing.",
    )
    accel: float = param(1.0, "Descent acceleration (m/s^2).")
    fast_speed: float = param(
        0.45, "tilt mode: speed (m/s) while every pad over the table is above slow_height."
    )
    slow_height: float = param(
        0.32, "tilt mode: slow down to speed once a pad over the table is this low (m above it)."
    )
    min_tilt_deg: float = param(-5.0, "tilt mode: never lower the upper arm below this (deg).")
    margin: float = param(0.05, "Inflation of the contacting pad's footprint on every side (m).")
    safety_height: float | None = param(
        None, "Stop this high above the table (m); default the workspace's safety clearance (0.10)."
    )


class DescendUntilSkinContact(MovingBehaviour):
    """Descent until a skin pad reports contact or the safety height is reached.

    Paper: "At every step, it descends towards the table. The state of the
    artificial skin is continually examined during this movement and, if a
    collision is detected, the robot is stopped"; the contacting pad's
    footprint on the table, slightly inflated, bounds where the object is, and
    its lowest point is the probe and grasp height. In ``tilt`` mode the
    stretched arm is lowered about the shoulder with the tool's orientation
    kept (wrist 1 compensates), so the whole underside approaches the table;
    ``vertical`` moves the TCP straight down. The descent stops without
    contact when the TCP or the lowest point of a pad above the table reaches
    ``safety_height`` (assumption iv of the paper): FAILURE, "no skin contact".
    The return to ``start_pose`` / ``start_q`` is :class:`Retreat`'s job.
    """

    NAME = "DescendUntilSkinContact"
    Params = DescendParams
    NEEDS = ("arm", "skin")
    OUTPUTS = {
        "start_pose": Port("Pose", "The TCP pose the descent started from."),
        "start_q": Port(
            "list", "The joint angles the descent started from (Retreat returns there)."
        ),
        "contact_pad": Port("str", "Name of the pad that touched."),
        "footprint": Port("Footprint", "The pad's footprint on the table, inflated by margin."),
        "min_z": Port("float", "Height of the pad's lowest point at contact (m)."),
    }

    def plan(self) -> list[Leg] | str:
        """One guarded leg down to the safety height."""
        ws = self.rig.workspace
        h = (
            self.params.safety_height
            if self.params.safety_height is not None
            else ws.safety_clearance
        )
        self.floor = float(ws.table_z + h)
        here = self.tcp()
        q0 = np.asarray(self.rig.arm.joint_positions(), dtype=float)
        self.write("start_pose", here)
        self.write("start_q", [float(v) for v in q0])
        self.rig.skin.reset_detector()
        self.contact: str | None = None
        self.slow_zone = False
        self.slowed = False
        self.slow_z = float(ws.table_z + self.params.slow_height)
        self.table = geo.Rect(ws.x_range[0], ws.x_range[1], ws.y_range[0], ws.y_range[1])
        self.area = self.table.inflate(0.05)
        if here.xyz[2] <= self.floor + 1e-3:
            return "already at the safety height: nothing to descend"
        p = self.params
        if p.mode == "vertical":
            target = here.with_position((here.xyz[0], here.xyz[1], self.floor))
            return [Leg(target, p.speed, p.accel, guard=self._guard, label="descent")]
        # tilt: shoulder (joint 2) down to min_tilt, wrist 1 compensating (joints 2-4 are parallel).
        tilt = -q0[1]
        dq = tilt - math.radians(p.min_tilt_deg)
        if dq <= 1e-3:
            return "the arm is not raised: nothing to descend"
        q1 = q0.copy()
        q1[1] += dq
        q1[3] -= dq
        envelope = getattr(self.rig.arm, "envelope", None)
        if envelope is not None:
            reach = envelope.joint_reach(q0, q1)
            if reach < 1.0:
                q1 = q0 + reach * (q1 - q0)
                self.emit(
                    EventKind.ENVELOPE,
                    f"descent ends at tilt {math.degrees(-q1[1]):.1f} deg, not "
                    f"{p.min_tilt_deg:.1f}: lower, the arm would break its clearance above the table",
                    tilt_deg=math.degrees(-q1[1]),
                )
                if reach * dq <= 1e-3:
                    return "the safety envelope leaves no room to descend from here"
        reach = max(float(np.hypot(here.xyz[0], here.xyz[1])), 0.3)
        accel = max(p.accel / reach, 0.1)
        self.slow_leg = Leg(
            here, p.speed / reach, accel, guard=self._guard, label="descent", joints=q1
        )
        if p.fast_speed > p.speed and self._lowest() > self.slow_z:
            fast = Leg(
                here,
                p.fast_speed / reach,
                accel,
                guard=self._fast_guard,
                label="fast descent",
                joints=q1,
            )
            return [fast]
        return [self.slow_leg]

    def _lowest(self) -> float:
        skin = self.rig.skin
        lowest = math.inf
        for pad in skin.pads():
            fp = skin.footprint(pad.name)
            if fp.min_z < lowest and all(self.area.contains(c) for c in fp.corners):
                lowest = fp.min_z
        return lowest

    def _fast_guard(self) -> bool:
        if self._guard():
            return True
        if self._lowest() <= self.slow_z:
            self.slow_zone = True
            return True
        return False

    def _guard(self) -> bool:
        skin = self.rig.skin
        touched = skin.contacts()
        if touched:
            if len(touched) > 1:
                pressures = {r.name: r.pressure for r in skin.readings()}
                touched = sorted(touched, key=lambda n: -pressures.get(n, 0.0))
            self.contact = touched[0]
            return True
        tcp = self.tcp().xyz
        if self.area.contains(tcp[:2]) and tcp[2] <= self.floor:
            return True
        for pad in skin.pads():
            fp = skin.footprint(pad.name)
            # Pads wholly over the table only: a pad reaching back over the base
            # has its lowest corner there, where no object can stand.
            if fp.min_z <= self.floor and all(self.area.contains(c) for c in fp.corners):
                return True
        return False

    def on_guarded(self) -> Status:
        """Contact: write the inflated footprint and min_z; floor: FAILURE, no contact."""
        if self.contact is None and self.slow_zone and not self.slowed:
            # Near the objects' heights: go on slowly from here.
            self.slowed = True
            self.runner = self.run_legs([self.slow_leg])
            return Status.RUNNING
        if self.contact is None:
            return self.fail("no skin contact down to the safety height")
        fp = self.rig.skin.footprint(self.contact)
        rect = geo.Rect.from_corners(fp.corners).inflate(self.params.margin)
        inflated = Footprint(fp.pad, rect.corners(), float(fp.min_z), fp.max_z)
        self.write("contact_pad", self.contact)
        self.write("footprint", inflated)
        self.write("min_z", float(fp.min_z))
        self.emit(
            EventKind.SKIN_CONTACT,
            f"pad {self.contact} touched at min_z {fp.min_z:.3f} m",
            pad=self.contact,
            footprint=[list(c) for c in inflated.corners],
            min_z=float(fp.min_z),
        )
        self.feedback_message = f"contact on {self.contact}"
        return Status.SUCCESS

    def on_done(self) -> Status:
        """Reached the lowest posture without any guard: no contact."""
        return self.fail("no skin contact down to the safety height")


BEHAVIOURS = [SweepStep, SweepDone, DescendUntilSkinContact]
