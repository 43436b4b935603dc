"""A stand-in for ur_rtde's two interfaces, for tests and for trying the real rig without a robot.

:class:`StandInRobot` keeps a kinematic UR10e (the project's DH model): an
asynchronous ``moveL`` moves the TCP along a straight line at the commanded
speed, ``moveJ`` interpolates the joints, ``stopL``/``stopJ`` halt where the
arm is. Its ``.control`` and ``.receive`` objects have ur_rtde 1.6's method
names and parameter names (``moveL(pose, speed=0.25, acceleration=1.2,
asynchronous=False)``, ...), record every call in ``robot.calls``, and can be
made to fail like a robot does: :meth:`StandInRobot.protective_stop`,
:meth:`StandInRobot.drop_connection` (after which a command reconnects by
itself, as ur_rtde's does), :meth:`StandInRobot.kill_script`,
an external force on the wrist (``robot.external_force``).

Time comes from ``time_fn`` (default: the monotonic clock) so tests can step it.

Nothing here is a robot: it checks the adapter's protocol use, not the
controller's behaviour (acceleration ramps, blending, real protective-stop
recovery are not modelled).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from hardware.interfaces import Pose, quat_slerp

__all__ = ["StandInRobot", "StandInControl", "StandInReceive", "StandInAsyncStatus"]

_HOME_Q = (-1.5708, -1.2, 1.6, -1.97, -1.5708, 0.0)


class StandInRobot:
    """The shared state behind the stand-in control and receive interfaces."""

    def __init__(
        self, time_fn: Callable[[], float] = time.monotonic, q0: tuple[float, ...] = _HOME_Q
    ) -> None:
        from hardware import kinematics

        self._kin = kinematics
        self.time_fn = time_fn
        self.calls: list[tuple[str, tuple]] = []
        self.q = np.asarray(q0, dtype=float)
        self.tool = np.eye(4)
        self.connected = True
        #: False once a test froze the state stream (the timestamp stops advancing).
        self.streaming = True
        self._frozen_stamp = 0.0
        self.program_running = True
        self.protective_stopped = False
        self.emergency_stopped = False
        self.allow_reconnect = True
        self.external_force = np.zeros(6)
        self.ft_offset = np.zeros(6)
        self.payload: float | None = None
        self.watchdog_hz: float | None = None
        self.watchdog_kicks = 0
        #: The control program's asynchronous operation id (ur_rtde's script: +1 for each
        #: operation it starts, mod 128, from 0 in every new program).
        self.operation_id = 0
        self._progress_done = -1
        self._motion: dict | None = None
        self.control = StandInControl(self)
        self.receive = StandInReceive(self)

    # ------------------------------------------------------------------ faults a test can inject

    def protective_stop(self) -> None:
        """The controller enters a protective stop: motion halts, the flag is set."""
        self._halt()
        self.protective_stopped = True

    def freeze(self) -> None:
        """The controller goes quiet but the link stays open: the state stops updating."""
        self._frozen_stamp = self.time_fn()
        self.streaming = False

    def drop_connection(self) -> None:
        """The link resets: both interfaces report disconnected until a command or
        ``reconnect()`` opens it again (with a new control program)."""
        self._halt()
        self.connected = False

    def restart_program(self) -> None:
        """The control program starts again with no link dropped and an installation whose
        TCP and payload equal the config's: only its operation count (from 0) and the lost
        RTDE watchdog tell."""
        self._halt()
        self.operation_id = 0
        self.watchdog_hz = None

    def kill_script(self) -> None:
        """The ur_rtde control script stops on the controller."""
        self._halt()
        self.program_running = False

    # ------------------------------------------------------------------ model

    def tcp_matrix(self) -> np.ndarray:
        """The TCP pose (4x4) at the current joints."""
        self.update()
        return self._kin.fk(self.q, self.tool)

    def update(self) -> None:
        """Advance the current motion to ``time_fn()``."""
        m = self._motion
        if m is None:
            return
        s = 1.0 if m["duration"] <= 0 else min(1.0, (self.time_fn() - m["t0"]) / m["duration"])
        if m["kind"] == "J":
            self.q = m["q0"] + s * (m["q1"] - m["q0"])
        else:
            p = m["p0"] + s * (m["p1"] - m["p0"])
            quat = quat_slerp(m["r0"], m["r1"], s)
            T = self._kin.pose_to_matrix(p, quat) @ np.linalg.inv(self.tool)
            q = self._kin.ik(T, q_near=self.q)
            if q is not None:
                self.q = np.asarray(q, dtype=float)
        if s >= 1.0:
            self._finish()

    def _finish(self) -> None:
        self._motion = None
        self._progress_done = -2 if self._progress_done == -1 else -1

    def _halt(self) -> None:
        if self._motion is not None:
            self.update()
            if self._motion is not None:
                self._finish()

    def progress(self) -> int:
        """ur_rtde's async progress: 0 while running, then -1 / -2 alternating per finished operation."""
        self.update()
        return 0 if self._motion is not None else self._progress_done

    def start_operation(self) -> None:
        """An asynchronous operation starts (a move or an asynchronous stop)."""
        self.operation_id = (self.operation_id + 1) % 128

    def start_linear(self, pose: list[float], speed: float) -> None:
        """Begin a straight-line TCP motion."""
        self._halt()
        self.start_operation()
        T0 = self.tcp_matrix()
        p0, r0 = self._kin.matrix_to_pose(T0)
        target = Pose.from_ur(pose)
        p1, r1 = target.xyz, target.q
        dist = float(np.linalg.norm(p1 - p0))
        self._motion = {
            "kind": "L",
            "t0": self.time_fn(),
            "duration": dist / max(speed, 1e-6),
            "p0": p0,
            "p1": p1,
            "r0": r0,
            "r1": r1,
        }

    def start_joints(self, q: list[float], speed: float) -> None:
        """Begin a joint-space motion."""
        self._halt()
        self.start_operation()
        q1 = np.asarray(q, dtype=float)
        span = float(np.max(np.abs(q1 - self.q)))
        self._motion = {
            "kind": "J",
            "t0": self.time_fn(),
            "duration": span / max(speed, 1e-6),
            "q0": self.q.copy(),
            "q1": q1,
        }

    def _need_link(self, name: str, *, command: bool = True) -> None:
        """A command on a dropped link does what ur_rtde's ``sendCommand`` does: it
        reconnects and uploads a new control program, which runs with the
        installation's TCP (the flange) and payload and no RTDE watchdog (recorded as
        ``"ur_rtde reconnect"``). Without ``allow_reconnect``, or for a read, it raises."""
        if self.connected:
            return
        if not (command and self.allow_reconnect):
            raise RuntimeError(f"RTDE: {name}: not connected to the robot")
        self.calls.append(("ur_rtde reconnect", (name,)))
        self.connected = self.program_running = True
        self.tool = np.eye(4)
        self.payload = None
        self.watchdog_hz = None
        self.operation_id = 0


class StandInAsyncStatus:
    """Stand-in for ``rtde_control.AsyncOperationStatus`` (the calls the adapter makes)."""

    def __init__(self, operation_id: int, running: bool) -> None:
        self._id, self._running = operation_id, running

    def operationId(self) -> int:  # noqa: N802 - ur_rtde's name
        """The id of the latest operation the program started (7 bits)."""
        return self._id

    def isAsyncOperationRunning(self) -> bool:  # noqa: N802 - ur_rtde's name
        """Whether an asynchronous operation runs."""
        return self._running


class StandInControl:
    """Stand-in for ``rtde_control.RTDEControlInterface`` (ur_rtde 1.6 names and parameters)."""

    def __init__(self, robot: StandInRobot) -> None:
        self._r = robot

    def _rec(self, name: str, *args: object) -> None:
        self._r.calls.append((name, args))

    def _can_move(self) -> bool:
        r = self._r
        return r.program_running and not r.protective_stopped and not r.emergency_stopped

    def moveL(
        self,
        pose: list[float],
        speed: float = 0.25,
        acceleration: float = 1.2,
        asynchronous: bool = False,
    ) -> bool:
        """Start (asynchronous=True) a linear move; the stand-in never blocks."""
        self._rec("moveL", pose, speed, acceleration, asynchronous)
        self._r._need_link("moveL")
        if not self._can_move():
            return False
        self._r.start_linear(list(pose), speed)
        return True

    def moveJ(
        self,
        q: list[float],
        speed: float = 1.05,
        acceleration: float = 1.4,
        asynchronous: bool = False,
    ) -> bool:
        """Start a joint move."""
        self._rec("moveJ", q, speed, acceleration, asynchronous)
        self._r._need_link("moveJ")
        if not self._can_move():
            return False
        self._r.start_joints(list(q), speed)
        return True

    def stopL(self, a: float = 10.0, asynchronous: bool = False) -> None:
        """Stop a linear move where the arm is."""
        self._rec("stopL", a, asynchronous)
        self._r._need_link("stopL")
        self._r._halt()
        if asynchronous:
            self._r.start_operation()

    def stopJ(self, a: float = 2.0, asynchronous: bool = False) -> None:
        """Stop a joint move where the arm is."""
        self._rec("stopJ", a, asynchronous)
        self._r._need_link("stopJ")
        self._r._halt()
        if asynchronous:
            self._r.start_operation()

    def getAsyncOperationProgress(self) -> int:
        """>= 0 while an async operation runs, < 0 (toggling -1/-2) when it has finished."""
        self._r._need_link("getAsyncOperationProgress", command=False)
        return self._r.progress()

    def getAsyncOperationProgressEx(self) -> StandInAsyncStatus:
        """The extended progress: the operation id and whether one runs (ur_rtde 1.6)."""
        self._r._need_link("getAsyncOperationProgressEx", command=False)
        return StandInAsyncStatus(self._r.operation_id, self._r.progress() >= 0)

    def zeroFtSensor(self) -> bool:
        """Take the current wrench as the sensor's zero."""
        self._rec("zeroFtSensor")
        self._r._need_link("zeroFtSensor")
        self._r.ft_offset = self._r.external_force.copy()
        return True

    def isProgramRunning(self) -> bool:
        """Whether the control script runs."""
        return self._r.connected and self._r.program_running

    def isConnected(self) -> bool:
        """Whether the RTDE link is up."""
        return self._r.connected

    def reconnect(self) -> bool:
        """Re-open the link (if the test allows it); motion is not resumed."""
        self._rec("reconnect")
        if self._r.allow_reconnect:
            self._r.connected = True
            self._r.program_running = True
        return self._r.connected

    def disconnect(self) -> None:
        """Close the link."""
        self._rec("disconnect")
        self._r.connected = False

    def setTcp(self, arg0: list[float]) -> bool:
        """Set the flange-to-TCP transform (a UR pose)."""
        self._rec("setTcp", arg0)
        self._r._need_link("setTcp")
        p = Pose.from_ur(arg0)
        self._r.tool = self._r._kin.pose_to_matrix(p.xyz, p.q)
        return True

    def setPayload(self, arg0: float, arg1: list[float]) -> bool:
        """Set the payload mass (kg) and centre of gravity."""
        self._rec("setPayload", arg0, arg1)
        self._r.payload = float(arg0)
        return True

    def setWatchdog(self, min_frequency: float = 10.0) -> bool:
        """Enable the robot-side RTDE watchdog."""
        self._rec("setWatchdog", min_frequency)
        self._r.watchdog_hz = float(min_frequency)
        return True

    def kickWatchdog(self) -> bool:
        """Kick the watchdog."""
        self._r._need_link("kickWatchdog")
        self._r.watchdog_kicks += 1
        return True

    def getInverseKinematicsHasSolution(
        self,
        x: list[float],
        qnear: list[float] = [],  # noqa: B006 - ur_rtde's own signature
        max_position_error: float = 1e-10,
        max_orientation_error: float = 1e-10,
    ) -> bool:
        """Whether the DH model has an IK solution for the TCP pose ``x``."""
        p = Pose.from_ur(x)
        T = self._r._kin.pose_to_matrix(p.xyz, p.q) @ np.linalg.inv(self._r.tool)
        return self._r._kin.ik(T, q_near=np.asarray(qnear) if qnear else None) is not None

    def stopScript(self) -> None:
        """Terminate the control script."""
        self._rec("stopScript")
        self._r.program_running = False

    def triggerProtectiveStop(self) -> bool:
        """Trigger a protective stop (as ur_rtde offers for testing)."""
        self._rec("triggerProtectiveStop")
        self._r.protective_stop()
        return True


class StandInReceive:
    """Stand-in for ``rtde_receive.RTDEReceiveInterface`` (ur_rtde 1.6 names)."""

    def __init__(self, robot: StandInRobot) -> None:
        self._r = robot

    def getActualTCPPose(self) -> list[float]:
        """The TCP as [x, y, z, rx, ry, rz]."""
        p, q = self._r._kin.matrix_to_pose(self._r.tcp_matrix())
        return Pose(tuple(p), tuple(q)).to_ur()

    def getActualTCPForce(self) -> list[float]:
        """The wrench at the TCP (base frame), less the last zero."""
        return [float(v) for v in self._r.external_force - self._r.ft_offset]

    def getActualQ(self) -> list[float]:
        """The joint angles."""
        self._r.update()
        return [float(v) for v in self._r.q]

    def getPayload(self) -> float:
        """The active payload mass (kg; 0 until set)."""
        return float(self._r.payload or 0.0)

    def getTimestamp(self) -> float:
        """The controller's time of the latest state (s); it stops while frozen."""
        return self._r.time_fn() if self._r.streaming else self._r._frozen_stamp

    def getSafetyMode(self) -> int:
        """1 normal, 3 protective stop, 7 robot emergency stop."""
        if self._r.emergency_stopped:
            return 7
        return 3 if self._r.protective_stopped else 1

    def getRobotMode(self) -> int:
        """7 = running."""
        return 7

    def isProtectiveStopped(self) -> bool:
        """Whether the robot is in a protective stop."""
        return self._r.protective_stopped

    def isEmergencyStopped(self) -> bool:
        """Whether the robot is emergency-stopped."""
        return self._r.emergency_stopped

    def isConnected(self) -> bool:
        """Whether the RTDE link is up."""
        return self._r.connected

    def reconnect(self) -> bool:
        """Re-open the link (if the test allows it)."""
        self._r.calls.append(("receive.reconnect", ()))
        if self._r.allow_reconnect:
            self._r.connected = True
        return self._r.connected

    def disconnect(self) -> None:
        """Close the link."""
        self._r.calls.append(("receive.disconnect", ()))
