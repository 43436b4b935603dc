"""Errors the hardware layer raises; the framework maps them to its own at the CLI edge.

``hardware`` imports nothing of the framework, so it has its own two: an input
mistake with a location (scene or rig-config file, ``--object`` argument), and
a rig fault (raised only after the robot was stopped).
"""

from __future__ import annotations

from hardware.interfaces import RigFault

__all__ = ["HardwareInputError", "HardwareInputErrors", "RigFault"]


class HardwareInputError(ValueError):
    """A mistake in a scene file, rig config or object spec, with where it is.

    ``path`` is the file (or the argument name, e.g. ``--object``); ``line`` and
    ``col`` are 1-based where known.
    """

    def __init__(
        self, message: str, path: str | None = None, line: int | None = None, col: int | None = None
    ) -> None:
        super().__init__(message)
        self.message = message
        self.path = path
        self.line = line
        self.col = col

    def __str__(self) -> str:
        loc = self.path or ""
        if self.line is not None:
            loc += f":{self.line}"
            if self.col is not None:
                loc += f":{self.col}"
        return f"{loc}: {self.message}" if loc else self.message


class HardwareInputErrors(HardwareInputError):
    """Every mistake found in one input (a scene or rig-config file), in the file's order.

    ``errors`` lists them; the first gives the location. The message carries the later
    mistakes on their own lines, so a caller that prints only "location: message"
    still shows every one of them.
    """

    def __init__(self, errors: list[HardwareInputError]) -> None:
        flat = [
            x for e in errors for x in (e.errors if isinstance(e, HardwareInputErrors) else [e])
        ]
        flat.sort(key=lambda e: (e.line or 0, e.col or 0))
        first = flat[0]
        rest = "".join("\n" + HardwareInputError.__str__(e) for e in flat[1:])
        super().__init__(first.message + rest, first.path, first.line, first.col)
        self.errors = flat

    def __str__(self) -> str:
        return "\n".join(HardwareInputError.__str__(e) for e in self.errors)
