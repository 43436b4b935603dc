"""One safety envelope on every rig: the shipped trees run inside the real robot's limits.

The simulation runs behind the shipped real-robot config's envelope by default; the
paper's trees succeed in the dry run with no command refused; a tree that commands a
motion outside the envelope is refused in the simulation exactly as in the dry run.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from envelope_fakes import DOWN, ENVELOPE, HOME, LATERAL, LIM, RecordingArm, at

from behaviours.legs import Leg, LegOutcome, LegRunner
from bt_blind.cli import main
from hardware.clock import SimClock
from hardware.interfaces import Pose
from hardware.safe_arm import SafeArm

pytest.importorskip("hardware.sim")

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "ur10e_airskin.yaml"


def run_json(capsys, *argv: str) -> tuple[int, dict, str]:
    rc = main([*argv, "--viz", "none", "--json"])
    out, err = capsys.readouterr()
    return rc, json.loads(out.strip().splitlines()[-1]), err


@pytest.mark.parametrize("tree", ["clear_table", "clear_table_plus", "baseline_ee_only"])
def test_the_shipped_trees_pass_the_real_robots_dry_run(capsys, tree: str) -> None:
    rc, result, _ = run_json(
        capsys, "run", tree, "--rig", "real", "--config", str(CONFIG), "--dry-run"
    )
    safety = result["info"]["safety"]
    assert rc == 0 and result["status"] == "SUCCESS", result["reason"]
    assert result["objects_in_bin"] == 1 == result["objects_total"]
    # No limit of the envelope is broken. A line the arm cannot follow (kind "path": out of
    # reach, a singularity) is refused here too since the envelope took over the arm's
    # rule; before, the arm refused it and this count did not see it. The plus tree's
    # fallbacks meet such lines and recover (the run must still succeed, above).
    broken = [v for v in safety["violations"] if v["kind"] != "path"]
    assert broken == [], broken
    assert safety["commands_checked"] > 20  # every motion went through the layer


def test_a_plain_sim_run_reports_its_envelope(capsys) -> None:
    rc, result, _ = run_json(capsys, "run", "clear_table")
    safety = result["info"]["safety"]
    assert rc == 0 and result["objects_in_bin"] == 1
    assert safety["enabled"] and safety["commands_refused"] == 0
    assert safety["commands_checked"] > 20
    # Behaviours said where they planned inside the envelope.
    assert result["events_by_kind"].get("envelope", 0) > 0


OUTSIDE = """\
tree: into_the_base
description: Move the tool over the robot's own base, where the envelope keeps it out.
root:
  sequence:
    memory: true
    children:
      - behaviour: MoveTo
        params: {x: 0.0, y: 0.45, z: 0.35, orientation: down, speed: 0.3}
      - behaviour: MoveTo
        params: {x: 0.0, y: 0.22, z: 0.35, orientation: down, speed: 0.3}
"""


@pytest.mark.parametrize(
    "rig", [("--rig", "sim"), ("--rig", "real", "--config", str(CONFIG), "--dry-run")]
)
def test_a_motion_outside_the_envelope_is_refused_on_every_rig(
    capsys, tmp_path: Path, rig: tuple[str, ...]
) -> None:
    tree = tmp_path / "into_the_base.yaml"
    tree.write_text(OUTSIDE)
    rc, result, _ = run_json(capsys, "run", str(tree), *rig)
    assert rc == 1 and result["status"] == "FAILURE"
    # the reason names the layer, the command and the limit
    assert "refused by the safety layer: move_linear" in result["reason"], result["reason"]
    assert "from the base's axis (the tool keeps 0.120 m away)" in result["reason"]
    safety = result["info"]["safety"]
    assert safety["commands_refused"] == 1
    assert safety["violations"][0]["kind"] == "base"
    assert safety["violations"][0]["target"] == pytest.approx([0.0, 0.22, 0.35])


def test_no_safety_is_loud_and_recorded(capsys, tmp_path: Path) -> None:
    tree = tmp_path / "into_the_base.yaml"
    tree.write_text(OUTSIDE)
    rc, result, err = run_json(capsys, "run", str(tree), "--no-safety")
    assert "warning: --no-safety" in err
    assert rc == 0 and result["info"]["safety"]["enabled"] is False


def test_a_config_gives_the_sim_its_limits(capsys, tmp_path: Path) -> None:
    slow = tmp_path / "slow.yaml"
    slow.write_text(CONFIG.read_text().replace("max_linear_speed: 0.50", "max_linear_speed: 0.20"))
    tree = tmp_path / "fast.yaml"
    tree.write_text(OUTSIDE.replace("y: 0.22", "y: 0.60"))
    rc, result, _ = run_json(capsys, "run", str(tree), "--config", str(slow))
    # MoveTo asks for 0.3 m/s; the behaviour plans inside the 0.2 m/s cap and says so
    assert rc == 0 and result["info"]["safety"]["commands_refused"] == 0
    assert result["events_by_kind"].get("envelope", 0) >= 1


def test_no_safety_is_for_the_sim_only(capsys) -> None:
    assert main(["run", "examples/hello", "--rig", "null", "--no-safety"]) == 2
    err = capsys.readouterr().err
    assert "--no-safety applies to --rig sim only" in err and "Traceback" not in err


# --------------------------------------------------------------------------- planning inside


def _runner(arm, legs, notes):

    arm.arrive_after = 1
    safe = SafeArm(arm, envelope=ENVELOPE)
    clock = SimClock()
    runner = LegRunner(safe, clock, legs, note=lambda m, **d: notes.append(m))
    return runner, safe, clock


def _run_all(runner, clock, limit: int = 200) -> str:
    for _ in range(limit):
        r = runner.poll()
        if r is not LegOutcome.RUNNING:
            return r
        clock.advance(0.02)
    return LegOutcome.RUNNING


def test_legs_above_the_caps_are_lowered_and_said() -> None:

    arm = RecordingArm()
    notes: list[str] = []
    q = HOME + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    runner, safe, clock = _runner(arm, [Leg(None, 2.0, 3.0, label="swing", joints=q)], notes)
    assert _run_all(runner, clock) is LegOutcome.DONE
    assert arm.sent == [("J", tuple(q), LIM.max_joint_speed, LIM.max_joint_accel)]
    assert notes == [
        "swing: joint speed 2 -> 1.05 rad/s, joint acceleration 3 -> 1.5 rad/s^2 "
        "(the envelope's caps)"
    ]
    assert safe.commands_refused == 0


@pytest.mark.parametrize(("z0", "z1"), [(0.4, 0.06), (0.06, 0.4)])
def test_a_line_through_the_slow_zone_is_split_at_its_edge(z0: float, z1: float) -> None:

    arm = at((0.0, 0.6, z0))
    notes: list[str] = []
    runner, safe, clock = _runner(arm, [Leg(Pose((0.0, 0.6, z1), DOWN), 0.3, 1.0)], notes)
    assert _run_all(runner, clock) is LegOutcome.DONE
    heights = [round(float(s[1].xyz[2]), 3) for s in arm.sent]
    speeds = [s[2] for s in arm.sent]
    edge = round(LIM.slow_zone_z + 0.005, 3)
    assert heights == [edge, z1]
    assert speeds == ([0.3, LIM.slow_speed] if z1 < z0 else [LIM.slow_speed, 0.3])
    assert safe.commands_refused == 0 and len(notes) == 1 and "slow zone" in notes[0]


def test_a_target_the_wrist_cannot_reach_is_raised_until_it_can() -> None:

    arm = at((0.0, 0.6, 0.2), LATERAL)
    notes: list[str] = []
    leg = Leg(Pose((0.0, 0.6, 0.07), LATERAL), 0.05, 0.5, label="approach")
    runner, safe, clock = _runner(arm, [leg], notes)
    assert _run_all(runner, clock) is LegOutcome.DONE
    z = float(arm.sent[-1][1].xyz[2])
    assert 0.07 < z < 0.12 and safe.commands_refused == 0
    assert any(n.startswith("approach: raised") for n in notes)


def test_a_guarded_search_ends_where_the_envelope_does() -> None:

    arm = at((0.0, 0.45, 0.3))
    notes: list[str] = []
    leg = Leg(Pose((0.0, 0.22, 0.3), DOWN), 0.08, 0.5, guard=lambda: False, label="scan")
    runner, safe, clock = _runner(arm, [leg], notes)
    assert _run_all(runner, clock) is LegOutcome.DONE
    y = float(arm.sent[-1][1].xyz[1])
    assert 0.22 < y < 0.40 and safe.commands_refused == 0
    assert "scan: ends after" in notes[0]
    # an unguarded move there is not shortened: the safety layer refuses it
    runner, safe, clock = _runner(arm, [Leg(Pose((0.0, 0.22, 0.3), DOWN), 0.08, 0.5)], [])
    assert _run_all(runner, clock) is LegOutcome.ERROR and safe.commands_refused == 1
    assert "refused by the safety layer" in runner.error


def test_the_speed_scale_slows_every_command_before_its_checks() -> None:
    arm = at((0.0, 0.6, 0.35))
    safe = SafeArm(arm, envelope=ENVELOPE)
    safe.speed_scale = 0.25
    safe.move_joints(arm.q, 0.8, 1.2)
    safe.move_linear(Pose(np.array([0.0, 0.6, 0.3]), np.array(DOWN)), 0.4, 1.0)
    assert [c[2:] for c in arm.sent] == [(0.2, 0.3), (0.1, 0.25)]
    assert safe.summary()["speed_scale"] == 0.25


@pytest.mark.parametrize(
    "rig", [("--rig", "sim"), ("--rig", "real", "--config", str(CONFIG), "--dry-run")]
)
def test_a_run_at_half_speed_takes_longer_and_says_so(
    capsys, tmp_path: Path, rig: tuple[str, ...]
) -> None:
    tree = tmp_path / "there.yaml"
    tree.write_text(OUTSIDE.replace("y: 0.22", "y: 0.60"))
    times = {}
    for scale in ("1", "0.5"):
        rc, result, _ = run_json(capsys, "run", str(tree), *rig, "--speed-scale", scale)
        assert rc == 0 and result["info"]["safety"]["speed_scale"] == float(scale)
        times[scale] = result["rig_time_s"]
    assert times["0.5"] > 1.5 * times["1"]


@pytest.mark.parametrize("scale", ["0", "1.5", "0.05"])
def test_a_speed_scale_out_of_range_is_a_usage_error(capsys, scale: str) -> None:
    assert main(["run", "examples/hello", "--rig", "sim", "--speed-scale", scale]) == 2
    assert "--speed-scale must be in [0.1, 1]" in capsys.readouterr().err


def test_a_line_the_arm_cannot_follow_is_refused_by_the_envelope_first() -> None:
    """The controller stops its program on a ``movel`` it cannot follow (a singularity, a
    line out of reach); the envelope refuses it first, by the rule the simulated arm moves
    by (hardware.line_path), so on every rig the tree sees a refusal it can recover from."""
    arm = RecordingArm()
    safe = SafeArm(arm, envelope=ENVELOPE)
    far = Pose(np.array([1.3, 1.2, 0.5]), np.array(DOWN))  # in the cell, out of the arm's reach
    cid = safe.move_linear(far, 0.1, 0.5)
    assert arm.sent == []  # nothing reached the arm
    m = safe.motion()
    assert m.command_id == cid and not m.moving
    assert "is unreachable (no IK solution" in m.error
    (v,) = safe.violations
    assert v.kind.value == "path"
