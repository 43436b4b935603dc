"""ur_rtde's own clients against the emulated UR controller, over real sockets on loopback.

The emulator runs in a process of its own (``python -m hardware.ur.controller_emulator``)
on a loopback address of its own, so tests can run side by side on ur_rtde's fixed ports.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest

rtde_receive = pytest.importorskip("rtde_receive")
dashboard_client = pytest.importorskip("dashboard_client")

from hardware.ur import rtde_wire as rw  # noqa: E402


class _Emulator:
    def __init__(self) -> None:
        self.host = f"127.{random.randint(2, 250)}.{os.getpid() % 250 + 1}.{random.randint(2, 250)}"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hardware.ur.controller_emulator", "--host", self.host],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if line.startswith("ready"):
                return
            if not line and self.proc.poll() is not None:
                break
        raise RuntimeError("the emulator did not start")

    def say(self, command: str) -> str:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def close(self) -> None:
        try:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.flush()
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()


@pytest.fixture
def emulator() -> Iterator[_Emulator]:
    emu = _Emulator()
    try:
        yield emu
    finally:
        emu.close()


def test_wire_tables_follow_the_rtde_guide() -> None:
    assert rw.output_type("actual_q") == "VECTOR6D"
    assert rw.output_type("robot_mode") == "INT32" and rw.output_type("runtime_state") == "UINT32"
    assert rw.output_type("output_int_register_47") == "INT32"
    assert rw.output_type("output_int_register_48") is None
    assert rw.output_type("output_bit_register_64") == "BOOL"
    assert rw.input_type("input_double_register_3") == "DOUBLE"
    assert rw.input_type("output_int_register_0") is None
    types = ["DOUBLE", "VECTOR6D", "INT32", "UINT64"]
    values = [1.5, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0), -7, 2**40]
    blob = rw.encode(types, values)
    assert len(blob) == 8 + 48 + 4 + 8
    assert rw.decode(types, blob) == [1.5, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0), -7, 2**40]
    assert rw.package(rw.Package.CONTROL_PACKAGE_START)[:3] == b"\x00\x03S"


def test_ur_rtde_receive_reads_the_simulated_arm(emulator: _Emulator) -> None:
    import json

    r = rtde_receive.RTDEReceiveInterface(emulator.host)
    try:
        assert r.isConnected()
        truth = json.loads(emulator.say("state"))
        assert np.allclose(r.getActualQ(), truth["q"], atol=1e-6)
        assert np.allclose(r.getActualTCPPose()[:3], truth["tcp_pose"][:3], atol=1e-3)
        assert r.getRobotMode() == 7 and r.getSafetyMode() == 1
        t0 = r.getTimestamp()
        time.sleep(0.3)
        assert r.getTimestamp() - t0 == pytest.approx(0.3, abs=0.15)
        # A silent link: the sockets stay open, the data stops. ur_rtde keeps calling it
        # connected and the timestamp freezes (the adapter must notice, not the client).
        assert emulator.say("silent 1.0").startswith("silent")
        time.sleep(0.2)
        frozen = r.getTimestamp()
        time.sleep(0.4)
        assert r.isConnected() and r.getTimestamp() == frozen
        time.sleep(1.0)
        assert r.getTimestamp() > frozen
        # An emergency stop: the controller reports it in the safety mode.
        emulator.say("estop")
        time.sleep(0.2)
        assert r.getSafetyMode() == 7
    finally:
        r.disconnect()


def test_ur_rtde_dashboard_client_talks_to_the_emulated_dashboard(emulator: _Emulator) -> None:
    d = dashboard_client.DashboardClient(emulator.host)
    d.connect()
    try:
        assert d.isConnected()
        assert "RUNNING" in d.robotmode()
        assert "NORMAL" in d.safetystatus()
        assert d.isInRemoteControl()
        assert "5.11" in d.polyscopeVersion()
        emulator.say("protective")
        assert "PROTECTIVE_STOP" in d.safetystatus()
        d.unlockProtectiveStop()
        assert "NORMAL" in d.safetystatus()
        emulator.say("remote off")
        assert not d.isInRemoteControl()
    finally:
        d.disconnect()
