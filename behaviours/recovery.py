"""Recovery from a failed carry: what the jaws still hold is set down on the table.

A carry can fail with the object still in the jaws. One case, traced on the
stressed tuning scenes: a lateral grasp of a tall bottle rises, and as the elbow
turns, the forearm comes down on the bottle's top while the fingers hold it
lower. The wrist force climbs past the limit and the safety layer stops the arm.
The tree's usual way back, a rise and then a joint move to the sweep posture,
presses the forearm on the bottle again: the layer stops the rise, refuses the
joint move while the force stays high, and the sweep ends holding the object.
:class:`SetDownHeld` does what an operator would do by hand, with what the robot
senses: it lowers the object straight down onto the table (which takes the
forearm off it), guarded by the change of the wrist force from its reading at
rest, opens the jaws and pulls the tool back along its own axis, out from around
the object. The object stays on the table for a later attempt instead of being
carried off or dropped from a height.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from behaviours.carry import release_leg
from behaviours.legs import Leg, zeroed_at_rest
from behaviours.motion import MovingBehaviour
from bt_blind.behaviour import Port, Status, param
from bt_blind.events import EventKind
from hardware.interfaces import rotation_matrix

__all__ = ["SetDownHeldParams", "SetDownHeld", "BEHAVIOURS"]


class _Stage(Enum):
    """Where a set down is."""

    NOTHING = "nothing held"
    LOWER = "lower"
    LET_GO = "let go"


@dataclass(frozen=True)
class SetDownHeldParams:
    """Parameters of :class:`SetDownHeld`."""

    above: float = param(
        0.005,
        "Lower to this far above the grasp's own height (m): where the object stood "
        "when the jaws closed on it.",
    )
    min_width: float = param(
        0.01, "Jaws closed to less than this (m) hold nothing (the object slipped out)."
    )
    width_margin: float = param(
        0.005,
        "Jaws open wider than the grasp's closed width (``grasp_width``) by more than this "
        "(m) no longer hold what that grasp took.",
    )
    contact_band: float = param(
        0.06,
        "The table can meet the held object only this far (m) above the grasp's height (it "
        "slips down in the jaws, not up). Down to there the lowering stops only on a hard "
        "push up (``high_push``): a change of force up there is a load coming off the object. "
        "There the F/T is read at rest again, and the last part is guarded finely.",
    )
    high_push: float = param(
        40.0,
        "Above the contact band, an upward wrist force this large (N, as read) stops the "
        "lowering: a load coming off (the forearm's push down) only brings it up to zero.",
    )
    speed: float = param(0.05, "Speed of the lowering and the withdrawal (m/s).")
    accel: float = param(0.5, "Their acceleration (m/s^2).")
    settle_before: float = param(0.1, "Rig seconds at rest before the F/T readings.")
    rest_samples: int = param(
        12,
        "F/T readings at rest before the lowering (the sensor is not zeroed): its guard's "
        "tare and noise.",
    )
    touch_force: float = param(
        8.0, "The table pushing back on the held object (N): the lowering stops there."
    )
    touch_sigmas: float = param(6.0, "...and at least this many rest standard deviations.")
    open_force: float = param(40.0, "Force of the jaws' opening (N).")
    settle: float = param(0.3, "Rig seconds to wait once the jaws stop.")
    withdraw: float = param(
        0.12,
        "Then pull the tool back along its own axis by this much (m), out from around the "
        "object (as DropInBin's back off: the object's centre sits 4 cm inside the jaws).",
    )


class SetDownHeld(MovingBehaviour):
    """Lower what the jaws hold back onto the table, open them and pull the tool back.

    Something is held when the gripper reports a grip, or when its jaws stand
    between closed and the grasp's closed width (``grasp_width``); otherwise it
    does nothing. Held away from the table (outside the workspace's x and y
    ranges) it is not set down: FAILURE. The F/T is read but never zeroed (the
    object may still press on something). The lowering goes straight down to
    the grasp's height (``grasp_pose``; without it, 2 cm above the table). Down
    to ``contact_band`` above that height it stops only on a hard push up; in
    the band, on any change of the wrist force from its reading at rest there.
    Where the envelope refuses or ends the lowering, the jaws open where they
    are, and the ``info`` event says so. The
    withdrawal runs where the envelope allows it. SUCCESS with the jaws open.
    """

    NAME = "SetDownHeld"
    Params = SetDownHeldParams
    NEEDS = ("arm", "ft", "gripper")
    INPUTS = {
        "grasp_pose": Port("Pose", "Optional: the TCP pose where the jaws closed."),
        "grasp_width": Port("float", "Optional: the jaws' closed width of that grasp (m)."),
    }

    def _holds(self) -> bool:
        """Whether something the last grasp took is between the jaws."""
        p = self.params
        st = self.rig.gripper.state()
        if st.grasp_detected:
            return True
        # The RG6 drops its grip bit while the jaws creep on a slipping object.
        closed = self.read("grasp_width", None)
        return closed is not None and p.min_width < st.width <= float(closed) + p.width_margin

    def plan(self) -> list[Leg] | str:
        """The first readings at rest and the lowering; nothing when nothing is held."""
        self.stage = _Stage.NOTHING
        self.note: str | None = None
        if not self._holds():
            return []
        here = self.tcp()
        ws = self.rig.workspace
        x, y = float(here.xyz[0]), float(here.xyz[1])
        if not (ws.x_range[0] <= x <= ws.x_range[1] and ws.y_range[0] <= y <= ws.y_range[1]):
            return f"the jaws hold an object at ({x:.2f}, {y:.2f}), away from the table"
        grasp = self.read("grasp_pose", None)
        floor = ws.table_z + 0.02
        self.target_z = max(
            float(grasp.xyz[2]) + self.params.above if grasp is not None else floor, floor
        )
        self.stage = _Stage.LOWER
        if self.target_z >= float(here.xyz[2]) - 1e-3:
            return []
        return self._lower_legs()

    def _lower_legs(self) -> list[Leg]:
        """Down to the contact band, stopped only by a hard push up; read at rest; down to
        the target, stopped by any change of the force from that reading."""
        p = self.params
        ft = self.rig.ft
        here = self.tcp()
        legs: list[Leg] = []
        band_z = self.target_z + p.contact_band
        if float(here.xyz[2]) > band_z + 1e-3:
            legs.append(
                Leg(
                    here.with_position((here.xyz[0], here.xyz[1], band_z)),
                    p.speed,
                    p.accel,
                    guard=lambda: any(w.force[2] > p.high_push for w in ft.samples()),
                    label="set down",
                )
            )
        low, rest = zeroed_at_rest(ft, p.rest_samples, p.settle_before, zero=False)
        legs += rest
        legs.append(
            Leg(
                here.with_position((here.xyz[0], here.xyz[1], self.target_z)),
                p.speed,
                p.accel,
                guard=lambda: low.any_exceeded(ft.samples(), p.touch_force, p.touch_sigmas),
                label="set down",
            )
        )
        return legs

    def _let_go(self) -> Status:
        """Open the jaws, then pull the tool back along its axis (where the envelope allows)."""
        p = self.params
        g = self.rig.gripper
        here = self.tcp()
        self.released_dz = float(here.xyz[2]) - self.target_z
        legs = [release_leg(g, float(g.max_width), p.open_force, p.settle)]
        if p.withdraw > 0:
            axis = rotation_matrix(here.q)[:, 2]
            back = here.with_position(tuple(float(v) for v in here.xyz - axis * p.withdraw))
            legs.append(Leg(back, p.speed, p.accel, label="withdraw", optional=True))
        self.stage = _Stage.LET_GO
        self.runner = self.run_legs(legs)
        return Status.RUNNING

    def on_done(self) -> Status:
        """Down (or as far as the plan went): let go; let go: SUCCESS."""
        if self.stage is _Stage.NOTHING:
            return Status.SUCCESS
        if self.stage is _Stage.LOWER:
            return self._let_go()
        if self.note is None and self.released_dz <= self.params.contact_band:
            self.emit(EventKind.INFO, "held object set down on the table and released")
        else:
            self.emit(
                EventKind.INFO,
                f"held object released {self.released_dz * 100:.0f} cm above its grasp height"
                + (f": {self.note}" if self.note else ""),
            )
        return Status.SUCCESS

    def on_guarded(self) -> Status:
        """The object met the table (only the lowering is guarded): let go there."""
        return self._let_go()

    def on_error(self) -> Status:
        """The envelope refused or ended the lowering: let go where the jaws are; the
        jaws could not open: FAILURE."""
        assert self.runner is not None
        if self.stage is _Stage.LOWER:
            self.note = self.runner.error or "the lowering failed"
            return self._let_go()
        return self.fail(f"could not let go: {self.runner.error}")


BEHAVIOURS = [SetDownHeld]
