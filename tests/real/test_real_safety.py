"""The safety envelope refuses every kind of bad command before it reaches the arm, and stops on force.

The envelope is the shipped rig config's (its limits, its tool, its pads), checked along the
planned path; the arm under it records what reaches it and moves there at once.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from envelope_fakes import DOWN, ENVELOPE, LATERAL, LIM, RecordingArm, at

from hardware.body import Zone
from hardware.interfaces import Pose, Wrench
from hardware.safe_arm import SafeArm
from hardware.safety import LimitKind, SafetyLimits


class FT:
    def __init__(self) -> None:
        self.force = (0.0, 0.0, 0.0)

    def wrench(self) -> Wrench:
        return Wrench(self.force)

    def samples(self) -> list[Wrench]:
        return [self.wrench()]

    def zero(self) -> None:
        pass


@pytest.fixture
def arm() -> RecordingArm:
    return at((0.0, 0.6, 0.4))


@pytest.fixture
def safe(arm: RecordingArm) -> SafeArm:
    return SafeArm(arm, envelope=ENVELOPE, ft=FT())


def refused(safe: SafeArm, cid: int, kind: LimitKind, words: str) -> None:
    st = safe.motion()
    assert st.command_id == cid and not st.moving and st.error is not None, st
    assert st.error.startswith("refused by the safety layer")
    assert words in st.error, st.error
    assert safe.violations[-1].kind is kind


def test_a_good_linear_move_goes_through(safe: SafeArm, arm: RecordingArm) -> None:
    cid = safe.move_linear(Pose((0.1, 0.7, 0.3), DOWN), 0.3, 1.0)
    assert len(arm.sent) == 1 and safe.motion().command_id == cid and safe.motion().error is None
    assert safe.commands_checked == 1 and safe.commands_refused == 0


@pytest.mark.parametrize(
    ("target", "speed", "accel", "kind", "words"),
    [
        ((1.5, 0.6, 0.4), 0.2, 1.0, LimitKind.BOX, "x = 1.500 m not in [-1.350, 1.350]"),
        ((0.0, 0.05, 0.4), 0.2, 1.0, LimitKind.BOX, "y = 0.050"),
        ((0.0, 0.6, 1.5), 0.2, 1.0, LimitKind.BOX, "z = 1.500"),
        ((0.0, 0.6, 0.005), 0.05, 1.0, LimitKind.CLEARANCE, "below the tool clearance 0.010 m"),
        ((0.0, 0.6, 0.3), 0.9, 1.0, LimitKind.SPEED, "speed 0.900 m/s exceeds the cap 0.500 m/s"),
        ((0.0, 0.6, 0.3), -0.1, 1.0, LimitKind.SPEED, "positive"),
        ((0.0, 0.6, 0.3), 0.2, 5.0, LimitKind.ACCEL, "exceeds the cap 1.500"),
        ((0.0, 0.6, math.nan), 0.2, 1.0, LimitKind.NONFINITE, "not a finite number"),
        # the slow zone: below 15 cm above the table the TCP moves at 0.1 m/s at most
        ((0.0, 0.6, 0.10), 0.2, 1.0, LimitKind.SLOW_ZONE, "below 0.150 m the cap is 0.100 m/s"),
    ],
)
def test_bad_linear_moves_are_refused_and_never_sent(
    safe: SafeArm, arm: RecordingArm, target, speed, accel, kind, words
) -> None:
    cid = safe.move_linear(Pose(target, DOWN), speed, accel)
    assert arm.sent == []
    refused(safe, cid, kind, words)
    assert safe.violations[-1].to_json()["kind"] == kind.value


def test_the_body_keeps_its_clearance_not_only_the_tcp() -> None:
    # A lateral grasp with the TCP 7 cm up is fine for the TCP, but the wrist hangs
    # below it: the arm would come within 2 cm of the table.
    arm = at((0.0, 0.6, 0.2), LATERAL)
    safe = SafeArm(arm, envelope=ENVELOPE)
    low = Pose((0.0, 0.6, 0.07), LATERAL)
    assert LIM.check_point(low.xyz) is None  # the TCP alone is inside
    cid = safe.move_linear(low, 0.05, 0.5)
    assert arm.sent == []
    refused(safe, cid, LimitKind.CLEARANCE, "below its clearance 0.020 m")
    assert "wrist" in safe.motion().error  # it names the part
    # Where the envelope says it can be, it goes.
    lift = ENVELOPE.lift_to_clear(low, arm.q)
    assert 0.0 < lift < 0.05
    safe.move_linear(low.with_position(low.xyz + [0.0, 0.0, lift]), 0.05, 0.5)
    assert len(arm.sent) == 1


def test_a_joint_move_is_checked_along_its_path() -> None:
    # Both ends keep every part well above the table; half way, wrist 2 dips below it.
    q0 = np.array([-1.474, -1.688, 0.874, -0.767, -2.955, 0.08])
    q1 = np.array([-0.181, -0.542, 3.35, -0.587, -3.071, -1.427])
    body = ENVELOPE.body
    floor = LIM.table_z + LIM.arm_clearance
    assert body.lowest_z(np.stack([q0, q1])).min() > floor + 0.05
    arm = RecordingArm(q0)
    safe = SafeArm(arm, envelope=ENVELOPE)
    cid = safe.move_joints(q1, 0.1, 1.0)  # slow enough for the slow zone it passes
    assert arm.sent == []
    refused(safe, cid, LimitKind.CLEARANCE, "on the joint path")
    # The envelope says how far along the path the body stays clear.
    reach = ENVELOPE.joint_reach(q0, q1)
    assert 0.0 < reach < 1.0
    part = body.lowest_z(q0 + reach * (q1 - q0))
    assert np.all(part >= np.where(body.zones == Zone.ARM, floor, LIM.tool_clearance))


def test_the_tool_stays_out_of_the_base() -> None:
    arm = at((0.0, 0.45, 0.3))
    safe = SafeArm(arm, envelope=ENVELOPE)
    # The TCP stays in the cell (y >= 0.10), but the opened fingers reach 10.5 cm towards
    # the base and would come within its 12 cm.
    cid = safe.move_linear(Pose((0.0, 0.22, 0.3), DOWN), 0.2, 1.0)
    assert arm.sent == []
    refused(safe, cid, LimitKind.BASE, "from the base's axis")
    # A guarded search line may stop where the envelope ends instead.
    reach = ENVELOPE.line_reach(arm.q, Pose((0.0, 0.22, 0.3), DOWN))
    assert 0.2 < reach < 1.0


def test_a_fast_joint_move_in_the_slow_zone_is_refused() -> None:
    arm = at((0.0, 0.6, 0.08))
    safe = SafeArm(arm, envelope=ENVELOPE)
    q = arm.q.copy()
    q[0] += 0.3  # swing the base: the TCP sweeps sideways at 0.6 m per rad
    cid = safe.move_joints(q, 1.0, 1.0)
    refused(safe, cid, LimitKind.SLOW_ZONE, "moves the TCP faster than 0.100 m/s")
    cap = ENVELOPE.tcp_speed_cap(arm.q, q, 1.0)
    assert 0.05 < cap < 0.5
    safe.move_joints(q, cap, 1.0)
    assert len(arm.sent) == 1


def test_a_non_unit_quaternion_is_refused(safe: SafeArm, arm: RecordingArm) -> None:
    cid = safe.move_linear(Pose((0.0, 0.6, 0.3), (0.0, 0.0, 0.0, 2.0)), 0.2, 1.0)
    assert arm.sent == []
    refused(safe, cid, LimitKind.NONFINITE, "unit quaternion")


def test_a_part_below_its_clearance_may_rise_but_not_go_on() -> None:
    arm = at((0.0, 0.6, 0.005))  # e.g. after a calibration touch
    safe = SafeArm(arm, envelope=ENVELOPE)
    safe.move_linear(Pose((0.0, 0.6, 0.08), DOWN), 0.05, 1.0)
    assert len(arm.sent) == 1
    arm.q = at((0.0, 0.6, 0.005)).q
    cid = safe.move_linear(Pose((0.1, 0.6, 0.005), DOWN), 0.05, 1.0)  # sideways down there: no
    assert len(arm.sent) == 1
    refused(safe, cid, LimitKind.CLEARANCE, "below the tool clearance")


@pytest.mark.parametrize(
    ("q", "speed", "accel", "kind", "words"),
    [
        ((0.0, 0.0, 0.0), 0.5, 1.0, LimitKind.JOINTS, "needs 6 angles"),
        (
            (-1.57, -1.57, 1.57, -1.57, -1.57, 7.0),
            0.5,
            1.0,
            LimitKind.JOINTS,
            "joint 6 target 7.000 rad",
        ),
        (
            (-1.57, -1.57, 1.57, -1.57, -1.57, 0.0),
            2.0,
            1.0,
            LimitKind.SPEED,
            "joint speed 2.000 rad/s exceeds",
        ),
        (
            (-1.57, -1.57, 1.57, -1.57, -1.57, 0.0),
            0.5,
            9.0,
            LimitKind.ACCEL,
            "joint acceleration 9.000",
        ),
        (
            (0.0, -1.57, 1.57, -1.57, -1.57, 0.0),
            0.5,
            1.0,
            LimitKind.BOX,
            "outside the workspace box",
        ),
    ],
)
def test_bad_joint_moves_are_refused(
    safe: SafeArm, arm: RecordingArm, q, speed, accel, kind, words
) -> None:
    cid = safe.move_joints(np.array(q), speed, accel)
    assert arm.sent == []
    refused(safe, cid, kind, words)


def test_a_good_joint_move_goes_through(safe: SafeArm, arm: RecordingArm) -> None:
    safe.move_joints(np.array([-1.4, -1.7, 1.7, -1.6, -1.5708, 0.0]), 0.8, 1.2)
    assert [s[0] for s in arm.sent] == ["J"]


def test_force_above_the_limit_stops_the_arm_and_aborts_the_command(
    safe: SafeArm, arm: RecordingArm
) -> None:
    cid = safe.move_linear(Pose((0.0, 0.6, 0.2), DOWN), 0.1, 1.0)
    safe.poll()
    assert arm.stops == []
    safe.ft.force = (0.0, 0.0, 120.0)  # the table pushes up on the tool
    safe.poll()
    assert arm.stops == [LIM.stop_decel]
    st = safe.motion()
    assert (
        st.command_id == cid and "stopped by the safety layer" in st.error and "120.0 N" in st.error
    )
    assert safe.violations[-1].kind is LimitKind.FORCE
    # While the force stays high: pushing on is refused, moving out (up, along the force) is allowed.
    cid2 = safe.move_linear(Pose((0.0, 0.6, 0.19), DOWN), 0.05, 1.0)
    refused(safe, cid2, LimitKind.FORCE, "only a motion out of the contact")
    cid3 = safe.move_linear(Pose((0.1, 0.6, 0.2), DOWN), 0.1, 1.0)  # across the force: no
    refused(safe, cid3, LimitKind.FORCE, "only a motion out of the contact")
    n = len(arm.sent)
    safe.move_linear(Pose((0.0, 0.6, 0.5), DOWN), 0.1, 1.0)
    assert len(arm.sent) == n + 1
    refused_j = safe.move_joints(np.array([-1.4, -1.7, 1.7, -1.6, -1.5708, 0.0]), 0.5, 1.0)
    refused(safe, refused_j, LimitKind.FORCE, "joint moves are refused")
    # The guard lets go below 80 % of the limit.
    safe.ft.force = (0.0, 0.0, 10.0)
    safe.poll()
    assert not safe.force_latched
    safe.move_linear(Pose((0.1, 0.6, 0.5), DOWN), 0.1, 1.0)
    assert len(arm.sent) == n + 2


def test_reachable_says_no_outside_the_envelope(safe: SafeArm) -> None:
    assert safe.reachable(Pose((0.0, 0.6, 0.3), DOWN))
    assert not safe.reachable(Pose((0.0, 0.6, 0.005), DOWN))
    assert not safe.reachable(Pose((0.0, 0.6, 0.07), LATERAL))  # the wrist would be too low


def test_limits_validate_themselves() -> None:
    with pytest.raises(ValueError, match="lower bound"):
        SafetyLimits(box_min=(1.0, 0.0, 0.0), box_max=(0.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="force_limit"):
        SafetyLimits(force_limit=0.0)
    with pytest.raises(ValueError, match="slow_speed"):
        SafetyLimits(slow_speed=-1.0)


def test_summary_lists_the_violations(safe: SafeArm) -> None:
    safe.move_linear(Pose((0.0, 0.6, 0.005), DOWN), 0.05, 1.0)
    s = safe.summary()
    assert s["commands_checked"] == 1 and s["commands_refused"] == 1
    assert (
        s["violations"][0]["kind"] == "clearance" and s["violations"][0]["command"] == "move_linear"
    )
