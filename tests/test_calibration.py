"""Bring-up calibration: the pure rules of hardware.calibration, the touch-offs on the dry run,
and a scene's ``table_z``.

The emulator tests (tests/real/test_calibrate.py) run the same commands over the wire.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hardware.calibration import (
    FtNoise,
    false_alarms_per_hour,
    fire_probability,
    fit_table,
    ft_noise,
    pad_noise,
    propose_detector,
    propose_ft_guards,
    write_config,
)
from hardware.errors import HardwareInputError
from hardware.rig_config import load_rig_config
from hardware.touch import TouchArray, TouchParams

ROOT = Path(__file__).resolve().parents[1]


def test_the_false_alarm_rate_matches_the_detector_it_models() -> None:
    """Gaussian noise through the real detector fires as often as the integral says."""
    rng = np.random.default_rng(3)
    pads, samples, std = 400, 4000, 0.15
    for k, threshold in ((4.0, 0.45), (2.0, 0.4)):
        array = TouchArray(pads, TouchParams(k=k, threshold=threshold, window=30))
        fired = 0
        for i in range(samples):
            fire = array.update(rng.normal(0.0, std, pads))
            if i >= 30:
                fired += int(fire.sum())
        measured = fired / ((samples - 30) * pads)
        predicted = fire_probability(std, k=k, threshold=threshold, window=30)
        # 4000 x 400 samples: a few hundred firings at least, so 20 % is several sigma
        assert fired > 200
        assert measured == pytest.approx(predicted, rel=0.2), (k, threshold)


def test_the_proposed_threshold_is_the_least_that_meets_the_target() -> None:
    stds = [0.15] * 10
    common = {"k": 4.0, "window": 30, "rate_hz": 30.0}
    threshold, rate = propose_detector(stds, target=1.0, **common)
    assert rate <= 1.0
    assert false_alarms_per_hour(stds, threshold=threshold - 0.05, **common) > 1.0
    # noisier pads need a higher threshold; at the config's old 0.5 they alarm often
    assert propose_detector([0.3] * 10, target=1.0, **common)[0] > threshold
    assert false_alarms_per_hour(stds, threshold=0.5, **common) > 50


def test_pad_noise_ignores_missing_samples_and_rejects_too_few() -> None:
    p = np.array([[0.1, np.nan], [0.3, 1.0], [0.2, 3.0]])
    a, b = pad_noise(["a", "b"], p)
    assert (a.mean, a.samples) == (pytest.approx(0.2), 3)
    assert b.std == pytest.approx(math.sqrt(2.0)) and b.samples == 2
    with pytest.raises(ValueError, match="pad b"):
        pad_noise(["a", "b"], np.array([[0.1, np.nan], [0.2, 0.3]]))


def test_ft_noise_separates_noise_from_drift() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(2500) / 500.0
    sigma = np.array([1.2, 1.0, 0.8, 0.05, 0.04, 0.03])
    slope = np.array([0.1, -0.2, 0.0, 0.0, 0.0, 0.0])
    w = rng.normal(0.0, 1.0, (len(t), 6)) * sigma + np.outer(t, slope) + 3.0
    n = ft_noise(t, w)
    np.testing.assert_allclose(n.force_std, sigma[:3], rtol=0.05)
    np.testing.assert_allclose(n.torque_std, sigma[3:], rtol=0.05)
    se = sigma[:3] / (math.sqrt(len(t)) * t.std())  # the standard error of a fitted slope
    assert np.all(np.abs(np.array(n.drift_per_s) - slope[:3]) < 4 * se)
    with pytest.raises(ValueError, match="too few"):
        ft_noise(t[:5], w[:5])


def test_ft_guards_meet_the_false_alarm_target_per_guard_window() -> None:
    n = FtNoise((1.2, 1.2, 1.2), (0.05,) * 3, (0.0,) * 3, 1000, 5.0)
    g = propose_ft_guards(n, window_s=0.02, target=1.0)
    per_window = 1.0 * 0.02 / 3600.0
    lateral = math.exp(-(g["force_threshold"] ** 2) / (2 * 1.2**2))
    assert lateral <= per_window < math.exp(-((g["force_threshold"] - 0.5) ** 2) / (2 * 1.2**2))
    assert g["landing_threshold"] > g["force_threshold"]  # three axes of noise, not two
    # a quieter sensor allows a more sensitive guard
    quiet = propose_ft_guards(FtNoise((0.4,) * 3, (0.02,) * 3, (0.0,) * 3, 1000, 5.0))
    assert quiet["force_threshold"] < g["force_threshold"]
    # the guards' readings are 20 ms means: their noise, where measured, sets the guard
    averaged = replace(n, guard_force_std=(0.6, 0.6, 0.6))
    assert propose_ft_guards(averaged)["force_threshold"] < g["force_threshold"]


def test_the_guards_noise_is_that_of_20_ms_means() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(5000) / 500.0
    w = rng.normal(size=(5000, 6))  # white noise of 1 N at 500 Hz: 10 samples a window
    n = ft_noise(t, w)
    np.testing.assert_allclose(n.force_std, 1.0, rtol=0.05)
    np.testing.assert_allclose(n.guard_force_std, 1.0 / math.sqrt(10), rtol=0.1)


def test_fit_table_recovers_height_and_tilt() -> None:
    gx, gy = math.tan(math.radians(0.5)), 0.0
    pts = [
        (x, y, 0.012 + gx * x + gy * (y - 0.6))
        for x, y in ((-0.2, 0.4), (0.2, 0.4), (0.2, 0.8), (-0.2, 0.8))
    ]
    plane = fit_table(pts, (0.0, 0.6))
    assert plane.table_z == pytest.approx(0.012, abs=1e-9)
    assert plane.tilt_deg == pytest.approx(0.5, abs=1e-6)
    assert plane.residual < 1e-9
    with pytest.raises(ValueError, match="one line"):
        fit_table([(0, 0.4, 0), (0.1, 0.4, 0), (0.2, 0.4, 0)], (0.0, 0.6))


def test_write_config_keeps_comments_and_the_result_loads(tmp_path: Path) -> None:
    path = tmp_path / "rig.yaml"
    shutil.copy(ROOT / "configs" / "emulated.yaml", path)
    before = path.read_text()
    write_config(
        path,
        {
            "skin": {"detector.threshold": 0.75},
            "workspace": {"table_z": 0.0081},
            "ft": {"force_std": [1.2, 1.1, 1.0], "guards.force_threshold": 6.0},
        },
    )
    after = path.read_text()
    comments = [line.strip() for line in before.splitlines() if line.strip().startswith("#")]
    assert comments and all(c in after for c in comments)
    assert "# s without a datagram before the arm is stopped" in after  # an end-of-line comment
    cfg = load_rig_config(path)
    assert cfg.skin.detector.threshold == 0.75 and cfg.skin.detector.k == 5.0
    assert cfg.workspace.table_z == pytest.approx(0.0081)
    assert cfg.limits.table_z == pytest.approx(0.0081)  # the envelope moves with the table
    assert cfg.ft.force_std == (1.2, 1.1, 1.0) and cfg.ft.guards == {"force_threshold": 6.0}


def test_a_bad_ft_section_is_located(tmp_path: Path) -> None:
    path = tmp_path / "rig.yaml"
    text = (ROOT / "configs" / "emulated.yaml").read_text()
    path.write_text(text + "ft:\n  force_std: [1, 2]\n  guards: {force_treshold: 3}\n")
    with pytest.raises(HardwareInputError) as e:
        load_rig_config(path)
    msg = str(e.value)
    assert "ft.force_std must be a list of 3 numbers" in msg
    assert "did you mean 'force_threshold'" in msg


# --------------------------------------------------------------------------- table_z


def test_a_scene_table_z_raises_the_simulated_table_and_its_objects() -> None:
    pytest.importorskip("pybullet")
    from hardware.sim import Scene, SimRig
    from hardware.sim.scene import parse_scene

    scene = parse_scene("table_z: 0.012\nobjects: [{type: can, xy: [0.0, 0.6]}]\n", "t.yaml")
    assert scene.table_z == 0.012 and scene.to_dict()["table_z"] == 0.012
    low, high = SimRig(Scene.default()), SimRig(scene)
    try:
        z0 = low.object_poses()[0]["position"][2]
        z1 = high.object_poses()[0]["position"][2]
        assert z1 - z0 == pytest.approx(0.012, abs=5e-4)
        assert high.workspace.table_z == 0.0  # what the robot believes is unchanged
    finally:
        low.close()
        high.close()


def test_a_scene_table_z_out_of_range_is_located() -> None:
    from hardware.sim.scene import parse_scene

    with pytest.raises(HardwareInputError) as e:
        parse_scene("table_z: 0.2\nobjects: []\n", "t.yaml")
    assert (e.value.line, e.value.col) == (1, 10) and "table_z must be at most 0.05" in str(e.value)


# --------------------------------------------------------------------------- touch-offs


def _calibrate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bt_blind", "calibrate", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )


@pytest.mark.parametrize("table_z", [0.008, -0.015])
def test_calibrate_table_finds_a_misplaced_table_on_the_dry_run(
    tmp_path: Path, table_z: float
) -> None:
    pytest.importorskip("pybullet")
    scene = tmp_path / "scene.yaml"
    scene.write_text(f"table_z: {table_z}\nobjects: []\n")
    config = tmp_path / "rig.yaml"
    shutil.copy(ROOT / "configs" / "ur10e_airskin.yaml", config)
    p = _calibrate("table", str(config), "--dry-run", "--scene", str(scene), "--json", "--write")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout.splitlines()[-1])
    assert r["table_z"] == pytest.approx(table_z, abs=0.002)
    assert r["tilt_deg"] < 0.1 and len(r["points"]) == 4
    assert load_rig_config(config).workspace.table_z == pytest.approx(r["table_z"])
    assert "# The paper's setup" in config.read_text()


def test_calibrate_table_says_when_the_table_is_below_its_search(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    scene = tmp_path / "scene.yaml"
    scene.write_text("table_z: -0.04\nobjects: []\n")
    p = _calibrate(
        "table", "configs/ur10e_airskin.yaml", "--dry-run", "--scene", str(scene), "--points", "3"
    )
    assert p.returncode == 3, p.stderr
    assert "the table is lower than that" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["table", "configs/ur10e_airskin.yaml", "--points", "7"], "--points must be 3, 4 or 5"),
        (["skin", "configs/ur10e_airskin.yaml", "--seconds", "0"], "--seconds must be between"),
        (["table", "configs/ur10e_airskin.yaml", "--scene", "x.yaml"], "apply to --dry-run only"),
        (["ft", "nope.yaml"], "nope.yaml"),
    ],
)
def test_calibrate_usage_errors_exit_2(args: list[str], message: str) -> None:
    p = _calibrate(*args)
    assert p.returncode == 2 and message in p.stderr and "Traceback" not in p.stderr
