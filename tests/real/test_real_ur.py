"""The ur_rtde adapter against a stand-in with ur_rtde's own signatures; bounded-time connection failures.

What these tests show: the adapter calls ur_rtde's documented methods with the
right arguments and reacts to a protective stop and a dropped connection as it
should. What they cannot show: a real controller's timing, acceleration
ramps, or how it recovers from a protective stop (docs/real-robot.md).
"""

from __future__ import annotations

import inspect
import re
import socket
import struct
import threading
import time

import numpy as np
import pytest
import rtde_control
import rtde_receive

from hardware.interfaces import Pose, RigFault
from hardware.ur import URArm, URForceTorque, connect_ur, probe_rtde
from hardware.ur.standin import StandInControl, StandInReceive, StandInRobot

from .conftest import free_port


class StepClock:
    """A clock the test moves by hand (shared by the stand-in robot and the adapter)."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


@pytest.fixture
def clock() -> StepClock:
    return StepClock()


@pytest.fixture
def robot(clock: StepClock) -> StandInRobot:
    return StandInRobot(time_fn=clock.now)


@pytest.fixture
def arm(robot: StandInRobot, clock: StepClock) -> URArm:
    return URArm(
        robot.control,
        robot.receive,
        clock=clock,
        tcp_offset=[0, 0, 0.2, 0, 0, 0],
        payload=1.2,
        watchdog_hz=10,
    )


def _ur_params(cls: type, name: str) -> list[str]:
    """Parameter names of a ur_rtde method, from its pybind11 signature line(s)."""
    doc = getattr(cls, name).__doc__
    sigs = [line for line in doc.splitlines() if re.match(rf"(\d+\. )?{name}\(self", line)]
    for sig in reversed(sigs):  # the single-pose overload is the last one of moveL/moveJ
        inner = sig[sig.index("(") + 1 : sig.rindex(") ->")]
        names = [p.split(":")[0].strip() for p in re.split(r",\s*(?![^\[]*\])", inner)]
        return names[1:]
    raise AssertionError(f"no signature for {name}")


@pytest.mark.parametrize(
    ("standin", "real", "names"),
    [
        (
            StandInControl,
            rtde_control.RTDEControlInterface,
            [
                "moveL",
                "moveJ",
                "stopL",
                "stopJ",
                "getAsyncOperationProgress",
                "zeroFtSensor",
                "isProgramRunning",
                "isConnected",
                "reconnect",
                "disconnect",
                "setTcp",
                "setPayload",
                "setWatchdog",
                "kickWatchdog",
                "getInverseKinematicsHasSolution",
                "stopScript",
                "triggerProtectiveStop",
            ],
        ),
        (
            StandInReceive,
            rtde_receive.RTDEReceiveInterface,
            [
                "getActualTCPPose",
                "getActualTCPForce",
                "getActualQ",
                "getSafetyMode",
                "getRobotMode",
                "isProtectiveStopped",
                "isEmergencyStopped",
                "isConnected",
                "reconnect",
                "disconnect",
            ],
        ),
    ],
)
def test_the_standin_has_ur_rtde_signatures(standin: type, real: type, names: list[str]) -> None:
    for name in names:
        ours = list(inspect.signature(getattr(standin, name)).parameters)[1:]
        assert ours == _ur_params(real, name), name


def test_settings_are_applied_on_construction(arm: URArm, robot: StandInRobot) -> None:
    names = [c[0] for c in robot.calls]
    assert names == ["setTcp", "setPayload", "setWatchdog"]
    assert robot.calls[0][1] == ([0, 0, 0.2, 0, 0, 0],) and robot.watchdog_hz == 10.0


def test_async_move_linear_reports_progress_then_done(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    p0 = arm.tcp_pose()
    target = p0.with_position(p0.xyz + np.array([0.0, 0.0, -0.05]))
    cid = arm.move_linear(target, 0.1, 0.8)
    name, args = robot.calls[-1]
    assert name == "moveL" and args[1:] == (0.1, 0.8, True)
    assert np.allclose(args[0], target.to_ur())
    clock.t = 0.25
    st = arm.motion()
    assert st.moving and st.command_id == cid and st.progress == pytest.approx(0.5, abs=0.02)
    clock.t = 0.6
    st = arm.motion()
    assert not st.moving and st.progress == 1.0 and st.error is None
    assert np.allclose(arm.tcp_pose().xyz, target.xyz, atol=1e-6)


def test_a_cycle_reads_one_robot_state_and_motion_reads_the_live_one(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    p0 = arm.tcp_pose()
    target = p0.with_position(p0.xyz + np.array([0.0, 0.0, -0.05]))
    arm.move_linear(target, 0.1, 0.8)
    clock.t = 0.1
    arm.begin_cycle()
    q, tcp = arm.joint_positions(), arm.tcp_pose()
    clock.t = 0.2  # the receive thread has a newer state; this cycle still judges the old one
    assert np.array_equal(arm.joint_positions(), q) and np.array_equal(arm.tcp_pose().xyz, tcp.xyz)
    assert tcp.xyz[2] == pytest.approx(p0.xyz[2] - 0.01, abs=1e-6)
    assert arm.motion().progress == pytest.approx(0.4, abs=0.02)  # the motion: the live state
    clock.t = 0.6
    assert not arm.motion().moving  # "at rest" compares live states, not one snapshot twice
    arm.begin_cycle()
    assert np.allclose(arm.tcp_pose().xyz, target.xyz, atol=1e-6)


def test_health_is_judged_once_per_cycle(arm: URArm, robot: StandInRobot) -> None:
    assert arm.health() is None
    robot.protective_stop()
    assert "protective stop" in arm.health()  # outside a cycle: every call judges anew
    robot.protective_stopped = False
    arm.begin_cycle()
    assert arm.health() is None
    robot.protective_stop()
    assert arm.health() is None  # the cycle's answer, from the state it read
    arm.begin_cycle()
    assert "protective stop" in arm.health()


def test_stop_uses_stopL_and_ends_the_motion_without_error(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    p0 = arm.tcp_pose()
    arm.move_linear(p0.with_position(p0.xyz + [0.2, 0, 0]), 0.1, 1.0)
    clock.t = 0.5
    arm.stop(3.0)
    assert robot.calls[-1] == ("stopL", (3.0, True))
    st = arm.motion()
    assert not st.moving and st.error is None and 0.2 < st.progress < 0.3


def test_joint_moves_use_moveJ_and_stopJ(arm: URArm, robot: StandInRobot, clock: StepClock) -> None:
    q = arm.joint_positions() + 0.1
    arm.move_joints(q, 0.5, 1.0)
    assert robot.calls[-1][0] == "moveJ" and robot.calls[-1][1][1:] == (0.5, 1.0, True)
    clock.t = 0.1
    assert arm.motion().moving
    arm.stop(2.5)
    assert robot.calls[-1] == ("stopJ", (2.5, True))  # asynchronous: the cycle goes on
    arm.stop(2.5, wait=True)
    assert robot.calls[-1] == ("stopJ", (2.5, False))  # the fault path's: returns at rest


def test_protective_stop_is_detected_and_reported(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    p0 = arm.tcp_pose()
    arm.move_linear(p0.with_position(p0.xyz + [0.2, 0, 0]), 0.1, 1.0)
    clock.t = 0.3
    robot.control.triggerProtectiveStop()
    assert "protective stop" in arm.health()
    st = arm.motion()
    assert not st.moving and "aborted: the robot is in a protective stop" in st.error
    cid = arm.move_linear(p0, 0.1, 1.0)
    st = arm.motion()
    assert st.command_id == cid and st.error.startswith(
        "not sent: the robot is in a protective stop"
    )
    assert [c[0] for c in robot.calls].count("moveL") == 1


def test_lost_connection_is_reported_and_reconnect_never_resumes(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    p0 = arm.tcp_pose()
    arm.move_linear(p0.with_position(p0.xyz + [0.2, 0, 0]), 0.1, 1.0)
    clock.t = 0.3
    robot.drop_connection()
    assert arm.health().startswith(
        "lost the RTDE connection to the robot (receive interface): the link was reset (the "
        "controller restarted"
    )
    with pytest.raises(RigFault, match=r"arm: stopL not sent: lost the RTDE connection"):
        arm.stop()  # not sent: ur_rtde's sendCommand would reconnect (a new program)
    with pytest.raises(RigFault, match="arm: kickWatchdog not sent: lost the RTDE connection"):
        arm.kick()  # refused at once from then on
    assert "ur_rtde reconnect" not in [c[0] for c in robot.calls]
    n_moves = [c[0] for c in robot.calls].count("moveL")
    assert arm.reconnect() is True
    assert arm.health() is None
    clock.t = 5.0
    st = arm.motion()
    assert (
        not st.moving
        and "aborted: the connection to the robot was lost; the motion is not resumed" in st.error
    )
    assert [c[0] for c in robot.calls].count("moveL") == n_moves  # nothing re-sent
    assert [c[0] for c in robot.calls][-3:] == [
        "setTcp",
        "setPayload",
        "setWatchdog",
    ]  # settings re-applied


def test_reconnect_that_fails_returns_false(arm: URArm, robot: StandInRobot) -> None:
    robot.drop_connection()
    robot.allow_reconnect = False
    assert arm.reconnect() is False
    assert "lost the RTDE connection" in arm.health()


def test_a_dead_control_script_and_a_rejected_move(arm: URArm, robot: StandInRobot) -> None:
    robot.kill_script()
    assert arm.health() == "the ur_rtde control script is not running on the controller"
    robot.program_running = True
    robot.control.moveL = lambda pose, speed=0.25, acceleration=1.2, asynchronous=False: False
    arm.move_linear(arm.tcp_pose(), 0.1, 1.0)
    assert arm.motion().error == "the controller rejected the moveL command"


def _count_ik_queries(robot: StandInRobot) -> list[int]:
    """Count the controller's IK-has-solution queries (the stand-in's method, wrapped)."""
    asked = [0]
    query = robot.control.getInverseKinematicsHasSolution

    def counted(*args: object) -> bool:
        asked[0] += 1
        return query(*args)

    robot.control.getInverseKinematicsHasSolution = counted
    return asked


def test_watchdog_kick_and_reachability(arm: URArm, robot: StandInRobot) -> None:
    asked = _count_ik_queries(robot)
    arm.kick()
    arm.kick()
    assert robot.watchdog_kicks == 2
    assert arm.reachable(arm.tcp_pose())
    assert not arm.reachable(Pose((3.0, 0.0, 0.5), (1.0, 0.0, 0.0, 0.0)))
    # with the tool known, the kinematics answer: no controller round trip per candidate
    assert asked == [0]


def test_reachability_without_a_tool_asks_the_controller(robot: StandInRobot, clock) -> None:
    asked = _count_ik_queries(robot)
    arm = URArm(robot.control, robot.receive, clock=clock)
    assert arm.reachable(arm.tcp_pose())
    assert not arm.reachable(Pose((3.0, 0.0, 0.5), (1.0, 0.0, 0.0, 0.0)))
    assert asked == [2]


def test_force_torque_reads_and_zeroes(robot: StandInRobot) -> None:
    ft = URForceTorque(robot.receive, robot.control)
    robot.external_force[:] = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]
    w = ft.wrench()
    assert w.force == (1.0, 2.0, 3.0) and w.torque == pytest.approx((0.1, 0.2, 0.3))
    ft.zero()
    assert robot.calls[-1][0] == "zeroFtSensor" and ft.wrench().force_magnitude == 0.0
    robot.external_force[2] += 5.0
    assert ft.wrench().force == (0.0, 0.0, 5.0)


def test_force_torque_falls_back_to_a_software_bias(robot: StandInRobot) -> None:
    robot.control.zeroFtSensor = lambda: False
    ft = URForceTorque(robot.receive, robot.control)
    robot.external_force[:] = [4.0, 0, 0, 0, 0, 0]
    ft.zero()
    assert ft.wrench().force == (0.0, 0.0, 0.0)


# --------------------------------------------------------------------------- bounded connection failures


def test_a_closed_port_is_refused_quickly() -> None:
    port = free_port()
    with pytest.raises(RigFault, match=rf"UR controller at 127.0.0.1:{port}: connection refused"):
        probe_rtde("127.0.0.1", port, timeout=1.0)


def _serve(handler) -> tuple[int, threading.Event]:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    done = threading.Event()

    def run() -> None:
        srv.settimeout(3.0)
        try:
            conn, _ = srv.accept()
        except OSError:
            return
        with conn:
            handler(conn)
            done.wait(3.0)
        srv.close()

    threading.Thread(target=run, daemon=True).start()
    return srv.getsockname()[1], done


def test_a_silent_server_fails_within_the_timeout() -> None:
    port, done = _serve(
        lambda conn: None
    )  # accepts, never answers (ur_rtde itself would hang here)
    with pytest.raises(RigFault, match=r"connected, but no RTDE answer within 0.3 s"):
        probe_rtde("127.0.0.1", port, timeout=0.3)
    done.set()


def test_an_rtde_handshake_is_accepted() -> None:
    seen = {}

    def answer(conn: socket.socket) -> None:
        seen["request"] = conn.recv(5)
        conn.sendall(struct.pack(">HBB", 4, 86, 1))

    port, done = _serve(answer)
    probe_rtde("127.0.0.1", port, timeout=1.0)
    assert seen["request"] == struct.pack(">HBH", 5, 86, 2)
    done.set()


def test_connect_ur_to_an_unreachable_robot_fails_clearly() -> None:
    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", 30004)) == 0:
            pytest.skip("something listens on 127.0.0.1:30004")
    with pytest.raises(
        RigFault, match="127.0.0.1:30004: connection refused .is the robot powered on"
    ):
        connect_ur("127.0.0.1", timeout=0.5)


def test_completion_without_progress_reports_uses_the_measured_pose(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    """Should the controller not report async progress for a move, resting at the target ends it."""
    robot.progress = lambda: -1  # never changes
    p0 = arm.tcp_pose()
    target = p0.with_position(p0.xyz + [0.05, 0.0, 0.0])
    arm.move_linear(target, 0.1, 1.0)
    clock.t = 0.2
    assert arm.motion().moving
    clock.t = 2.0  # long after the start timeout: it moved, so no "did not start" error
    assert arm.motion().moving  # first sample at rest
    st = arm.motion()
    assert not st.moving and st.error is None and st.progress == 1.0


def test_a_motion_that_never_starts_is_an_error(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    robot.progress = lambda: -1
    robot.start_linear = lambda pose, speed: None  # the controller ignores the command
    p0 = arm.tcp_pose()
    arm.move_linear(p0.with_position(p0.xyz + [0.05, 0.0, 0.0]), 0.1, 1.0)
    clock.t = 1.5
    st = arm.motion()
    assert not st.moving and st.error == "the controller did not start the motion within 1.0 s"


# --------------------------------------------------------------------------- threads


class RacyControl:
    """The stand-in control interface, counting callers inside it at once (ur_rtde allows one)."""

    def __init__(self, inner: StandInControl) -> None:
        self.inner = inner
        self.inside = 0
        self.overlaps = 0
        self.calls = 0
        self._count = threading.Lock()

    def __getattr__(self, name: str):
        attr = getattr(self.inner, name)

        def call(*args):
            with self._count:
                self.inside += 1
                self.calls += 1
                if self.inside > 1:
                    self.overlaps += 1
            try:
                time.sleep(0.0005)  # an RTDE exchange takes time: widen the window
                return attr(*args)
            finally:
                with self._count:
                    self.inside -= 1

        return call


def _race(control, calls_from_main, stop) -> None:
    """Main thread: ``calls_from_main`` in a loop; another thread: ``stop()`` in a loop."""
    done = threading.Event()

    def stopper() -> None:
        while not done.is_set():
            stop()

    t = threading.Thread(target=stopper, daemon=True)
    t.start()
    try:
        for _ in range(150):
            calls_from_main()
    finally:
        done.set()
        t.join(2.0)


def test_the_race_is_real_without_a_lock() -> None:
    # Two threads on the bare interface do end up inside it together: the detector sees it.
    robot = StandInRobot()
    racy = RacyControl(robot.control)
    _race(racy, lambda: racy.getAsyncOperationProgress(), lambda: racy.stopL(2.0, False))
    assert racy.overlaps > 0


def test_a_stop_from_another_thread_never_races_the_control_loop() -> None:
    # The real rig's watchdog thread stops the arm while the control loop polls and moves it.
    robot = StandInRobot()
    racy = RacyControl(robot.control)
    arm = URArm(racy, robot.receive, watchdog_hz=10)
    ft = URForceTorque(robot.receive, arm.control)
    here = arm.tcp_pose()

    def loop() -> None:
        arm.move_linear(here.with_position(here.xyz + [0.0, 0.0, 0.01]), 0.05, 0.5)
        arm.motion()
        arm.kick()
        ft.zero()

    _race(racy, loop, lambda: arm.stop(3.0))
    assert racy.calls > 600 and racy.overlaps == 0


def test_a_payload_that_is_not_the_configs_is_reported_after_three_checks(
    robot: StandInRobot, clock: StepClock
) -> None:
    """A restarted program has the installation's payload (here none): the controller's
    payload output then differs from the config's, and health says so once it lasted
    three checks (one state from before setPayload may still be in flight)."""
    arm = URArm(robot.control, robot.receive, clock=clock, payload=1.25, payload_tolerance=0.05)
    assert robot.payload == 1.25 and arm.health() is None
    robot.payload = 0.0  # what a restarted program reports
    assert arm.health() is None and arm.health() is None
    assert re.search(r"payload is 0\.00 kg, not the config's 1\.25 kg: .* restarted", arm.health())
    robot.payload = 1.25
    assert arm.health() is None


def test_a_program_restart_with_the_configs_tool_is_seen_by_its_operation_count(
    arm: URArm, robot: StandInRobot, clock: StepClock
) -> None:
    """ur_rtde's script numbers its asynchronous operations (7 bits) from 0 in every new
    program. Over more than 128 moves and asynchronous stops the count follows ours;
    a program started again with the installation's TCP and payload equal to the
    config's (no dropped link, no TCP or payload to tell) is seen by its count alone."""
    p0 = arm.tcp_pose()
    for i in range(70):  # 140 operations: past the 7-bit wrap
        arm.begin_cycle()
        assert arm.health() is None, i
        arm.move_linear(p0.with_position(p0.xyz + [0.01 * (i % 2), 0.0, 0.0]), 0.1, 1.0)
        clock.t += 0.05
        arm.begin_cycle()
        assert arm.health() is None, i
        arm.stop()  # asynchronous: an operation too
        clock.t += 0.05
    assert robot.operation_id == 140 % 128
    robot.restart_program()
    arm.begin_cycle()
    problem = arm.health()
    assert problem is not None and problem.startswith(
        "the control program restarted: its operation count is 0, where the program this "
        "run configured stands at 11 (with 1 more sent)"  # the last stop, not seen yet
    ), problem
    assert arm.tcp_error() < 1e-9 and robot.payload == arm.payload  # nothing else told
