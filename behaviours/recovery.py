"""Recovery from a failed carry: what the jaws still hold is set down on the table.

A carry can fail with the object still in the jaws. The commonest case: a
lateral grasp of a tall bottle rises, and as the elbow turns, the forearm comes
down on the bottle's top while the fingers hold it lower. The wrist force
climbs past the limit and the safety layer stops the arm. The tree's usual
way back, a rise and then a joint move to the sweep posture, would press the
forearm on the bottle again: the layer stops the rise, refuses the joint move
while the force stays high, and the sweep ends holding the object.
:class:`SetDownHeld` does what an operator would do by hand, with what the
robot senses: it lowers the object straight down onto the table (which takes
the forearm off it), guarded by the change of the wrist force from its reading
at rest, opens the jaws and pulls the
tool back along its own axis, out from around the object. The object stays on
the table for a later attempt instead of being carried off or dropped from a
height.
"""

from __future__ import annotations

from dataclasses import dataclass

from behaviours.drop_in_bin import release_leg
from behaviours.force_watch import RestForce
from behaviours.legs import action_leg
from behaviours.motion import Leg, MovingBehaviour, _doc
from bt_blind.behaviour import Port, Status
from hardware.interfaces import rotation_matrix

__all__ = ["SetDownHeldParams", "SetDownHeld", "BEHAVIOURS"]


@dataclass(frozen=True)
class SetDownHeldParams:
    """Parameters of :class:`SetDownHeld`."""

    above: float = _doc(
        0.005,
        "Lower to this far above the grasp's own height (m): where the object stood "
        "when the jaws closed on it.",
    )
    min_width: float = _doc(
        0.01, "Jaws closed to less than this (m) hold nothing (the object slipped out)."
    )
    open_margin: float = _doc(0.01, "Jaws within this (m) of fully open hold nothing.")
    speed: float = _doc(0.05, "Speed of the lowering (m/s).")
    accel: float = _doc(0.5, "Its acceleration (m/s^2).")
    settle_before: float = _doc(0.1, "Rig seconds at rest before the F/T readings.")
    rest_samples: int = _doc(
        12,
        "F/T readings at rest before the lowering (the sensor is not zeroed): its guard's "
        "tare and noise.",
    )
    touch_force: float = _doc(
        8.0, "The table pushing back on the held object (N): the lowering stops there."
    )
    touch_sigmas: float = _doc(6.0, "...and at least this many rest standard deviations.")
    open_force: float = _doc(40.0, "Force of the jaws' opening (N).")
    settle: float = _doc(0.3, "Rig seconds to wait once the jaws stop.")
    withdraw: float = _doc(
        0.08, "Then pull the tool back along its own axis by this much (m), out from around it."
    )


class SetDownHeld(MovingBehaviour):
    """Lower what the jaws hold back onto the table, open them and pull the tool back.

    With nothing between the jaws (no grasp detected, by the gripper's own
    report, and the jaws closed or open fully) it does nothing. The F/T is read
    at rest but not zeroed: the object may still press on something. The
    lowering goes straight down to the grasp's height (``grasp_pose``; without
    it, 2 cm above the table) and stops early when the wrist force says the
    object met the table; where the envelope refuses it, the jaws open where
    they are. The withdrawal runs where the envelope allows it. SUCCESS with
    the jaws open; FAILURE when the jaws cannot open.
    """

    NAME = "SetDownHeld"
    Params = SetDownHeldParams
    NEEDS = ("arm", "ft", "gripper")
    INPUTS = {"grasp_pose": Port("Pose", "Optional: the TCP pose where the jaws closed.")}

    def plan(self) -> list[Leg] | str:
        """Zero at rest and lower (guarded); nothing when nothing is held."""
        p = self.params
        st = self.rig.gripper.state()
        # The RG6 drops its grip bit while the jaws creep on a slipping object; jaws
        # stopped short of both ends still have something between them.
        self.held = st.grasp_detected or (
            p.min_width < st.width < float(self.rig.gripper.max_width) - p.open_margin
        )
        self.letting_go = False
        if not self.held:
            return []
        here = self.tcp()
        grasp = self.read("grasp_pose", None)
        floor = self.rig.workspace.table_z + 0.02
        z = max(float(grasp.xyz[2]) + p.above if grasp is not None else floor, floor)
        if z >= float(here.xyz[2]) - 1e-3:
            return []
        ft = self.rig.ft
        # Read at rest without zeroing: a zero under load would hide that load from the
        # safety layer's force guard, which reads the same sensor.
        at_rest = RestForce()

        def sampled() -> bool:
            at_rest.add(ft.wrench().force)
            return len(at_rest.samples) >= p.rest_samples

        rest = [
            action_leg(None, "settle", dwell=p.settle_before),
            action_leg(None, "measure F/T at rest", until=sampled),
        ]
        lower = Leg(
            here.with_position((here.xyz[0], here.xyz[1], z)),
            p.speed,
            p.accel,
            guard=lambda: at_rest.exceeded(ft.wrench().force, p.touch_force, p.touch_sigmas),
            label="set down",
            optional=True,
        )
        return [*rest, lower]

    def _let_go(self) -> Status:
        """Open the jaws, then pull the tool back along its axis (where the envelope allows)."""
        p = self.params
        g = self.rig.gripper
        legs = [release_leg(g, float(g.max_width), p.open_force, p.settle)]
        if p.withdraw > 0:
            here = self.tcp()
            axis = rotation_matrix(here.q)[:, 2]
            back = here.with_position(tuple(float(v) for v in here.xyz - axis * p.withdraw))
            legs.append(Leg(back, p.speed, p.accel, label="withdraw", optional=True))
        self.letting_go = True
        self.runner = self.run_legs(legs)
        return Status.RUNNING

    def on_guarded(self) -> Status:
        """The object met the table: let go there."""
        return self._let_go()

    def on_done(self) -> Status:
        """Down (or as far as the envelope allowed): let go; let go: SUCCESS."""
        if not self.held:
            return Status.SUCCESS
        if not self.letting_go:
            return self._let_go()
        self.emit("info", "held object set down on the table and released")
        return Status.SUCCESS


BEHAVIOURS = [SetDownHeld]
