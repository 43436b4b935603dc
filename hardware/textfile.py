"""Reading a text file of ours (tree, scene, rig config, campaign): UTF-8, mistakes located.

One reader for every file format, so a file that is not UTF-8 gets the same
``file:line:col: not UTF-8 text`` whatever it holds, pointing at the first
byte that is not.
"""

from __future__ import annotations

from pathlib import Path

from hardware.errors import HardwareInputError

__all__ = ["read_text", "decode_utf8", "utf8_error_position"]


def utf8_error_position(data: bytes, error: UnicodeDecodeError) -> tuple[int, int]:
    """The 1-based (line, column) of the first byte ``error`` refused in ``data``."""
    line = data[: error.start].count(b"\n") + 1
    col = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
    return line, col


def decode_utf8(data: bytes, path: str) -> str:
    """``data`` as text; a HardwareInputError at the first byte that is not UTF-8."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line, col = utf8_error_position(data, e)
        raise HardwareInputError("not UTF-8 text", path, line, col) from None


def read_text(path: str | Path, what: str) -> str:
    """The text of the ``what`` file at ``path`` (``what``: "scene", "rig config", ...).

    Missing, unreadable and non-UTF-8 files raise HardwareInputError naming the path
    (with line and column for a byte that is not UTF-8).
    """
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise HardwareInputError(f"{what} file not found", str(path)) from None
    except OSError as e:
        raise HardwareInputError(
            f"cannot read the {what} file: {e.strerror or e}", str(path)
        ) from None
    return decode_utf8(data, str(path))
