"""RTDE on the wire, protocol version 2, as UR's RTDE guide gives it: packages, variables, types.

A package is a big-endian header (``uint16`` size including the header, ``uint8``
type) and a payload. The controller's variables and their types are those of
the guide's "Robot controller outputs" and "Robot controller inputs" tables
(the subset a UR10e running PolyScope 5 offers and ur_rtde 1.6 asks for, plus
the general purpose registers 0-47). Pure functions and tables: the emulated
controller (:mod:`hardware.ur.controller_emulator`) and its tests use them.
"""

from __future__ import annotations

import re
import socket
import struct
from collections.abc import Sequence
from enum import IntEnum
from typing import Any

__all__ = [
    "Package",
    "PROTOCOL_VERSION",
    "FORMATS",
    "output_type",
    "input_type",
    "package",
    "read_package",
    "encode",
    "decode",
    "text_message",
    "TextLevel",
]

#: The protocol version this module speaks (the guide's version 2).
PROTOCOL_VERSION = 2


class Package(IntEnum):
    """RTDE package types (the guide's "Header", ASCII letters)."""

    REQUEST_PROTOCOL_VERSION = 86  # V
    GET_URCONTROL_VERSION = 118  # v
    TEXT_MESSAGE = 77  # M
    DATA_PACKAGE = 85  # U
    CONTROL_PACKAGE_SETUP_OUTPUTS = 79  # O
    CONTROL_PACKAGE_SETUP_INPUTS = 73  # I
    CONTROL_PACKAGE_START = 83  # S
    CONTROL_PACKAGE_PAUSE = 80  # P


class TextLevel(IntEnum):
    """A text message's warning level (RTDE guide, protocol 2: "Text message")."""

    EXCEPTION = 0
    ERROR = 1
    WARNING = 2
    INFO = 3


#: struct format (without byte order) of each RTDE data type.
FORMATS = {
    "BOOL": "?",
    "UINT8": "B",
    "UINT32": "I",
    "UINT64": "Q",
    "INT32": "i",
    "DOUBLE": "d",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "VECTOR6UINT32": "6I",
}

_V6 = "VECTOR6D"
_OUTPUTS: dict[str, str] = {
    "timestamp": "DOUBLE",
    **{
        n: _V6
        for n in (
            "target_q",
            "target_qd",
            "target_qdd",
            "target_current",
            "target_moment",
            "actual_q",
            "actual_qd",
            "actual_current",
            "actual_current_window",
            "joint_control_output",
            "actual_TCP_pose",
            "actual_TCP_speed",
            "actual_TCP_force",
            "target_TCP_pose",
            "target_TCP_speed",
            "joint_temperatures",
            "actual_joint_voltage",
            "ft_raw_wrench",
            "payload_inertia",
        )
    },
    "actual_digital_input_bits": "UINT64",
    "actual_digital_output_bits": "UINT64",
    "actual_execution_time": "DOUBLE",
    "robot_mode": "INT32",
    "joint_mode": "VECTOR6INT32",
    "safety_mode": "INT32",
    "safety_status": "INT32",
    "actual_tool_accelerometer": "VECTOR3D",
    "speed_scaling": "DOUBLE",
    "target_speed_fraction": "DOUBLE",
    "actual_momentum": "DOUBLE",
    "actual_main_voltage": "DOUBLE",
    "actual_robot_voltage": "DOUBLE",
    "actual_robot_current": "DOUBLE",
    "runtime_state": "UINT32",
    "elbow_position": "VECTOR3D",
    "elbow_velocity": "VECTOR3D",
    "robot_status_bits": "UINT32",
    "safety_status_bits": "UINT32",
    "analog_io_types": "UINT32",
    "standard_analog_input0": "DOUBLE",
    "standard_analog_input1": "DOUBLE",
    "standard_analog_output0": "DOUBLE",
    "standard_analog_output1": "DOUBLE",
    "io_current": "DOUBLE",
    "tool_mode": "UINT32",
    "tool_analog_input_types": "UINT32",
    "tool_analog_input0": "DOUBLE",
    "tool_analog_input1": "DOUBLE",
    "tool_output_voltage": "INT32",
    "tool_output_current": "DOUBLE",
    "tool_temperature": "DOUBLE",
    "tcp_force_scalar": "DOUBLE",
    "output_bit_registers0_to_31": "UINT32",
    "output_bit_registers32_to_63": "UINT32",
    "input_bit_registers0_to_31": "UINT32",
    "input_bit_registers32_to_63": "UINT32",
    "payload": "DOUBLE",
    "payload_cog": "VECTOR3D",
    "script_control_line": "UINT32",
}
_INPUTS: dict[str, str] = {
    "speed_slider_mask": "UINT32",
    "speed_slider_fraction": "DOUBLE",
    "standard_digital_output_mask": "UINT8",
    "standard_digital_output": "UINT8",
    "configurable_digital_output_mask": "UINT8",
    "configurable_digital_output": "UINT8",
    "tool_digital_output_mask": "UINT8",
    "tool_digital_output": "UINT8",
    "standard_analog_output_mask": "UINT8",
    "standard_analog_output_type": "UINT8",
    "standard_analog_output_0": "DOUBLE",
    "standard_analog_output_1": "DOUBLE",
    "input_bit_registers0_to_31": "UINT32",
    "input_bit_registers32_to_63": "UINT32",
    "external_force_torque": _V6,
}
_REGISTER = re.compile(r"^(input|output)_(int|double|bit)_register_(\d+)$")
_REGISTER_TYPES = {"int": "INT32", "double": "DOUBLE", "bit": "BOOL"}


def _register_type(name: str, side: str) -> str | None:
    m = _REGISTER.match(name)
    if m is None:
        return None
    io, kind, index = m.group(1), m.group(2), int(m.group(3))
    ok = 64 <= index <= 127 if kind == "bit" else 0 <= index <= 47
    if not ok or (side == "input" and io != "input"):
        return None
    return _REGISTER_TYPES[kind]


def output_type(name: str) -> str | None:
    """The type of a variable a client may subscribe to, or None (the guide's NOT_FOUND)."""
    return _OUTPUTS.get(name) or _register_type(name, "output")


def input_type(name: str) -> str | None:
    """The type of a variable a client may write, or None (NOT_FOUND)."""
    return _INPUTS.get(name) or _register_type(name, "input")


def package(kind: int, payload: bytes = b"") -> bytes:
    """One package: header (size, type) and payload."""
    return struct.pack(">HB", len(payload) + 3, int(kind)) + payload


def _exact(sock: socket.socket, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("closed by the peer")
        buf += chunk
    return buf


def read_package(sock: socket.socket) -> tuple[int, bytes]:
    """Read one package: (type, payload); ConnectionError when the peer closes."""
    size, kind = struct.unpack(">HB", _exact(sock, 3))
    return kind, _exact(sock, max(0, size - 3))


def _fmt(types: Sequence[str]) -> str:
    return ">" + "".join(FORMATS[t] for t in types)


def encode(types: Sequence[str], values: Sequence[Any]) -> bytes:
    """The values of a recipe, in order, as the data package carries them."""
    flat: list[Any] = []
    for t, v in zip(types, values, strict=True):
        if t.startswith("VECTOR"):
            flat.extend(v)
        else:
            flat.append(v)
    return struct.pack(_fmt(types), *flat)


def decode(types: Sequence[str], body: bytes) -> list[Any]:
    """The values of a recipe from a data package's payload (after its recipe id)."""
    flat = list(struct.unpack(_fmt(types), body))
    out: list[Any] = []
    for t in types:
        n = int(FORMATS[t][:-1]) if len(FORMATS[t]) > 1 else 1
        out.append(tuple(flat[:n]) if n > 1 else flat[0])
        del flat[:n]
    return out


def text_message(
    message: str, source: str = "bt-blind emulator", level: TextLevel = TextLevel.INFO
) -> bytes:
    """A protocol-2 text message package, at one of UR's levels."""
    m, s = message.encode()[:255], source.encode()[:255]
    payload = bytes([len(m)]) + m + bytes([len(s)]) + s + bytes([int(level)])
    return package(Package.TEXT_MESSAGE, payload)
