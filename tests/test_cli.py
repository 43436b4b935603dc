"""The bt-blind CLI: every exit code, --json output, validate/show/behaviours, Ctrl-C in a real process."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bt_blind.cli import SUBCOMMAND_MODULES, build_parser, main, parse_sets
from bt_blind.errors import UsageError
from bt_blind.rigs import sim_available

ROOT = Path(__file__).parent.parent


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def test_version(capsys):
    from bt_blind import __version__

    rc, out, _ = run(capsys, "--version")
    assert rc == 0 and out.strip() == f"bt-blind {__version__}"


def test_run_success_json_is_the_last_line(capsys):
    rc, out, _ = run(capsys, "run", "examples/hello", "--rig", "null", "--json", "--viz", "none")
    assert rc == 0
    j = last_json(out)
    assert j["status"] == "SUCCESS" and j["ticks"] == 26
    assert j["rig_time_s"] == pytest.approx(0.52)
    assert j["objects_total"] is None and j["objects_in_bin"] is None
    for key in ("wall_time_s", "real_time_factor", "reason", "events_count"):
        assert key in j


def test_run_failure_exits_1(capsys, tree_file):
    p = tree_file("root: {behaviour: Fail, params: {reason: nothing there}}\n")
    rc, out, _ = run(capsys, "run", str(p), "--rig", "null", "--viz", "none")
    assert rc == 1
    assert out.startswith("FAILURE: nothing there (1 ticks")


def test_run_timeout_exits_1(capsys, tree_file):
    p = tree_file("root: {behaviour: Running}\n")
    rc, out, _ = run(
        capsys, "run", str(p), "--rig", "null", "--max-time", "3", "--rate", "10", "--json"
    )
    assert rc == 1
    j = last_json(out)
    assert j["status"] == "TIMEOUT" and j["ticks"] == 30


def test_set_overrides_and_their_errors(capsys):
    rc, out, _ = run(capsys, "run", "examples/hello", "--rig", "null", "--set", "pause=1", "--json")
    assert rc == 0 and last_json(out)["rig_time_s"] == pytest.approx(1.02)
    rc, _, err = run(capsys, "run", "examples/hello", "--rig", "null", "--set", "pause=long")
    assert rc == 2
    assert "--set pause: param 'pause' (float): expected a number, got 'long'" in err
    assert "Traceback" not in err
    rc, _, err = run(capsys, "run", "examples/hello", "--rig", "null", "--set", "pause")
    assert rc == 2 and "--set expects KEY=VALUE, got 'pause'" in err


def test_invalid_tree_exits_2_with_located_errors(capsys, tree_file):
    p = tree_file("root:\n  sequence:\n    memory: maybe\n    children: [{behaviour: Wiat}]\n")
    rc, out, err = run(capsys, "run", str(p), "--rig", "null")
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert lines[0] == f"{p}:3:13: sequence 'memory': expected true or false, got str 'maybe'"
    assert lines[1] == f"{p}:4:28: unknown behaviour 'Wiat'; did you mean 'Wait'?"
    assert lines[-1] == "bt-blind: 2 errors"


def test_bad_arguments_exit_2(capsys, tree_file):
    rc, _, err = run(capsys, "run", "examples/hello", "--rate", "fast")
    assert rc == 2 and "--rate expects a number" in err
    rc, _, err = run(capsys, "run", "examples/hello", "--rig", "null", "--scene", "s.yaml")
    assert rc == 2 and "--scene applies to --rig sim" in err
    rc, _, err = run(capsys, "run", "examples/hello", "--rig", "null", "--dry-run")
    assert rc == 2 and "--dry-run applies to --rig real" in err
    rc, _, err = run(capsys, "run", "examples/hello", "--rig", "real")
    assert rc == 2 and "--rig real needs --config" in err
    rc, _, err = run(capsys, "run", "no/such/tree")
    assert rc == 2 and "no tree file 'no/such/tree'" in err
    rc, _, err = run(capsys, "frobnicate")
    assert rc == 2


def test_a_tree_needing_hardware_on_the_null_rig_exits_2(capsys):
    rc, _, err = run(capsys, "run", "clear_table", "--rig", "null")
    assert rc == 2
    assert "needs the rig's" in err and "the 'null' rig has none (try --rig sim)" in err


def test_hardware_fault_exits_3(capsys, monkeypatch):
    from hardware.interfaces import RigFault
    from hardware.null import NullRig

    class Faulty(NullRig):
        def advance(self, dt: float) -> None:
            raise RigFault("lost connection to the robot")

    monkeypatch.setattr("bt_blind.rigs.make_rig", lambda *a, **k: Faulty())
    rc, _, err = run(capsys, "run", "examples/hello", "--rig", "null")
    assert rc == 3
    assert (
        err.strip()
        == "bt-blind: error: rig fault: lost connection to the robot (the arm was stopped)"
    )


def test_validate_many(capsys, tree_file):
    bad = tree_file("root: {behaviour: Succeed, parms: {}}\n", "bad.yaml")
    rc, out, err = run(capsys, "validate", "examples/hello", "clear_table")
    assert rc == 0 and out.count("ok: ") == 2
    rc, out, err = run(capsys, "validate", "examples/hello", str(bad))
    assert rc == 2
    assert f"{bad}:1:28: unknown key 'parms' in a behaviour node; did you mean 'params'?" in err
    assert "1 of 2 trees have errors" in err


def test_show_unicode_ascii_and_dot(capsys):
    rc, out, _ = run(capsys, "show", "examples/hello")
    assert rc == 0
    assert out.splitlines()[0] == "hello  [sequence]  memory=True"
    assert "├── Wait  [Wait]  duration=0.5" in out
    rc, out, _ = run(capsys, "show", "examples/hello", "--format", "ascii")
    assert "|-- Wait  [Wait]  duration=0.5" in out
    rc, out, _ = run(capsys, "show", "examples/hello", "--format", "dot")
    assert out.startswith('digraph "hello" {') and "n0 -> n1;" in out


def test_behaviours_text_and_json(capsys):
    rc, out, _ = run(capsys, "behaviours")
    assert rc == 0
    assert "Wait - Stay RUNNING for a duration of rig time, then succeed." in out
    assert "    param  duration: float = 1.0  seconds of rig time to wait" in out
    rc, out, _ = run(capsys, "behaviours", "--json", "Wait")
    doc = json.loads(out)
    assert [b["name"] for b in doc["behaviours"]] == ["Wait"]
    rc, _, err = run(capsys, "behaviours", "Wiat")
    assert rc == 2 and "did you mean 'Wait'" in err


def test_parse_sets_and_plugin_list():
    assert parse_sets(["a=1", "b = x=y"]) == {"a": "1", "b": " x=y"}
    with pytest.raises(UsageError):
        parse_sets(["=1"])
    assert isinstance(SUBCOMMAND_MODULES, list)
    choices = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert {"run", "validate", "show", "behaviours", "schema"} <= set(choices)


def _interrupted_run(tree_file, preexec_fn=None) -> tuple[subprocess.Popen, str, str]:
    """Start ``bt-blind run`` of a tree that runs forever, send SIGINT once it started."""
    p = tree_file(
        "root:\n  sequence:\n    memory: true\n    children:\n"
        "      - {behaviour: Log, params: {message: started}}\n      - {behaviour: Running}\n"
    )
    args = ["run", str(p), "--rig", "null", "--max-time", "1e6", "--json", "--viz", "plain"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "bt_blind", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        preexec_fn=preexec_fn,
    )
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 60
        seen = ""
        while "started" not in seen and time.monotonic() < deadline:
            seen += proc.stdout.readline()
        assert "started" in seen
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc, out, err


def test_sigint_is_taken_even_when_started_ignored(tree_file):
    # A background job of a non-interactive shell starts with SIGINT ignored.
    proc, out, _err = _interrupted_run(
        tree_file, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)
    )
    assert proc.returncode == 130
    assert json.loads(out.strip().splitlines()[-1])["status"] == "INTERRUPTED"


def test_ctrl_c_in_a_real_process_stops_safely_and_exits_130(tree_file):
    proc, out, err = _interrupted_run(tree_file)
    assert proc.returncode == 130, err
    j = json.loads(out.strip().splitlines()[-1])
    assert j["status"] == "INTERRUPTED" and j["reason"] == "interrupted (Ctrl-C)"
    assert "Traceback" not in err


needs_sim = pytest.mark.skipif(not sim_available(), reason="the simulator is not installed")


@needs_sim
def test_sim_rig_with_objects_and_seed(capsys):
    rc, out, _ = run(
        capsys,
        "run",
        "examples/hello",
        "--object",
        "can:0.1,0.6",
        "--object",
        "block:-0.2,0.55,45",
        "--seed",
        "3",
        "--json",
        "--viz",
        "none",
    )
    assert rc == 0
    j = last_json(out)
    assert j["rig"] == "sim" and j["objects_total"] == 2 and j["objects_in_bin"] == 0
    assert j["info"]["seed"] == 3


@needs_sim
def test_sim_input_mistakes_exit_2_with_their_location(capsys, tree_file):
    rc, _, err = run(capsys, "run", "examples/hello", "--object", "cann:0,0.6")
    assert rc == 2 and err.startswith("bt-blind: error: --object") and "Traceback" not in err
    scene = tree_file("objects:\n  - {type: can, xy: [0, 0.6]}\nfriction: lots\n", "scene.yaml")
    rc, _, err = run(capsys, "run", "examples/hello", "--scene", str(scene))
    assert rc == 2 and f"{scene}:" in err and "Traceback" not in err
    # every mistake of the file, each on its own located line
    scene = tree_file("objects:\n  - {type: cann, xy: [0.1]}\nfriction: lots\n", "scene2.yaml")
    rc, _, err = run(capsys, "run", "examples/hello", "--scene", str(scene))
    lines = err.strip().splitlines()
    assert rc == 2 and "Traceback" not in err and len(lines) == 3, err
    assert lines[0].startswith(f"bt-blind: error: {scene}:2:12: unknown object type 'cann'")
    assert lines[1].startswith(f"{scene}:2:22: xy must be a list of two numbers")
    assert lines[2].startswith(f"{scene}:3:11: friction must be a number")


def test_trees_lists_the_bundled_trees_and_their_interfaces(capsys):
    rc, out, _ = run(capsys, "trees", "--json")
    assert rc == 0
    trees = {t["name"]: t for t in json.loads(out)["trees"]}
    loc = trees["localize"]
    assert loc["file"] == "localize.yaml" and "Alg. 1" in loc["description"]
    assert loc["params"]["scan_speed"] == {
        "type": "float",
        "default": 0.08,
        "doc": loc["params"]["scan_speed"]["doc"],
    }
    assert set(loc["in"]) == {"/footprint", "/min_z"}
    assert {"/center", "/grasp_z", "/approach"} <= set(loc["out"])
    assert "/p1" not in loc["in"] and "/p1" not in loc["out"]  # its own business
    rc, out, _ = run(capsys, "trees", "localize")
    assert rc == 0 and out.startswith("localize.yaml - ") and "in     /footprint: Footprint" in out
    rc, _, err = run(capsys, "trees", "localise")
    assert rc == 2 and "did you mean 'localize'" in err and "Traceback" not in err


def test_a_break_typo_is_refused_before_any_rig_starts(capsys) -> None:
    """Checked against the tree before the rig is made: the real rig's robot is never dialled."""
    config = Path(__file__).resolve().parents[1] / "configs" / "ur10e_airskin.yaml"
    code = main(
        ["run", "clear_table", "--rig", "real", "--config", str(config), "--break", "Locallize"]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "--break 'Locallize': no node of that name" in err and "did you mean 'Localize'" in err
    assert "robot" not in err.lower()  # no connection was attempted
