"""The simulated arm: IK round trips through the physics, straight lines at speed, stops, refusals."""

from __future__ import annotations

import numpy as np
import pytest
from sim_helpers import DT, run_motion

from hardware import kinematics as kin
from hardware.interfaces import Pose, rotation_matrix
from hardware.sim import HOME_Q, Scene, SimRig
from hardware.sim.robot import TOOL


@pytest.fixture
def rig():
    r = SimRig(Scene(objects=[]), limits=None)  # the simulated arm itself, no safety layer
    yield r
    r.close()


def test_link_frames_match_kinematics(rig: SimRig) -> None:
    q = np.array([-1.2, -1.1, 1.3, -2.0, -1.4, 0.7])
    rig.set_joint_positions(q)
    frames = kin.fk_all(q)
    for k in range(6):
        # pybullet link k is DH frame k rotated by joint k+1
        T = rig._link_matrix(k)
        assert np.allclose(T[:3, 3], frames[k][:3, 3], atol=1e-6)
    assert np.allclose(rig._link_matrix(6), frames[6], atol=1e-6)
    pose = rig.arm.tcp_pose()
    assert np.allclose(pose.xyz, kin.fk(q, TOOL)[:3, 3], atol=1e-6)


def test_ik_round_trips_through_the_physics(rig: SimRig) -> None:
    rng = np.random.default_rng(5)
    home = rig.arm.tcp_pose()
    R0 = rotation_matrix(home.q)
    for _ in range(6):
        dxyz = rng.uniform([-0.25, -0.1, -0.2], [0.25, 0.25, 0.05])
        axis = rng.normal(size=3)
        ang = rng.uniform(0, 0.4)
        rv = axis / np.linalg.norm(axis) * ang
        Rr = rotation_matrix(
            np.concatenate([np.sin(ang / 2) * rv / max(ang, 1e-9), [np.cos(ang / 2)]])
        )
        T = np.eye(4)
        T[:3, :3] = Rr @ R0
        T[:3, 3] = home.xyz + dxyz
        p, q = kin.matrix_to_pose(T)
        target = Pose(tuple(p), tuple(q))
        assert rig.arm.reachable(target)
        cid = rig.arm.move_linear(target, 0.5, 2.0)
        run_motion(rig, 10.0)
        st = rig.arm.motion()
        assert st.command_id == cid and st.error is None and not st.moving and st.progress == 1.0
        rig.advance(0.2)
        got = rig.arm.tcp_pose()
        assert np.linalg.norm(got.xyz - target.xyz) < 2e-3
        assert abs(float(np.dot(got.q, target.q))) > np.cos(np.radians(0.5) / 2)
        # and the measured joints reproduce the pose through FK
        assert np.allclose(kin.fk(rig.arm.joint_positions(), TOOL)[:3, 3], got.xyz, atol=1e-9)


def test_linear_move_keeps_speed_and_line(rig: SimRig) -> None:
    start = rig.arm.tcp_pose()
    goal = start.with_position(start.xyz + np.array([0.35, 0.10, -0.10]))
    speed, accel = 0.12, 0.6
    rig.arm.move_linear(goal, speed, accel)
    line = goal.xyz - start.xyz
    L = float(np.linalg.norm(line))
    u = line / L
    samples = []
    while rig.arm.motion().moving:
        rig.advance(DT)
        samples.append((rig.clock.now(), rig.arm.tcp_pose().xyz))
    ts = np.array([t for t, _ in samples])
    xs = np.array([x for _, x in samples])
    rel = xs - start.xyz
    along = rel @ u
    off = np.linalg.norm(rel - np.outer(along, u), axis=1)
    assert off.max() < 1.5e-3, "the TCP stays on the straight line"
    v = np.diff(along) / np.diff(ts)
    cruise = v[(along[1:] > 0.1 * L) & (along[1:] < 0.8 * L)]
    assert cruise.size > 20 and np.allclose(cruise, speed, rtol=0.03)
    duration = ts[-1] - ts[0]
    expected = L / speed + speed / accel
    assert duration == pytest.approx(expected, abs=0.1)
    assert np.linalg.norm(rig.arm.tcp_pose().xyz - goal.xyz) < 1.5e-3


def _one_second_into_a_line(rig: SimRig) -> np.ndarray:
    """Start a 40 cm line along x at 0.2 m/s, let a second pass; the TCP's position then."""
    start = rig.arm.tcp_pose()
    rig.arm.move_linear(start.with_position(start.xyz + np.array([0.4, 0.0, 0.0])), 0.2, 2.0)
    for _ in range(50):
        rig.advance(DT)
    return rig.arm.tcp_pose().xyz


def test_stop_decelerates_along_the_path(rig: SimRig) -> None:
    at_stop = _one_second_into_a_line(rig)
    rig.arm.stop(1.0)
    assert rig.arm.motion().moving, "a stop is a deceleration, not a freeze"
    run_motion(rig, 2.0)
    rig.advance(0.2)
    travelled = float(np.linalg.norm(rig.arm.tcp_pose().xyz - at_stop))
    assert travelled == pytest.approx(0.2**2 / (2 * 1.0), rel=0.3)
    st = rig.arm.motion()
    assert not st.moving and st.error is None and 0.3 < st.progress < 0.7


def test_a_joint_stop_decelerates_the_joints_and_keeps_near_the_line(rig: SimRig) -> None:
    """UR's stopj (what ur_rtde's synchronous stopL runs): the joints decelerate together
    from their speed, the fastest at the given rate; the tool comes to rest a little off
    the line, and the command's progress stays where the stop began."""
    at_stop = _one_second_into_a_line(rig)
    progress = rig.arm.motion().progress
    qd = rig.raw_arm.joint_velocities()
    rig.raw_arm.stop(2.0, joints=True)
    assert rig.arm.motion().moving
    t0 = rig.clock.now()
    run_motion(rig, 2.0)
    lead = float(np.max(np.abs(qd)))
    T = lead / 2.0  # 0.2 s: the leading joint at 0.4 rad/s
    assert rig.clock.now() - t0 == pytest.approx(T, abs=0.03)
    rig.advance(0.2)
    end = rig.arm.tcp_pose().xyz
    # each joint covers half its speed x T, so the tool about 0.2 m/s x T / 2 (stopl at
    # 2 m/s^2 would take 1 cm)
    assert float(np.linalg.norm(end - at_stop)) == pytest.approx(0.2 * T / 2, rel=0.15)
    assert abs(end[1] - at_stop[1]) < 2e-3 and abs(end[2] - at_stop[2]) < 2e-3  # near the line
    st = rig.arm.motion()
    assert not st.moving and st.error is None and st.progress == pytest.approx(progress, abs=0.02)


def test_a_second_stop_replaces_the_first_from_where_the_arm_is(rig: SimRig) -> None:
    """As ur_rtde's script kills its stop thread for a new stop: a harder stop after 0.1 s
    of a gentle one ends the motion at the gentle stop's speed then, at the new rate."""
    at_stop = _one_second_into_a_line(rig)
    rig.arm.stop(0.5)  # gentle: 4 cm to rest from 0.2 m/s
    for _ in range(5):
        rig.advance(DT)  # 0.1 s: the set-point slowed to 0.15 m/s, 1.75 cm on
    rig.arm.stop(0.5)  # the same again changes nothing
    rig.arm.stop(3.0)  # then 0.15**2 / 6 = 0.375 cm more
    run_motion(rig, 2.0)
    rig.advance(0.2)
    travelled = float(np.linalg.norm(rig.arm.tcp_pose().xyz - at_stop))
    expected = 0.2 * 0.1 - 0.5 * 0.5 * 0.1**2 + 0.15**2 / (2 * 3.0)
    assert travelled == pytest.approx(expected, rel=0.3)
    assert travelled < 0.75 * 0.2**2 / (2 * 0.5)  # well short of the gentle stop alone (4 cm)
    st = rig.arm.motion()
    assert not st.moving and st.error is None


def test_unreachable_and_invalid_commands_are_refused(rig: SimRig) -> None:
    q0 = rig.arm.joint_positions()
    far = Pose((0.0, 2.5, 0.5), (1.0, 0.0, 0.0, 0.0))
    assert not rig.arm.reachable(far)
    cid = rig.arm.move_linear(far, 0.1, 1.0)
    st = rig.arm.motion()
    assert st.command_id == cid and not st.moving and "unreachable" in st.error
    assert "positive" in rig.arm.motion().error if rig.arm.move_linear(far, -1.0, 1.0) else True
    # a line over the base: the wrist would have to pass the shoulder axis
    here = rig.arm.tcp_pose()
    behind = here.with_position((0.0, -0.45, here.position[2]))
    rig.arm.move_linear(behind, 0.2, 1.0)
    assert "of the way" in rig.arm.motion().error, rig.arm.motion().error
    rig.arm.move_joints(np.array([0, 0, 0, 0, 0, 7.0]), 1.0, 1.0)
    assert "outside its limits" in rig.arm.motion().error
    rig.arm.move_joints(np.zeros(5), 1.0, 1.0)
    assert "6 finite joint angles" in rig.arm.motion().error
    rig.advance(0.5)
    assert np.allclose(rig.arm.joint_positions(), q0, atol=1e-3), "a refused command moves nothing"


def test_joint_move_respects_max_joint_speeds(rig: SimRig) -> None:
    target = np.array(HOME_Q) + np.array([1.0, 0.3, -0.3, 0.5, 0.5, 1.5])
    rig.arm.move_joints(target, 10.0, 10.0)  # asks for more than the UR10e can
    peak = np.zeros(6)
    while rig.arm.motion().moving:
        rig.advance(DT)
        peak = np.maximum(peak, np.abs(rig.arm.joint_velocities()))
    assert np.all(peak <= kin.MAX_JOINT_SPEED * 1.05)
    assert np.allclose(rig.arm.joint_positions(), target, atol=2e-3)


def test_clock_advances_exactly(rig: SimRig) -> None:
    for _ in range(500):
        rig.advance(0.02)
    assert rig.clock.now() == pytest.approx(10.0, abs=1e-12)
    assert rig.info()["substeps"] == 1500
    for dt in (0.013, 0.007, 0.0001, 0.1):
        rig.advance(dt)
    assert rig.clock.now() == pytest.approx(10.1201, abs=1e-12)
    assert rig.info()["substeps"] == int(10.1201 * 150)
    with pytest.raises(ValueError):
        rig.advance(-0.1)


def test_a_move_held_back_by_the_table_ends_with_an_error(rig: SimRig) -> None:
    start = rig.arm.tcp_pose()
    goal = start.with_position((start.xyz[0], start.xyz[1], rig.workspace.table_z - 0.03))
    rig.arm.move_linear(goal, 0.1, 0.5)
    t_end = rig.clock.now() + 30.0
    while rig.arm.motion().moving and rig.clock.now() < t_end:
        rig.advance(DT)
    state = rig.arm.motion()
    assert not state.moving
    assert state.error is not None, "a move that never reaches its target is not 'done'"
    assert rig.arm.tcp_pose().xyz[2] > goal.xyz[2] + 0.02
