"""ur_rtde's own clients against the emulated UR controller, over real sockets on loopback.

The emulator runs in a process of its own (``python -m hardware.ur.controller_emulator``)
on a loopback address of its own, so tests can run side by side on ur_rtde's fixed ports.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

rtde_receive = pytest.importorskip("rtde_receive")
dashboard_client = pytest.importorskip("dashboard_client")

from hardware.ur import rtde_wire as rw  # noqa: E402
from tests.real.emulators import URControllerProcess as _Emulator  # noqa: E402


def test_wire_tables_follow_the_rtde_guide() -> None:
    assert rw.output_type("actual_q") == "VECTOR6D"
    assert rw.output_type("robot_mode") == "INT32" and rw.output_type("runtime_state") == "UINT32"
    assert rw.output_type("output_int_register_47") == "INT32"
    assert rw.output_type("output_int_register_48") is None
    assert rw.output_type("output_bit_register_64") == "BOOL"
    assert rw.input_type("input_double_register_3") == "DOUBLE"
    assert rw.input_type("output_int_register_0") is None
    types = ["DOUBLE", "VECTOR6D", "INT32", "UINT64"]
    values = [1.5, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0), -7, 2**40]
    blob = rw.encode(types, values)
    assert len(blob) == 8 + 48 + 4 + 8
    assert rw.decode(types, blob) == [1.5, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0), -7, 2**40]
    assert rw.package(rw.Package.CONTROL_PACKAGE_START)[:3] == b"\x00\x03S"
    # a text message as the RTDE guide lays it out (protocol 2): message length, message,
    # source length, source, warning level
    msg = rw.text_message("joint limit near", "controller", rw.TextLevel.WARNING)
    assert msg[:3] == bytes([0, 3 + 1 + 16 + 1 + 10 + 1]) + b"M"
    assert msg[3:] == b"\x10joint limit near\x0acontroller\x02"


def test_ur_rtde_receive_reads_the_simulated_arm(ur_emulator: _Emulator) -> None:
    import json

    r = rtde_receive.RTDEReceiveInterface(ur_emulator.host)
    try:
        assert r.isConnected()
        truth = json.loads(ur_emulator.say("state"))
        # the two reads are a few ms apart while the arm still settles under gravity
        assert np.allclose(r.getActualQ(), truth["q"], atol=5e-4)
        assert np.allclose(r.getActualTCPPose()[:3], truth["tcp_pose"][:3], atol=1e-3)
        assert r.getRobotMode() == 7 and r.getSafetyMode() == 1
        t0 = r.getTimestamp()
        time.sleep(0.3)
        assert r.getTimestamp() - t0 == pytest.approx(0.3, abs=0.15)
        # A silent link: the sockets stay open, the data stops. ur_rtde keeps calling it
        # connected and the timestamp freezes (the adapter must notice, not the client).
        assert ur_emulator.say("silent 1.0").startswith("silent")
        time.sleep(0.2)
        frozen = r.getTimestamp()
        time.sleep(0.4)
        assert r.isConnected() and r.getTimestamp() == frozen
        time.sleep(1.0)
        assert r.getTimestamp() > frozen
        # An emergency stop: the controller reports it in the safety mode.
        ur_emulator.say("estop")
        time.sleep(0.2)
        assert r.getSafetyMode() == 7
    finally:
        r.disconnect()


def test_ur_rtde_dashboard_client_talks_to_the_emulated_dashboard(ur_emulator: _Emulator) -> None:
    d = dashboard_client.DashboardClient(ur_emulator.host)
    d.connect()
    try:
        assert d.isConnected()
        assert "RUNNING" in d.robotmode()
        assert "NORMAL" in d.safetystatus()
        assert d.isInRemoteControl()
        assert "5.11" in d.polyscopeVersion()
        ur_emulator.say("protective")
        assert "PROTECTIVE_STOP" in d.safetystatus()
        with pytest.raises(RuntimeError, match="until 5s after occurrence"):
            d.unlockProtectiveStop()  # at once: refused, as UR's rule says (not before 5 s)
        assert "PROTECTIVE_STOP" in d.safetystatus()
        deadline = time.monotonic() + 30.0  # a generous bound on the event, not its time
        while "PROTECTIVE_STOP" in d.safetystatus() and time.monotonic() < deadline:
            time.sleep(0.5)
            try:
                d.unlockProtectiveStop()
            except RuntimeError:
                pass  # still inside the 5 s
        assert "NORMAL" in d.safetystatus()
        ur_emulator.say("remote off")
        assert not d.isInRemoteControl()
    finally:
        d.disconnect()


def test_dashboard_stop_ends_the_program_and_says_why_when_it_cannot(
    ur_emulator: _Emulator,
) -> None:
    """The fault path's stop when the RTDE link cannot carry one: the dashboard's ``stop``
    through ur_rtde's client, answered in words and never raising."""
    from hardware.ur.dashboard import dashboard_stop

    assert dashboard_stop(ur_emulator.host, 2.0) == "stopped"  # a run's: see test_emulate
    ur_emulator.say("remote off")  # PolyScope refuses it in local control
    assert dashboard_stop(ur_emulator.host, 2.0).startswith("not sent: RuntimeError")


def test_dashboard_stop_is_bounded_on_a_controller_that_never_answers() -> None:
    """A frozen controller accepts the connection and says nothing: the call returns at its
    bound with the reason, leaving only a daemon thread behind."""
    import socket

    from hardware.ur.dashboard import DASHBOARD_PORT, dashboard_stop

    host = "127.0.0.9"
    with socket.create_server((host, DASHBOARD_PORT)) as server:
        server.listen()
        started = time.monotonic()
        outcome = dashboard_stop(host, 0.5)
        took = time.monotonic() - started
    assert outcome.startswith("not sent:"), outcome
    assert took < 30.0  # generous: the event (it returned), not its time
