"""The rig config: the example loads, and every mistake comes back as path:line:col."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hardware.errors import HardwareInputError
from hardware.interfaces import rotation_matrix
from hardware.rig_config import RigConfigError, load_rig_config, parse_rig_config

EXAMPLE_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "ur10e_airskin.yaml"


def test_the_example_config_loads() -> None:
    c = load_rig_config(EXAMPLE_CONFIG)
    assert c.robot.ip == "192.168.1.10" and c.gripper.unit == 65 and c.gripper.model == "rg6"
    assert c.skin.transport == "udp" and len(c.skin.pads) == 10 and c.skin.rate_hz == 30
    assert c.limits.table_z == c.workspace.table_z
    assert c.workspace.basket_xy == (0.69, 0.30) and len(c.workspace.home_q) == 6
    # the paper's 10 cm is the floor of the whole-body descent, not a TCP clearance
    assert c.workspace.safety_clearance == pytest.approx(0.10)
    assert c.limits.tool_clearance < c.limits.arm_clearance < c.workspace.safety_clearance


def test_the_default_limits_are_the_shipped_config() -> None:
    # The simulation runs behind the shipped config's envelope when no config is given.
    from hardware.safety import SafetyLimits

    assert load_rig_config(EXAMPLE_CONFIG).limits == SafetyLimits()


def test_the_example_pads_are_the_simulated_skin() -> None:
    skin = pytest.importorskip("hardware.sim.skin")
    pads = load_rig_config(EXAMPLE_CONFIG).skin.pads
    assert [p.name for p in pads] == [p.name for p in skin.PADS]
    for a, b in zip(pads, skin.PADS, strict=True):
        assert a.link == b.link and np.allclose(a.offset, b.offset) and np.allclose(a.size, b.size)
        assert np.allclose(
            rotation_matrix(np.array(a.quat)), rotation_matrix(np.array(b.quat)), atol=1e-9
        )


def located(text: str) -> list[str]:
    with pytest.raises(HardwareInputError) as ei:
        parse_rig_config(text, "rig.yaml")
    return str(ei.value).splitlines()


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("port: 502\n", "port: 70000\n", "gripper.port must be in [1, 65535] (got 70000)"),
        ("unit: 65 ", "unit: sixty-five ", "gripper.unit must be an integer (got 'sixty-five')"),
        ("ip: 192.168.1.10", "ip: 300.1.1.1", "robot.ip must be an IP address or host name"),
        (
            "arm_clearance: 0.02 ",
            "arm_clearnce: 0.02 ",
            "unknown key 'arm_clearnce'; did you mean 'arm_clearance'?",
        ),
        ("link: wrist2", "link: wrist_2", "unknown link 'wrist_2'; did you mean 'wrist2'?"),
        ("size: [0.40, 0.15]}", "size: [0.40]}", "size must be a list of 2 numbers (got 1 items)"),
        ("model: rg6", "model: rg7", "gripper.model must be 'rg2' or 'rg6'"),
        ("max_width: 0.15 ", "max_width: 0.2 ", "gripper.max_width must be in [0.0, 0.16]"),
        ("transport: udp", "transport: can", "skin.transport must be 'udp'"),
        (
            "x: [-1.35, 1.35]",
            "x: [1.35, -1.35]",
            "lower bound 1.35 must be below the upper bound -1.35",
        ),
        (
            "xy: [0.69, 0.30]",
            "xy: [1.45, 0.30]",
            "basket drop point (1.450, 0.300, 0.450) is outside the workspace box",
        ),
        ("drop_z: 0.45", "drop_z: 0.005", "below the tool clearance"),
        (
            "scan_x: [-0.40, 0.40]",
            "scan_x: [-0.40, 1.40]",
            "workspace.scan_x [-0.4, 1.4] is not inside the safety box",
        ),
        (
            "home_q: [-1.5708, -1.9",
            "home_q: [0.0, -1.9",
            "workspace.home_q: the TCP at home_q",
        ),
        (
            "force_limit: 100.0",
            "force_limit: true",
            "safety.force_limit must be a number (got True)",
        ),
        ("window: 30}", "window: 1}", "skin.detector.window must be in [2, 10000]"),
    ],
)
def test_each_mistake_is_located(config_text: str, old: str, new: str, message: str) -> None:
    assert old in config_text, old
    text = config_text.replace(old, new, 1)
    lines = located(text)
    assert len(lines) == 1, lines
    expected_line = line_of(text, new.strip().split("\n")[0][:20])
    assert lines[0].startswith(f"rig.yaml:{expected_line}:"), lines
    assert message in lines[0], lines


def test_all_mistakes_come_in_one_error_in_file_order(config_text: str) -> None:
    text = (
        config_text.replace("port: 502\n", "port: 0\n")
        .replace("model: rg6", "model: x")
        .replace("force_limit: 100.0", "force_limit: 900")
    )
    with pytest.raises(RigConfigError) as ei:
        parse_rig_config(text, "rig.yaml")
    errs = ei.value.errors
    assert len(errs) == 3 and [e.line for e in errs] == sorted(e.line for e in errs)
    assert ei.value.line == errs[0].line and "gripper.port" in ei.value.message
    # The message alone carries the later mistakes too (the CLI prints location + message).
    assert "safety.force_limit" in ei.value.message


def test_missing_sections_and_keys(config_text: str) -> None:
    text = config_text.replace("  ip: 192.168.1.10", "  rtde_frequency2: 1")
    lines = located(text)
    assert any("robot: missing required key 'ip'" in s for s in lines)
    assert any("unknown key 'rtde_frequency2'" in s for s in lines)
    lines = located("robot: {ip: 1.2.3.4}\n")
    assert lines[0].startswith("rig.yaml:1:1:")
    assert "config: missing required keys 'gripper', 'skin', 'workspace', 'safety'" in lines[0]


def test_duplicate_pad_names_and_keys(config_text: str) -> None:
    text = config_text.replace("name: forearm_top", "name: forearm_bottom")
    assert any("pad name 'forearm_bottom' is used twice" in s for s in located(text))
    text = config_text.replace("  port: 502\n", "  port: 502\n  port: 503\n")
    assert any("key 'port' appears twice" in s for s in located(text))


def test_yaml_syntax_empty_and_missing_files(tmp_path: Path) -> None:
    assert located("robot: [1,\n")[0].startswith("rig.yaml:2:1: YAML syntax error")
    assert located("")[0] == "rig.yaml:1:1: the rig config is empty"
    assert "must be a mapping" in located("- 1\n- 2\n")[0]
    with pytest.raises(HardwareInputError, match="rig config file not found"):
        load_rig_config(tmp_path / "nope.yaml")


def test_yaml_tags_cannot_construct_objects() -> None:
    src = EXAMPLE_CONFIG.read_text().replace("ip: 192.168.1.10", "ip: !!python/name:os.system")
    lines = located(src)
    assert len(lines) == 1 and "robot.ip" not in lines[0], lines
    assert "cannot read this value: could not determine a constructor" in lines[0]
    assert lines[0].startswith(f"rig.yaml:{line_of(src, '!!python')}:")
