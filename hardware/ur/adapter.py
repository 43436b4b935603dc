"""The UR10e through ur_rtde: Arm and ForceTorque on RTDEControlInterface / RTDEReceiveInterface.

:class:`URArm` and :class:`URForceTorque` take the two interface objects by
injection, so tests drive them with a stand-in of the same method signatures
(:mod:`hardware.ur.standin`) and the real rig passes ur_rtde's own. What they do:

* moves are asynchronous ``moveL(pose, speed, acceleration, True)`` /
  ``moveJ(q, speed, acceleration, True)``; :meth:`URArm.motion` follows them
  with ``getAsyncOperationProgress()`` (>= 0 while running, < 0 when done) and
  the measured TCP pose (the fraction of the path covered);
* ``stop`` is ``stopL`` (or ``stopJ`` after a joint move);
* the TCP pose, joint angles and the wrist wrench (``getActualTCPForce``, the
  robot's own sensor, base frame) are read from the receive interface;
  ``ForceTorque.zero`` is ``zeroFtSensor``;
* :meth:`URArm.health` reports a protective or emergency stop, a lost RTDE
  connection or a dead control script; the real rig stops the arm and raises
  :class:`~hardware.interfaces.RigFault` on any of them;
* reconnecting (:meth:`URArm.reconnect`) re-opens both interfaces and
  re-applies the TCP, payload and watchdog, but never resumes the interrupted
  motion: that command stays aborted and the tree must command again.

:func:`connect_ur` opens the real interfaces with a bounded wait: ur_rtde's
constructors block (holding the GIL) on a host that accepts TCP but never
answers, so the RTDE handshake is first tried from Python with a timeout
(:func:`probe_rtde`).
"""

from __future__ import annotations

import math
import queue
import socket
import struct
import threading
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from hardware import kinematics as kin
from hardware.clock import WallClock
from hardware.ft_window import GUARD_WINDOW_S, boxcar_wrenches
from hardware.interfaces import Clock, MotionState, Pose, RigFault, Wrench

__all__ = [
    "RTDE_PORT",
    "probe_rtde",
    "connect_ur",
    "URArm",
    "URForceTorque",
    "Serialized",
    "serialized",
]

#: The RTDE port of every UR controller (fixed; ur_rtde cannot use another).
RTDE_PORT = 30004
_RTDE_REQUEST_PROTOCOL_VERSION = 86  # 'V'
_RTDE_PROTOCOL_VERSION = 2

# Safety modes (UR client interface): 1 normal, 2 reduced, 3 protective stop, ...
_SAFETY_MODES = {
    1: "normal",
    2: "reduced",
    3: "protective stop",
    4: "recovery",
    5: "safeguard stop",
    6: "system emergency stop",
    7: "robot emergency stop",
    8: "violation",
    9: "fault",
    10: "validate joint id",
    11: "undefined",
    12: "automatic mode safeguard stop",
    13: "system three-position enabling stop",
}


def probe_rtde(host: str, port: int = RTDE_PORT, timeout: float = 3.0) -> None:
    """Check within ``timeout`` seconds that ``host:port`` speaks RTDE; raise RigFault saying why not.

    Sends RTDE_REQUEST_PROTOCOL_VERSION (v2) and waits for the controller's answer.
    """
    where = f"UR controller at {host}:{port}"
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except ConnectionRefusedError:
        raise RigFault(
            f"{where}: connection refused (is the robot powered on, and is robot.ip right?)"
        ) from None
    except TimeoutError:
        raise RigFault(
            f"{where}: no answer within {timeout:.1f} s (check the network and robot.ip)"
        ) from None
    except OSError as exc:
        raise RigFault(f"{where}: cannot connect: {exc.strerror or exc}") from None
    try:
        sock.settimeout(timeout)
        sock.sendall(struct.pack(">HBH", 5, _RTDE_REQUEST_PROTOCOL_VERSION, _RTDE_PROTOCOL_VERSION))
        head = _recv_exact(sock, 3)
        size, kind = struct.unpack(">HB", head)
        body = _recv_exact(sock, max(0, size - 3))
    except TimeoutError:
        raise RigFault(
            f"{where}: connected, but no RTDE answer within {timeout:.1f} s (is it a UR controller?)"
        ) from None
    except (OSError, ConnectionError) as exc:
        raise RigFault(f"{where}: the connection broke during the RTDE handshake: {exc}") from None
    finally:
        sock.close()
    if kind != _RTDE_REQUEST_PROTOCOL_VERSION or not body or body[0] != 1:
        raise RigFault(
            f"{where}: the controller refused RTDE protocol version {_RTDE_PROTOCOL_VERSION}"
        )


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("closed by the peer")
        buf += chunk
    return buf


def connect_ur(ip: str, *, frequency: float = 500.0, timeout: float = 3.0) -> tuple[Any, Any]:
    """Open ur_rtde's control and receive interfaces to ``ip``; RigFault with the reason on failure.

    The RTDE handshake is tried first with ``timeout`` (see :func:`probe_rtde`),
    so an unreachable or silent address fails within bounded time.
    """
    probe_rtde(ip, RTDE_PORT, timeout)
    try:
        import rtde_control
        import rtde_receive
    except ImportError as exc:  # pragma: no cover - ur_rtde is a dependency
        raise RigFault(f"ur_rtde is not installed ({exc}); pip install ur-rtde") from None
    try:
        receive = rtde_receive.RTDEReceiveInterface(ip, frequency)
    except RuntimeError as exc:
        raise RigFault(f"UR at {ip}: RTDE receive interface failed: {exc}") from None
    try:
        control = rtde_control.RTDEControlInterface(ip, frequency)
    except RuntimeError as exc:
        receive.disconnect()
        raise RigFault(
            f"UR at {ip}: RTDE control interface failed: {exc} "
            "(is the robot in remote control mode, with no other program running?)"
        ) from None
    return control, receive


class LinkDown(RuntimeError):
    """A command not sent because the RTDE link was found down (see :class:`Serialized`)."""


class Serialized:
    """A ur_rtde interface whose calls take turns, on one worker thread, each bounded in time.

    ur_rtde's ``RTDEControlInterface`` is not thread-safe, and the real rig calls it
    from two threads: the control loop, and the host watchdog that stops a stalled
    loop's arm. Every method call is queued to one worker thread, so calls never
    interleave, and the caller waits at most :attr:`timeout` seconds for it
    (:attr:`SLOW` for the calls that wait on the arm, such as a synchronous stop).
    A call that does not return in time means the controller does not answer: the
    interface is then :attr:`dead`, and every later call fails at once instead of
    queueing behind the stuck one. So no call into ur_rtde holds the tick loop, a
    stop or the process's end longer than its bound, whatever the link does.
    """

    #: Calls allowed longer than :attr:`timeout` (seconds). A synchronous stop waits for
    #: rest, within ``timeout`` too: 0.5 s from 1 rad/s at stopJ's 2 rad/s^2.
    SLOW = {"stopScript": 2.0, "disconnect": 2.0, "reconnect": 5.0}
    #: The calls sent whatever the link's state. ur_rtde sends every other command
    #: through ``sendCommand``, which reconnects when it finds the link down and so
    #: uploads a new control program: one with the installation's TCP and payload and
    #: no RTDE watchdog. Those calls are sent only while ``isConnected()`` holds.
    LINK_FREE = frozenset({"isConnected", "disconnect", "reconnect"})

    def __init__(self, inner: Any, timeout: float = 1.0) -> None:
        self._inner = inner
        self.timeout = float(timeout)
        #: Why the interface stopped answering (a call that did not return), or None.
        self.dead: str | None = None
        #: Why commands are no longer sent (the link was found down), or None; an
        #: explicit ``reconnect()`` that succeeds clears it.
        self.down: str | None = None
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._worker = threading.Thread(target=self._serve, name="ur-rtde-calls", daemon=True)
        self._worker.start()

    @property
    def inner(self) -> Any:
        """The wrapped interface."""
        return self._inner

    def _serve(self) -> None:
        while True:
            fn, args, kwargs, done, box = self._jobs.get()
            try:
                box.append((True, fn(*args, **kwargs)))
            except BaseException as exc:  # noqa: BLE001 - handed back to the caller
                box.append((False, exc))
            done.set()

    def call(self, name: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
        """Run ``fn(*args, **kwargs)`` on the worker; RuntimeError past its bound, when
        dead, or (a command) when the link is down."""
        if self.dead is not None:
            raise RuntimeError(f"not sent: {self.dead}")
        linked = name not in self.LINK_FREE
        if linked and self.down is not None:
            raise LinkDown(f"not sent: {self.down}")
        done, box = threading.Event(), []
        job = (self._on_link, (fn, *args)) if linked else (fn, args)
        self._jobs.put((*job, kwargs, done, box))
        limit = self.SLOW.get(name, self.timeout)
        if not done.wait(limit):
            self.dead = f"{name} did not return within {limit:g} s (the controller does not answer)"
            raise RuntimeError(self.dead)
        ok, value = box[0]
        if ok:
            if name == "reconnect" and value:
                self.down = None
            return value
        raise value

    def _on_link(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        # on the worker, right before the call: no other call of ours comes between
        is_connected = getattr(self._inner, "isConnected", None)
        if is_connected is not None and not is_connected():
            self.down = (
                "the RTDE link is down (a command now would make ur_rtde reconnect and "
                "start a new control program)"
            )
            raise LinkDown(self.down)
        return fn(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._inner, name)
        if not callable(attr):
            return attr

        def bounded_call(*args: Any, **kwargs: Any) -> Any:
            return self.call(name, attr, *args, **kwargs)

        bounded_call.__name__ = name
        return bounded_call


def serialized(interface: Any) -> Serialized:
    """``interface`` behind its own lock, or unchanged if it already is behind one."""
    return interface if isinstance(interface, Serialized) else Serialized(interface)


def _call(what: str, fn: Any, *args: Any) -> Any:
    """Call a ur_rtde method, turning its RuntimeError into a RigFault named by the arm
    (a link found down is said as the lost link it is)."""
    try:
        return fn(*args)
    except RuntimeError as exc:
        if isinstance(exc, LinkDown):
            raise RigFault(
                f"arm: {what} not sent: lost the RTDE connection to the robot{_RESTART}"
            ) from None
        raise RigFault(f"arm: {what} failed: {exc}") from None


#: What a lost link means for the run, said with it.
_RESTART = (
    ": the link was reset (the controller restarted, or the network failed); a control "
    "program started again runs without the config's TCP, payload and RTDE watchdog, so "
    "the run does not go on"
)

#: How many operation ids ur_rtde's control script counts through (7 bits) before it wraps.
_OPERATION_IDS = 128

#: Checks in a row (control cycles) a payload mismatch must last before :meth:`URArm.health`
#: reports it.
PAYLOAD_CYCLES = 3


class URArm:
    """:class:`~hardware.interfaces.Arm` on ur_rtde's interfaces (or a stand-in with the same signatures).

    ``tcp_offset`` (a UR pose, flange to TCP), ``payload`` (kg) and
    ``watchdog_hz`` (the robot-side RTDE watchdog: the controller stops the
    program if :meth:`kick` is not called that often) are applied on
    construction and after every reconnect. A move that ends farther than
    ``position_tolerance`` (m, linear moves) or ``joint_tolerance`` (rad, on
    any joint, joint moves) from its target failed. The joint tolerance covers
    the emulated robot too: the simulated arm's elbow sags up to 2e-3 rad when
    the arm is stretched out, where a UR10e settles within about 1e-4 rad.
    ``state_timeout`` (s): :meth:`health` reports the robot's state stale when its
    RTDE timestamp has not advanced for longer (a controller that froze with the
    link open; the force guard and the skin footprints would read a frozen pose).
    ``tcp_tolerance`` (m): :meth:`health` reports a controller whose actual TCP is
    farther than that from the forward kinematics of its actual joints with
    ``tcp_offset``: a program that restarted with the installation's TCP would put
    the flange where the fingertips were meant to be. ``payload_tolerance`` (kg):
    :meth:`health` reports a controller whose payload (RTDE's ``payload`` output)
    differs from ``payload`` by more than that on :data:`PAYLOAD_CYCLES` checks
    in a row: a program that restarted (ur_rtde's own reconnects included) starts
    with the installation's payload, and without the RTDE watchdog.
    """

    def __init__(
        self,
        control: Any,
        receive: Any,
        *,
        clock: Clock | None = None,
        tcp_offset: Sequence[float] | None = None,
        payload: float | None = None,
        watchdog_hz: float | None = None,
        position_tolerance: float = 0.002,
        joint_tolerance: float = 0.003,
        start_timeout: float = 1.0,
        state_timeout: float | None = None,
        tcp_tolerance: float | None = None,
        payload_tolerance: float | None = None,
    ) -> None:
        self.control = serialized(control)
        self.state_timeout = state_timeout
        self.tcp_tolerance = tcp_tolerance
        self.payload_tolerance = payload_tolerance
        self._payload_off = 0  # checks in a row with the controller's payload not ours
        self._stamp: float | None = None  # the RTDE timestamp last seen advancing
        self._stamp_at = 0.0  # when (this clock)
        self.receive = receive
        self.clock = clock or WallClock()
        self.tcp_offset = list(tcp_offset) if tcp_offset is not None else None
        self._tool_inv: np.ndarray | None = None
        if self.tcp_offset is not None:
            tool = Pose.from_ur(self.tcp_offset)
            self._tool_inv = np.linalg.inv(kin.pose_to_matrix(tool.xyz, tool.q))
        self.payload = payload
        self.watchdog_hz = watchdog_hz
        self.position_tolerance = position_tolerance
        self.joint_tolerance = joint_tolerance
        self.start_timeout = start_timeout
        self._id = 0
        self._kind: str | None = None  # "L" or "J"
        self._start: np.ndarray | None = None
        self._target: np.ndarray | None = None
        self._t_cmd = 0.0
        self._progress_before = -1
        self._seen_running = False
        self._done = True
        self._stopped = False
        self._error: str | None = None
        self._last_fraction = 1.0
        self._last_here: np.ndarray | None = None
        self._snapshot: tuple[np.ndarray, Pose] | None = None  # this cycle's state
        self._cycle = 0  # control cycles begun
        self._health_cycle = -1  # the cycle whose health is kept in _health
        self._health: str | None = None
        # The control program's asynchronous operations (ur_rtde's script numbers each
        # one it starts, 7 bits, from 0 in every new program): the id when we began,
        # the operations we sent and those the program has started since.
        self._op_base: int | None = None
        self._ops_sent = 0
        self._ops_seen = 0
        self._configure()

    def _configure(self) -> None:
        if self.tcp_offset is not None and not _call(
            "setTcp", self.control.setTcp, self.tcp_offset
        ):
            raise RigFault(f"arm: the controller refused the TCP offset {self.tcp_offset}")
        if self.payload is not None and not _call(
            "setPayload", self.control.setPayload, self.payload, []
        ):
            raise RigFault(f"arm: the controller refused the payload {self.payload} kg")
        if self.watchdog_hz is not None and not _call(
            "setWatchdog", self.control.setWatchdog, float(self.watchdog_hz)
        ):
            raise RigFault("arm: the controller refused to enable the RTDE watchdog")
        self._op_base, self._ops_sent, self._ops_seen = self._operation_id(), 0, 0

    # ------------------------------------------------------------------ health

    def health(self) -> str | None:
        """Why the arm cannot move now (lost connection, protective/emergency stop, dead script), or None.

        Judged once per control cycle (:meth:`begin_cycle`): the rig's checks, the
        motion's progress and a command sent in the same tick share one answer, from
        the state the cycle read (outside a cycle, every call judges anew).
        """
        if self._snapshot is not None and self._health_cycle == self._cycle:
            return self._health
        health = self._judge_health()
        if self._snapshot is not None:
            self._health_cycle, self._health = self._cycle, health
        return health

    def _judge_health(self) -> str | None:
        try:
            for name, part in (("receive", self.receive), ("control", self.control)):
                if not part.isConnected():
                    return f"lost the RTDE connection to the robot ({name} interface){_RESTART}"
            if self.receive.isEmergencyStopped():
                return "the robot is emergency-stopped"
            if self.receive.isProtectiveStopped():
                return "the robot is in a protective stop (collision or safety limit); clear it on the pendant"
            mode = int(self.receive.getSafetyMode())
            if mode not in (1, 2):
                return f"the robot's safety mode is '{_SAFETY_MODES.get(mode, mode)}'"
            stale = (
                self._stale()
                or self._tcp_mismatch()
                or self._payload_mismatch()
                or self._program_restarted()
            )
            if stale is not None:
                return stale
            if not self.control.isProgramRunning():
                return "the ur_rtde control script is not running on the controller"
        except (RuntimeError, RigFault) as exc:
            return f"reading the robot's state failed: {exc}"
        return None

    def _stale(self) -> str | None:
        """Why the robot's state is stale (its timestamp stopped advancing), or None."""
        if self.state_timeout is None:
            return None
        stamp, now = float(self.receive.getTimestamp()), self.clock.now()
        if stamp != self._stamp:
            self._stamp, self._stamp_at = stamp, now
            return None
        since = now - self._stamp_at
        if since > self.state_timeout:
            return (
                f"the robot's state is stale: its RTDE timestamp has not advanced for "
                f"{since:.2f} s (limit {self.state_timeout:.2f} s; the controller froze?)"
            )
        return None

    def tcp_error(self) -> float | None:
        """How far (m) the controller's actual TCP is from the forward kinematics of its
        actual joints with ``tcp_offset``; None without a tool, or when a new state came
        between the reads (judge the next one)."""
        if self.tcp_offset is None:
            return None
        state = self._snapshot if self._snapshot is not None else self._read_state()
        if state is None:
            return None
        q, tcp = state
        tool = Pose.from_ur(self.tcp_offset)
        want = kin.fk(q, kin.pose_to_matrix(tool.xyz, tool.q))[:3, 3]
        return float(np.linalg.norm(want - np.asarray(tcp.xyz, dtype=float)))

    def _tcp_mismatch(self) -> str | None:
        """Why the controller's TCP is not the config's (FK against its actual TCP), or None."""
        if self.tcp_tolerance is None:
            return None
        off = self.tcp_error()
        if off is not None and off > self.tcp_tolerance:
            return (
                f"the controller's TCP is {1000 * off:.1f} mm from where its joints and "
                f"robot.tcp_offset put it (limit {1000 * self.tcp_tolerance:.1f} mm): its TCP "
                "is not the config's (a program restarted with the installation's TCP?)"
            )
        return None

    def _payload_mismatch(self) -> str | None:
        """Why the controller's payload is not the config's, or None."""
        if self.payload_tolerance is None or self.payload is None:
            return None
        got = float(self.receive.getPayload())
        if abs(got - self.payload) <= self.payload_tolerance:
            self._payload_off = 0
            return None
        self._payload_off += 1
        if self._payload_off < PAYLOAD_CYCLES:
            return None  # a state from before our setPayload may still be in flight
        return (
            f"the controller's payload is {got:.2f} kg, not the config's {self.payload:.2f} kg: "
            "its control program restarted with the installation's (and without the RTDE "
            "watchdog)"
        )

    def _operation_id(self) -> int | None:
        """The control program's latest asynchronous operation id, or None where the
        interface does not report it (ur_rtde before 1.5's ``getAsyncOperationProgressEx``)."""
        ex = getattr(self.control, "getAsyncOperationProgressEx", None)
        if ex is None:
            return None
        return int(_call("getAsyncOperationProgressEx", ex).operationId())

    def _program_restarted(self) -> str | None:
        """Why the control program is not the one we configured (it numbers its
        asynchronous operations from 0 again), or None.

        Each asynchronous move or stop we send starts one operation, numbered by the
        script (mod 128). An id more operations ahead of the last one seen than we have
        sent since means the count started again: a new program, which runs without the
        RTDE watchdog whatever its TCP and payload. A restart that lands the count where
        ours stands (one chance in 128) is not seen this way.
        """
        if self._op_base is None:
            return None
        op = self._operation_id()
        if op is None:
            return None
        ahead = (op - self._op_base - self._ops_seen) % _OPERATION_IDS
        if ahead > self._ops_sent - self._ops_seen:
            expected = (self._op_base + self._ops_seen) % _OPERATION_IDS
            sent = self._ops_sent - self._ops_seen
            return (
                f"the control program restarted: its operation count is {op}, where the "
                f"program this run configured stands at {expected} (with {sent} more sent); "
                "a new program runs without the config's RTDE watchdog"
            )
        self._ops_seen += ahead
        return None

    @property
    def link_dead(self) -> str | None:
        """Why the control interface stopped answering (a call past its bound), or None."""
        return getattr(self.control, "dead", None)

    def kick(self) -> None:
        """Kick the robot-side watchdog (once per control cycle)."""
        if self.watchdog_hz is not None:
            _call("kickWatchdog", self.control.kickWatchdog)

    def reconnect(self) -> bool:
        """Re-open both interfaces and re-apply settings; the interrupted command stays aborted."""
        if not self._done:
            self._abort("aborted: the connection to the robot was lost; the motion is not resumed")
        self._health_cycle = -1  # judge the new link anew
        try:
            ok = bool(self.receive.reconnect()) and bool(self.control.reconnect())
        except RuntimeError:
            return False
        if ok:
            self._configure()
        return ok

    def _abort(self, reason: str) -> None:
        self._done = True
        self._error = reason

    # ------------------------------------------------------------------ Arm protocol

    def begin_cycle(self) -> None:
        """Read the robot's measured state once for this control cycle.

        Until the next call, :meth:`tcp_pose` and :meth:`joint_positions` answer from
        this one RTDE state (the joints and the TCP of the same sample), as a
        ros_control loop reads its hardware once per cycle. ur_rtde's receive thread
        replaces the state at 500 Hz, so without it a plan and the safety check of
        the same command, a few milliseconds apart in one tick, would judge two
        different states of an arm that is still settling (a speed cap computed from
        one and checked against the other is refused by a hair).
        """
        self._snapshot = None
        self._cycle += 1
        for _ in range(3):
            self._snapshot = self._read_state()
            if self._snapshot is not None:
                return

    def _read_state(self) -> tuple[np.ndarray, Pose] | None:
        """The joints and the TCP of one RTDE state; None when a newer state came
        between the reads."""
        q = _call("getActualQ", self.receive.getActualQ)
        tcp = _call("getActualTCPPose", self.receive.getActualTCPPose)
        if list(_call("getActualQ", self.receive.getActualQ)) != list(q):
            return None
        return np.asarray(q, dtype=float), Pose.from_ur(tcp)

    def _live_tcp(self) -> Pose:
        return Pose.from_ur(_call("getActualTCPPose", self.receive.getActualTCPPose))

    def _live_q(self) -> np.ndarray:
        return np.asarray(_call("getActualQ", self.receive.getActualQ), dtype=float)

    def tcp_pose(self) -> Pose:
        """The measured TCP pose (``getActualTCPPose``) of this cycle (:meth:`begin_cycle`)."""
        if self._snapshot is not None:
            return self._snapshot[1]
        return self._live_tcp()

    def joint_positions(self) -> np.ndarray:
        """The measured joint angles (``getActualQ``) of this cycle (:meth:`begin_cycle`)."""
        if self._snapshot is not None:
            return self._snapshot[0].copy()
        return self._live_q()

    def reachable(self, target: Pose) -> bool:
        """Whether ``target`` has an inverse-kinematics solution near the present joints.

        With ``tcp_offset`` known the UR10e's kinematics answer here, as the safety
        envelope's line check does, with no controller round trip (a planner asks
        about dozens of candidates); without it the controller's
        ``getInverseKinematicsHasSolution`` (PolyScope 5.10 or newer) answers.
        """
        if self._tool_inv is not None:
            T = kin.pose_to_matrix(target.xyz, target.q) @ self._tool_inv
            return kin.ik(T, q_near=np.asarray(self.joint_positions(), dtype=float)) is not None
        q = list(map(float, self.joint_positions()))
        return bool(
            _call(
                "getInverseKinematicsHasSolution",
                self.control.getInverseKinematicsHasSolution,
                target.to_ur(),
                q,
                1e-6,
                1e-6,
            )
        )

    def _begin(self, kind: str, start: np.ndarray, target: np.ndarray) -> int:
        self._id += 1
        self._kind = kind
        self._start = start
        self._target = target
        self._t_cmd = self.clock.now()
        self._seen_running = False
        self._done = False
        self._stopped = False
        self._error = None
        self._last_fraction = 0.0
        self._last_here = None
        return self._id

    def move_linear(self, target: Pose, speed: float, accel: float) -> int:
        """Start an asynchronous ``moveL``; returns the command id at once."""
        problem = self.health()
        start = (
            np.asarray(self.tcp_pose().position, dtype=float) if problem is None else np.zeros(3)
        )
        cid = self._begin("L", start, np.asarray(target.position, dtype=float))
        if problem is not None:
            self._abort(f"not sent: {problem}")
            return cid
        self._progress_before = int(
            _call("getAsyncOperationProgress", self.control.getAsyncOperationProgress)
        )
        self._ops_sent += 1  # counted sent whatever the answer: the script may start it
        ok = _call("moveL", self.control.moveL, target.to_ur(), float(speed), float(accel), True)
        if not ok:
            self._abort("the controller rejected the moveL command")
        return cid

    def move_joints(self, q: np.ndarray, speed: float, accel: float) -> int:
        """Start an asynchronous ``moveJ``; returns the command id at once."""
        qa = np.asarray(q, dtype=float).reshape(-1)
        problem = self.health()
        start = self.joint_positions() if problem is None else np.zeros(6)
        cid = self._begin("J", start, qa)
        if problem is not None:
            self._abort(f"not sent: {problem}")
            return cid
        self._progress_before = int(
            _call("getAsyncOperationProgress", self.control.getAsyncOperationProgress)
        )
        self._ops_sent += 1
        ok = _call(
            "moveJ", self.control.moveJ, [float(v) for v in qa], float(speed), float(accel), True
        )
        if not ok:
            self._abort("the controller rejected the moveJ command")
        return cid

    def stop(self, decel: float = 2.0, *, wait: bool = False) -> None:
        """Decelerate to rest: ``stopJ`` after a joint move, else ``stopL``; raises RigFault if it cannot be sent.

        By default the stop is asynchronous: the call returns once the controller
        has taken it, and :meth:`motion` reports the arm moving until it rests, so
        a guard's stop does not hold the control cycle for the whole deceleration
        (a synchronous stop from the descent's speed took 170 ms of a 20 ms cycle,
        0.7 of the controller's 250 ms watchdog). ur_rtde's script runs an
        asynchronous stop as ``stopl`` on its stop thread. ``wait`` sends the
        synchronous stop, which returns when the arm is at rest (within the
        adapter's bound on every call): the fault path's stop.
        """
        self._stopped = True
        asynchronous = not wait
        self._ops_sent += asynchronous  # an asynchronous stop runs as an operation too
        if self._kind == "J":
            _call("stopJ", self.control.stopJ, max(float(decel), 2.0), asynchronous)
        else:
            _call("stopL", self.control.stopL, float(decel), asynchronous)

    def _fraction(self) -> float:
        if self._start is None or self._target is None:
            return 1.0
        now = self._live_tcp().xyz if self._kind == "L" else self._live_q()
        span = self._target - self._start
        total = float(np.max(np.abs(span))) if self._kind == "J" else float(np.linalg.norm(span))
        if total < 1e-9:
            return 1.0
        if self._kind == "J":
            done = float(np.max(np.abs(now - self._start)))
        else:
            done = float(np.dot(now - self._start, span)) / total
        return float(np.clip(done / total, 0.0, 1.0))

    def _here(self) -> np.ndarray:
        # motion() may be asked twice in a cycle; "at rest" needs two different states
        return self._live_tcp().xyz if self._kind == "L" else self._live_q()

    def _at_target(self) -> bool:
        if self._target is None:
            return True
        if self._kind == "L":
            return (
                float(np.linalg.norm(self._live_tcp().xyz - self._target))
                <= self.position_tolerance
            )
        return float(np.max(np.abs(self._live_q() - self._target))) <= self.joint_tolerance

    def motion(self) -> MotionState:
        """The current command: moving, fraction of the path done, and the error if it failed."""
        if self._kind is None:
            return MotionState(moving=False, progress=1.0, error=None, command_id=0)
        if self._done:
            return MotionState(
                moving=False, progress=self._last_fraction, error=self._error, command_id=self._id
            )
        problem = self.health()
        if problem is not None:
            self._abort(f"aborted: {problem}")
            return MotionState(
                moving=False, progress=self._last_fraction, error=self._error, command_id=self._id
            )
        progress = int(_call("getAsyncOperationProgress", self.control.getAsyncOperationProgress))
        fraction = self._fraction()
        self._last_fraction = fraction
        if progress >= 0:
            self._seen_running = True
            return MotionState(
                moving=True, progress=min(fraction, 0.999), error=None, command_id=self._id
            )
        # Done: the async operation ended (progress went negative and changed), or, should the
        # controller not report progress for this command, the arm rests at the target (or,
        # after a stop, rests anywhere).
        here = self._here()
        steady = (
            self._last_here is not None and float(np.max(np.abs(here - self._last_here))) < 1e-4
        )
        self._last_here = here
        finished = (
            self._seen_running
            or progress != self._progress_before
            or (steady and (self._at_target() or self._stopped))
        )
        if not finished:
            moved = (
                float(np.max(np.abs(here - self._start))) > 1e-3
                if self._start is not None
                else True
            )
            if (
                not moved
                and self.clock.now() - self._t_cmd > self.start_timeout
                and not self._stopped
            ):
                self._abort(
                    f"the controller did not start the motion within {self.start_timeout:.1f} s"
                )
                return MotionState(
                    moving=False, progress=fraction, error=self._error, command_id=self._id
                )
            return MotionState(
                moving=True, progress=min(fraction, 0.999), error=None, command_id=self._id
            )
        self._done = True
        if not self._stopped and not self._at_target():
            self._error = "the motion ended before reaching its target"
        else:
            self._last_fraction = 1.0 if not self._stopped else fraction
        return MotionState(
            moving=False, progress=self._last_fraction, error=self._error, command_id=self._id
        )


class URForceTorque:
    """:class:`~hardware.interfaces.ForceTorque` from the UR10e's built-in wrist sensor.

    ``getActualTCPForce`` gives the payload-compensated wrench at the TCP in
    the base frame; ``zero()`` is ``zeroFtSensor`` (a software bias is kept
    only if the controller refuses it).

    The sensor streams at the RTDE rate (500 Hz), ten times the tick rate, and
    the receive interface keeps only the latest sample. :meth:`start_sampling`
    runs a thread that keeps every new sample (by RTDE timestamp), so
    :meth:`samples` gives a guard every reading of the control cycle; without
    it :meth:`samples` is the latest reading alone.
    """

    #: The sampler's poll period (s): faster than the 2 ms between RTDE samples, so few are lost.
    SAMPLE_PERIOD = 0.0015
    #: At most this many samples are kept (2 s at 500 Hz: a stalled cycle keeps its newest).
    MAX_SAMPLES = 1000
    #: RTDE periods after a zero whose samples are dropped as well (see :meth:`zero`).
    ZERO_SETTLE_PERIODS = 3

    def __init__(self, receive: Any, control: Any, frequency: float = 500.0) -> None:
        self.receive = receive
        # pass the arm's ``control`` (already serialized): zeroFtSensor then takes its turn too
        self.control = serialized(control)
        self._bias = np.zeros(6)
        self._lock = threading.Lock()
        #: The samples since the last zero: (controller timestamp, six numbers), oldest first.
        self._hist: deque[tuple[float, tuple[float, ...]]] = deque(maxlen=self.MAX_SAMPLES)
        #: This cycle's samples are those stamped after ``_mark``: the newest stamp the
        #: previous cycle's calls of :meth:`samples` handed out (``_handed``).
        self._mark = -math.inf
        self._handed = -math.inf
        self._hz = float(frequency)
        self._since = -math.inf  # samples stamped at or before this are from before a zero
        self._last_stamp: float | None = None
        #: The guard's boxcar in samples, at the RTDE rate.
        self._box = max(1, round(GUARD_WINDOW_S * frequency))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _raw(self) -> np.ndarray:
        v = np.asarray(_call("getActualTCPForce", self.receive.getActualTCPForce), dtype=float)
        if v.shape != (6,) or not np.all(np.isfinite(v)):
            raise RigFault(f"arm: getActualTCPForce returned {v.tolist()}, not 6 finite numbers")
        return v

    def wrench(self) -> Wrench:
        """The latest wrench, bias removed."""
        v = self._raw() - self._bias
        return Wrench(force=tuple(map(float, v[:3])), torque=tuple(map(float, v[3:])))

    # ------------------------------------------------------------------ every sample

    def start_sampling(self) -> None:
        """Keep every RTDE sample from now on, on a daemon thread (until :meth:`close`)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._sample_loop, name="ur-ft", daemon=True)
            self._thread.start()

    def _sample_loop(self) -> None:
        while not self._stop.wait(self.SAMPLE_PERIOD):
            self.sample_once()

    def sample_once(self) -> bool:
        """Keep the receive interface's latest sample if it is new; whether it was.

        The sampler's one step (tests call it to sample at chosen moments).
        """
        try:  # the receive interface's getters read its latest packet: they never block
            stamp = float(self.receive.getTimestamp())
            if stamp == self._last_stamp:
                return False
            v = tuple(float(x) for x in self.receive.getActualTCPForce())
        except Exception:  # a lost link is the arm's health check's to report
            return False
        if len(v) != 6 or not all(math.isfinite(x) for x in v):
            return False  # wrench() raises on it
        self._last_stamp = stamp
        with self._lock:
            if stamp <= self._since:
                return False
            self._hist.append((stamp, v))
        return True

    def begin_cycle(self) -> None:
        """A control cycle begins: :meth:`samples` gives the samples no earlier call handed out."""
        with self._lock:
            self._mark = self._handed

    def samples(self) -> list[Wrench]:
        """The samples kept since those the previous cycle's calls handed out (none from
        before the last zero), each the mean over :data:`~hardware.ft_window.GUARD_WINDOW_S`;
        the latest reading alone when none is new (no sampler, or none since the zero).

        Every sample reaches one cycle's guards, none two cycles' (a debounce over ticks
        counts each once), whatever the cycle's phase against the RTDE stream.
        """
        new: list[tuple[float, tuple[float, ...]]] = []
        before: list[tuple[float, ...]] = []  # the boxcar's readings from before the cycle
        with self._lock:
            mark = self._mark
            for t, v in reversed(self._hist):
                if t > mark:
                    new.append((t, v))
                elif len(before) < self._box - 1:
                    before.append(v)
                else:
                    break
            if new:
                self._handed = max(self._handed, new[0][0])
        if not new and not before:
            return [self.wrench()]
        values = [v for _, v in new]
        if not values:  # nothing new: the latest reading's mean
            values, before = before[:1], before[1:]
        b = self._bias
        readings = [[x - y for x, y in zip(v, b)] for v in (*reversed(before), *reversed(values))]  # noqa: B905
        return boxcar_wrenches(readings, len(before), self._box)

    def zero(self) -> None:
        """Zero the sensor on the controller (``zeroFtSensor``); fall back to a software bias.

        Samples stamped up to :data:`ZERO_SETTLE_PERIODS` RTDE periods after the zero
        returned are dropped too: the receive interface's packets can trail the control
        interface's reply, and a reading from before the zero, with its old bias, would
        stand alone in the guards' first mean.
        """
        if _call("zeroFtSensor", self.control.zeroFtSensor):
            self._bias = np.zeros(6)
        else:
            self._bias = self._raw()
        try:
            since = float(self.receive.getTimestamp()) + self.ZERO_SETTLE_PERIODS / self._hz
        except Exception:  # a lost link: keep none of what came before
            since = self._hist[-1][0] if self._hist else self._since
        with self._lock:
            self._since = since
            self._hist.clear()
            self._mark = self._handed = -math.inf

    def close(self) -> None:
        """Stop the sampler (joined within a bound: it only reads local packets)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(0.2)
