"""ur_rtde's control script, run as a UR controller runs it: the register protocol over a robot.

``RTDEControlInterface`` uploads a URScript program (``rtde_control.script``,
inside the ur_rtde wheel) to the controller's script port and then drives it
through RTDE registers. :class:`ControlScript` does what that program does,
cycle by cycle (the controller runs it at 500 Hz), for the commands the real
rig's adapter and a researcher's direct calls use:

* the handshake: ``output_int_register_0`` is 1 when the script is ready for a
  command, 2 when it is done with one; the client then clears
  ``input_int_register_0`` (``NO_CMD``) and the script is ready again;
* each command's arguments in ``input_double_register_0..`` and
  ``input_int_register_1`` (the ``async`` flag of the moves), its results in
  ``output_double_register_0..5`` or ``output_int_register_1``;
* ``output_int_register_2``, the async progress register (bits 0-14 progress,
  bit 15 running, 16-22 a write counter, 24-30 the operation id), as the
  script's ``write_async_progress_register`` encodes it;
* ``rtde_set_watchdog("input_int_register_0", f, "stop")``: the program stops
  (and with it the arm) when that register is not written at ``f`` Hz.

Command numbers are ur_rtde's (``RTDE::RobotCommand::Type``). A command this
emulation does not run stops the program with a text message, so a client sees
the failure instead of a silent success. What a URScript runtime error would do
on the robot (``get_inverse_kin`` without a solution, a move the arm refuses),
the emulation does too: the program stops.

The robot side is a :class:`ScriptRobot`; :class:`hardware.ur.sim_robot.SimRobot`
is the simulated UR10e.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from enum import IntEnum
from typing import Any, Protocol

__all__ = [
    "Command",
    "StopType",
    "ScriptRobot",
    "ControlScript",
    "READY",
    "DONE",
    "async_progress_value",
    "is_control_script",
    "register_offset",
]

#: ``output_int_register_0``: ready for a command / done with the command.
READY, DONE = 1, 2


class StopType(IntEnum):
    """The script's ``stop_type``: which stop its synchronous stops run."""

    STOPJ = 0
    STOPL = 1


class Command(IntEnum):
    """ur_rtde's command numbers (``input_int_register_0``), those the emulation runs."""

    NO_CMD = 0
    MOVEJ = 1
    MOVEJ_IK = 2
    MOVEL = 3
    MOVEL_FK = 4
    ZERO_FT_SENSOR = 8
    SET_PAYLOAD = 17
    SET_TCP = 29
    GET_INVERSE_KINEMATICS_ARGS = 30
    PROTECTIVE_STOP = 31
    STOPL = 33
    STOPJ = 34
    SET_WATCHDOG = 35
    GET_TCP_OFFSET = 40
    GET_FORWARD_KINEMATICS_DEFAULT = 43
    GET_FORWARD_KINEMATICS_ARGS = 44
    GET_INVERSE_KINEMATICS_DEFAULT = 46
    IS_STEADY = 47
    GET_INVERSE_KINEMATICS_HAS_SOLUTION_DEFAULT = 60
    GET_INVERSE_KINEMATICS_HAS_SOLUTION_ARGS = 61
    STOP_SCRIPT = 255


class ScriptRobot(Protocol):
    """The arm a control script commands (UR poses: x, y, z, rx, ry, rz in the base frame)."""

    def move_linear(self, pose: list[float], speed: float, accel: float) -> str | None:
        """Start ``movel``; why not, or None."""

    def move_joints(self, q: list[float], speed: float, accel: float) -> str | None:
        """Start ``movej``; why not, or None."""

    def stop(self, decel: float) -> None:
        """``stopl``: decelerate along the path to rest at ``decel`` (m/s^2)."""

    def stop_joints(self, decel: float) -> None:
        """``stopj``: decelerate every joint to rest at ``decel`` (rad/s^2, the leading joint)."""

    def halt(self) -> None:
        """Stop at once (a protective or emergency stop)."""

    def moving(self) -> bool:
        """Whether a motion is in progress."""

    def steady(self) -> bool:
        """Whether the arm is at rest."""

    def set_tcp(self, pose: list[float]) -> None:
        """The flange-to-TCP transform (``set_tcp``)."""

    def tcp_offset(self) -> list[float]:
        """The active TCP offset."""

    def set_payload(self, mass: float, cog: list[float]) -> None:
        """The payload (``set_payload``)."""

    def inverse_kinematics(
        self, pose: list[float], q_near: list[float] | None
    ) -> list[float] | None:
        """Joint angles for a TCP pose near ``q_near`` (None: the present ones), or None."""

    def forward_kinematics(self, q: list[float] | None, tcp: list[float] | None) -> list[float]:
        """The TCP pose of ``q`` (None: the present joints) with ``tcp`` (None: the active one)."""

    def zero_ft(self) -> None:
        """``zero_ftsensor()``."""


def async_progress_value(write_count: int, operation_id: int, progress: int) -> int:
    """The async progress register: a negative ``progress`` means no operation running."""
    value = (write_count & 0x7F) * 65536 + (operation_id & 0x7F) * 16777216
    if progress >= 0:
        value += min(progress, 32767) + 32768
    return value


def is_control_script(text: str) -> bool:
    """Whether ``text`` is ur_rtde's control script (the program this emulation can run)."""
    return "def rtde_control" in text and "NODE_CONTROL_LOOP_BEGINS" in text


def register_offset(text: str) -> int:
    """The int register offset injected into the script (0, or 24 for the upper range)."""
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("global reg_offset_int"):
            try:
                return int(s.split("=", 1)[1].split("#")[0])
            except ValueError:
                return 0
    return 0


_REALTIME = frozenset({6, 9, 10, 11, 24, 25, 26, 27, 38})  # servo/speed/force: not emulated


class ControlScript:
    """One run of ur_rtde's control script over ``robot``, its registers in ``registers``.

    ``registers`` is the controller's register table (input registers written by
    RTDE clients, output registers read by them) and ``lock`` guards it; it is
    never held while the robot is commanded. :meth:`step` is one cycle of the
    script's main loop; :attr:`ended` says why the program stopped (None while
    it runs). ``on_end`` is called once when it stops, with the reason.
    """

    def __init__(
        self,
        registers: dict[str, Any],
        lock: Any,
        robot: ScriptRobot,
        *,
        offset: int = 0,
        input_stamp: Callable[[str], float | None] | None = None,
        on_end: Callable[[str], None] | None = None,
        on_protective_stop: Callable[[str], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        has_ik_solution: bool = True,
    ) -> None:
        self.registers = registers
        self.has_ik_solution = has_ik_solution  # get_inverse_kin_has_solution: PolyScope 5.10+
        self.lock = lock
        self.robot = robot
        self.offset = int(offset)
        self.input_stamp = input_stamp or (lambda _name: None)
        self.on_end = on_end
        self.on_protective_stop = on_protective_stop  # the controller's own protective stop
        self.clock = clock
        self.messages: list[str] = []
        self.ended: str | None = None
        self.watchdog_hz: float | None = None
        self._watchdog_from = 0.0
        self._executing = False
        self._pending: Callable[[], bool] | None = None
        #: The move thread of an asynchronous move, not yet started: the script answers
        #: the command first (signal_done_with_cmd) and plans the motion in the thread.
        self._move_thread: Callable[[], None] | None = None
        self._async_running = False
        #: An asynchronous stop's thread is running.
        self._stop_thread = False
        #: ``stop_type``: the stop a synchronous stopL or stopJ runs (stopj until an
        #: asynchronous stop has run); :attr:`stops`, every stop the program ran.
        self.stop_type = StopType.STOPJ
        self.stops: list[StopType] = []
        self._write_count = 0
        self._operation_id = 0
        self._write_async(-1)  # reset_async_progress()
        self._write_int(0, READY)  # signal_ready()
        self.text("RTDE Control Script Loaded")

    # ------------------------------------------------------------------ registers

    def _in_int(self, i: int) -> int:
        with self.lock:
            return int(self.registers.get(f"input_int_register_{i + self.offset}", 0))

    def _in_doubles(self, first: int, n: int) -> list[float]:
        with self.lock:
            return [
                float(self.registers.get(f"input_double_register_{i + self.offset}", 0.0))
                for i in range(first, first + n)
            ]

    def _write_int(self, i: int, value: int) -> None:
        with self.lock:
            self.registers[f"output_int_register_{i + self.offset}"] = int(value)

    def _write_doubles(self, first: int, values: list[float]) -> None:
        with self.lock:
            for k, v in enumerate(values):
                self.registers[f"output_double_register_{first + k + self.offset}"] = float(v)

    def _write_async(self, progress: int) -> None:
        self._write_count = (self._write_count + 1) % 128
        if progress == 0:
            self._operation_id = (self._operation_id + 1) % 128
        self._write_int(2, async_progress_value(self._write_count, self._operation_id, progress))

    def text(self, message: str) -> None:
        """``textmsg``: the controller's log."""
        self.messages.append(message)

    # ------------------------------------------------------------------ the main loop

    def end(self, reason: str) -> None:
        """Stop the program (the arm decelerates; a stop that halts it is the caller's)."""
        if self.ended is not None:
            return
        self.ended = reason
        self.text(reason)
        self._pending = None
        self._move_thread = None
        if self._async_running or self._stop_thread:
            self._async_running = self._stop_thread = False
            self._write_async(-1)
        if self.on_end is not None:
            self.on_end(reason)

    def step(self) -> None:
        """One cycle of the main loop (the controller runs 500 a second)."""
        if self.ended is not None:
            return
        self._check_watchdog()
        if self.ended is not None:
            return
        if self._move_thread is not None:  # the move thread runs (before any new command)
            start, self._move_thread = self._move_thread, None
            start()
            if self.ended is not None:
                return
        if (self._async_running or self._stop_thread) and not self.robot.moving():
            self._async_running = self._stop_thread = False
            self._write_async(-1)  # signal_async_operation_finished()
        if self._pending is not None:  # a synchronous command blocks the loop until it is done
            if not self._pending():
                return
            self._pending = None
            self._write_int(0, DONE)
            return
        cmd = self._in_int(0)
        if cmd == Command.NO_CMD:
            self._executing = False
            self._write_int(0, READY)
        elif not self._executing:
            self._executing = True
            self._write_int(0, 0)
            self._process(cmd)

    def _check_watchdog(self) -> None:
        if self.watchdog_hz is None:
            return
        name = f"input_int_register_{self.offset}"
        last = self.input_stamp(name)
        since = max(last if last is not None else 0.0, self._watchdog_from)
        if self.clock() - since > 1.0 / self.watchdog_hz:
            self.end(
                f"RTDE watchdog: {name} was not updated at {self.watchdog_hz:g} Hz; program stopped"
            )

    def _done(self) -> None:
        self._write_int(0, DONE)

    def _wait(self, until: Callable[[], bool]) -> None:
        self._pending = until

    def _process(self, cmd: int) -> None:
        r = self.robot
        if cmd in (Command.MOVEJ, Command.MOVEL, Command.MOVEJ_IK, Command.MOVEL_FK):
            self._move(Command(cmd))
            return
        if cmd in (Command.STOPL, Command.STOPJ):
            self._stop(Command(cmd))
            return
        if cmd == Command.ZERO_FT_SENSOR:
            r.zero_ft()
        elif cmd == Command.SET_PAYLOAD:
            mass, *cog = self._in_doubles(0, 4)
            r.set_payload(mass, cog)
        elif cmd == Command.SET_TCP:
            r.set_tcp(self._in_doubles(0, 6))
        elif cmd == Command.GET_TCP_OFFSET:
            self._write_doubles(0, r.tcp_offset())
        elif cmd in (
            Command.GET_INVERSE_KINEMATICS_ARGS,
            Command.GET_INVERSE_KINEMATICS_DEFAULT,
            Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_ARGS,
            Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_DEFAULT,
        ):
            with_args = cmd in (
                Command.GET_INVERSE_KINEMATICS_ARGS,
                Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_ARGS,
            )
            asks_solution = cmd in (
                Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_ARGS,
                Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_DEFAULT,
            )
            if asks_solution and not self.has_ik_solution:
                self.end("get_inverse_kin_has_solution is not defined before PolyScope 5.10")
                return
            pose = self._in_doubles(0, 6)
            q = r.inverse_kinematics(pose, self._in_doubles(6, 6) if with_args else None)
            if cmd in (
                Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_ARGS,
                Command.GET_INVERSE_KINEMATICS_HAS_SOLUTION_DEFAULT,
            ):
                self._write_int(1, 1 if q is not None else 0)
            elif q is None:
                self.end(f"get_inverse_kin: no solution for {_fmt(pose)}; program stopped")
                return
            else:
                self._write_doubles(0, q)
        elif cmd == Command.GET_FORWARD_KINEMATICS_DEFAULT:
            self._write_doubles(0, r.forward_kinematics(None, None))
        elif cmd == Command.GET_FORWARD_KINEMATICS_ARGS:
            self._write_doubles(
                0, r.forward_kinematics(self._in_doubles(0, 6), self._in_doubles(6, 6))
            )
        elif cmd == Command.IS_STEADY:
            self._write_int(1, 1 if r.steady() else 0)
        elif cmd == Command.SET_WATCHDOG:
            hz = self._in_doubles(0, 1)[0]
            if not hz > 0:
                self.end(f"rtde_set_watchdog: frequency {hz} is not positive; program stopped")
                return
            self.watchdog_hz = hz
            self._watchdog_from = self.clock()
            self.text(f"set_watchdog {hz:g} Hz on input_int_register_{self.offset}")
        elif cmd == Command.PROTECTIVE_STOP:
            if self.on_protective_stop is not None:  # a real one: halted, to be unlocked
                self.on_protective_stop("protective_stop() called by the client")
            else:
                self.end("protective_stop() called by the client")
            return
        elif cmd == Command.STOP_SCRIPT:
            self.end("Received stop script!")
            return
        else:
            kind = "a real-time (servo, speed or force) command" if cmd in _REALTIME else "command"
            self.end(f"the emulated controller does not run {kind} {cmd}; program stopped")
            return
        self._done()

    def _stop(self, cmd: Command) -> None:
        """``exec_stopl_stopj``: which stop runs depends on the program's past, not on ``cmd``.

        The script keeps one ``stop_type`` for the program, stopj until an asynchronous
        stop has run: a synchronous ``stopL`` before that runs ``stopj``. An asynchronous
        stop sets stopl and runs on the stop thread (async progress: started, finished);
        a stop while that thread runs kills it and leaves the move thread alone (already
        killed).
        """
        r = self.robot
        decel = self._in_doubles(0, 1)[0]
        asynchronous = self._in_int(1) == 1
        self.text(f"{'stopl' if cmd == Command.STOPL else 'stopj'} {int(asynchronous)}")
        stop_move = True
        if self._stop_thread:
            stop_move = False
            self.text("killing stop_thrd")
            self._stop_thread = False
            self._write_async(-1)
        if stop_move and self._async_running:  # stop_async_move()
            self.text("stopping async movement - killing move_thrd")
            self._async_running = False
            self._write_async(-1)
        if asynchronous:
            self.stop_type = StopType.STOPL
            self._stop_thread = True
            self._write_async(0)  # the stop thread's signal_async_operation_started()
            self.stops.append(StopType.STOPL)
            r.stop(decel)
            self._done()
            return
        self.stops.append(self.stop_type)
        if self.stop_type is StopType.STOPJ:
            r.stop_joints(decel)
        else:
            r.stop(decel)
        # the stop returns when the deceleration ends, not when the joints are still
        self._wait(lambda: not r.moving())

    def _move(self, cmd: Command) -> None:
        r = self.robot
        target = self._in_doubles(0, 6)
        speed, accel = self._in_doubles(6, 2)
        asynchronous = self._in_int(1) == 1
        if cmd == Command.MOVEJ_IK:
            q = r.inverse_kinematics(target, None)
            if q is None:
                self.end(f"movej: no inverse kinematics for {_fmt(target)}; program stopped")
                return
            target, cmd = q, Command.MOVEJ
        if cmd == Command.MOVEL_FK:
            target, cmd = r.forward_kinematics(target, None), Command.MOVEL
        self.text(f"{'movej' if cmd == Command.MOVEJ else 'movel'} to {_fmt(target)}")
        if self._async_running:  # stop_async_move(): the running move thread is killed
            self._async_running = False
            self._write_async(-1)
        name = "movej" if cmd == Command.MOVEJ else "movel"
        start = r.move_joints if cmd == Command.MOVEJ else r.move_linear

        def run_move() -> None:
            why = start(target, speed, accel)
            if why is not None:  # the controller's own refusal stops the program
                self.end(f"{name}: {why}; program stopped")

        if asynchronous:
            # ur_rtde's script: `move_thrd = run move_thread()`, then
            # signal_done_with_cmd(); the motion is planned in the thread, after the answer
            self._async_running = True
            self._write_async(0)  # signal_async_operation_started()
            self._move_thread = run_move
            self._done()
        else:
            run_move()
            if self.ended is None:
                self._wait(lambda: not r.moving())


def _fmt(values: list[float]) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in values) + "]"
