"""ur_rtde's control script's register protocol, cycle by cycle, over a recording robot (no wire)."""

from __future__ import annotations

import threading

import pytest

from hardware.ur.control_script import (
    DONE,
    READY,
    Command,
    ControlScript,
    StopType,
    async_progress_value,
    is_control_script,
    register_offset,
)


class _Robot:
    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self.is_moving = False
        self.refuse: str | None = None
        self.ik: list[float] | None = [0.1] * 6

    def move_linear(self, pose, speed, accel):
        self.calls.append(("movel", pose, speed, accel))
        self.is_moving = self.refuse is None
        return self.refuse

    def move_joints(self, q, speed, accel):
        self.calls.append(("movej", q, speed, accel))
        self.is_moving = self.refuse is None
        return self.refuse

    def stop(self, decel):
        self.calls.append(("stopl", decel))

    def stop_joints(self, decel):
        self.calls.append(("stopj", decel))

    def halt(self):
        self.calls.append(("halt",))

    def moving(self):
        return self.is_moving

    def steady(self):
        return not self.is_moving

    def set_tcp(self, pose):
        self.calls.append(("set_tcp", pose))

    def tcp_offset(self):
        return [0.0, 0.0, 0.215, 0.0, 0.0, 0.0]

    def set_payload(self, mass, cog):
        self.calls.append(("set_payload", mass, cog))

    def inverse_kinematics(self, pose, q_near):
        self.calls.append(("ik", pose, q_near))
        return self.ik

    def forward_kinematics(self, q, tcp):
        return [1.0, 2.0, 3.0, 0.0, 0.0, 0.0]

    def zero_ft(self):
        self.calls.append(("zero_ft",))


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _script(offset: int = 0):
    regs: dict = {}
    robot = _Robot()
    clock = _Clock()
    stamps: dict = {}
    ended: list[str] = []
    script = ControlScript(
        regs,
        threading.Lock(),
        robot,
        offset=offset,
        input_stamp=stamps.get,
        on_end=ended.append,
        clock=clock,
    )
    return script, regs, robot, clock, stamps, ended


def _send(regs: dict, cmd: int, doubles=(), ints=(), offset: int = 0) -> None:
    regs[f"input_int_register_{offset}"] = int(cmd)
    for i, v in enumerate(doubles):
        regs[f"input_double_register_{i + offset}"] = float(v)
    for i, v in enumerate(ints, start=1):
        regs[f"input_int_register_{i + offset}"] = int(v)


def _state(regs: dict, offset: int = 0) -> int:
    return regs[f"output_int_register_{offset}"]


def test_async_progress_register_layout() -> None:
    # bit 15 running with the progress below it; the write counter at 16, the operation at 24
    assert async_progress_value(1, 0, -1) == 65536
    assert async_progress_value(2, 1, 0) == 2 * 65536 + 16777216 + 32768
    assert async_progress_value(3, 1, 40000) == 3 * 65536 + 16777216 + 32768 + 32767
    assert async_progress_value(128, 128, -1) == 0  # 7-bit counters wrap


def test_the_uploaded_script_is_recognised_with_its_register_offset() -> None:
    text = "def rtde_control():\n    global reg_offset_int = 24 # int register offset\n# NODE_CONTROL_LOOP_BEGINS\nend\n"
    assert is_control_script(text) and register_offset(text) == 24
    assert not is_control_script("def other():\n  movej([0,0,0,0,0,0])\nend\n")


def test_handshake_ready_busy_done_then_ready_after_the_clear() -> None:
    script, regs, robot, *_ = _script()
    assert _state(regs) == READY
    _send(regs, Command.MOVEL, [0.1, 0.2, 0.3, 3.14, 0, 0, 0.25, 1.2], [1])
    script.step()
    assert _state(regs) == DONE  # answered first: the move thread plans the motion after
    assert robot.calls == []
    progress = regs["output_int_register_2"]
    assert progress & 32768  # an async operation runs
    script.step()  # the move thread's movel starts
    assert robot.calls == [("movel", [0.1, 0.2, 0.3, 3.14, 0.0, 0.0], 0.25, 1.2)]
    script.step()  # the command stays in the register until the client clears it: not run twice
    assert len(robot.calls) == 1 and _state(regs) == DONE
    _send(regs, Command.NO_CMD)
    script.step()
    assert _state(regs) == READY
    robot.is_moving = False
    script.step()
    assert not regs["output_int_register_2"] & 32768  # finished


def test_an_asynchronous_move_the_controller_refuses_stops_the_program_after_its_answer() -> None:
    """The move thread plans the motion: a line through a singularity is answered DONE,
    then the thread's movel stops the program, as the controller's does."""
    script, regs, robot, _clock, _stamps, ended = _script()
    robot.refuse = "the line passes through a singularity at 89 % of the way"
    _send(regs, Command.MOVEL, [0.1, 0.2, 0.3, 3.14, 0, 0, 0.25, 1.2], [1])
    script.step()
    assert _state(regs) == DONE and not ended
    script.step()
    assert ended == [
        "movel: the line passes through a singularity at 89 % of the way; program stopped"
    ]
    assert not regs["output_int_register_2"] & 32768  # the operation ended with the program


def test_a_synchronous_stop_is_done_when_the_arm_is_at_rest() -> None:
    script, regs, robot, *_ = _script()
    robot.is_moving = True
    _send(regs, Command.STOPL, [3.0], [0])
    script.step()
    # stopL before any asynchronous stop runs stopj, as exec_stopl_stopj does
    assert robot.calls == [("stopj", 3.0)] and _state(regs) == 0  # busy
    script.step()
    assert _state(regs) == 0
    robot.is_moving = False
    script.step()
    assert _state(regs) == DONE


def _running(regs: dict) -> bool:
    return bool(regs["output_int_register_2"] & 32768)


def _clear(script: ControlScript, regs: dict) -> None:
    _send(regs, Command.NO_CMD)
    script.step()
    assert _state(regs) == READY


def test_an_asynchronous_stop_runs_stopl_on_its_thread_and_sets_the_stop_type() -> None:
    script, regs, robot, *_ = _script()
    _send(regs, Command.MOVEL, [0.1] * 6 + [0.25, 1.2], [1])
    script.step()
    _clear(script, regs)
    assert _running(regs)
    _send(regs, Command.STOPJ, [4.0], [1])  # the command's name does not choose the stop
    script.step()
    assert robot.calls[-1] == ("stopl", 4.0) and _state(regs) == DONE
    assert "stopping async movement - killing move_thrd" in script.messages
    assert _running(regs)  # the stop thread's operation
    _clear(script, regs)
    robot.is_moving = False
    script.step()
    assert not _running(regs)
    # from now on the program's synchronous stops are stopl
    robot.is_moving = True
    _send(regs, Command.STOPJ, [2.0], [0])
    script.step()
    assert robot.calls[-1] == ("stopl", 2.0)
    assert script.stops == [StopType.STOPL, StopType.STOPL]


def test_a_stop_while_the_stop_thread_runs_kills_that_thread() -> None:
    script, regs, robot, *_ = _script()
    robot.is_moving = True
    _send(regs, Command.STOPL, [0.5], [1])
    script.step()
    _clear(script, regs)
    assert _running(regs)
    _send(regs, Command.STOPL, [5.0], [0])
    script.step()
    assert "killing stop_thrd" in script.messages and not _running(regs)
    assert robot.calls[-1] == ("stopl", 5.0) and _state(regs) == 0  # until at rest
    robot.is_moving = False
    script.step()
    assert _state(regs) == DONE


def test_register_offset_moves_every_register() -> None:
    script, regs, robot, *_ = _script(offset=24)
    assert _state(regs, 24) == READY
    _send(regs, Command.ZERO_FT_SENSOR, offset=24)
    script.step()
    assert robot.calls == [("zero_ft",)] and _state(regs, 24) == DONE


def test_inverse_kinematics_results_and_the_runtime_error_without_a_solution() -> None:
    script, regs, robot, _clock, _stamps, ended = _script()
    _send(regs, Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_ARGS, [0.5] * 14)
    script.step()
    assert regs["output_int_register_1"] == 1 and _state(regs) == DONE
    _send(regs, Command.NO_CMD)
    script.step()
    robot.ik = None
    _send(regs, Command.GET_INVERSE_KINEMATICS_ARGS, [0.5] * 14)
    script.step()
    assert script.ended is not None and "no solution" in ended[0]


def test_the_watchdog_stops_the_program_when_its_register_is_not_written() -> None:
    script, regs, _robot, clock, stamps, ended = _script()
    _send(regs, Command.SET_WATCHDOG, [4.0])
    script.step()
    assert script.watchdog_hz == 4.0
    for _ in range(5):  # kicked every 0.2 s: runs on
        clock.t += 0.2
        stamps["input_int_register_0"] = clock.t
        script.step()
    assert script.ended is None
    clock.t += 0.26
    script.step()
    assert script.ended is not None and "RTDE watchdog" in ended[0]


@pytest.mark.parametrize("cmd", [Command.STOP_SCRIPT, 11, 123])
def test_stop_script_and_commands_it_does_not_run_end_the_program(cmd: int) -> None:
    script, regs, _robot, _clock, _stamps, ended = _script()
    _send(regs, cmd)
    script.step()
    assert script.ended is not None and len(ended) == 1
    assert _state(regs) != DONE  # no silent success
