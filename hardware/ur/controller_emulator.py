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
reset, an emergency stop, a protective stop, remote control refused.

Not emulated (docs/real-robot.md): the script interface on 30002/30003 that
``RTDEControlInterface`` uploads its control script to, so commanded motion
still needs the real robot or the simulator's own rig; the real controller's
timing, its safety planes and URCaps.

Run it in a process of its own (ur_rtde's constructors hold the GIL, so an
emulator in the client's process deadlocks)::

    python -m hardware.ur.controller_emulator --host 127.0.0.42

It prints ``ready HOST`` once listening and then reads fault commands, one per
line, on stdin: ``silent SECONDS``, ``reset``, ``estop``, ``protective``,
``release``, ``remote off``, ``remote on``, ``state`` (prints the emulated
state as JSON) and ``quit``.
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

__all__ = [
    "RTDE_PORT",
    "DASHBOARD_PORT",
    "RobotMode",
    "SafetyMode",
    "ControllerState",
    "ControllerEmulator",
    "main",
]

RTDE_PORT = 30004
DASHBOARD_PORT = 29999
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
    program_running: bool = False
    q: tuple[float, ...] = (0.0,) * 6
    qd: tuple[float, ...] = (0.0,) * 6
    tcp_pose: tuple[float, ...] = (0.0,) * 6
    tcp_force: tuple[float, ...] = (0.0,) * 6
    started: float = field(default_factory=time.monotonic)
    registers: dict[str, Any] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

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
            "speed_scaling": 1.0,
            "target_speed_fraction": 1.0,
            "actual_main_voltage": 48.0,
            "actual_robot_voltage": 48.0,
            "payload": 1.25,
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

    def __init__(self, host: str, state: ControllerState | None = None) -> None:
        """Bind both servers (OSError if the ports are taken on ``host``)."""
        self.host = host
        self.state = state or ControllerState()
        self._silent_until = 0.0
        self._stop = threading.Event()
        self._conns: set[socket.socket] = set()
        self._conns_lock = threading.Lock()
        self._input_owner: dict[str, int] = {}  # guarded by _conns_lock
        self._servers = [self._listen(RTDE_PORT), self._listen(DASHBOARD_PORT)]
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
        """Accept connections in background threads."""
        for server, handler in zip(self._servers, (self._rtde, self._dashboard), strict=True):
            t = threading.Thread(target=self._accept, args=(server, handler), daemon=True)
            t.start()
            self._threads.append(t)

    def close(self) -> None:
        """Stop serving and close every connection."""
        self._stop.set()
        self.reset()
        for s in self._servers:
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
        with st.lock:
            if word == "estop":
                st.safety_mode, st.robot_mode = SafetyMode.ROBOT_EMERGENCY_STOP, RobotMode.IDLE
                st.program_running = False
                return "emergency stop"
            if word == "protective":
                st.safety_mode, st.program_running = SafetyMode.PROTECTIVE_STOP, False
                return "protective stop"
            if word == "release":
                st.safety_mode, st.robot_mode = SafetyMode.NORMAL, RobotMode.RUNNING
                return "released"
            if word == "remote":
                st.remote_control = bool(rest) and rest[0] == "on"
                return f"remote control {'on' if st.remote_control else 'off'}"
        raise ValueError(f"unknown fault command {command!r}")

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
        while not self._stop.is_set():
            kind, body = rw.read_package(conn)
            if kind == rw.Package.REQUEST_PROTOCOL_VERSION:
                (version,) = struct.unpack(">H", body[:2])
                reply(kind, bytes([1 if version in (1, 2) else 0]))
            elif kind == rw.Package.GET_URCONTROL_VERSION:
                reply(kind, struct.pack(">IIII", *CONTROLLER_VERSION))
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
                        rid = len(outputs) + len(inputs) + 1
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
                with self.state.lock:
                    self.state.registers.update(zip(r.names, values, strict=True))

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
                return "URSoftware {}.{}.{}.{}".format(*CONTROLLER_VERSION)
            if c == "version":
                return "Version: {}.{}.{}.{}".format(*CONTROLLER_VERSION)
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
                if st.safety_mode != SafetyMode.PROTECTIVE_STOP:
                    return "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before unlocking"
                st.safety_mode = SafetyMode.NORMAL
                return "Protective stop releasing"
            if c == "close popup":
                return "closing popup"
            if c == "close safety popup":
                return "closing safety popup"
            if c == "play":
                st.program_running = True
                return "Starting program"
            if c == "stop":
                st.program_running = False
                return "Stopped"
            if c == "pause":
                st.program_running = False
                return "Pausing program"
            if c == "quit":
                return "Disconnected"
        return f"could not understand: '{command}'"


# --------------------------------------------------------------------------- the simulated arm


def _sample_sim(rig: Any, state: ControllerState) -> None:
    """Copy the simulated arm's joints, TCP and wrist wrench into the controller's state."""
    arm = rig.raw_arm
    q = tuple(float(v) for v in arm.joint_positions())
    qd = tuple(float(v) for v in arm.joint_velocities())
    pose = tuple(arm.tcp_pose().to_ur())
    w = rig.ft.wrench()
    force = tuple(float(v) for v in (*w.force, *w.torque))
    with state.lock:
        state.q, state.qd, state.tcp_pose, state.tcp_force = q, qd, pose, force


def run_sim(
    emulator: ControllerEmulator,
    rig: Any,
    stop: threading.Event,
    lock: threading.Lock | None = None,
    dt: float = 0.02,
) -> None:
    """Step the simulation in real time, ``dt`` at a time, and publish its state, until ``stop``.

    ``lock``, held while stepping, is shared with the rig's other users (PyBullet is not
    thread-safe).
    """
    lock = lock or threading.Lock()
    next_t = time.monotonic()
    while not stop.is_set():
        with lock:
            rig.advance(dt)
            _sample_sim(rig, emulator.state)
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

    scene = load_scene(args.scene) if args.scene else Scene.default()
    rig = SimRig(scene)
    emulator = ControllerEmulator(args.host)
    _sample_sim(rig, emulator.state)
    stop = threading.Event()
    stepper = threading.Thread(target=run_sim, args=(emulator, rig, stop), daemon=True)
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
                with emulator.state.lock:
                    st = emulator.state
                    snap = {
                        "robot_mode": st.robot_mode,
                        "safety_mode": st.safety_mode,
                        "q": st.q,
                        "tcp_pose": st.tcp_pose,
                    }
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
