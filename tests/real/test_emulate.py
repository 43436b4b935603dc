"""``bt-blind emulate`` and ``bt-blind check-rig`` over real sockets: the three devices at the wire.

The emulator serves a copy of configs/emulated.yaml moved to a loopback address and ports
of this test's own, so tests can run side by side.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rtde_receive")
pytest.importorskip("pymodbus")

ROOT = Path(__file__).resolve().parents[2]


def _config(tmp_path: Path) -> tuple[Path, str]:
    host = f"127.{random.randint(2, 250)}.{os.getpid() % 250 + 1}.{random.randint(2, 250)}"
    port = random.randint(20000, 40000)
    text = (ROOT / "configs" / "emulated.yaml").read_text()
    text = text.replace("127.0.0.42", host).replace("port: 50100", f"port: {port}")
    text = text.replace("port: 5020 ", f"port: {port + 1} ")
    path = tmp_path / "emulated.yaml"
    path.write_text(text)
    return path, host


def _check_rig(config: Path, *extra: str) -> tuple[int, dict]:
    p = subprocess.run(
        [sys.executable, "-m", "bt_blind", "check-rig", str(config), "--json", *extra],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    return p.returncode, json.loads(p.stdout.strip().splitlines()[-1])


def test_check_rig_reads_all_three_emulated_devices(tmp_path: Path) -> None:
    config, host = _config(tmp_path)
    emu = subprocess.Popen(
        [sys.executable, "-m", "bt_blind", "emulate", "--config", str(config)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=ROOT,
    )
    try:
        ready = emu.stdout.readline()
        assert ready.startswith("ready:") and host in ready, ready
        rc, report = _check_rig(config)
        parts = report["parts"]
        assert rc == 0 and report["ok"], report
        assert parts["robot"]["robot_mode"] == 7 and parts["robot"]["safety_mode"] == 1
        assert len(parts["robot"]["q"]) == 6
        assert parts["gripper"]["width_m"] > 0.1 and not parts["gripper"]["busy"]
        assert len(parts["skin"]["pads"]) == 10
        assert parts["skin"]["rate_hz"] == pytest.approx(30.0, rel=0.25), parts["skin"]
        # Faults at the wire: the skin falls silent, the robot is emergency-stopped.
        for command in ("skin stop", "estop"):
            emu.stdin.write(command + "\n")
            emu.stdin.flush()
            assert emu.stdout.readline().strip()
        time.sleep(0.3)
        rc, report = _check_rig(config)
        assert rc == 3 and not report["parts"]["skin"]["ok"], report
        assert (
            "skin" in report["parts"]["skin"]["error"]
            or "datagram" in report["parts"]["skin"]["error"]
        )
        assert report["parts"]["robot"]["emergency_stop"] is True
        emu.stdin.write("quit\n")
        emu.stdin.flush()
        out = emu.communicate(timeout=20)[0]
        truth = json.loads(out.split("truth: ", 1)[1])
        assert truth["objects_total"] == 1 and truth["objects"][0]["type"] == "can"
    finally:
        if emu.poll() is None:
            emu.kill()
