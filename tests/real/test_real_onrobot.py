"""The RG6 client against pymodbus's own Modbus TCP server holding a register model: a real exchange."""

from __future__ import annotations

import time

import pytest

from hardware.interfaces import RigFault
from hardware.onrobot import RGGripper, RGRegisterModel, RGSimServer
from hardware.onrobot import registers as reg

from .conftest import free_port


def wait_idle(g: RGGripper, limit: float = 2.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        s = g.state()
        if not s.busy:
            return s
        time.sleep(0.02)
    raise AssertionError("the gripper stayed busy")


@pytest.fixture
def gripper(rg_server: RGSimServer):
    g = RGGripper("127.0.0.1", rg_server.port, 65, timeout=1.0, max_width=0.15)
    g.connect()
    yield g
    g.close()


def test_close_on_an_object_detects_the_grip(gripper: RGGripper, rg_server: RGSimServer) -> None:
    s = gripper.state()
    assert s.width == pytest.approx(0.16) and not s.busy and not s.grasp_detected
    gripper.move(0.02, 40.0)
    assert gripper.state().busy
    # One write of registers 0..2: force 400 (1/10 N), width 200 (1/10 mm), grip with offset.
    assert rg_server.model.commands[-1] == (reg.CMD_GRIP_WITH_OFFSET, 400, 200)
    s = wait_idle(gripper)
    assert s.grasp_detected and s.width == pytest.approx(0.08, abs=1e-4) and s.force == 40.0
    gripper.move(0.15, 40.0)
    s = wait_idle(gripper)
    assert not s.grasp_detected and s.width == pytest.approx(0.15, abs=1e-4)


def test_closing_on_nothing_is_an_empty_grasp(gripper: RGGripper, rg_server: RGSimServer) -> None:
    rg_server.model.object_width = None
    gripper.move(0.0, 40.0)
    s = wait_idle(gripper)
    assert s.width == pytest.approx(0.0, abs=1e-4) and not s.grasp_detected


def test_empty_width_overrides_the_grippers_own_detection(
    gripper: RGGripper, rg_server: RGSimServer
) -> None:
    rg_server.model.object_width = (
        0.005  # below empty_width (1.2 cm): the paper's width check says empty
    )
    gripper.move(0.0, 40.0)
    s = wait_idle(gripper)
    assert rg_server.model.grip and not s.grasp_detected


def test_a_move_while_busy_stops_first_and_sends_the_grip_when_idle(
    gripper: RGGripper, rg_server: RGSimServer
) -> None:
    rg_server.model.object_width = None
    gripper.move(0.0, 40.0)
    time.sleep(0.05)
    gripper.poll()
    assert gripper.status.busy
    gripper.move(0.12, 30.0)
    controls = [c[0] for c in rg_server.model.commands]
    assert controls[-1] == reg.CMD_STOP
    s = wait_idle(gripper)
    assert rg_server.model.commands[-1] == (reg.CMD_GRIP_WITH_OFFSET, 300, 1200)
    assert s.width == pytest.approx(0.12, abs=1e-4)


def test_stop_halts_the_jaws(gripper: RGGripper, rg_server: RGSimServer) -> None:
    rg_server.model.object_width = None
    gripper.move(0.0, 40.0)
    time.sleep(0.1)
    gripper.stop()
    s1 = wait_idle(gripper)
    time.sleep(0.1)
    s2 = gripper.state()
    assert 0.01 < s1.width < 0.15 and s2.width == s1.width


def test_out_of_range_commands_are_clamped(gripper: RGGripper, rg_server: RGSimServer) -> None:
    gripper.move(0.5, 500.0)
    assert rg_server.model.commands[-1] == (reg.CMD_GRIP_WITH_OFFSET, 1200, 1500)
    assert "clamped" in gripper.warnings[-1]


def test_a_tripped_safety_circuit_is_reported(gripper: RGGripper, rg_server: RGSimServer) -> None:
    rg_server.model.trigger_safety()
    gripper.poll()
    assert (
        gripper.health() == "gripper: safety circuit 1 triggered (power-cycle the gripper to reset)"
    )


def test_fingertip_offset_registers(rg_server: RGSimServer) -> None:
    rg_server.model.fingertip_offset = 0.005
    rg_server.model.object_width = None
    g = RGGripper("127.0.0.1", rg_server.port, use_fingertip_offset=True)
    g.connect()
    s = g.poll()
    assert s.fingertip_offset == pytest.approx(0.005) and s.width_with_offset == pytest.approx(
        s.width - 0.01
    )
    g.move(0.05, 20.0)
    st = wait_idle(g)
    assert st.width == pytest.approx(0.05, abs=1e-4)  # between the fingertips
    assert g.poll().width == pytest.approx(0.06, abs=1e-4)  # between the aluminium fingers
    g.close()


def test_an_unreachable_gripper_fails_within_the_timeout() -> None:
    port = free_port()
    g = RGGripper("127.0.0.1", port, timeout=0.5)
    with pytest.raises(
        RigFault, match=rf"gripper at 127.0.0.1:{port} \(Modbus device 65\): cannot connect"
    ):
        g.connect()


def test_a_server_that_goes_away_is_a_rig_fault() -> None:
    server = RGSimServer(model=RGRegisterModel()).start()
    g = RGGripper("127.0.0.1", server.port, timeout=0.3)
    g.connect()
    server.stop()
    time.sleep(0.05)
    with pytest.raises(RigFault, match="gripper at 127.0.0.1"):
        for _ in range(3):
            g.poll()
    g.close()
