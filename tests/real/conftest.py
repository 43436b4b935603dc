"""Fixtures for the real-rig tests: loopback-only stand-ins for the robot, gripper and skin.

Everything here talks to 127.0.0.1 only: the RG6 register model is served by
pymodbus's own Modbus TCP server on a free port, the skin datagrams go
through a real UDP socket pair, and the robot is the ur_rtde stand-in.
"""

from __future__ import annotations

import socket
import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from hardware.airskin import UdpSkinReceiver, UdpSkinSender
from hardware.onrobot import RGRegisterModel, RGSimServer
from tests.real.emulators import emulated_rig_slot, ur_emulator  # noqa: F401 - fixtures

EXAMPLE_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "ur10e_airskin.yaml"


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port nothing listens on right now (127.0.0.1)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def rg_server() -> Iterator[RGSimServer]:
    """A simulated RG6 on 127.0.0.1:<free port>, device 65, with an 8 cm object between the fingers."""
    server = RGSimServer("127.0.0.1", 0, 65, RGRegisterModel(object_width=0.08, speed=0.5))
    server.start()
    yield server
    server.stop()


@pytest.fixture
def skin_link() -> Iterator[tuple[UdpSkinReceiver, UdpSkinSender]]:
    """A started UDP skin receiver (10 pads) on a free loopback port and a sender aimed at it."""
    receiver = UdpSkinReceiver("127.0.0.1", 0, 10)
    receiver.start()
    sender = UdpSkinSender("127.0.0.1", receiver.address[1])
    yield receiver, sender
    sender.close()
    receiver.close()


@pytest.fixture
def config_text() -> str:
    """The example config's text."""
    return EXAMPLE_CONFIG.read_text()


@pytest.fixture
def loopback_config(tmp_path: Path, config_text: str) -> Callable[..., Path]:
    """``loopback_config(gripper_port=..., skin_port=..., robot_ip=...)``: the example config aimed at 127.0.0.1."""

    def make(
        *, gripper_port: int, skin_port: int, robot_ip: str = "127.0.0.1", extra: str = ""
    ) -> Path:
        text = (
            config_text.replace("ip: 192.168.1.10", f"ip: {robot_ip}")
            .replace("ip: 192.168.1.1 ", "ip: 127.0.0.1 ")
            .replace("port: 502\n", f"port: {gripper_port}\n")
            .replace("host: 0.0.0.0", "host: 127.0.0.1")
            .replace("port: 50100", f"port: {skin_port}")
            .replace("connect_timeout: 3.0", "connect_timeout: 1.0")
            .replace("  # sender: 192.168.1.20", "  sender: 127.0.0.1     ")  # ready skin
        )
        p = tmp_path / "rig.yaml"
        p.write_text(text + textwrap.dedent(extra))
        return p

    return make
