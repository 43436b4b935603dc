"""A UR e-Series controller emulated at the wire: RTDE on 30004 and the dashboard server on 29999.

What ur_rtde 1.6's ``RTDEReceiveInterface`` and ``DashboardClient`` meet on a
real controller, served over real sockets from the simulated UR10e of
:mod:`hardware.sim` (one PyBullet world stepping in real time):

* **RTDE** (protocol version 2, UR's RTDE guide; :mod:`hardware.ur.rtde_wire`):
  version negotiation, the controller version (5.11), output recipes with the
  guide's variable types (``NOT_FOUND`` for the others), input recipes
  (``IN_USE`` for a register another client writes), start and pause, data
  packages at the recipe's frequency (500 Hz at most), text messages;
* **the dashboard server**: the answers PolyScope 5 gives to the commands
  ur_rtde and ``check-rig`` send (robot mode, safety status, program state,
  remote control, power, brakes, unlock protective stop, popups, play, stop);
* **robot and safety modes** as the controller reports them (``RUNNING`` and
  ``NORMAL``; an emergency or protective stop on demand, the arm then held).

Faults at the wire, for tests and rehearsals (:meth:`ControllerEmulator.fault`):
the RTDE link silent for N seconds (the sockets stay open, nothing is sent,
as the stalled link ur_rtde keeps calling "connected"), every connection
reset, an emergency stop, a protective stop, the control script stopped,
remote control refused.

* **the script interface** on 30002 and 30003: ur_rtde's control script,
  once received, runs as the controller runs it, 500 cycles a second
  (:mod:`hardware.ur.control_script`) over the simulated arm
  (:mod:`hardware.ur.sim_robot`): moves with async progress, stops, TCP,
  payload, F/T zeroing, kinematics and the RTDE watchdog;
* **a protective stop** when the wrist force exceeds the controller's limit
  (``force_limit``, 150 N: the e-Series' factory safety configuration).

Not emulated (docs/real-robot.md): programs other than ur_rtde's control
script, the real-time commands (servo, speed, force mode), the primary and
secondary interfaces' state streams, the real controller's timing, its safety
planes and URCaps.

Run it in a process of its own (ur_rtde's constructors hold the GIL, so an
emulator in the client's process deadlocks)::

    python -m hardware.ur.controller_emulator --host 127.0.0.42

It prints ``ready HOST`` once listening and then reads fault commands, one per
line, on stdin: ``silent SECONDS``, ``reset``, ``estop``, ``protective``,
``release``, ``script stop``, ``remote off``, ``remote on``, ``speed F``,
``text LEVEL MESSAGE`` (an RTDE text message at UR's level to every RTDE client),
``state`` (prints the emulated state as JSON) and ``quit``.
"""

from __future__ import annotations

import argparse
import json
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from hardware.ur import rtde_wire as rw
from hardware.ur.control_script import (
    ControlScript,
    ScriptRobot,
    is_control_script,
    register_offset,
)

__all__ = [
    "RTDE_PORT",
    "DASHBOARD_PORT",
    "SCRIPT_PORTS",
    "RobotMode",
    "SafetyMode",
    "ControllerState",
    "ControllerEmulator",
    "main",
]

RTDE_PORT = 30004
DASHBOARD_PORT = 29999
#: The serial number the dashboard reports (a UR10e's: year, model 5 = e-Series, type 5 = UR10).
SERIAL_NUMBER = "20215500001"
#: The primary and secondary client interfaces (ur_rtde sends its script to one of them).
SCRIPT_PORTS = (30002, 30003)
#: The controller's wrist force limit (N): the e-Series' factory safety configuration, normal mode.
FORCE_LIMIT = 150.0
#: The deceleration (rad/s^2 or m/s^2 along the path) when a program stops with the arm moving.
PROGRAM_STOP_DECEL = 3.0
#: The installation's TCP and payload, which every new program starts with (the flange,
#: nothing mounted): the client's setTcp and setPayload do not outlive its program.
INSTALLATION_TCP = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
INSTALLATION_PAYLOAD = 0.0
#: The least time (s) between a protective stop and its unlock (UR's dashboard rule).
PROTECTIVE_UNLOCK_S = 5.0
#: The controller version reported (a UR10e on PolyScope 5.11).
CONTROLLER_VERSION = (5, 11, 0, 108249)
_MAX_HZ = 500.0


class RobotMode:
    """``robot_mode`` values (the RTDE guide's, and the dashboard's names)."""

    NO_CONTROLLER = -1
    POWER_OFF = 3
    IDLE = 5
    RUNNING = 7
    NAMES = {-1: "NO_CONTROLLER", 3: "POWER_OFF", 5: "IDLE", 7: "RUNNING"}


class SafetyMode:
    """``safety_mode`` values (the guide's), with the dashboard's ``safetystatus`` names."""

    NORMAL = 1
    PROTECTIVE_STOP = 3
    ROBOT_EMERGENCY_STOP = 7
    NAMES = {1: "NORMAL", 3: "PROTECTIVE_STOP", 7: "ROBOT_EMERGENCY_STOP"}
    #: ``safety_status_bits`` (the guide's): bit 0 normal mode, 2 protective stopped,
    #: 6 robot emergency stopped, 7 emergency stopped, 10 stopped due to safety.
    BITS = {1: 1 << 0, 3: (1 << 2) | (1 << 10), 7: (1 << 6) | (1 << 7) | (1 << 10)}


@dataclass
class ControllerState:
    """What the controller reports: modes, the arm's joints and TCP, the wrist wrench, registers.

    ``sample`` fills the arm's part from the simulation; the rest is the
    controller's own bookkeeping. Every read and write goes through ``lock``.
    """

    robot_mode: int = RobotMode.RUNNING
    safety_mode: int = SafetyMode.NORMAL
    remote_control: bool = True
    #: The teach pendant's speed slider (``target_speed_fraction``), 0..1.
    speed_fraction: float = 1.0
    program_running: bool = False
    q: tuple[float, ...] = (0.0,) * 6
    qd: tuple[float, ...] = (0.0,) * 6
    tcp_pose: tuple[float, ...] = (0.0,) * 6
    tcp_force: tuple[float, ...] = (0.0,) * 6
    #: The active TCP offset (a UR pose) and payload (kg): the program's, else the installation's.
    tcp_offset: tuple[float, ...] = INSTALLATION_TCP
    payload: float = INSTALLATION_PAYLOAD
    started: float = field(default_factory=time.monotonic)
    #: When the present protective stop began (monotonic s; None: none): unlock after 5 s.
    protective_since: float | None = None
    registers: dict[str, Any] = field(default_factory=dict)
    #: when each input register was last written by a client (monotonic s): the RTDE watchdog's view
    stamps: dict[str, float] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def snapshot(self) -> dict[str, Any]:
        """Modes, program state, joints, TCP and wrench as plain JSON values (takes the lock)."""
        with self.lock:
            return {
                "robot_mode": self.robot_mode,
                "safety_mode": self.safety_mode,
                "program_running": self.program_running,
                "q": self.q,
                "qd": self.qd,
                "tcp_pose": self.tcp_pose,
                "tcp_force": self.tcp_force,
                "tcp_offset": self.tcp_offset,
                "payload": self.payload,
            }

    def values(self, names: list[str], types: list[str]) -> list[Any]:
        """The current values of RTDE output variables of the given types (lock held)."""
        now = self._known()
        return [self._value(now, n, t) for n, t in zip(names, types, strict=True)]

    def _known(self) -> dict[str, Any]:
        return {
            "timestamp": time.monotonic() - self.started,
            "actual_q": self.q,
            "target_q": self.q,
            "actual_qd": self.qd,
            "target_qd": self.qd,
            "actual_TCP_pose": self.tcp_pose,
            "target_TCP_pose": self.tcp_pose,
            "actual_TCP_force": self.tcp_force,
            "ft_raw_wrench": self.tcp_force,
            "robot_mode": self.robot_mode,
            "safety_mode": self.safety_mode,
            "safety_status": self.safety_mode,
            "joint_mode": (253,) * 6,  # JOINT_RUNNING_MODE
            "runtime_state": 2 if self.program_running else 1,  # PLAYING / STOPPED
            "robot_status_bits": (1 if self.robot_mode == RobotMode.RUNNING else 0)
            | (2 if self.program_running else 0),
            "safety_status_bits": SafetyMode.BITS.get(self.safety_mode, 0),
            "speed_scaling": self.speed_fraction,
            "target_speed_fraction": self.speed_fraction,
            "actual_main_voltage": 48.0,
            "actual_robot_voltage": 48.0,
            "payload": self.payload,
        }

    def _value(self, known: dict[str, Any], name: str, kind: str) -> Any:
        if name in known:
            return known[name]
        if name in self.registers:
            return self.registers[name]
        zero = {"DOUBLE": 0.0, "VECTOR3D": (0.0,) * 3, "VECTOR6D": (0.0,) * 6, "BOOL": False}
        if kind.startswith("VECTOR6"):
            return zero.get(kind, (0,) * 6)
        return zero.get(kind, 0)


class _Recipe:
    def __init__(self, rid: int, names: list[str], types: list[str], hz: float = 0.0) -> None:
        self.id, self.names, self.types, self.hz = rid, names, types, hz


class ControllerEmulator:
    """The RTDE and dashboard servers of one emulated controller, bound to ``host``.

    ``state`` is what they report; ``host`` is a loopback address of its own
    (127.0.0.0/8 is all loopback) so that emulators for parallel tests never
    share ur_rtde's fixed ports.
    """

    def __init__(
        self,
        host: str,
        state: ControllerState | None = None,
        robot: ScriptRobot | None = None,
        *,
        force_limit: float = FORCE_LIMIT,
        version: tuple[int, int, int, int] = CONTROLLER_VERSION,
    ) -> None:
        """Bind the servers (OSError if the ports are taken on ``host``).

        ``robot`` is the arm ur_rtde's control script commands; without one the
        script port accepts the script but the program does not start.
        ``version`` is the PolyScope version reported (RTDE and dashboard); before
        5.10 the script has no ``get_inverse_kin_has_solution``.
        """
        self.host = host
        self.version = tuple(int(v) for v in version)
        self.state = state or ControllerState()
        self.robot = robot
        self.force_limit = float(force_limit)
        self.script: ControlScript | None = None
        self._script_text: str | None = None
        self._script_lock = threading.Lock()
        self._silent_until = 0.0
        self._stop = threading.Event()
        self._conns: set[socket.socket] = set()
        self._conns_lock = threading.Lock()
        #: The RTDE connections, each with the lock its packages are sent under.
        self._rtde_clients: dict[socket.socket, threading.Lock] = {}
        self._input_owner: dict[str, int] = {}  # guarded by _conns_lock
        self._servers = [self._listen(RTDE_PORT), self._listen(DASHBOARD_PORT)]
        self._script_servers = [self._listen(port) for port in SCRIPT_PORTS]
        self._threads: list[threading.Thread] = []

    def _listen(self, port: int) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind((self.host, port))
        s.listen(8)
        s.settimeout(0.2)
        return s

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        """Accept connections and run the control script's cycles in background threads."""
        handlers = [(self._servers[0], self._rtde), (self._servers[1], self._dashboard)]
        handlers += [(server, self._script_port) for server in self._script_servers]
        for server, handler in handlers:
            t = threading.Thread(target=self._accept, args=(server, handler), daemon=True)
            t.start()
            self._threads.append(t)
        t = threading.Thread(target=self._run_program, daemon=True)
        t.start()
        self._threads.append(t)

    def close(self) -> None:
        """Stop serving and close every connection."""
        self._stop.set()
        self.reset()
        for s in self._servers + self._script_servers:
            s.close()

    def _accept(self, server: socket.socket, handler: Callable[[socket.socket], None]) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._conns_lock:
                self._conns.add(conn)
            threading.Thread(target=self._serve, args=(conn, handler), daemon=True).start()

    def _serve(self, conn: socket.socket, handler: Callable[[socket.socket], None]) -> None:
        try:
            handler(conn)
        except (ConnectionError, OSError, struct.error):
            pass
        finally:
            with self._conns_lock:
                self._conns.discard(conn)
                for k in [k for k, v in self._input_owner.items() if v == id(conn)]:
                    del self._input_owner[k]
            conn.close()

    # ------------------------------------------------------------------ faults

    def fault(self, command: str) -> str:
        """Apply a fault or a recovery (the stdin commands of :func:`main`); its answer."""
        word, *rest = command.strip().split()
        st = self.state
        if word == "silent":
            seconds = float(rest[0]) if rest else 1.0
            self._silent_until = time.monotonic() + seconds
            return f"silent for {seconds:g} s"
        if word == "reset":
            self.reset()
            return "connections reset"
        if word == "estop":
            self.safety_stop(SafetyMode.ROBOT_EMERGENCY_STOP, "emergency stop")
            return "emergency stop"
        if word == "protective":
            self.safety_stop(SafetyMode.PROTECTIVE_STOP, "protective stop")
            return "protective stop"
        if word == "text" and rest and rest[0].isdigit():
            level = rw.TextLevel(int(rest[0]))
            sent = self.send_text(" ".join(rest[1:]) or level.name.lower(), level)
            return f"text message ({level.name.lower()}) sent to {sent} RTDE client(s)"
        if word == "script" and rest == ["stop"]:
            self.end_program("the control script was stopped")
            return "control script stopped"
        if word == "script" and rest == ["restart"]:
            with self._script_lock:
                text = self._script_text
            if text is None or self.robot is None:
                return "no control script to restart"
            tool = (list(self.robot.tcp_offset()), self.robot.payload)
            self.load_program(text, installation=tool)
            return "control script restarted (the installation's TCP and payload: the active ones)"
        with st.lock:
            if word == "release":  # the test harness's: at once, whatever stopped it
                st.safety_mode, st.robot_mode = SafetyMode.NORMAL, RobotMode.RUNNING
                st.protective_since = None
                return "released"
            if word == "remote":
                st.remote_control = bool(rest) and rest[0] == "on"
                return f"remote control {'on' if st.remote_control else 'off'}"
            if word == "speed" and len(rest) == 1:
                fraction = float(rest[0])
                if not 0.0 <= fraction <= 1.0:
                    raise ValueError(f"speed slider fraction must be in [0, 1] (got {fraction})")
                st.speed_fraction = fraction
                return f"speed slider at {100 * fraction:g} %"
        raise ValueError(f"unknown fault command {command!r}")

    def send_text(self, message: str, level: rw.TextLevel = rw.TextLevel.INFO) -> int:
        """Send an RTDE text message to every RTDE client; how many it reached.

        The controller sends these (exceptions, errors, warnings, information) between
        its data packages; a client must take them in its stream without losing it.
        """
        package = rw.text_message(message, "bt-blind emulator", level)
        with self._conns_lock:
            clients = list(self._rtde_clients.items())
        sent = 0
        for conn, lock in clients:
            try:
                with lock:
                    conn.sendall(package)
                sent += 1
            except OSError:
                pass
        return sent

    def safety_stop(self, mode: int, why: str) -> None:
        """A protective or emergency stop: the arm halts at once and the program stops."""
        if self.robot is not None:
            self.robot.halt()
        with self.state.lock:
            self.state.safety_mode = mode
            if mode == SafetyMode.PROTECTIVE_STOP:
                self.state.protective_since = time.monotonic()
            if mode == SafetyMode.ROBOT_EMERGENCY_STOP:
                self.state.robot_mode = RobotMode.IDLE
        self.end_program(why)

    def end_program(self, why: str) -> None:
        """Stop the running program; the arm decelerates to rest."""
        with self._script_lock:
            script = self.script
        if script is not None:
            script.end(why)  # its on_end stops the arm and clears program_running
        else:
            with self.state.lock:
                self.state.program_running = False

    def _program_ended(self, why: str) -> None:
        if self.robot is not None:
            self.robot.stop(PROGRAM_STOP_DECEL)
        with self.state.lock:
            self.state.program_running = False
        print(f"controller: program stopped: {why}", file=sys.stderr, flush=True)

    def reset(self) -> None:
        """Reset every open connection (a TCP reset, as a controller reboot gives)."""
        with self._conns_lock:
            conns = list(self._conns)
        for c in conns:
            try:
                c.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                c.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def silent(self) -> bool:
        """Whether the RTDE link is silenced now."""
        return time.monotonic() < self._silent_until

    # ------------------------------------------------------------------ RTDE

    def _rtde(self, conn: socket.socket) -> None:
        outputs: dict[int, _Recipe] = {}
        inputs: dict[int, _Recipe] = {}
        sending = threading.Event()
        send_lock = threading.Lock()

        def reply(kind: int, payload: bytes) -> None:
            with send_lock:
                conn.sendall(rw.package(kind, payload))

        sender = threading.Thread(
            target=self._stream, args=(conn, outputs, sending, send_lock), daemon=True
        )
        sender.start()
        with self._conns_lock:
            self._rtde_clients[conn] = send_lock
        try:
            self._rtde_requests(conn, outputs, inputs, sending, reply)
        finally:
            with self._conns_lock:
                self._rtde_clients.pop(conn, None)

    def _rtde_requests(
        self,
        conn: socket.socket,
        outputs: dict[int, _Recipe],
        inputs: dict[int, _Recipe],
        sending: threading.Event,
        reply: Callable[[int, bytes], None],
    ) -> None:
        """Answer one RTDE client's requests until it goes."""
        while not self._stop.is_set():
            kind, body = rw.read_package(conn)
            if kind == rw.Package.REQUEST_PROTOCOL_VERSION:
                (version,) = struct.unpack(">H", body[:2])
                reply(kind, bytes([1 if version in (1, 2) else 0]))
            elif kind == rw.Package.GET_URCONTROL_VERSION:
                reply(kind, struct.pack(">IIII", *self.version))
            elif kind == rw.Package.CONTROL_PACKAGE_SETUP_OUTPUTS:
                (hz,) = struct.unpack(">d", body[:8])
                names = [n for n in body[8:].decode().split(",") if n]
                types = [rw.output_type(n) or "NOT_FOUND" for n in names]
                rid = len(outputs) + 1
                if "NOT_FOUND" not in types and 0 < hz <= _MAX_HZ:
                    outputs[rid] = _Recipe(rid, names, types, hz)
                else:
                    rid = 0
                reply(kind, bytes([rid]) + ",".join(types).encode())
            elif kind == rw.Package.CONTROL_PACKAGE_SETUP_INPUTS:
                names = [n for n in body.decode().split(",") if n]
                types = []
                rid = 0
                with self._conns_lock:
                    for n in names:
                        t = rw.input_type(n)
                        taken = self._input_owner.get(n) not in (None, id(conn))
                        types.append("NOT_FOUND" if t is None else "IN_USE" if taken else t)
                    if all(t in rw.FORMATS for t in types):
                        rid = len(inputs) + 1  # input recipes are numbered on their own
                        inputs[rid] = _Recipe(rid, names, types)
                        for n in names:
                            self._input_owner[n] = id(conn)
                reply(kind, bytes([rid]) + ",".join(types).encode())
            elif kind == rw.Package.CONTROL_PACKAGE_START:
                sending.set()
                reply(kind, bytes([1 if outputs else 0]))
            elif kind == rw.Package.CONTROL_PACKAGE_PAUSE:
                sending.clear()
                reply(kind, bytes([1]))
            elif kind == rw.Package.DATA_PACKAGE and body and body[0] in inputs:
                r = inputs[body[0]]
                values = rw.decode(r.types, body[1:])
                now = time.monotonic()
                with self.state.lock:
                    self.state.registers.update(zip(r.names, values, strict=True))
                    self.state.stamps.update(dict.fromkeys(r.names, now))

    def _stream(
        self,
        conn: socket.socket,
        outputs: dict[int, _Recipe],
        sending: threading.Event,
        send_lock: threading.Lock,
    ) -> None:
        """Send each output recipe's data package at its frequency while started."""
        next_at: dict[int, float] = {}
        try:
            while not self._stop.is_set():
                if not sending.wait(0.1):
                    continue
                now = time.monotonic()
                for rid, r in list(outputs.items()):
                    due = next_at.get(rid, now)
                    if now < due:
                        continue
                    next_at[rid] = max(due + 1.0 / r.hz, now)
                    if self.silent():
                        continue
                    with self.state.lock:
                        values = self.state.values(r.names, r.types)
                    data = bytes([rid]) + rw.encode(r.types, values)
                    with send_lock:
                        conn.sendall(rw.package(rw.Package.DATA_PACKAGE, data))
                wake = min(next_at.values(), default=now + 0.002)
                time.sleep(max(0.0, min(wake - time.monotonic(), 0.01)))
        except OSError:
            pass

    # ------------------------------------------------------------------ script interface

    def _script_port(self, conn: socket.socket) -> None:
        """Receive programs; ur_rtde's control script starts running once it is complete."""
        buf = ""
        while not self._stop.is_set():
            chunk = conn.recv(65536)
            if not chunk:
                return
            buf += chunk.decode(errors="replace")
            if "NODE_CONTROL_LOOP_ENDS" in buf and buf.rstrip().endswith("end"):
                self.load_program(buf)
                buf = ""

    def load_program(
        self, text: str, *, installation: tuple[list[float], Any] | None = None
    ) -> None:
        """Start a program sent to the script port (it replaces the running one).

        ``installation``: the TCP (a UR pose) and payload ``(mass, cog)`` the new program
        starts with, for a controller whose installation equals a client's tool (default:
        :data:`INSTALLATION_TCP`, :data:`INSTALLATION_PAYLOAD`).
        """
        if not is_control_script(text):
            print(
                "controller: a program other than ur_rtde's control script was sent; "
                "the emulator runs only that one",
                file=sys.stderr,
                flush=True,
            )
            return
        with self.state.lock:
            safe = self.state.safety_mode == SafetyMode.NORMAL
            running = self.state.robot_mode == RobotMode.RUNNING
        if not (safe and running) or self.robot is None:
            return  # the controller does not start a program in a stop or without an arm
        self.end_program("replaced by a new program")
        # A new program starts from the installation: its TCP (the flange here) and
        # payload, and no RTDE watchdog (a fresh ControlScript has none) until the
        # client sets them again, as a real controller does after a reconnect.
        tcp, payload = installation or (list(INSTALLATION_TCP), (INSTALLATION_PAYLOAD, [0.0] * 3))
        self.robot.set_tcp(list(tcp))
        self.robot.set_payload(*payload)
        script = ControlScript(
            self.state.registers,
            self.state.lock,
            self.robot,
            offset=register_offset(text),
            input_stamp=self.state.stamps.get,
            on_end=self._program_ended,
            on_protective_stop=lambda why: self.safety_stop(SafetyMode.PROTECTIVE_STOP, why),
            has_ik_solution=self.version[:2] >= (5, 10),
        )
        with self._script_lock:
            self.script, self._script_text = script, text
        with self.state.lock:
            self.state.program_running = True

    def _run_program(self) -> None:
        """The controller's 500 Hz cycle: the force limit, then one step of the program."""
        period = 1.0 / _MAX_HZ
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self.state.lock:
                force = self.state.tcp_force[:3]
                normal = self.state.safety_mode == SafetyMode.NORMAL
            magnitude = sum(f * f for f in force) ** 0.5
            if normal and magnitude > self.force_limit:
                self.safety_stop(
                    SafetyMode.PROTECTIVE_STOP,
                    f"protective stop: the wrist force {magnitude:.0f} N exceeds {self.force_limit:g} N",
                )
            with self._script_lock:
                script = self.script
            if script is not None and script.ended is None:
                script.step()
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                next_t = time.monotonic()

    # ------------------------------------------------------------------ dashboard

    def _dashboard(self, conn: socket.socket) -> None:
        conn.sendall(b"Connected: Universal Robots Dashboard Server\n")
        buf = b""
        while not self._stop.is_set():
            chunk = conn.recv(1024)
            if not chunk:
                return
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                answer = self.dashboard_answer(line.decode(errors="replace").strip())
                conn.sendall(answer.encode() + b"\n")
                if answer == "Disconnected":
                    return

    def dashboard_answer(self, command: str) -> str:
        """PolyScope 5's answer to one dashboard command."""
        st = self.state
        c = command.lower()
        with st.lock:
            local = not st.remote_control
            moving = (
                c in ("play", "stop", "pause", "power on", "power off", "brake release")
                or c.startswith("load ")
                or c == "unlock protective stop"
            )
            if local and moving:
                return "Command is not allowed due to safety reasons"
            if c == "robotmode":
                return f"Robotmode: {RobotMode.NAMES.get(st.robot_mode, 'RUNNING')}"
            if c in ("safetystatus", "safetymode"):
                word = "Safetystatus" if c == "safetystatus" else "Safetymode"
                return f"{word}: {SafetyMode.NAMES.get(st.safety_mode, 'NORMAL')}"
            if c == "programstate":
                return ("PLAYING" if st.program_running else "STOPPED") + " <unnamed>"
            if c == "running":
                return f"Program running: {'true' if st.program_running else 'false'}"
            if c == "is in remote control":
                return "true" if st.remote_control else "false"
            if c == "polyscopeversion":
                return "URSoftware {}.{}.{}.{}".format(*self.version)
            if c == "version":
                return "Version: {}.{}.{}.{}".format(*self.version)
            if c == "power on":
                st.robot_mode = (
                    RobotMode.IDLE if st.robot_mode == RobotMode.POWER_OFF else st.robot_mode
                )
                return "Powering on"
            if c == "power off":
                st.robot_mode = RobotMode.POWER_OFF
                return "Powering off"
            if c == "brake release":
                if st.safety_mode == SafetyMode.NORMAL:
                    st.robot_mode = RobotMode.RUNNING
                return "Brake releasing"
            if c == "unlock protective stop":
                since = st.protective_since
                early = since is not None and time.monotonic() - since < PROTECTIVE_UNLOCK_S
                if st.safety_mode != SafetyMode.PROTECTIVE_STOP or early:
                    return "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before unlocking"
                st.safety_mode, st.protective_since = SafetyMode.NORMAL, None
                return "Protective stop releasing"
            if c == "get serial number":
                return SERIAL_NUMBER
            if c == "get robot model":
                return "UR10"
            if c == "get loaded program":
                return "Loaded program: <unnamed>" if self._script_text else "No program loaded"
            if c == "get operational mode":
                return "NONE"
            if c == "close popup":
                return "closing popup"
            if c == "close safety popup":
                return "closing safety popup"
            if c == "play":
                if self._script_text is None:
                    return "Failed to execute: play"
                threading.Thread(
                    target=self.load_program, args=(self._script_text,), daemon=True
                ).start()
                return "Starting program"
            if c in ("stop", "pause"):
                threading.Thread(
                    target=self.end_program, args=(f"dashboard: {c}",), daemon=True
                ).start()
                return "Stopped" if c == "stop" else "Pausing program"
            if c == "quit":
                return "Disconnected"
        return f"could not understand: '{command}'"


# --------------------------------------------------------------------------- the simulated arm


def _sample_sim(rig: Any, state: ControllerState, robot: Any = None) -> None:
    """Copy the simulated arm's joints, TCP (the controller's active one) and wrist wrench."""
    arm = rig.raw_arm
    qa = arm.joint_positions()
    q = tuple(float(v) for v in qa)
    qd = tuple(float(v) for v in arm.joint_velocities())
    pose = tuple(robot.tcp_pose(qa)) if robot is not None else tuple(arm.tcp_pose().to_ur())
    w = rig.ft.wrench()
    force = tuple(float(v) for v in (*w.force, *w.torque))
    with state.lock:
        state.q, state.qd, state.tcp_pose, state.tcp_force = q, qd, pose, force
        if robot is not None:
            state.tcp_offset, state.payload = tuple(robot.tcp_offset()), robot.payload[0]


def run_sim(
    emulator: ControllerEmulator,
    rig: Any,
    stop: threading.Event,
    lock: threading.Lock | None = None,
    dt: float = 1.0 / 150.0,
) -> None:
    """Step the simulation in real time, ``dt`` at a time, and publish its state, until ``stop``.

    The default ``dt`` is one physics substep (150 Hz): the controller's data
    packages go out at up to 500 Hz, the state in them changes at 150 Hz.

    ``lock``, held while stepping, is shared with the rig's other users (PyBullet is not
    thread-safe).
    """
    lock = lock or threading.Lock()
    next_t = time.monotonic()
    while not stop.is_set():
        with lock:
            rig.advance(dt)
            _sample_sim(rig, emulator.state, emulator.robot)
        next_t += dt
        time.sleep(max(0.0, next_t - time.monotonic()))
        if time.monotonic() - next_t > 1.0:  # fell behind (a slow machine): do not race
            next_t = time.monotonic()


def main(argv: list[str] | None = None) -> int:
    """Serve one emulated controller over the simulated UR10e; fault commands on stdin."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--host", default="127.0.0.1", help="loopback address to bind")
    ap.add_argument("--scene", default=None, help="scene file (default: the default scene)")
    args = ap.parse_args(argv)
    from hardware.sim import Scene, SimRig, load_scene
    from hardware.ur.sim_robot import SimRobot

    scene = load_scene(args.scene) if args.scene else Scene.default()
    rig = SimRig(scene, limits=None)  # the robot itself: the safety envelope is the client's
    lock = threading.Lock()
    emulator = ControllerEmulator(args.host, robot=SimRobot(rig, lock))
    _sample_sim(rig, emulator.state, emulator.robot)
    stop = threading.Event()
    stepper = threading.Thread(target=run_sim, args=(emulator, rig, stop, lock), daemon=True)
    stepper.start()
    emulator.start()
    print(f"ready {args.host}", flush=True)
    try:
        for line in sys.stdin:
            if not line.strip():
                continue
            if line.strip() == "quit":
                break
            if line.strip() == "state":
                snap = emulator.state.snapshot()
                print(json.dumps(snap), flush=True)
                continue
            try:
                print(emulator.fault(line), flush=True)
            except (ValueError, IndexError) as exc:
                print(f"error: {exc}", flush=True)
    finally:
        stop.set()
        stepper.join(timeout=2.0)
        emulator.close()
        rig.close()
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
