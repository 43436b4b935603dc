"""ur_rtde's own RTDEControlInterface against the emulated controller: motion, kinematics, faults.

The client uploads its control script to the emulator's script port and drives
it through RTDE registers, as on a robot; the emulated arm is the simulated
UR10e. Each test has an emulator of its own (:mod:`tests.real.emulators`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest

rtde_control = pytest.importorskip("rtde_control")
rtde_receive = pytest.importorskip("rtde_receive")

from hardware import kinematics as kin  # noqa: E402
from hardware.ur.sim_robot import matrix_ur_pose, ur_pose_matrix  # noqa: E402
from tests.real.emulators import URControllerProcess  # noqa: E402

TCP = [0.0, 0.0, 0.215, 0.0, 0.0, 0.0]


def _connect(host: str) -> tuple:
    receive = rtde_receive.RTDEReceiveInterface(host, 125.0)
    control = rtde_control.RTDEControlInterface(host, 125.0)
    return control, receive


def _at_rest(receive, within: float = 10.0) -> bool:
    """Whether the joints come to rest (every speed under 1e-3 rad/s), waiting at most
    ``within`` s of wall time: a generous bound on the event, not a claim about its time
    (the stopping times are the control script's, tested on its own clock)."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if float(np.max(np.abs(receive.getActualQd()))) < 1e-3:
            return True
        time.sleep(0.01)
    return False


def _one_state(receive: Any) -> tuple[list[float], list[float]]:
    """The TCP pose and the joints of one and the same RTDE state (the receive thread may
    take a new state between two getters: read until the timestamp holds across both)."""
    for _ in range(1000):
        stamp = receive.getTimestamp()
        pose, q = receive.getActualTCPPose(), receive.getActualQ()
        if receive.getTimestamp() == stamp:
            return pose, q
    raise AssertionError("no RTDE state held still for two reads")


def test_control_interface_moves_the_arm_and_answers_kinematics(
    ur_emulator: URControllerProcess,
) -> None:
    control, receive = _connect(ur_emulator.host)
    try:
        assert control.isConnected() and control.isProgramRunning()
        assert control.setTcp(TCP) and control.setPayload(1.25, [])
        time.sleep(0.05)  # the next state published (the simulation steps at 150 Hz)
        start, q_now = _one_state(receive)
        # the reported TCP is the one the client set: 215 mm beyond the flange
        flange = ur_pose_matrix(start) @ np.linalg.inv(ur_pose_matrix(TCP))
        assert np.allclose(kin.fk(np.array(q_now)), flange, atol=1e-6)

        target = list(start)
        target[0] += 0.05
        target[2] -= 0.08
        q = control.getInverseKinematics(target, receive.getActualQ(), 1e-6, 1e-6)
        assert np.allclose(
            matrix_ur_pose(kin.fk(np.array(q)) @ ur_pose_matrix(TCP))[:3], target[:3], atol=1e-6
        )
        assert control.getInverseKinematicsHasSolution(target, receive.getActualQ(), 1e-6, 1e-6)
        assert not control.getInverseKinematicsHasSolution(
            [3.0, 0.0, 0.5, *start[3:]], receive.getActualQ(), 1e-6, 1e-6
        )

        assert control.moveL(target, 0.2, 0.8, False)  # synchronous: returns at the target
        assert np.linalg.norm(np.subtract(receive.getActualTCPPose()[:3], target[:3])) < 1e-3

        q_goal = list(receive.getActualQ())
        q_goal[0] += 0.2
        assert control.moveJ(q_goal, 0.8, 1.5, False)
        assert np.max(np.abs(np.subtract(receive.getActualQ(), q_goal))) < 3e-3

        assert control.zeroFtSensor()
        assert np.linalg.norm(receive.getActualTCPForce()[:3]) < 5.0
    finally:
        control.disconnect()
        receive.disconnect()


def test_async_moves_report_progress_and_stop_on_stopl(ur_emulator: URControllerProcess) -> None:
    control, receive = _connect(ur_emulator.host)
    try:
        before = control.getAsyncOperationProgress()
        assert before < 0  # nothing running
        start = receive.getActualTCPPose()
        target = list(start)
        target[1] += 0.3
        assert control.moveL(target, 0.1, 0.5, True)  # returns at once
        time.sleep(0.3)
        assert control.getAsyncOperationProgress() >= 0  # running
        control.stopL(2.0, False)  # synchronous: returns once the arm is at rest
        assert float(np.max(np.abs(receive.getActualQd()))) < 0.02
        after = control.getAsyncOperationProgress()
        assert after < 0 and after != before  # a new operation ended
        assert _at_rest(receive)
        moved = np.linalg.norm(np.subtract(receive.getActualTCPPose()[:3], start[:3]))
        assert 0.005 < moved < 0.29  # stopped on the way, short of the 0.3 m line's end
    finally:
        control.disconnect()
        receive.disconnect()


def test_the_robot_stops_when_the_watchdog_is_not_kicked(ur_emulator: URControllerProcess) -> None:
    control, receive = _connect(ur_emulator.host)
    try:
        assert control.setWatchdog(4.0)
        target = list(receive.getActualQ())
        target[0] += 1.0
        assert control.moveJ(target, 0.5, 1.0, True)
        for _ in range(10):  # kicked: the program runs on
            control.kickWatchdog()
            time.sleep(0.05)
        assert control.isProgramRunning()
        # No more kicks: the controller ends the program (its 4 Hz limit is checked on the
        # script's own clock in test_control_script; here, that it happens, and why).
        t_last_kick = time.monotonic()
        while control.isProgramRunning() and time.monotonic() - t_last_kick < 20.0:
            time.sleep(0.01)
        assert not control.isProgramRunning()
        assert _at_rest(receive)
        assert abs(receive.getActualQ()[0] - target[0]) > 0.2  # it did not go on to the target
        assert "RTDE watchdog" in ur_emulator.messages()
        assert not control.moveJ(target, 0.5, 1.0, True)  # no program: commands fail
    finally:
        control.disconnect()
        receive.disconnect()


@pytest.mark.parametrize(
    ("fault", "safety_mode"), [("protective", 3), ("estop", 7), ("script stop", 1)]
)
def test_a_fault_mid_motion_leaves_the_arm_at_rest(
    ur_emulator: URControllerProcess, fault: str, safety_mode: int
) -> None:
    control, receive = _connect(ur_emulator.host)
    try:
        target = list(receive.getActualTCPPose())
        target[1] += 0.3
        assert control.moveL(target, 0.1, 0.5, True)
        time.sleep(0.3)
        ur_emulator.say(fault)
        assert _at_rest(receive)
        assert receive.getSafetyMode() == safety_mode
        assert not control.isProgramRunning()
        assert receive.isProtectiveStopped() == (fault == "protective")
        assert receive.isEmergencyStopped() == (fault == "estop")
        assert not control.moveL(target, 0.1, 0.5, True)
    finally:
        control.disconnect()
        receive.disconnect()


def test_pushing_into_the_table_ends_in_a_protective_stop(ur_emulator: URControllerProcess) -> None:
    control, receive = _connect(ur_emulator.host)
    try:
        assert control.setTcp(TCP) and control.zeroFtSensor()
        pose = list(receive.getActualTCPPose())
        pose[0], pose[1] = 0.35, 0.45  # clear of the can
        assert control.moveL(pose, 0.25, 1.0, False)
        down = list(pose)
        down[2] = -0.05  # 5 cm into the table
        assert control.moveL(down, 0.05, 0.5, True)
        deadline = time.monotonic() + 20.0
        while not receive.isProtectiveStopped() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert receive.isProtectiveStopped()
        time.sleep(0.2)
        # held against the table: the contact makes the wrist joints jitter, the TCP stays put
        held = receive.getActualTCPPose()[:3]
        time.sleep(0.5)
        assert np.linalg.norm(np.subtract(receive.getActualTCPPose()[:3], held)) < 2e-3
        assert receive.getActualTCPPose()[2] > -0.01  # it did not go on into the table
        assert "exceeds 150 N" in ur_emulator.messages()
    finally:
        control.disconnect()
        receive.disconnect()


def test_the_control_interface_refuses_a_robot_in_local_control(
    ur_emulator: URControllerProcess,
) -> None:
    ur_emulator.say("remote off")
    with pytest.raises(RuntimeError, match="remote control"):
        rtde_control.RTDEControlInterface(ur_emulator.host, 125.0)


def _eventually(check: Any, within: float = 5.0) -> bool:
    """Whether ``check()`` comes true within ``within`` s of wall time (a generous bound on
    an event: the next published state), polling."""
    deadline = time.monotonic() + within
    while not check():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_a_new_program_starts_with_the_installations_tcp(ur_emulator: URControllerProcess) -> None:
    """A client's setTcp and setPayload last as long as its program: a new control script
    (a reconnect uploads one) starts from the installation's TCP, the flange, and its
    payload, none, until they are set again; RTDE's ``payload`` output says which."""
    control, receive = _connect(ur_emulator.host)
    try:
        assert control.setPayload(1.25, [])
        assert _eventually(lambda: receive.getPayload() == 1.25)
        assert control.setTcp(TCP)
        time.sleep(0.05)  # the next state published
        flange = kin.fk(np.array(receive.getActualQ()))
        tcp = ur_pose_matrix(receive.getActualTCPPose())
        assert np.allclose(tcp, flange @ ur_pose_matrix(TCP), atol=1e-6)
        control.disconnect()
        control = rtde_control.RTDEControlInterface(ur_emulator.host, 125.0)  # a new program
        assert _eventually(lambda: receive.getPayload() == 0.0)
        time.sleep(0.05)
        flange = kin.fk(np.array(receive.getActualQ()))
        assert np.allclose(ur_pose_matrix(receive.getActualTCPPose()), flange, atol=1e-6)
    finally:
        control.disconnect()
        receive.disconnect()


def test_trigger_protective_stop_is_a_protective_stop(ur_emulator: URControllerProcess) -> None:
    """ur_rtde's triggerProtectiveStop runs the script's protective_stop(): the controller
    halts in a protective stop (not a plain program end) until it is unlocked."""
    control, receive = _connect(ur_emulator.host)
    try:
        control.triggerProtectiveStop()
        assert _eventually(receive.isProtectiveStopped)
        assert _eventually(lambda: not control.isProgramRunning())
        assert receive.getSafetyMode() == 3
    finally:
        control.disconnect()
        receive.disconnect()
