"""The RG6 client against an emulated Compute Box (pymodbus's own Modbus TCP server): a real exchange.

The register numbers and command codes below are OnRobot's, written here as numbers (not
taken from the client's ``registers`` module), so a wrong address in the client fails.
"""

from __future__ import annotations

import time

import pytest

from hardware.interfaces import RigFault
from hardware.onrobot import RGGripper, RGRegisterModel, RGSimServer

from .conftest import free_port

#: OnRobot's control codes (register 2).
GRIP_WITH_OFFSET = 0x0010
STOP = 0x0008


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
    # Registers 0, 1, 2: force 400 (1/10 N), width 200 (1/10 mm), 0x0010 grip with offset.
    assert rg_server.model.commands[-1] == (GRIP_WITH_OFFSET, 400, 200)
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
    assert controls[-1] == STOP
    s = wait_idle(gripper)
    assert rg_server.model.commands[-1] == (GRIP_WITH_OFFSET, 300, 1200)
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
    assert rg_server.model.commands[-1] == (GRIP_WITH_OFFSET, 1200, 1500)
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
    fingers, tips = g.widths()
    assert s.fingertip_offset == pytest.approx(0.005) and tips == pytest.approx(fingers - 0.01)
    assert s.width_with_offset == pytest.approx(tips)  # the one width the loop reads
    g.move(0.05, 20.0)
    st = wait_idle(g)
    assert st.width == pytest.approx(0.05, abs=1e-4)  # between the fingertips
    assert g.widths()[0] == pytest.approx(0.06, abs=1e-4)  # between the aluminium fingers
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


def test_the_client_asks_one_register_at_a_time(gripper: RGGripper, rg_server: RGSimServer):
    """Every request the client sends is one the Compute Box answers (none left unanswered)."""
    gripper.move(0.02, 40.0)
    wait_idle(gripper)
    gripper.stop()
    assert rg_server.requests > 5 and rg_server.unanswered == 0


def test_the_device_gives_no_reply_to_what_it_does_not_accept(rg_server: RGSimServer) -> None:
    from pymodbus.client import ModbusTcpClient
    from pymodbus.exceptions import ModbusException

    c = ModbusTcpClient("127.0.0.1", port=rg_server.port, timeout=0.3, retries=0)
    assert c.connect()
    try:
        assert c.read_holding_registers(268, count=1, device_id=65).registers[0] == 0
        for request in (
            lambda: c.read_holding_registers(258, count=18, device_id=65),  # a block read
            lambda: c.write_register(268, 1, device_id=65),  # a state register is read-only
            lambda: c.write_registers(0, [400, 200, 0x0010], device_id=65),  # function 16
            lambda: c.read_holding_registers(100, count=1, device_id=65),  # no such register
        ):
            before = rg_server.unanswered
            with pytest.raises(ModbusException):
                r = request()
                assert r.isError()  # pragma: no cover - an error reply would also fail here
            assert rg_server.unanswered == before + 1
    finally:
        c.close()


def test_a_second_client_is_turned_away(gripper: RGGripper, rg_server: RGSimServer) -> None:
    """A Compute Box takes one client: the second cannot read the gripper; the first still can."""
    other = RGGripper("127.0.0.1", rg_server.port, timeout=0.3)
    with pytest.raises(RigFault, match=r"gripper at 127.0.0.1:\d+ \(Modbus device 65\)"):
        other.connect()
    other.close()
    assert rg_server.refused >= 1
    assert gripper.state().width == pytest.approx(0.16)


def test_replies_slower_than_the_client_timeout_are_a_rig_fault() -> None:
    with RGSimServer(model=RGRegisterModel(), reply_delay=0.5) as server:
        g = RGGripper("127.0.0.1", server.port, timeout=0.2)
        with pytest.raises(RigFault, match="reading register 258 failed"):
            g.connect()
        g.close()


class _StepClock:
    """A clock the test moves: the poller stamps its reads with it."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


def _wait_for(cond, limit: float = 5.0) -> None:
    """Wait on an event, bounded generously; nothing is asserted on the time it takes."""
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < limit, "the event did not come"
        time.sleep(0.01)


def test_with_the_poller_the_loop_sends_no_read_and_trusts_no_state_from_before_its_command(
    rg_server: RGSimServer,
) -> None:
    clock = _StepClock()
    g = RGGripper("127.0.0.1", rg_server.port, 65, timeout=1.0, clock=clock)
    g.connect()
    g.start_polling(period=0.01)
    try:
        clock.t = 1.0
        g.move(0.05, 20.0)  # a grip command at t = 1
        assert g.state().busy  # every read held began before the command
        clock.t = 1.5  # past the busy grace: a read from now on is trusted
        _wait_for(lambda: g._t_status >= 1.5)
        _wait_for(lambda: not g.state().busy)
        assert g.state().width == pytest.approx(0.08, abs=2e-3)  # closed on the 8 cm object
        # the loop's poll and state take the poller's latest read: with the poller
        # stopped they send no request at all
        g._poll_stop.set()
        g._poller.join(2.0)
        before = rg_server.requests
        for _ in range(20):
            g.poll()
            g.state()
        assert rg_server.requests == before
        # nor does a command: its writes go to the poller, sent before its next read
        g.move(0.1, 20.0)
        assert rg_server.requests == before and g._outbox and g.state().busy
        # a stop is sent at once, from the caller, and a grip not yet sent never is
        g.stop()
        assert rg_server.requests > before and not g._outbox
        # no read for longer than stale_after: the loop's poll trips, naming the gripper
        clock.t += g.stale_after + 0.1
        with pytest.raises(RigFault, match=r"gripper at 127\.0\.0\.1.*no state read"):
            g.poll()
    finally:
        g.close()
