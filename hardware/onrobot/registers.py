"""The OnRobot RG2/RG6 Modbus TCP register map (holding registers, device address 65).

Source: OnRobot's Modbus TCP documentation for the RG2/RG6 behind the Compute
Box, as quoted field by field in public drivers that talk to real grippers:
takuya-ki/onrobot-rg (``src/onrobot.py``: registers 0, 1, 2, 258, 267, 268,
275 with the vendor's field descriptions) and a ROS 2 ``onrobot_driver``
(``rg_driver.hpp``: the same addresses in hex, 0x0102, 0x010B, 0x010C, 0x0113,
and the control and status bit values). The OnRobot user manual's "Modbus
TCP" section gives the connection settings: port 502, device address 65
(0x41) through the Quick Changer, Compute Box at 192.168.1.1 by default.
Both drivers agree on every value used here; see ``docs/real-robot.md``.

Units: forces in 1/10 N, widths and offsets in 1/10 mm. Width ranges:
RG2 0..1100, RG6 0..1600; force ranges: RG2 0..400, RG6 0..1200.
"""

from __future__ import annotations

__all__ = [
    "DEFAULT_PORT",
    "DEFAULT_UNIT",
    "TARGET_FORCE",
    "TARGET_WIDTH",
    "CONTROL",
    "FINGERTIP_OFFSET",
    "ACTUAL_DEPTH",
    "ACTUAL_RELATIVE_DEPTH",
    "ACTUAL_WIDTH",
    "STATUS",
    "ACTUAL_WIDTH_WITH_OFFSET",
    "CMD_GRIP",
    "CMD_STOP",
    "CMD_GRIP_WITH_OFFSET",
    "STATUS_BUSY",
    "STATUS_GRIP_DETECTED",
    "STATUS_S1_PUSHED",
    "STATUS_S1_TRIGGERED",
    "STATUS_S2_PUSHED",
    "STATUS_S2_TRIGGERED",
    "STATUS_SAFETY_ERROR",
    "STATUS_SAFETY_MASK",
    "LIMITS",
    "to_signed",
]

DEFAULT_PORT = 502
DEFAULT_UNIT = 65

# Writable command registers.
TARGET_FORCE = 0  # 1/10 N
TARGET_WIDTH = 1  # 1/10 mm
CONTROL = 2  # one of the CMD_* values

# Read-only state registers.
FINGERTIP_OFFSET = 258  # 1/10 mm, signed (two's complement)
ACTUAL_DEPTH = 263  # 1/10 mm, signed
ACTUAL_RELATIVE_DEPTH = 264  # 1/10 mm, signed
ACTUAL_WIDTH = 267  # 1/10 mm, between the aluminium fingers (no fingertip offset)
STATUS = 268  # bit field, STATUS_*
ACTUAL_WIDTH_WITH_OFFSET = 275  # 1/10 mm, the fingertip offset applied

# Control register values ("only one option at a time").
CMD_GRIP = 0x0001  # move to the target width with the target force (width without offset)
CMD_STOP = 0x0008  # stop the current motion
CMD_GRIP_WITH_OFFSET = 0x0010  # as grip, the width taken with the fingertip offset

# Status bits.
STATUS_BUSY = 0x0001  # a motion is ongoing; new grip commands are ignored while set
STATUS_GRIP_DETECTED = 0x0002  # an internal or external grip is detected
STATUS_S1_PUSHED = 0x0004
STATUS_S1_TRIGGERED = 0x0008  # safety circuit 1 active: no motion until power-cycled
STATUS_S2_PUSHED = 0x0010
STATUS_S2_TRIGGERED = 0x0020  # safety circuit 2 active: no motion until power-cycled
STATUS_SAFETY_ERROR = 0x0040  # a safety switch was pushed at power-on
STATUS_SAFETY_MASK = STATUS_S1_TRIGGERED | STATUS_S2_TRIGGERED | STATUS_SAFETY_ERROR

#: model -> (max width in 1/10 mm, max force in 1/10 N)
LIMITS = {"rg2": (1100, 400), "rg6": (1600, 1200)}


def to_signed(v: int) -> int:
    """A 16-bit register value as a signed integer."""
    v &= 0xFFFF
    return v - 0x10000 if v & 0x8000 else v
