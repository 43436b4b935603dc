"""The real rig: UR10e + RG6 + AIRSKIN behind the safety layer, on the wall clock; and its dry run.

:func:`make_real_rig` is what the framework calls for ``--rig real``
(``bt_blind/rigs.py``)::

    make_real_rig(config_path, dry_run=False) -> Rig

* ``dry_run=False``: :meth:`RealRig.connect` opens the skin stream, the
  gripper and the robot (each with a bounded timeout; a failure closes what
  was opened and raises :class:`~hardware.interfaces.RigFault`), and returns
  a :class:`RealRig`.
* ``dry_run=True``: :class:`DryRunRig`, the simulated rig (``hardware.sim``)
  with the config's workspace, its arm behind a :class:`~hardware.safe_arm.SafeArm`
  with the *real* limits, so every pose a tree commands is checked exactly as
  on the robot, before any real motion. Nothing connects to any device.

:class:`RealRig` implements :class:`~hardware.interfaces.Rig`. Its
``advance(dt)`` kicks the robot-side RTDE watchdog, polls every driver (skin
frames through the touch detectors, gripper registers, arm and skin health,
the force guard) and then waits on the wall clock until the cycle's deadline.
Any fault (protective stop, lost connection, a stale skin stream, a tripped
gripper safety circuit, an unexpected exception in a driver) stops the arm
first and then raises RigFault (the CLI exits with code 3). A stop the RTDE
link cannot carry is sent as the dashboard server's ``stop``, never through a
reconnect (which would start a new control program). A host watchdog
thread stops the arm if the control loop stalls (no ``advance`` for
``watchdog.timeout`` s while the arm moves); the next ``advance`` raises.
Ctrl-C reaches the runner, which calls :meth:`RealRig.safe_stop`.
"""

from __future__ import annotations

import inspect
import threading
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from hardware.body import BodyModel
from hardware.clock import WallClock
from hardware.interfaces import Arm, Clock, ForceTorque, Gripper, RigFault, Skin, Workspace
from hardware.rig_config import RigConfig, load_rig_config
from hardware.safe_arm import SafeArm
from hardware.safety import Envelope, tool_matrix
from hardware.ur.dashboard import dashboard_stop

__all__ = ["RealRig", "DryRunRig", "make_real_rig", "envelope_for"]


#: How far (kg) the controller's payload may be from ``robot.payload`` before the rig stops:
#: the controller reports back the value it was given, so any larger gap is another payload.
PAYLOAD_TOLERANCE = 0.05
#: How a fault's stop reached the robot, said with the fault: the arm's own stop was
#: sent; or the RTDE link could not carry it and the dashboard server ended the program;
#: or neither answered, and the control program's RTDE watchdog (the config's
#: ``robot.watchdog_hz``) stops it.
STOPPED_BY_HOST = "the arm was stopped"
STOPPED_BY_DASHBOARD = (
    "the arm's stop could not be sent; the program was stopped through the dashboard server"
)
NOT_STOPPED_BY_HOST = (
    "no stop could be sent: the controller does not answer; its RTDE watchdog stops the program"
)
#: How long (s) the fault path waits for the dashboard server's ``stop`` when the RTDE
#: link cannot carry one (a frozen controller accepts the connection and never answers).
DASHBOARD_STOP_TIMEOUT = 1.0


def envelope_for(config: RigConfig) -> Envelope:
    """The safety envelope of a rig config: its limits over its tool, its pads and the gripper."""
    return Envelope(
        config.limits,
        tool=tool_matrix(config.robot.tcp_offset),
        body=BodyModel(config.skin.pads, max_width=config.gripper.max_width),
    )


#: Set once this process has opened ur_rtde's interfaces to a controller (see :func:`ur_opened`).
_UR_OPENED: list[bool] = []


def ur_opened() -> bool:
    """Whether this process opened ur_rtde's interfaces to a controller.

    ur_rtde's threads can take the process down as it ends after the link broke
    (a reconnect under way when the interpreter shuts down: SIGSEGV or SIGABRT,
    seen through the emulator's ``silent``), which would replace the run's exit
    code. The command line then ends with ``os._exit`` once it has reported.
    """
    return bool(_UR_OPENED)


def bounded(fn: Callable[[], Any], seconds: float) -> bool:
    """Call ``fn`` in a daemon thread and wait at most ``seconds`` for it; True if it
    returned (whatever it returned or raised), False if it was still running."""
    thread = threading.Thread(target=_quietly, args=(fn,), name="real-rig-bounded", daemon=True)
    thread.start()
    thread.join(seconds)
    return not thread.is_alive()


def _stop_and_wait(arm: Any, decel: float) -> None:
    """The fault path's stop: synchronous where the arm offers it (returns at rest)."""
    if "wait" in inspect.signature(arm.stop).parameters:
        arm.stop(decel, wait=True)
    else:  # an arm of the plain protocol: its stop is its own
        arm.stop(decel)


def _quietly(fn: Callable[[], Any]) -> None:
    try:
        fn()
    except Exception:  # noqa: BLE001 - on the way out; the caller only needs the bound
        pass


class RealRig:
    """The UR10e, RG6 and AIRSKIN as one :class:`~hardware.interfaces.Rig`, on a :class:`WallClock`.

    Built from already-connected drivers (tests pass stand-ins); use
    :meth:`connect` to open the real ones from a config. ``arm`` must also
    offer ``health()`` and ``kick()`` (as :class:`~hardware.ur.URArm` does);
    ``skin`` and ``gripper`` may offer ``poll()``, ``health()`` and ``close()``.
    """

    name = "real"
    #: Its clock is the wall's: a tick that waits holds the control loop (and the
    #: controller's watchdog), so behaviours plan off the tick loop here.
    realtime = True

    def __init__(
        self,
        config: RigConfig,
        *,
        arm: Any,
        ft: ForceTorque,
        gripper: Gripper,
        skin: Skin,
        clock: WallClock | None = None,
        on_close: Callable[[], None] | None = None,
        program_stop: Callable[[], str] | None = None,
    ) -> None:
        self.config = config
        self.clock = clock or WallClock()
        self.raw_arm = arm
        self.ft = ft
        self.gripper = gripper
        self.skin = skin
        self.workspace: Workspace = config.workspace
        self.arm: Arm = SafeArm(arm, envelope=envelope_for(config), ft=ft, clock=self.clock)
        self.faults: list[str] = []
        #: What each stop by ``program_stop`` gave (the dashboard's ``stop``), in words.
        self.program_stops: list[str] = []
        self.overruns = 0
        self.cycles = 0
        self._on_close = on_close
        self._program_stop = program_stop
        self._program_stop_sent = False
        self._stopped_how = STOPPED_BY_HOST  # how the last safe_stop stopped the arm
        self._deadline: float | None = None
        self._fault: str | None = None
        self._closed = False
        self._lock = threading.Lock()
        self._gripper_stopping = False
        self._last_cycle = self.clock.now()
        self._moving = False
        self._wd_stop = threading.Event()
        self._wd_thread = threading.Thread(
            target=self._watchdog, name="real-rig-watchdog", daemon=True
        )
        self._wd_thread.start()

    # ------------------------------------------------------------------ construction

    @classmethod
    def connect(cls, config: RigConfig, clock: WallClock | None = None) -> RealRig:
        """Open skin, gripper and robot from ``config``; RigFault (after closing what opened) on failure."""
        from hardware.airskin import AirskinSkin, UdpSkinReceiver
        from hardware.onrobot import RGGripper
        from hardware.ur import URArm, URForceTorque, connect_ur

        clock = clock or WallClock()
        opened: list[Callable[[], None]] = []

        def close_opened() -> None:
            for fn in reversed(opened):
                try:
                    fn()
                except Exception:  # closing on the way out must not mask the fault
                    pass

        try:
            sc = config.skin
            receiver = UdpSkinReceiver(sc.host, sc.port, len(sc.pads), sender=sc.sender)
            receiver.start()
            opened.append(receiver.close)
            gc = config.gripper
            gripper = RGGripper(
                gc.ip,
                gc.port,
                gc.unit,
                model=gc.model,
                timeout=gc.timeout,
                max_width=gc.max_width,
                max_force=gc.max_force,
                effective_width=gc.effective_width,
                tcp_offset=float(config.robot.tcp_offset[2]),
                empty_width=gc.empty_width,
                use_fingertip_offset=gc.use_fingertip_offset,
                clock=clock,
            )
            gripper.connect()
            opened.append(gripper.close)
            gripper.start_polling()  # its reads off the control loop: a slow box slows no cycle
            wait_until = clock.now() + max(1.0, 3.0 * sc.stale_timeout)
            while receiver.age() is None and clock.now() < wait_until:
                clock.sleep_until(clock.now() + 0.02)
            if receiver.age() is None:
                raise RigFault(
                    f"skin: no AIRSKIN datagram on udp {sc.host}:{sc.port} within "
                    f"{max(1.0, 3.0 * sc.stale_timeout):.1f} s (is the skin controller sending there?)"
                )
            rc = config.robot
            control, receive = connect_ur(
                rc.ip, frequency=rc.rtde_frequency, timeout=rc.connect_timeout
            )
            _UR_OPENED.append(True)
            arm: URArm | None = None
            ft: URForceTorque | None = None

            def disconnect() -> None:
                # End the control program first: otherwise every run, a clean one too,
                # ends on the controller as an RTDE watchdog stop. Every call bounded
                # (through the arm's serialized interface): a mute link must not hold
                # the process, and one that stopped answering is not asked again.
                if arm is None:  # the arm was never made: the raw interface, bounded
                    bounded(control.disconnect, 2.0)
                elif arm.control.dead is None:
                    try:  # refused, without a reconnect, on a link found down
                        arm.control.stopScript()
                    except RuntimeError:
                        pass
                    try:
                        arm.control.disconnect()
                    except RuntimeError:
                        pass
                if ft is not None:
                    ft.close()
                bounded(receive.disconnect, 0.5)

            opened.append(disconnect)
            arm = URArm(
                control,
                receive,
                clock=clock,
                tcp_offset=rc.tcp_offset,
                payload=rc.payload,
                watchdog_hz=rc.watchdog_hz,
                state_timeout=rc.state_timeout,
                tcp_tolerance=rc.tcp_tolerance,
                payload_tolerance=PAYLOAD_TOLERANCE,
            )
            ft = URForceTorque(receive, arm.control, rc.rtde_frequency)  # the arm's lock
            ft.start_sampling()  # every RTDE sample for the guards, not the tick's last
            skin = AirskinSkin(
                sc.pads,
                receiver,
                clock,
                arm.joint_positions,
                detector=sc.detector,
                stale_timeout=sc.stale_timeout,
            )
        except RigFault:
            close_opened()
            raise
        except Exception as exc:
            close_opened()
            raise RigFault(f"connecting the real rig failed: {type(exc).__name__}: {exc}") from exc
        return cls(
            config,
            arm=arm,
            ft=ft,
            gripper=gripper,
            skin=skin,
            clock=clock,
            on_close=disconnect,
            program_stop=lambda: dashboard_stop(rc.ip, DASHBOARD_STOP_TIMEOUT),
        )

    # ------------------------------------------------------------------ Rig protocol

    def advance(self, dt: float) -> None:
        """Poll every driver and the safety checks, then wait until this cycle's wall-clock deadline."""
        if self._closed:
            raise RigFault("the real rig is closed")
        now = self.clock.now()
        with self._lock:
            self._last_cycle = now
        self._trip_pending()
        begin = getattr(self.ft, "begin_cycle", None)
        if begin is not None:
            begin()  # the guards see every F/T sample since the last cycle began
        problem: str | None = None
        try:
            self._read_state()  # one robot state for the whole cycle
            for part in (self.skin, self.gripper):
                poll = getattr(part, "poll", None)
                if poll is not None:
                    poll()
            problem = self._device_problem()
            if problem is None:
                try:
                    self.raw_arm.kick()  # the robot-side RTDE watchdog
                    self.arm.poll()  # the force guard
                    self._moving = bool(self.arm.motion().moving)
                except RigFault as exc:  # named by its device, as the health checks are
                    said = str(exc)
                    raise RigFault(said if said.startswith("arm: ") else f"arm: {said}") from None
        except RigFault as exc:
            problem = str(exc)
        except Exception as exc:
            problem = f"unexpected {type(exc).__name__} in the rig: {exc}"
        if problem is not None:
            self._trip(problem)
        self.cycles += 1
        if self._deadline is None or self._deadline < now - dt:
            if self._deadline is not None:
                self.overruns += 1
            self._deadline = now
        self._deadline += dt
        self.clock.sleep_until(self._deadline)

    def _device_problem(self) -> str | None:
        """The first device that reports a problem, as ``"device: problem"``; None if none."""
        for part, what in ((self.raw_arm, "arm"), (self.skin, "skin"), (self.gripper, "gripper")):
            health = getattr(part, "health", None)
            problem = health() if health is not None else None
            if problem is not None:
                return f"{what}: {problem}"
        return None

    def check(self) -> None:
        """Raise the rig's fault now (after stopping the arm) if a device reports one.

        The runner asks when a tree has ended: a protective stop between two cycles
        makes the next command fail at once, and the tree may fail on that before the
        next ``advance`` would see the stop. The run then ends as the fault it is
        (exit 3), not as a tree failure.
        """
        self._trip_pending()
        try:
            self._read_state()  # anew: the stop came after this cycle's checks
            problem = self._device_problem()
        except RigFault as exc:
            problem = str(exc)
        if problem is not None:
            self._trip(problem)

    def _read_state(self) -> None:
        """Read the robot's state for a new cycle (its health is judged once per cycle)."""
        begin = getattr(self.raw_arm, "begin_cycle", None)
        if begin is not None:
            begin()

    def _trip_pending(self) -> None:
        """Raise the fault the host watchdog (or an earlier cycle) recorded, if any."""
        with self._lock:
            pending = self._fault
        if pending is not None:
            self._trip(pending)

    def _trip(self, message: str) -> None:
        """Stop everything, remember the fault, raise it (saying how the arm was stopped)."""
        self.safe_stop()
        with self._lock:
            self._fault = message
            if not self.faults or self.faults[-1] != message:
                self.faults.append(message)
            stopped = self._stopped_how
        raise RigFault(f"{message} ({stopped})", stopped=stopped)

    def safe_stop(self) -> None:
        """Stop the arm (and a moving gripper) now; never raises.

        The gripper's stop runs beside the arm's, on a thread of its own, so a link
        that does not answer costs one bound, not the sum of both (each is bounded:
        the arm's calls by the adapter, the gripper's by its Modbus timeout).
        """
        with self._lock:  # one gripper stop at a time: a second would queue behind a mute link
            gripper = None if self._gripper_stopping else threading.Thread(
                target=_quietly, args=(self._stop_gripper,), name="real-rig-gripper-stop",
                daemon=True,
            )  # fmt: skip
            self._gripper_stopping = True
        if gripper is not None:
            gripper.start()
        decel = self.config.limits.stop_decel
        try:
            _stop_and_wait(self.raw_arm, decel)
            how = STOPPED_BY_HOST
        except Exception:  # the link cannot carry it: never a reconnect (a new program)
            with self._lock:  # once: the program it ends does not start again by itself
                first = not self._program_stop_sent
                self._program_stop_sent = True
            if self._program_stop is not None and first:
                outcome = self._program_stop()
                with self._lock:
                    self.program_stops.append(outcome)
            with self._lock:
                sent = "stopped" in self.program_stops
            how = STOPPED_BY_DASHBOARD if sent else NOT_STOPPED_BY_HOST
        with self._lock:
            self._stopped_how = how
        if gripper is not None:
            gripper.join(self.config.gripper.timeout + 0.5)
        self._moving = False

    @property
    def stopped_how(self) -> str:
        """How the last :meth:`safe_stop` reached the robot, in words (see :data:`STOPPED_BY_HOST`)."""
        with self._lock:
            return self._stopped_how

    def _stop_gripper(self) -> None:
        try:
            if getattr(self.gripper, "dead", None) is None and self.gripper.state().busy:
                self.gripper.stop()
        finally:
            with self._lock:
                self._gripper_stopping = False

    def _watchdog(self) -> None:
        timeout = self.config.watchdog.timeout
        while not self._wd_stop.wait(timeout / 4.0):
            with self._lock:
                stalled = self.clock.now() - self._last_cycle
                moving = self._moving
            if moving and stalled > timeout:
                msg = f"watchdog: no control cycle for {stalled:.2f} s (limit {timeout:.2f} s)"
                with self._lock:  # recorded first: the next cycle raises even while this stops
                    if self._fault is None:
                        self._fault = msg
                self.safe_stop()

    def close(self) -> None:
        """Stop the arm, end the watchdog, close the skin, gripper and robot connections."""
        if self._closed:
            return
        self._wd_stop.set()
        self.safe_stop()
        self._closed = True
        self._wd_thread.join(timeout=0.2)  # a daemon: at most in a stop of its own, bounded
        for part in (self.skin, self.gripper):
            close = getattr(part, "close", None)
            if close is not None:
                try:
                    close()
                except Exception:
                    pass
        if self._on_close is not None:
            try:
                self._on_close()
            except Exception:
                pass

    def info(self) -> dict:
        """Facts for results: no object count on the real rig (nobody watches the table), safety log."""
        summary = self.arm.summary() if isinstance(self.arm, SafeArm) else {}
        return {
            "rig": "real",
            "objects_total": None,
            "objects_in_bin": None,
            "config": self.config.path,
            "robot_ip": self.config.robot.ip,
            "cycles": self.cycles,
            "overruns": self.overruns,
            "faults": list(self.faults),
            "safety": summary,
        }


class DryRunRig:
    """The simulated rig configured like the real one, every command checked against the real limits.

    Trees see the config's workspace (table height, scan area, basket, home
    pose), so they command the poses the real run would; the simulated arm
    sits behind a :class:`~hardware.safe_arm.SafeArm` with the config's envelope
    (its limits, its tool offset and its pads), as the real arm would.
    ``info()["safety"]`` lists every refusal and safety stop.
    """

    name = "dry-run"

    def __init__(self, config: RigConfig, sim_rig: Any) -> None:
        self.config = config
        self.sim = sim_rig
        self.clock: Clock = sim_rig.clock
        self.skin = sim_rig.skin
        self.ft = sim_rig.ft
        self.gripper = sim_rig.gripper
        self.arm = sim_rig.arm
        sim_ws = sim_rig.workspace
        self.workspace = replace(config.workspace)
        self.notes: list[str] = []
        if abs(sim_ws.table_z - config.workspace.table_z) > 0.005:
            self.notes.append(
                f"the config's table is at z = {config.workspace.table_z:.3f} m, the simulated one at "
                f"{sim_ws.table_z:.3f} m: contacts happen at the simulator's heights"
            )

    def advance(self, dt: float) -> None:
        """Step the simulation (its safety layer runs the force guard)."""
        self.sim.advance(dt)

    def safe_stop(self) -> None:
        """Stop the simulated actuators."""
        self.sim.safe_stop()

    def close(self) -> None:
        """Close the simulator."""
        self.sim.close()

    def truth(self) -> list[dict[str, Any]]:
        """The simulator's ground truth (for the record, as :meth:`SimRig.truth`)."""
        return self.sim.truth()

    def render(self, width: int = 480, height: int = 360) -> Any:
        """A picture of the simulated cell (as :meth:`SimRig.render`)."""
        return self.sim.render(width, height)

    def info(self) -> dict:
        """The simulator's facts plus the safety log of the dry run."""
        info = dict(self.sim.info())
        info.update(
            {
                "rig": "dry-run",
                "dry_run": True,
                "config": self.config.path,
                "notes": list(self.notes),
            }
        )
        return info


def make_real_rig(
    config_path: str | Path | RigConfig,
    dry_run: bool = False,
    *,
    scene: Any = None,
    gui: bool = False,
) -> Any:
    """The rig for ``--rig real``: a connected :class:`RealRig`, or with ``dry_run`` a :class:`DryRunRig`.

    Raises :class:`~hardware.errors.HardwareInputError` for a bad config (with
    ``path:line:col``) and :class:`~hardware.interfaces.RigFault` when a device
    cannot be reached. ``scene`` and ``gui`` apply to the dry run only. A
    :class:`~hardware.rig_config.RigConfig` already loaded (and maybe changed,
    as calibration changes its limits) may stand for the path.
    """
    config = config_path if isinstance(config_path, RigConfig) else load_rig_config(config_path)
    if dry_run:
        from hardware.sim import Scene, SimRig

        sim = SimRig(
            scene if scene is not None else Scene.default(), gui=gui, envelope=envelope_for(config)
        )
        return DryRunRig(config, sim)
    return RealRig.connect(config)
