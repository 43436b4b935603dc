"""The real rig end to end on loopback stand-ins: pacing, safety, stop-then-fault, watchdog, dry run, check-rig.

The robot is the ur_rtde stand-in, the gripper a register model behind
pymodbus's Modbus TCP server, the skin a UDP sender: every byte stays on
127.0.0.1.
"""

from __future__ import annotations

import json
import math
import re
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hardware.airskin import AirskinSkin, UdpSkinReceiver, UdpSkinSender
from hardware.clock import WallClock
from hardware.interfaces import Pose, RigFault
from hardware.onrobot import RGGripper, RGSimServer
from hardware.real_rig import DryRunRig, RealRig, make_real_rig
from hardware.rig_config import load_rig_config
from hardware.safe_arm import SafeArm
from hardware.ur import URArm, URForceTorque
from hardware.ur.standin import StandInRobot

from .conftest import free_port


class SkippingClock(WallClock):
    """The wall clock, which a test can move ahead at once (a stalled control loop, seen by
    the host watchdog, without the test waiting on the wall clock for it)."""

    def __init__(self) -> None:
        super().__init__()
        self.offset = 0.0

    def now(self) -> float:
        return super().now() + self.offset

    def skip(self, seconds: float) -> None:
        """Let ``seconds`` pass on this clock at once."""
        self.offset += seconds


def wait_for(what, timeout: float = 20.0, poll: float = 0.02):
    """Poll ``what()`` until it returns something true (returned), or fail after ``timeout`` s:
    a generous bound on an event, never a claim about how long it took."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = what()
        if got:
            return got
        time.sleep(poll)
    raise AssertionError(f"not seen within {timeout:g} s: {what}")


class SkinStream:
    """Sends a resting 10-pad skin at 100 Hz from a thread until stopped."""

    def __init__(self, port: int) -> None:
        self.sender = UdpSkinSender("127.0.0.1", port)
        self.stop_event = threading.Event()
        self.press: int | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop_event.is_set():
            p = [0.0] * 10
            if self.press is not None:
                p[self.press] = 3.0
            self.sender.send(p)
            time.sleep(0.01)

    def stop(self) -> None:
        self.stop_event.set()
        self.thread.join(1.0)
        self.sender.close()


@pytest.fixture
def rig_env(rg_server: RGSimServer, loopback_config) -> Iterator[dict]:
    """A RealRig over stand-ins: robot (stand-in), gripper (Modbus TCP), skin (UDP)."""
    skin_port = free_port(socket.SOCK_DGRAM)
    cfg_path = loopback_config(gripper_port=rg_server.port, skin_port=skin_port)
    cfg_path.write_text(  # a generous host watchdog: the watchdog test moves the clock ahead
        cfg_path.read_text().replace(
            "timeout: 0.5                  # s: the longest", "timeout: 2.0  # s: the longest"
        )
    )
    config = load_rig_config(cfg_path)
    clock = SkippingClock()
    robot = StandInRobot()
    arm = URArm(
        robot.control,
        robot.receive,
        clock=clock,
        tcp_offset=config.robot.tcp_offset,
        watchdog_hz=10,
        state_timeout=config.robot.state_timeout,
        tcp_tolerance=config.robot.tcp_tolerance,
    )
    ft = URForceTorque(robot.receive, robot.control)
    gripper = RGGripper("127.0.0.1", rg_server.port, clock=clock, timeout=1.0)
    gripper.connect()
    rx = UdpSkinReceiver("127.0.0.1", skin_port, 10)
    rx.start()
    stream = SkinStream(skin_port)
    skin = AirskinSkin(
        config.skin.pads,
        rx,
        clock,
        arm.joint_positions,
        detector=config.skin.detector,
        stale_timeout=1.0,  # generous on a loaded machine; the stale test waits it out
    )
    time.sleep(0.05)
    dashboard: list[str] = []  # the program stops sent (by the dashboard server, on a robot)

    def program_stop() -> str:
        dashboard.append("stop")
        robot.kill_script()
        return "stopped"

    rig = RealRig(
        config,
        arm=arm,
        ft=ft,
        gripper=gripper,
        skin=skin,
        clock=clock,
        program_stop=program_stop,
    )
    env = {
        "dashboard": dashboard,
        "rig": rig,
        "robot": robot,
        "stream": stream,
        "server": rg_server,
        "config": config,
        "path": cfg_path,
        "clock": clock,
    }
    yield env
    stream.stop()
    rig.close()


def names(robot: StandInRobot) -> list[str]:
    return [c[0] for c in robot.calls]


class _RecordingClock(WallClock):
    """A clock that moves only when the rig sleeps (to the deadline it sleeps until), or when
    a test moves it; it records every deadline. Each sleep also lets 20 ms of wall time
    pass, so the skin's datagrams come in meanwhile."""

    def __init__(self, t0: float) -> None:
        super().__init__()
        self.t = t0
        self.deadlines: list[float] = []

    def now(self) -> float:
        return self.t

    def sleep_until(self, t: float) -> None:
        self.deadlines.append(t)
        self.t = max(self.t, t)
        time.sleep(0.02)


def test_advance_paces_on_deadlines_kicks_the_watchdog_and_rebases_after_an_overrun(
    rig_env: dict,
) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    rig.clock = clock = _RecordingClock(rig.clock.now())
    rig._deadline = None
    for _ in range(10):
        rig.advance(0.02)
    # one deadline per cycle, 20 ms apart: the loop is paced by deadlines, not by sleeps
    steps = np.diff(clock.deadlines)
    assert len(clock.deadlines) == 10 and np.allclose(steps, 0.02)
    assert clock.now() >= clock.deadlines[-1] and rig.overruns == 0
    assert rig.cycles == 10 and robot.watchdog_kicks == 10
    assert rig.skin.samples > 0 and rig.gripper.state().width == pytest.approx(0.16)
    # a cycle that overran its period: the next deadline is one period from now, not
    # a burst of cycles to catch up
    clock.t += 0.1
    rig.advance(0.02)
    assert rig.overruns == 1 and clock.deadlines[-1] == pytest.approx(clock.t)
    assert clock.deadlines[-1] - clock.deadlines[-2] == pytest.approx(0.12)


def test_the_rig_parts_work_through_the_protocols(rig_env: dict) -> None:
    rig = rig_env["rig"]
    assert isinstance(rig.arm, SafeArm) and rig.workspace == rig_env["config"].workspace
    p = rig.arm.tcp_pose()
    rig.arm.move_linear(p.with_position(p.xyz + [0.0, 0.0, 0.03]), 0.2, 1.0)
    for _ in range(30):
        rig.advance(0.02)
        if not rig.arm.motion().moving:
            break
    st = rig.arm.motion()
    assert not st.moving and st.error is None
    rig_env["stream"].press = 5
    for _ in range(5):
        rig.advance(0.02)
    assert rig.skin.contacts() == ["forearm_bottom"]
    rig.gripper.move(0.0, 30.0)
    for _ in range(40):
        rig.advance(0.02)
        if not rig.gripper.state().busy:
            break
    assert rig.gripper.state().grasp_detected  # the 8 cm object of the register model


def test_a_bad_command_never_reaches_the_robot(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    p = rig.arm.tcp_pose()
    rig.arm.move_linear(p.with_position((p.xyz[0], p.xyz[1], 0.005)), 0.05, 1.0)
    assert "moveL" not in names(robot)
    assert "below the tool clearance" in rig.arm.motion().error
    assert rig.info()["safety"]["commands_refused"] == 1


def test_protective_stop_stops_the_arm_then_faults(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    p = rig.arm.tcp_pose()
    rig.arm.move_linear(p.with_position(p.xyz + [0.1, 0.0, 0.0]), 0.1, 1.0)
    rig.advance(0.02)
    robot.protective_stop()
    with pytest.raises(
        RigFault, match=r"arm: the robot is in a protective stop.*\(the arm was stopped\)"
    ):
        rig.advance(0.02)
    assert names(robot)[-1] == "stopL"
    assert robot.calls[-1][1][1] is False  # the fault's stop is synchronous: it returns at rest
    with pytest.raises(RigFault):  # the fault sticks
        rig.advance(0.02)
    assert "protective stop" in rig.info()["faults"][0]


def test_a_protective_stop_that_fails_the_tree_ends_the_run_as_a_fault(rig_env: dict) -> None:
    """The stop comes between two cycles: the tree's next move is refused at once and the
    tree fails before an ``advance`` sees the stop. The run still ends as the fault."""
    from py_trees.common import Status

    from bt_blind.behaviour import BlindBehaviour
    from bt_blind.errors import HardwareError
    from bt_blind.loader import load_tree_text
    from bt_blind.registry import Registry
    from bt_blind.runner import Runner

    class MoveOnce(BlindBehaviour):
        """Send one joint move and judge it in the same tick (fails on a refused move)."""

        NAME = "MoveOnce"
        NEEDS = ("arm",)

        def update(self) -> Status:
            arm = self.rig.arm
            arm.move_joints(arm.joint_positions(), 0.1, 0.5)
            return Status.FAILURE if arm.motion().error else Status.SUCCESS

    rig, robot = rig_env["rig"], rig_env["robot"]
    cycle = rig.advance

    def advance(dt: float) -> None:
        cycle(dt)
        robot.protective_stop()  # after this cycle's checks, before the tick

    rig.advance = advance
    tree = load_tree_text("root: {behaviour: MoveOnce}\n", registry=Registry([MoveOnce]))
    with pytest.raises(HardwareError, match="arm: the robot is in a protective stop") as ei:
        Runner(tree, rig, max_time=5.0).run()
    assert ei.value.exit_code == 3
    assert names(robot)[-1] in ("stopL", "stopJ")


def test_a_frozen_robot_state_stops_the_arm_then_faults(rig_env: dict) -> None:
    """The link stays open but the controller says nothing new: the RTDE timestamp stops.
    Past ``robot.state_timeout`` (on the rig's clock) the arm is stopped and the rig faults."""
    rig, robot = rig_env["rig"], rig_env["robot"]
    p = rig.arm.tcp_pose()
    rig.arm.move_linear(p.with_position(p.xyz + [0.1, 0.0, 0.0]), 0.1, 1.0)
    rig.advance(0.02)
    robot.freeze()
    rig.advance(0.02)  # the last state seen: not stale yet
    limit = rig.config.robot.state_timeout
    rig_env["clock"].skip(limit + 0.05)
    with pytest.raises(RigFault, match=r"arm: the robot's state is stale: .* \(limit 0\.10 s"):
        rig.advance(0.02)
    assert names(robot)[-1] == "stopL"


def test_a_controller_tcp_that_is_not_the_configs_stops_the_arm(rig_env: dict) -> None:
    """A program that restarted with another TCP (here: none, the flange): the controller's
    TCP then disagrees with the FK of its joints and the config's tool by 21.5 cm."""
    rig, robot = rig_env["rig"], rig_env["robot"]
    rig.advance(0.02)
    robot.tool = np.eye(4)  # the installation's TCP: the flange
    with pytest.raises(RigFault, match=r"arm: the controller's TCP is 215\.0 mm from where"):
        rig.advance(0.02)
    assert names(robot)[-1] == "stopL"


def test_a_lost_link_stops_the_program_by_the_dashboard_never_by_a_reconnect(
    rig_env: dict,
) -> None:
    """A command on a dropped link would make ur_rtde reconnect and upload a new control
    program (the installation's TCP and payload, no watchdog): the rig sends none, and
    stops the program through the dashboard server instead."""
    rig, robot = rig_env["rig"], rig_env["robot"]
    p = rig.arm.tcp_pose()
    rig.arm.move_linear(p.with_position(p.xyz + [0.1, 0.0, 0.0]), 0.1, 1.0)
    rig.advance(0.02)
    n_calls = len(robot.calls)
    robot.drop_connection()
    with pytest.raises(
        RigFault,
        match=r"lost the RTDE connection.*\(the arm's stop could not be sent; the program was "
        r"stopped through the dashboard server\)$",
    ):
        rig.advance(0.02)
    for _ in range(3):  # the next cycles and the rig's own stop send nothing either
        with pytest.raises(RigFault):
            rig.advance(0.02)
    rig.safe_stop()
    assert robot.calls[n_calls:] == [] and robot.connected is False
    assert rig_env["dashboard"] and rig.program_stops[0] == "stopped"
    rig.close()  # closing sends nothing on the dropped link either
    assert robot.calls[n_calls:] == [] and robot.connected is False


def test_a_stale_skin_stream_stops_the_arm(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    rig.advance(0.02)
    rig_env["stream"].stop()

    def faulted() -> str | None:
        try:
            rig.advance(0.02)
        except RigFault as e:
            return str(e)
        return None

    assert re.search(r"skin: skin data is .* old", wait_for(faulted))
    assert names(robot)[-1] == "stopL"


def test_a_tripped_gripper_safety_circuit_stops_the_arm(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    rig_env["server"].model.trigger_safety()
    with pytest.raises(RigFault, match="gripper: gripper: safety circuit 1 triggered"):
        rig.advance(0.02)
    assert names(robot)[-1] == "stopL"


def test_an_exception_in_a_driver_stops_the_arm(rig_env: dict, monkeypatch) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]

    def broken() -> None:
        raise ValueError("boom")

    monkeypatch.setattr(rig.skin, "poll", broken)
    with pytest.raises(RigFault, match="unexpected ValueError in the rig: boom"):
        rig.advance(0.02)
    assert names(robot)[-1] == "stopL"


def test_force_above_the_limit_stops_without_faulting(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    p = rig.arm.tcp_pose()
    rig.arm.move_linear(p.with_position(p.xyz + [0.1, 0.0, 0.0]), 0.05, 1.0)
    rig.advance(0.02)
    robot.external_force[0] = -120.0  # something pushes back against the motion
    rig.advance(0.02)
    assert names(robot)[-1] == "stopL"
    assert "wrist force 120.0 N above the limit 100.0 N" in rig.arm.motion().error


def test_the_host_watchdog_stops_a_stalled_loop(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    p = rig.arm.tcp_pose()
    rig.arm.move_linear(p.with_position(p.xyz + [0.2, 0.0, 0.0]), 0.05, 1.0)
    rig.advance(0.02)
    assert rig._moving
    limit = rig.config.watchdog.timeout
    rig_env["clock"].skip(limit + 0.25)  # the tree "hangs" for longer than the watchdog's limit
    wait_for(lambda: "stopL" in names(robot))
    with pytest.raises(
        RigFault, match=rf"watchdog: no control cycle for \d\.\d+ s \(limit {limit:.2f} s\)"
    ):
        rig.advance(0.02)


def test_close_stops_and_releases(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    rig.close()
    assert names(robot)[-1] == "stopL"
    with pytest.raises(RigFault, match="closed"):
        rig.advance(0.02)
    info = rig.info()
    assert (
        info["rig"] == "real" and info["objects_total"] is None and info["robot_ip"] == "127.0.0.1"
    )


def test_connect_fails_clearly_and_closes_what_it_opened(
    rg_server: RGSimServer, loopback_config
) -> None:
    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", 30004)) == 0:
            pytest.skip("something listens on 127.0.0.1:30004")
    skin_port = free_port(socket.SOCK_DGRAM)
    cfg = load_rig_config(loopback_config(gripper_port=rg_server.port, skin_port=skin_port))
    stream = SkinStream(skin_port)
    try:
        with pytest.raises(RigFault, match=r"UR controller at 127.0.0.1:30004: connection refused"):
            RealRig.connect(cfg)
    finally:
        stream.stop()
    again = UdpSkinReceiver("127.0.0.1", skin_port, 10)
    again.start()  # the skin port was released
    again.close()


def test_connect_reports_a_silent_skin(rg_server: RGSimServer, loopback_config) -> None:
    cfg = load_rig_config(
        loopback_config(gripper_port=rg_server.port, skin_port=free_port(socket.SOCK_DGRAM))
    )
    with pytest.raises(RigFault, match="skin: no AIRSKIN datagram on udp 127.0.0.1"):
        RealRig.connect(cfg)


def test_make_real_rig_dry_run_checks_the_real_limits() -> None:
    sim = pytest.importorskip("hardware.sim")
    if not hasattr(sim, "SimRig"):
        pytest.skip("no simulated rig yet")
    path = Path(__file__).resolve().parents[2] / "configs" / "ur10e_airskin.yaml"
    rig = make_real_rig(path, dry_run=True)
    try:
        assert isinstance(rig, DryRunRig) and isinstance(rig.arm, SafeArm)
        config = load_rig_config(path)
        assert rig.workspace == config.workspace and rig.arm.limits == config.limits
        p = rig.arm.tcp_pose()
        rig.arm.move_linear(Pose((p.xyz[0], p.xyz[1], 0.005), p.quat), 0.1, 1.0)
        assert "below the tool clearance" in rig.arm.motion().error
        rig.arm.move_linear(p.with_position(p.xyz + [0.0, 0.0, 0.02]), 0.9, 1.0)
        assert "exceeds the cap 0.500 m/s" in rig.arm.motion().error
        rig.arm.move_linear(p.with_position(p.xyz + [0.0, 0.0, 0.02]), 0.1, 1.0)
        for _ in range(60):
            rig.advance(0.02)
        st = rig.arm.motion()
        assert not st.moving and st.error is None
        info = rig.info()
        assert (
            info["dry_run"] and info["safety"]["commands_refused"] == 2 and info["rig"] == "dry-run"
        )
    finally:
        rig.close()


# --------------------------------------------------------------------------- the CLI


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    from bt_blind.cli import main

    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_check_rig_prints_every_part_and_fails_on_the_missing_robot(
    rg_server, loopback_config, capsys
) -> None:
    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", 30004)) == 0:
            pytest.skip("something listens on 127.0.0.1:30004")
    skin_port = free_port(socket.SOCK_DGRAM)
    cfg = loopback_config(gripper_port=rg_server.port, skin_port=skin_port)
    stream = SkinStream(skin_port)
    stream.press = 1
    try:
        code, out, _ = run_cli(["check-rig", str(cfg), "--duration", "0.3"], capsys)
        assert code == 3
        assert "[OK  ] skin" in out and "[OK  ] gripper" in out and "[FAIL] robot" in out
        assert "connection refused" in out and "width_m: 0.16" in out
        assert "pad upper_arm_bottom" in out and "CONTACT" in out
        code, out, _ = run_cli(
            ["check-rig", str(cfg), "--only", "skin,gripper", "--duration", "0.2", "--json"], capsys
        )
        report = json.loads(out)
        assert code == 0 and report["ok"] and set(report["parts"]) == {"skin", "gripper"}
        assert (
            report["parts"]["skin"]["frames"] > 5
            and report["parts"]["gripper"]["grip_detected"] is False
        )
    finally:
        stream.stop()


def test_check_rig_input_mistakes_exit_2_with_a_location(
    tmp_path: Path, config_text: str, capsys
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(config_text.replace("unit: 65 ", "unit: -1 "))
    code, _, err = run_cli(["check-rig", str(bad)], capsys)
    line = next(i for i, s in enumerate(bad.read_text().splitlines(), 1) if "unit: -1" in s)
    assert code == 2 and f"bad.yaml:{line}:9: gripper.unit must be in [0, 255] (got -1)" in err
    code, _, err = run_cli(["check-rig", str(bad), "--only", "arm"], capsys)
    assert code == 2 and "--only: unknown part(s) arm" in err
    assert "Traceback" not in err


def test_run_dry_run_from_the_cli(capsys) -> None:
    sim = pytest.importorskip("hardware.sim")
    if not hasattr(sim, "SimRig"):
        pytest.skip("no simulated rig yet")
    path = Path(__file__).resolve().parents[2] / "configs" / "ur10e_airskin.yaml"
    code, out, _ = run_cli(
        ["run", "examples/hello", "--rig", "real", "--config", str(path), "--dry-run", "--json"],
        capsys,
    )
    result = json.loads(out.strip().splitlines()[-1])
    assert (
        code == 0
        and result["info"]["rig"] == "dry-run"
        and result["info"]["safety"]["violations"] == []
    )


def test_the_dry_run_takes_the_simulations_scene_objects_and_seed(capsys, tmp_path) -> None:
    """--object, --scene and --seed place the dry run's simulated world, as in the sim."""
    path = Path(__file__).resolve().parents[2] / "configs" / "ur10e_airskin.yaml"
    base = ["run", "examples/hello", "--rig", "real", "--config", str(path), "--dry-run", "--json"]
    code, out, _ = run_cli([*base, "--object", "block:0.1,0.6,30", "--seed", "3"], capsys)
    result = json.loads(out.strip().splitlines()[-1])
    assert code == 0 and result["info"]["rig"] == "dry-run", result
    assert result["info"]["seed"] == 3
    (block,) = result["info"]["objects"]
    assert block["type"] == "block" and math.dist(block["xy"], (0.1, 0.6)) < 0.02, block
    scene = tmp_path / "two.yaml"
    scene.write_text("objects: [{type: can, xy: [0.2, 0.5]}, {type: can, xy: [-0.2, 0.5]}]\n")
    code, out, _ = run_cli([*base, "--scene", str(scene)], capsys)
    assert code == 0 and json.loads(out.strip().splitlines()[-1])["objects_total"] == 2
    code, _, err = run_cli(
        ["run", "examples/hello", "--rig", "null", "--object", "can:0,0.6"], capsys
    )
    assert code == 2 and "--object applies to --rig sim or a --dry-run" in err


def test_joint_path_checks_use_the_real_tool(rig_env: dict) -> None:
    rig, robot = rig_env["rig"], rig_env["robot"]
    q = np.array([-1.5708, -1.0, 2.6, -1.5708, -1.5708, 0.0])  # drives the TCP into the table
    rig.arm.move_joints(q, 0.5, 1.0)
    assert "moveJ" not in names(robot) and "joint" in rig.arm.motion().error


def test_run_on_the_real_rig_reports_an_unreachable_robot_with_exit_3(
    rg_server, loopback_config, capsys
) -> None:
    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", 30004)) == 0:
            pytest.skip("something listens on 127.0.0.1:30004")
    skin_port = free_port(socket.SOCK_DGRAM)
    cfg = loopback_config(gripper_port=rg_server.port, skin_port=skin_port)
    stream = SkinStream(skin_port)
    try:
        code, _, err = run_cli(
            ["run", "examples/hello", "--rig", "real", "--config", str(cfg)], capsys
        )
    finally:
        stream.stop()
    assert code == 3 and "UR controller at 127.0.0.1:30004: connection refused" in err
    assert "Traceback" not in err


def test_run_with_a_broken_config_lists_every_mistake_with_exit_2(
    tmp_path: Path, config_text: str, capsys
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        config_text.replace("port: 502\n", "port: 0\n").replace(
            "force_limit: 100.0", "force_limit: 900"
        )
    )
    code, _, err = run_cli(
        ["run", "examples/hello", "--rig", "real", "--config", str(bad), "--dry-run"], capsys
    )
    assert code == 2
    line = next(i for i, t in enumerate(bad.read_text().splitlines(), 1) if "port: 0" in t)
    assert f"bad.yaml:{line}:9: gripper.port must be in [1, 65535] (got 0)" in err
    assert "safety.force_limit must be in [1.0, 150.0] (got 900)" in err
