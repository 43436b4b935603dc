"""``bt-blind emulate`` and ``bt-blind check-rig`` over real sockets: the three devices at the wire.

The emulator serves a copy of configs/emulated.yaml moved to a loopback address and ports
of this test's own, so tests can run side by side.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rtde_receive")
pytest.importorskip("pymodbus")

from tests.real.emulators import RigEmulator as _RigEmulator  # noqa: E402
from tests.real.emulators import emulated_config as _config  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

#: The emulated rigs run one at a time; each test waits for its turn in its setup.
# The rig slot is taken in setup, and the wait for it counts in the test's timeout: with one
# emulated rig at a time a test may queue behind the whole chain of the others' real-time
# runs (about 370 s here), so these tests get 900 s, not the suite's 300 s.
pytestmark = [pytest.mark.usefixtures("emulated_rig_slot"), pytest.mark.timeout(900)]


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
    emu = _RigEmulator(tmp_path)
    try:
        assert emu.host in emu.ready
        rc, report = _check_rig(emu.config)
        parts = report["parts"]
        assert rc == 0 and report["ok"], report
        assert parts["robot"]["robot_mode"] == 7 and parts["robot"]["safety_mode"] == 1
        assert len(parts["robot"]["q"]) == 6
        # the config's tool, set in a control program and read back: taken, and the
        # nominal kinematics put the TCP where the controller does
        robot = parts["robot"]
        assert robot["tcp_offset_set"] == pytest.approx(robot["tcp_offset_config"], abs=1e-5)
        assert robot["payload_set_kg"] == pytest.approx(robot["payload_config_kg"], abs=0.01)
        assert robot["fk_tcp_mm"] < 0.5 and robot["fk_tcp_limit_mm"] == 2.0
        assert emu.program_stops()[-1] == "Received stop script!"
        assert parts["gripper"]["width_m"] > 0.1 and not parts["gripper"]["busy"]
        assert len(parts["skin"]["pads"]) == 10
        assert parts["skin"]["rate_hz"] == pytest.approx(30.0, rel=0.25), parts["skin"]
        # Faults at the wire: the skin falls silent, the robot is emergency-stopped.
        for command in ("skin stop", "estop"):
            assert emu.say(command)
        time.sleep(0.3)
        rc, report = _check_rig(emu.config)
        assert rc == 3 and not report["parts"]["skin"]["ok"], report
        assert (
            "skin" in report["parts"]["skin"]["error"]
            or "datagram" in report["parts"]["skin"]["error"]
        )
        assert report["parts"]["robot"]["emergency_stop"] is True
    finally:
        truth = emu.close()
    assert truth["objects_total"] == 1 and truth["objects"][0]["type"] == "can"


def _run(
    config: Path,
    tree: str,
    log: Path,
    *extra: str,
    timeout: float = 150.0,
    session: bool = False,
) -> subprocess.Popen:
    """``bt-blind run TREE --rig real`` on the emulated rig; ``session``: in a process
    group of its own, as a terminal's foreground job (a Ctrl-C reaches the group)."""
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bt_blind",
            "run",
            tree,
            "--rig",
            "real",
            "--config",
            str(config),
            "--log",
            str(log),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        start_new_session=session,
    )


def _rig_time(log: Path) -> float:
    """The rig time of the last tick a running run's log holds (0 before its first tick)."""
    try:
        lines = log.read_text().splitlines()
    except FileNotFoundError:
        return 0.0
    for line in reversed(lines):
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # the line being written
        if row.get("type") == "tick":
            return float(row["t"])
    return 0.0


def _sweeping(p: subprocess.Popen, emu: _RigEmulator, log: Path) -> float:
    """Wait until the run is connected and sweeping: its own tick log past 5 s of rig time
    (the first descent) with the arm moving, however long the start takes (at most 90 s
    of wall time, a generous bound on the event). Returns the largest joint speed seen."""
    deadline = time.monotonic() + 90.0
    moving = 0.0
    while p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
        if _rig_time(log) >= 5.0:
            moving = float(np.max(np.abs(json.loads(emu.say("state"))["qd"])))
            if moving > 0.01:
                break
    return moving


def _comes_to_rest(emu: _RigEmulator, timeout: float = 20.0) -> bool:
    """Whether the emulated arm comes to rest (every joint under 0.01 rad/s), waiting at
    most ``timeout`` s of wall time: a generous bound on the event, not a claim on its time."""
    deadline = time.monotonic() + timeout
    while True:
        if np.max(np.abs(json.loads(emu.say("state"))["qd"])) < 0.01:
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.05)


def test_a_tree_runs_end_to_end_through_the_drivers(tmp_path: Path) -> None:
    """One descent and the F/T localization of the default can, through ur_rtde, pymodbus and UDP.

    The drivers are under test, not the sensors: the emulated rig runs the ideal profile, so
    the centre is checked against the pipeline's own error.
    """
    scene = tmp_path / "ideal.yaml"
    scene.write_text("profile: ideal\nobjects: [{type: can, xy: [0.0, 0.6]}]\n")
    # the whole tree, its last Retreat included: that joint move out of the slow zone was
    # refused in one run of about eight while the rig's plan and its safety check read
    # two robot states of one tick (they read one since)
    tree = ROOT / "trees" / "examples" / "localize_only.yaml"
    emu = _RigEmulator(tmp_path, "--scene", str(scene))
    truth: dict = {}
    try:
        log = tmp_path / "run.jsonl"
        p = _run(emu.config, str(tree), log, "--set", "pan_deg=0")
        out, err = p.communicate(timeout=150)
        events = [
            (round(e["t"], 2), e["kind"], e["message"])
            for line in log.read_text().splitlines()
            for e in json.loads(line).get("events", [])
        ]
        assert p.returncode == 0, (out, err, events[:4])
    finally:
        truth = emu.close()
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    versions = rows[0]["versions"]
    assert versions["ur-rtde"] and versions["pymodbus"]
    assert rows[0]["rig"]["rig"] == "real"
    found = [
        e["data"] for r in rows for e in r.get("events", []) if e["kind"] == "object_localized"
    ]
    assert found, "no centre estimate in the log"
    # Within the pipeline's own error for one probe pair, from where the can stood (in the
    # simulated rig 2.1 cm here). Not from where it ends: the probes push it on after
    # their contacts (by 1.2-1.5 cm through the drivers, where the controller's stopj
    # stops the probe; the estimate is of where the can was when touched).
    assert truth["objects"][0]["type"] == "can"
    assert np.hypot(*np.subtract(found[-1]["center"][:2], (0.0, 0.6))) < 0.03


def test_the_paper_tree_clears_the_default_can_through_the_drivers(tmp_path: Path) -> None:
    """The product's main job as a user with a robot runs it: ``clear_table --rig real`` on
    the default scene (the realistic sensors), through ur_rtde, pymodbus and UDP. The can
    ends in the basket, the run ends SUCCESS, and the controller saw one clean end of the
    program (no watchdog or protective stop). The controller's RTDE text messages, at each
    of UR's levels, come mid-run and the run takes them in its stream."""
    emu = _RigEmulator(tmp_path)
    log = tmp_path / "run.jsonl"
    try:
        p = _run(emu.config, "clear_table", log, "--json", "--viz", "none")
        assert _sweeping(p, emu, log) > 0.01, p.communicate()
        for level in (3, 2, 1, 0):  # info, warning, error, exception
            sent = emu.say(f"text {level} a controller message at level {level}")
            assert sent.endswith("sent to 2 RTDE client(s)"), sent  # receive and control
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, (out[-2000:], err[-3000:])
        result = json.loads(out.strip().splitlines()[-1])
        assert result["status"] == "SUCCESS", result
        stops = emu.program_stops()
    finally:
        truth = emu.close()
    assert truth["objects_in_bin"] == 1 == truth["objects_total"], truth
    assert stops == ["Received stop script!"], stops
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert rows[0]["rig"]["rig"] == "real" and rows[-1]["status"] == "SUCCESS"
    kinds = {e["kind"] for r in rows for e in r.get("events", [])}
    assert {"skin_contact", "ft_contact", "object_localized", "object_binned"} <= kinds


def test_the_emulator_serves_on_after_its_stdin_ends_and_stops_on_sigterm(tmp_path: Path) -> None:
    """Started as a service would start it (stdin from /dev/null): it keeps serving, and
    SIGTERM ends it cleanly (exit 0, the ground truth printed)."""
    config, _host = _config(tmp_path)
    proc = subprocess.Popen(
        [sys.executable, "-m", "bt_blind", "emulate", "--config", str(config)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        assert proc.stdout.readline().startswith("ready:")
        assert proc.stdout.readline().startswith("stdin ended: serving until SIGINT or SIGTERM")
        rc, report = _check_rig(config, "--only", "robot,gripper")
        assert rc == 0, report
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert out.startswith("truth: ") and "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()


def test_check_rig_names_why_a_robot_that_answers_cannot_run(tmp_path: Path) -> None:
    """Protective stop, emergency stop, remote control off, the speed slider below 100 %:
    each one a named miss and exit 3, though every device answers; 0 once released."""
    emu = _RigEmulator(tmp_path)
    try:
        rc, report = _check_rig(emu.config, "--only", "robot")
        assert rc == 0 and report["parts"]["robot"]["problems"] == [], report
        robot = report["parts"]["robot"]
        assert robot["remote_control"] is True and robot["polyscope"].startswith("5.11")
        for fault, words in (
            ("protective", "in a protective stop"),
            ("estop", "emergency-stopped"),
            ("remote off", "remote control is off"),
            ("speed 0.5", "the speed slider is at 50 %"),
        ):
            assert emu.say(fault)
            rc, report = _check_rig(emu.config, "--only", "robot")
            part = report["parts"]["robot"]
            assert rc == 3 and not report["ok"] and not part["ok"], (fault, report)
            assert any(words in p for p in part["problems"]), (fault, part["problems"])
            assert part["error"].startswith("not ready: ")
            for undo in ("release", "remote on", "speed 1"):
                emu.say(undo)
        rc, report = _check_rig(emu.config, "--only", "robot")
        assert rc == 0, report
    finally:
        emu.close()


def test_a_clean_run_ends_the_control_script_and_sigterm_stops_the_arm(tmp_path: Path) -> None:
    """A run that ends well ends its control program (no watchdog stop on the controller);
    SIGTERM mid-motion stops the arm through the host and ends the run (exit 130)."""
    emu = _RigEmulator(tmp_path)
    try:
        p = _run(emu.config, "examples/hello", tmp_path / "hello.jsonl", "--set", "pause=1")
        out, err = p.communicate(timeout=60)
        assert p.returncode == 0, (out, err)
        assert emu.program_stops() == ["Received stop script!"], emu.stderr.read_text()[-2000:]

        log = tmp_path / "run.jsonl"
        p = _run(emu.config, "clear_table", log)
        moving = _sweeping(p, emu, log)
        assert p.poll() is None and moving > 0.01, p.communicate()
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 130, (out, err)
        assert "INTERRUPTED: terminated (SIGTERM)" in out and "Traceback" not in err, (out, err)
        stops = emu.program_stops()
        assert stops == ["Received stop script!"] * 2, stops  # never the RTDE watchdog
        assert _comes_to_rest(emu)

        # Ctrl-C in a terminal reaches the whole foreground job: the command and the run
        # it supervises each get SIGINT (and the run its supervisor's SIGTERM): one stop.
        log = tmp_path / "ctrl-c.jsonl"
        p = _run(emu.config, "clear_table", log, session=True)
        moving = _sweeping(p, emu, log)
        assert p.poll() is None and moving > 0.01, p.communicate()
        os.killpg(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 130, (out, err)
        assert "INTERRUPTED" in out and "Traceback" not in err, (out, err)
        assert emu.program_stops() == ["Received stop script!"] * 3, emu.program_stops()
        assert _comes_to_rest(emu)
    finally:
        emu.close()


def test_a_run_that_crashes_is_a_fault_and_its_program_is_stopped(tmp_path: Path) -> None:
    """A native crash in a driver library (ur_rtde's own reconnect thread can take the
    process down with SIGSEGV after a link reset) cannot be caught in the process: the
    command runs the tree in a child and reports the child's death as a rig fault, exit
    3, with the controller's program stopped through its dashboard server."""
    emu = _RigEmulator(tmp_path)
    try:
        log = tmp_path / "run.jsonl"
        p = _run(emu.config, "clear_table", log, "--json", "--viz", "none")
        moving = _sweeping(p, emu, log)
        assert p.poll() is None and moving > 0.01, p.communicate()
        children = Path(f"/proc/{p.pid}/task/{p.pid}/children").read_text().split()
        assert len(children) == 1, children  # the run itself, under the command
        os.kill(int(children[0]), signal.SIGSEGV)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 3, (out, err)
        lines = [line for line in err.strip().splitlines() if line.startswith("bt-blind")]
        assert len(lines) == 1, err
        assert "rig fault: the run's process died of SIGSEGV" in lines[0], lines
        assert "stopped through its dashboard server" in lines[0], lines
        result = json.loads(out.strip().splitlines()[-1])
        assert result["status"] == "FAULT" and result["exit_code"] == 3, result
        assert emu.program_stops() == ["dashboard: stop"], emu.program_stops()
        assert _comes_to_rest(emu)
    finally:
        emu.close()


@pytest.mark.parametrize("how", ["frozen", "killed"])
def test_a_frozen_or_killed_controller_ends_the_run_with_exit_3(tmp_path: Path, how: str) -> None:
    """The emulator (controller, Compute Box and skin in one process) stops mid-sweep:
    SIGSTOP, a link that stays open and says nothing, or SIGKILL, connections reset.
    The run stops, exits 3 and names the device it saw fail, in one line; no call
    into the drivers holds it (measured: 3.0-3.1 s frozen, 1.1 s killed). The line says how
    the stop went: on a frozen controller neither the arm's stop nor the dashboard's answers."""
    emu = _RigEmulator(tmp_path)
    log = tmp_path / "run.jsonl"
    p = _run(emu.config, "clear_table", log)
    try:
        deadline = time.monotonic() + 90.0
        while _rig_time(log) < 5.0 and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert p.poll() is None, p.communicate()
        emu.proc.send_signal(signal.SIGSTOP if how == "frozen" else signal.SIGKILL)
        out, err = p.communicate(timeout=60)  # generous: the event, not its time
        assert p.returncode == 3, (out, err)
        lines = [line for line in err.strip().splitlines() if line.startswith("bt-blind")]
        assert len(lines) == 1 and "rig fault: " in lines[0], err
        assert any(d in lines[0] for d in ("gripper at", "arm:", "skin:")), lines[0]
        stopped = (
            "(the arm was stopped)",  # the stop went out before the link went
            "the program was stopped through the dashboard server)",
            "no stop could be sent: the controller does not answer; its RTDE watchdog stops",
        )
        assert any(s in lines[0] for s in stopped) and "Traceback" not in err, lines[0]
    finally:
        if p.poll() is None:
            p.kill()
        if how == "frozen":
            emu.proc.send_signal(signal.SIGCONT)
        emu.kill()


@pytest.mark.parametrize(
    ("fault", "device", "words"),
    [
        ("protective", "arm", "protective stop"),
        ("silent 5", "arm", "state is stale"),
        # the command path ("X not sent: lost the RTDE connection") or the cycle's health
        # check ("lost the RTDE connection (receive interface)") sees the reset first,
        # whichever runs first after it: both say this
        ("reset", "arm", "the link was reset (the controller restarted"),
        ("script stop", "arm", "control script"),
        ("script restart", "arm", "the control program restarted: its operation count is"),
        ("skin stop", "skin", "skin stream stopped"),
        ("gripper delay 1.5", "gripper at", "No response"),
    ],
)
def test_a_fault_mid_scan_stops_the_arm_and_exits_3(
    tmp_path: Path, fault: str, device: str, words: str
) -> None:
    emu = _RigEmulator(tmp_path)
    try:
        log = tmp_path / "run.jsonl"
        p = _run(emu.config, "clear_table", log, "--json", "--viz", "none")
        moving = _sweeping(p, emu, log)
        assert p.poll() is None, p.communicate()
        assert moving > 0.01  # the arm was moving when the fault came
        emu.say(fault)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 3, (out, err)
        lines = [line for line in err.strip().splitlines() if line.startswith("bt-blind")]
        assert len(lines) == 1 and "rig fault: " in lines[0] and "Traceback" not in err, err
        result = json.loads(out.strip().splitlines()[-1])  # --json: the result, on a fault too
        assert result["status"] == "FAULT" and result["exit_code"] == 3, result
        assert _comes_to_rest(emu)
        stops = emu.program_stops()
        if fault != "reset" or "died of" not in lines[0]:
            assert f"rig fault: {device}" in lines[0] and words in lines[0], err
            assert result["info"]["fault"]["device"] == device.split()[0], result
            assert result["info"]["fault"]["doing"], result  # the behaviour that ran
        if fault == "reset":
            # The rig sends nothing on a link it found down and never reconnects; ur_rtde
            # reconnects by itself (its receive thread, or a command under way when the
            # link broke) and may start a new program. Every program that ran was stopped
            # by the host (the dashboard's stop or stopScript), none by the watchdog; a
            # crash of ur_rtde's reconnect thread is a fault too (the supervisor's line).
            assert stops and stops[-1] in ("dashboard: stop", "Received stop script!"), stops
            assert not any("watchdog" in why for why in stops), stops
    finally:
        emu.close()


def test_an_older_polyscope_is_ready_and_named(tmp_path: Path) -> None:
    """A 5.9 controller has no get_inverse_kin_has_solution; the adapter does not need it
    (the config's kinematics answer reachability), so check-rig passes and names the version."""
    emu = _RigEmulator(tmp_path, "--polyscope", "5.9")
    try:
        rc, report = _check_rig(emu.config, "--only", "robot")
        assert rc == 0, report
        assert report["parts"]["robot"]["polyscope"].startswith("5.9")
    finally:
        emu.close()
