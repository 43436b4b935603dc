"""The AIRSKIN driver: the datagram format, a real UDP exchange on loopback, detection, staleness."""

from __future__ import annotations

import struct
import time

import numpy as np
import pytest

from hardware.airskin import (
    AirskinSkin,
    UdpSkinReceiver,
    UdpSkinSender,
    decode_frame,
    encode_frame,
    link_frames,
)
from hardware.airskin.udp import FLAG_FAULT, HEADER
from hardware.clock import WallClock
from hardware.rig_config import load_rig_config
from hardware.touch import TouchParams

from .conftest import EXAMPLE_CONFIG

Q_STRETCHED = np.array([-np.pi / 2, -0.3, 0.3, -np.pi / 2, -np.pi / 2, 0.0])


def wait_frames(rx: UdpSkinReceiver, n: int, limit: float = 2.0) -> None:
    t0 = time.monotonic()
    while rx.received < n and time.monotonic() - t0 < limit:
        time.sleep(0.005)


def test_the_datagram_format_is_the_documented_one() -> None:
    data = encode_frame(7, [0.5, -1.0, 2.25], stamp=12.5, flags=FLAG_FAULT)
    assert data[:4] == b"ASKN" and len(data) == HEADER.size + 12 == 32
    assert struct.unpack_from("<BBHId", data, 4) == (1, 1, 3, 7, 12.5)
    f = decode_frame(data, received=1.0, n_pads=3)
    assert f.seq == 7 and f.pressures == (0.5, -1.0, 2.25) and f.flags == FLAG_FAULT


@pytest.mark.parametrize(
    ("data", "n", "words"),
    [
        (b"ASKN", None, "shorter than the 20-byte header"),
        (b"XXXX" + encode_frame(0, [1.0], 0.0)[4:], None, "bad magic"),
        (
            encode_frame(0, [1.0], 0.0)[:4] + b"\x02" + encode_frame(0, [1.0], 0.0)[5:],
            None,
            "unsupported version 2",
        ),
        (encode_frame(0, [1.0, 2.0], 0.0), 3, "datagram has 2 pads, the config has 3"),
        (encode_frame(0, [1.0, 2.0], 0.0)[:-1], None, "does not hold 2 pads"),
    ],
)
def test_malformed_datagrams_are_refused_with_the_reason(
    data: bytes, n: int | None, words: str
) -> None:
    with pytest.raises(ValueError, match=words):
        decode_frame(data, 0.0, n)


def test_frames_arrive_over_udp_with_drops_and_garbage_counted(skin_link) -> None:
    rx, tx = skin_link
    tx.send([0.0] * 10)
    tx.seq += 2  # two datagrams lost on the way
    tx.send([1.0] * 10)
    tx.send_raw(b"garbage")
    tx.send([2.0] * 3)  # wrong pad count
    wait_frames(rx, 2)
    time.sleep(0.05)
    frames = rx.drain()
    assert [f.pressures[0] for f in frames] == [0.0, 1.0]
    stats = rx.stats()
    assert stats["received"] == 2 and stats["dropped"] == 2 and stats["malformed"] == 2
    assert rx.drain() == [] and rx.age() is not None and rx.age() < 1.0


def make_skin(rx: UdpSkinReceiver, q=Q_STRETCHED, stale: float = 0.3) -> AirskinSkin:
    pads = load_rig_config(EXAMPLE_CONFIG).skin.pads
    return AirskinSkin(
        pads,
        rx,
        WallClock(),
        lambda: q,
        detector=TouchParams(k=4.0, threshold=0.5),
        stale_timeout=stale,
    )


def test_a_pressed_pad_is_detected_from_a_30_hz_stream(skin_link) -> None:
    rx, tx = skin_link
    skin = make_skin(rx)
    rng = np.random.default_rng(1)
    for i in range(45):  # 1.5 s of skin at 30 Hz, sent as fast as loopback takes it
        p = list(rng.normal(0.0, 0.02, 10))
        if i >= 40:
            p[5] += 2.0  # forearm_bottom pressed
        tx.send(p)
    wait_frames(rx, 45)
    assert skin.poll() == 45
    assert skin.contacts() == ["forearm_bottom"]
    r = {x.name: x for x in skin.readings()}
    assert (
        r["forearm_bottom"].contact
        and r["forearm_bottom"].pressure > 1.5
        and not r["wrist1"].contact
    )
    assert skin.health() is None
    skin.reset_detector()
    assert skin.contacts() == []


def test_stale_stream_and_fault_flag_make_the_skin_unhealthy(skin_link) -> None:
    rx, tx = skin_link
    skin = make_skin(rx, stale=0.1)
    assert "no skin data received yet" in skin.health()
    tx.send([0.0] * 10, flags=FLAG_FAULT)
    wait_frames(rx, 1)
    skin.poll()
    assert skin.health() == "the AIRSKIN controller reports a fault (flag bit 0 set)"
    tx.send([0.0] * 10)
    wait_frames(rx, 2)
    skin.poll()
    assert skin.health() is None
    time.sleep(0.15)
    assert "skin data is" in skin.health() and "the skin stream stopped" in skin.health()


def test_footprints_follow_the_arm(skin_link) -> None:
    rx, _ = skin_link
    skin = make_skin(rx)
    fp = skin.footprint("upper_arm_bottom")
    ys = [c[1] for c in fp.corners]
    xs = [c[0] for c in fp.corners]
    # Stretched along +y, the 40 x 15 cm pad lies along y.
    assert max(ys) - min(ys) == pytest.approx(0.40, abs=0.05) and max(xs) - min(
        xs
    ) == pytest.approx(0.15, abs=0.05)
    assert fp.min_z < skin.footprint("upper_arm_top").min_z
    with pytest.raises(KeyError, match="no skin pad named 'nope'"):
        skin.footprint("nope")


def test_the_footprints_match_the_simulated_skin() -> None:
    """Same pads, same joints: the real driver's footprints equal the simulator's (same link frames)."""
    sim = pytest.importorskip("hardware.sim")
    if not hasattr(sim, "SimRig"):
        pytest.skip("hardware.sim has no SimRig yet")
    rig = sim.SimRig(sim.Scene.default())
    try:
        q = rig.arm.joint_positions()
        frames = link_frames(q)
        from hardware.airskin.geometry import pad_footprint

        for pad in rig.skin.pads():
            ours = pad_footprint(pad, frames[pad.link])
            theirs = rig.skin.footprint(pad.name)
            assert np.allclose(ours.corners, theirs.corners, atol=2e-3), pad.name
            assert ours.min_z == pytest.approx(theirs.min_z, abs=2e-3), pad.name
    finally:
        rig.close()


def test_the_receiver_reports_a_taken_port() -> None:
    a = UdpSkinReceiver("127.0.0.1", 0, 1)
    a.start()
    b = UdpSkinReceiver("127.0.0.1", a.address[1], 1)
    from hardware.interfaces import RigFault

    with pytest.raises(RigFault, match="skin: cannot listen for UDP on 127.0.0.1"):
        b.start()
    a.close()


def test_the_sender_cli_sends_for_a_while(skin_link) -> None:
    from hardware.airskin.udp import main

    rx, _ = skin_link
    assert (
        main(["--port", str(rx.address[1]), "--pads", "10", "--rate", "200", "--duration", "0.1"])
        == 0
    )
    wait_frames(rx, 5)
    assert rx.received >= 5
    assert UdpSkinSender  # the class the CLI uses


def test_only_the_configured_sender_feeds_the_skin() -> None:
    """With ``skin.sender`` set, a second device's datagrams are counted and dropped."""
    import socket

    from hardware.airskin.udp import encode_frame

    rx = UdpSkinReceiver("127.0.0.1", 0, 10, sender="127.0.0.1")
    rx.start()
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(("127.0.0.2", 0))  # all of 127.0.0.0/8 is loopback: another host
    tx = UdpSkinSender("127.0.0.1", rx.address[1])
    try:
        intruder.sendto(encode_frame(1, [9.0] * 10, time.monotonic()), rx.address)
        tx.send([1.0] * 10)
        wait_frames(rx, 1)
        time.sleep(0.05)
        assert [f.pressures[0] for f in rx.drain()] == [1.0]
        stats = rx.stats()
        assert stats["foreign"] == 1 and stats["last_foreign"].startswith("127.0.0.2:")
        assert stats["sender"] == "127.0.0.1" and stats["received"] == 1
    finally:
        tx.close()
        intruder.close()
        rx.close()


def test_the_config_names_the_sender(tmp_path) -> None:
    text = EXAMPLE_CONFIG.read_text().replace(
        "  # sender: 192.168.1.20", "  sender: 192.168.1.20\n  #"
    )
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    assert load_rig_config(path).skin.sender == "192.168.1.20"
    assert load_rig_config(EXAMPLE_CONFIG).skin.sender is None


def test_a_sender_given_by_name_is_resolved() -> None:
    from hardware.interfaces import RigFault

    rx = UdpSkinReceiver("127.0.0.1", 0, 10, sender="localhost")
    rx.start()
    tx = UdpSkinSender("127.0.0.1", rx.address[1])
    try:
        tx.send([1.0] * 10)
        wait_frames(rx, 1)
        assert rx.stats()["foreign"] == 0
    finally:
        tx.close()
        rx.close()
    bad = UdpSkinReceiver("127.0.0.1", 0, 10, sender="no-such-host.invalid")
    with pytest.raises(RigFault, match="cannot resolve skin.sender 'no-such-host.invalid'"):
        bad.start()
