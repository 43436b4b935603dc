"""The paper's rig emulated at the wire, over one simulated world: ``bt-blind emulate``.

One process (not the client's: ur_rtde's constructors hold the GIL) serves, on
the addresses of a rig config (``configs/emulated.yaml``):

* the UR controller's RTDE and dashboard servers
  (:mod:`hardware.ur.controller_emulator`) over the simulated UR10e;
* the OnRobot Compute Box with the RG6 (:mod:`hardware.onrobot.sim_server`:
  pymodbus's own server, the manual's register map, one client at a time);
* the AIRSKIN controller: one UDP datagram per sample at the config's rate
  with the simulated pads' pressures, sent from the config's ``skin.sender``
  address (the receiver drops any other sender).

The simulation steps in real time; ur_rtde's control script moves the
simulated arm, and the Compute Box's grip commands move the simulated fingers
(:class:`SimFingers`): the real rig's drivers clear the table through the
wire (docs/real-robot.md, "Rehearsing on the emulator").

Fault commands, one per line on stdin: the controller's (``silent S``,
``reset``, ``estop``, ``protective``, ``release``, ``script stop``, ``remote
off|on``, ``speed F``: the speed slider, ``text LEVEL MESSAGE``: an RTDE text
message at UR's level), ``skin stop``, ``skin start``, ``gripper delay S`` (each Modbus
reply takes S seconds), ``state`` (the controller's modes, the arm's joints, the
active TCP offset and payload as JSON), ``truth`` (the simulation's ground truth as JSON) and
``quit``; the ground truth is printed when the emulator stops too. When stdin
ends, it serves on until SIGINT or SIGTERM.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

from hardware.airskin.udp import UdpSkinSender
from hardware.onrobot.sim_server import RGRegisterModel, RGSimServer
from hardware.rig_config import RigConfig
from hardware.ur.controller_emulator import ControllerEmulator, run_sim
from hardware.ur.sim_robot import SimRobot

__all__ = ["SimFingers", "SkinEmulator", "RigEmulator", "loopback_config"]


class SimFingers(RGRegisterModel):
    """The Compute Box's registers over the simulated RG6's fingers.

    A grip command moves the simulated jaws (target width between the
    fingertips, force); the width, busy and grip-detected bits are read back
    from the simulated gripper. Grip detection is the simulated gripper's own
    (both fingers on one body), not yet the RG6's force and width logic.
    """

    def __init__(self, rig: Any, lock: threading.Lock, model: str = "rg6") -> None:
        """Serve ``rig.gripper`` under ``lock`` (the rig's)."""
        super().__init__(model)
        self.rig = rig
        self.rig_lock = lock
        self.update()

    def start_jaws(self) -> None:
        """Move the simulated jaws to the target width between the fingertips."""
        with self.rig_lock:
            self.rig.gripper.move(self.width_at(self.target), self.force)
        self.busy = True  # until the simulated gripper's state says otherwise

    def stop_jaws(self) -> None:
        """Hold the simulated jaws where they are."""
        with self.rig_lock:
            self.rig.gripper.stop()

    def update(self, now: float | None = None) -> None:
        """Read the simulated jaws."""
        with self.rig_lock:
            st = self.rig.gripper.state()
        self.width = st.width + 2.0 * self.fingertip_offset
        self.busy = st.busy
        self.grip = st.grasp_detected


class SkinEmulator:
    """The AIRSKIN controller's datagrams at ``rate_hz``, from ``sender`` to ``host:port``."""

    def __init__(
        self, rig: Any, lock: threading.Lock, sender: str, host: str, port: int, rate_hz: float
    ) -> None:
        """Send from ``sender`` (the address the receiver accepts); ``lock`` guards the rig."""
        self.rig = rig
        self.lock = lock
        self.period = 1.0 / rate_hz
        self.sender = UdpSkinSender(host, port, bind=sender)
        self.sending = threading.Event()
        self.sending.set()

    def run(self, stop: threading.Event) -> None:
        """Send a sample each period until ``stop`` (none while paused)."""
        next_t = time.monotonic()
        while not stop.is_set():
            if self.sending.is_set():
                with self.lock:
                    pressures = [r.pressure for r in self.rig.skin.readings()]
                self.sender.send(pressures)
            next_t += self.period
            time.sleep(max(0.0, next_t - time.monotonic()))

    def close(self) -> None:
        """Close the socket."""
        self.sender.close()


class RigEmulator:
    """The three devices of a rig config, emulated over one simulated rig."""

    def __init__(
        self, config: RigConfig, rig: Any, *, version: tuple[int, int, int, int] | None = None
    ) -> None:
        """Bind every server to the config's addresses (OSError when one is taken).

        ``version``: the PolyScope version the controller reports (default 5.11).
        """
        self.config = config
        self.rig = rig
        self.stop = threading.Event()
        self.lock = threading.Lock()  # PyBullet is not thread-safe: one user of the rig at a time
        extra = {} if version is None else {"version": version}
        self.ur = ControllerEmulator(config.robot.ip, robot=SimRobot(rig, self.lock), **extra)
        g = config.gripper
        model = SimFingers(rig, self.lock, g.model)
        self.rg = RGSimServer(host=g.ip, port=g.port, unit=g.unit, model=model)
        sc = config.skin
        target = "127.0.0.1" if sc.host in ("0.0.0.0", "") else sc.host
        self.skin = SkinEmulator(
            rig, self.lock, sc.sender or "127.0.0.1", target, sc.port, sc.rate_hz
        )
        self._threads: list[threading.Thread] = []

    def start(self) -> None:
        """Start stepping the simulation and serving."""
        self.rg.start()
        self.ur.start()
        for fn, args in (
            (run_sim, (self.ur, self.rig, self.stop, self.lock)),
            (self.skin.run, (self.stop,)),
        ):
            t = threading.Thread(target=fn, args=args, daemon=True)
            t.start()
            self._threads.append(t)

    def close(self) -> None:
        """Stop everything."""
        self.stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        self.ur.close()
        self.rg.stop()
        self.skin.close()

    def truth(self) -> dict[str, Any]:
        """The simulation's ground truth: each object, where it is, whether it is in the basket."""
        with self.lock:
            info = self.rig.info()
        return {
            "objects_total": info.get("objects_total"),
            "objects_in_bin": info.get("objects_in_bin"),
            "objects": info.get("objects"),
        }

    def command(self, line: str) -> str:
        """Apply one stdin command; its answer."""
        words = line.split()
        if words == ["skin", "stop"]:
            self.skin.sending.clear()
            return "skin datagrams stopped"
        if words == ["skin", "start"]:
            self.skin.sending.set()
            return "skin datagrams resumed"
        if len(words) == 3 and words[:2] == ["gripper", "delay"]:
            self.rg.reply_delay = float(words[2])
            return f"gripper replies take {self.rg.reply_delay:g} s"
        if words == ["truth"]:
            return json.dumps(self.truth())
        if words == ["state"]:
            return json.dumps(self.ur.state.snapshot())
        return self.ur.fault(line)

    def describe(self) -> str:
        """Where each device listens."""
        c = self.config
        return (
            f"ready: UR controller at {c.robot.ip} (RTDE 30004, dashboard 29999, script 30002/30003); "
            f"RG6 Compute Box at {c.gripper.ip}:{self.rg.port} (unit {c.gripper.unit}); "
            f"AIRSKIN datagrams from {self.skin.sender.source} to "
            f"{self.skin.sender.addr[0]}:{self.skin.sender.addr[1]} at {c.skin.rate_hz:g} Hz"
        )


def serve(
    emulator: RigEmulator,
    commands: TextIO = sys.stdin,
    out: TextIO = sys.stdout,
    until: threading.Event | None = None,
) -> int:
    """Serve until ``quit`` on ``commands``, or after their end until SIGINT or SIGTERM
    (a KeyboardInterrupt; or ``until`` set); print the ground truth at the end.

    The end of stdin does not stop it, so it runs in the background or under a
    service manager (stdin from /dev/null) as well as in a terminal.
    """
    emulator.start()
    print(emulator.describe(), file=out, flush=True)
    try:
        quit_ = False
        for line in commands:
            line = line.strip()
            if not line:
                continue
            if line == "quit":
                quit_ = True
                break
            try:
                print(emulator.command(line), file=out, flush=True)
            except (ValueError, IndexError) as exc:
                print(f"error: {exc}", file=out, flush=True)
        if not quit_:
            print("stdin ended: serving until SIGINT or SIGTERM", file=out, flush=True)
            (until or threading.Event()).wait()
    except KeyboardInterrupt:
        pass  # SIGINT, or SIGTERM through the command line's handler: stop serving
    finally:
        truth = emulator.truth()
        emulator.close()
        print(f"truth: {json.dumps(truth)}", file=out, flush=True)
    return 0


def loopback_config(source: str | Path, dest_dir: str | Path) -> tuple[Path, str]:
    """A copy of the rig config ``source`` in ``dest_dir`` on a loopback address and ports
    of its own: the robot, the Compute Box and the skin's sender at one random
    127.x.y.z, the gripper and the skin on random unprivileged ports. Several
    emulated rigs (and their clients) then run side by side on one machine; the
    copy keeps the source's comments. Returns the copy's path and its address."""
    from hardware.calibration import write_config

    host = f"127.{random.randint(2, 250)}.{os.getpid() % 250 + 1}.{random.randint(2, 250)}"
    port = random.randint(20000, 40000)
    path = Path(dest_dir) / Path(source).name
    shutil.copyfile(source, path)
    write_config(
        path,
        {
            "robot": {"ip": host},
            "gripper": {"ip": host, "port": port + 1},
            "skin": {"port": port, "sender": host},
        },
    )
    return path, host
