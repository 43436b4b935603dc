"""fit_leg, the pure planner that fits one leg inside the shipped config's envelope.

No arm and no runner: the leg, the envelope and where the arm is go in, the fitted leg
(and a split-off part) and the notes come out. Every fitted leg is checked against the
envelope's own line check, so a fit is one the safety layer passes.
"""

from __future__ import annotations

import numpy as np
import pytest
from envelope_fakes import DOWN, ENVELOPE, HOME, LATERAL, LIM, tcp_of

from behaviours import geometry as geo
from behaviours.leg_fit import ZONE_MARGIN, fit_leg
from behaviours.legs import Leg
from hardware import kinematics as kin
from hardware.interfaces import Pose


def _q_at(xyz: tuple[float, float, float], quat: tuple = DOWN) -> np.ndarray:
    T = kin.pose_to_matrix(np.array(xyz), np.array(quat)) @ ENVELOPE.tool_inv
    return kin.ik(T, q_near=HOME)


def test_a_leg_inside_every_cap_comes_back_as_it_is() -> None:
    q = _q_at((0.0, 0.6, 0.35))
    leg = Leg(Pose((0.1, 0.6, 0.35), DOWN), 0.2, 0.5, label="move")
    fit = fit_leg(ENVELOPE, leg, q, tcp_of(q))
    assert fit.leg == leg and fit.then is None and fit.notes == ()


def test_no_envelope_or_no_motion_is_no_fit() -> None:
    leg = Leg(Pose((0.0, 0.6, 0.06), DOWN), 5.0, 9.0)
    assert fit_leg(None, leg, HOME).leg is leg
    wait = Leg(None, label="wait", dwell=1.0)
    assert fit_leg(ENVELOPE, wait, HOME).leg is wait


def test_joint_caps_lower_a_joint_leg_and_say_by_how_much() -> None:
    q1 = HOME + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    fit = fit_leg(ENVELOPE, Leg(None, 2.0, 3.0, label="swing", joints=q1), HOME)
    assert (fit.leg.speed, fit.leg.accel) == (LIM.max_joint_speed, LIM.max_joint_accel)
    assert [n.message for n in fit.notes] == [
        "swing: joint speed 2 -> 1.05 rad/s, joint acceleration 3 -> 1.5 rad/s^2 "
        "(the envelope's caps)"
    ]
    assert fit.notes[0].data == {"label": "swing"}


def test_a_linear_leg_needs_the_pose_it_starts_from() -> None:
    with pytest.raises(ValueError, match="from the TCP pose it starts at"):
        fit_leg(ENVELOPE, Leg(Pose((0.0, 0.6, 0.3), DOWN), label="down"), HOME)


@pytest.mark.parametrize(("z0", "z1"), [(0.4, 0.06), (0.06, 0.4)])
def test_a_line_across_the_slow_zone_is_split_at_its_edge(z0: float, z1: float) -> None:
    q = _q_at((0.0, 0.6, z0))
    leg = Leg(Pose((0.0, 0.6, z1), DOWN), 0.3, 1.0, label="line")
    fit = fit_leg(ENVELOPE, leg, q, tcp_of(q))
    assert fit.then is not None
    edge = LIM.slow_zone_z + ZONE_MARGIN
    assert fit.leg.pose.xyz[2] == pytest.approx(edge, abs=1e-9)
    assert fit.then.pose.xyz[2] == pytest.approx(z1)
    down = z1 < z0  # down: fast to the zone, slow in it; up: slow out of it, then fast
    assert (fit.leg.speed, fit.then.speed) == (
        (0.3, LIM.slow_speed) if down else (LIM.slow_speed, 0.3)
    )
    assert [n.message for n in fit.notes] == [
        f"line: {LIM.slow_speed:.3g} m/s below z = {LIM.slow_zone_z:.3f} m (the slow zone)"
    ]
    # the part in the zone is one the envelope passes at its speed
    slow = fit.then if down else fit.leg
    start = fit.leg.pose if down else tcp_of(q)
    q_start = _q_at(tuple(start.xyz))
    assert ENVELOPE.check_linear(q_start, start, slow.pose, slow.speed, slow.accel) is None


def test_a_line_wholly_in_the_slow_zone_is_slowed_whole() -> None:
    q = _q_at((0.0, 0.6, 0.08))
    fit = fit_leg(ENVELOPE, Leg(Pose((0.1, 0.6, 0.07), DOWN), 0.3, 1.0, label="low"), q, tcp_of(q))
    assert fit.then is None and fit.leg.speed == LIM.slow_speed
    assert fit.leg.pose.xyz[2] == pytest.approx(0.07)
    assert fit.notes[0].message.startswith("low: 0.3 -> ")


def test_a_target_the_wrist_cannot_reach_is_raised_until_it_can() -> None:
    q = _q_at((0.0, 0.6, 0.2), LATERAL)
    leg = Leg(Pose((0.0, 0.6, 0.07), LATERAL), 0.05, 0.5, label="approach")
    fit = fit_leg(ENVELOPE, leg, q, tcp_of(q))
    lift = fit.notes[0].data["lift"]
    assert 0.0 < lift < 0.05
    assert fit.leg.pose.xyz[2] == pytest.approx(0.07 + lift)
    assert fit.notes[0].message.startswith(f"approach: raised {1000 * lift:.0f} mm")
    assert ENVELOPE.lift_to_clear(fit.leg.pose, q) < 1e-3  # clear up there


def test_a_guarded_search_ends_where_the_envelope_ends_the_line() -> None:
    q = _q_at((0.0, 0.45, 0.3))
    target = Pose((0.0, 0.22, 0.3), DOWN)
    fit = fit_leg(ENVELOPE, Leg(target, 0.08, 0.5, guard=lambda: False, label="scan"), q, tcp_of(q))
    reach = fit.notes[0].data["reach"]
    assert 0.0 < reach < 1.0
    assert fit.leg.pose.xyz[1] == pytest.approx(0.45 + reach * (0.22 - 0.45), abs=1e-9)
    assert fit.notes[0].message.startswith(f"scan: ends after {100 * reach:.0f} % of the line")
    # an unguarded move is not shortened: the safety layer refuses it whole
    plain = fit_leg(ENVELOPE, Leg(target, 0.08, 0.5, label="move"), q, tcp_of(q))
    assert plain.leg.pose == target and plain.notes == ()


def test_the_fit_leaves_the_leg_it_was_given_as_it_was() -> None:
    q = _q_at((0.0, 0.6, 0.4))
    leg = Leg(Pose((0.0, 0.6, 0.06), geo.probe_down_quat((0.0, -1.0))), 2.0, 5.0, label="dive")
    before = (leg.pose, leg.speed, leg.accel)
    fit = fit_leg(ENVELOPE, leg, q, tcp_of(q))
    assert (leg.pose, leg.speed, leg.accel) == before
    assert fit.leg.speed == LIM.max_linear_speed and fit.then.speed == LIM.slow_speed
    assert [n.message for n in fit.notes] == [
        f"dive: speed 2 -> {LIM.max_linear_speed:.3g} m/s, acceleration 5 -> "
        f"{LIM.max_linear_accel:.3g} m/s^2 (the envelope's caps)",
        f"dive: {LIM.slow_speed:.3g} m/s below z = {LIM.slow_zone_z:.3f} m (the slow zone)",
    ]
