"""``bt-blind calibrate skin|ft|table`` against ``bt-blind emulate``: the bring-up over the wire.

The emulated rig's sensors are the simulation's realistic ones (pads 0.15 of noise, the
F/T 1.2 N and 0.05 N m per axis, docs/sim.md), and its table stands 8 mm higher than the
config says.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rtde_receive")
pytest.importorskip("pymodbus")

from hardware.rig_config import load_rig_config  # noqa: E402
from hardware.sim.fidelity import profile_defaults  # noqa: E402
from tests.real.emulators import ROOT, RigEmulator  # noqa: E402

#: The emulated rigs run one at a time; each test waits for its turn in its setup.
# The rig slot is taken in setup, and the wait for it counts in the test's timeout: with one
# emulated rig at a time a test may queue behind the whole chain of the others' real-time
# runs (about 370 s here), so these tests get 900 s, not the suite's 300 s.
pytestmark = [pytest.mark.usefixtures("emulated_rig_slot"), pytest.mark.timeout(900)]


def _calibrate(config: Path, *args: str) -> dict:
    p = subprocess.run(
        [sys.executable, "-m", "bt_blind", "calibrate", args[0], str(config), "--json", *args[1:]],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_calibration_measures_the_emulated_sensors_and_finds_the_table(tmp_path: Path) -> None:
    noise = profile_defaults("realistic")["noise"]
    scene = tmp_path / "scene.yaml"
    scene.write_text("table_z: 0.008\nobjects: []\n")
    emu = RigEmulator(tmp_path, "--scene", str(scene))
    try:
        skin = _calibrate(emu.config, "skin", "--seconds", "4", "--write")
        stds = [p["std"] for p in skin["pads"]]
        assert len(stds) == 10
        assert statistics.median(stds) == pytest.approx(noise["skin"], rel=0.2), stds
        assert all(abs(s / noise["skin"] - 1.0) < 0.35 for s in stds), stds
        assert skin["false_alarms_per_hour"] <= 1.0 < skin["detector"]["threshold"] * 10

        ft = _calibrate(emu.config, "ft", "--seconds", "3", "--write")
        for v in ft["force_std"]:
            assert v == pytest.approx(noise["ft"], rel=0.2), ft
        for v in ft["torque_std"]:
            assert v == pytest.approx(noise["ft_torque"], rel=0.2), ft
        assert ft["guards"]["force_threshold"] > 3 * noise["ft"]

        table = _calibrate(emu.config, "table", "--points", "3", "--write")
        assert table["table_z"] == pytest.approx(0.008, abs=0.002), table
        assert table["tilt_deg"] < 0.2
        assert not any("protective" in why for why in emu.program_stops())
    finally:
        emu.close()
    cfg = load_rig_config(emu.config)
    assert cfg.skin.detector.threshold == skin["detector"]["threshold"]
    assert cfg.ft.guards == ft["guards"]
    assert cfg.workspace.table_z == pytest.approx(table["table_z"])
    text = emu.config.read_text()
    assert "# The paper's rig emulated at the wire" in text
    assert "# s without a datagram before the arm is stopped" in text
