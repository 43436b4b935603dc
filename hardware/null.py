"""The null rig: a clock and nothing else, for trees of pure logic and for tests."""

from __future__ import annotations

from hardware.clock import SimClock
from hardware.interfaces import Workspace

__all__ = ["NullRig"]


class NullRig:
    """A rig with only a simulated clock; ``advance`` just moves time.

    Behaviours that need an arm, skin, F/T sensor or gripper find ``None`` and
    fail with a reason, so a tree can be exercised without any simulator.
    """

    name = "null"

    def __init__(self) -> None:
        self.clock = SimClock()
        self.arm = None
        self.skin = None
        self.ft = None
        self.gripper = None
        self.workspace = Workspace()
        self.stopped = False

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds of rig time pass."""
        self.clock.advance(dt)

    def safe_stop(self) -> None:
        """Nothing moves; remembers that a stop was asked for."""
        self.stopped = True

    def close(self) -> None:
        """Nothing to release."""

    def info(self) -> dict:
        """No objects on a null rig."""
        return {
            "rig": "null",
            "objects_total": None,
            "objects_in_bin": None,
            # no arm: nothing to check, nothing refused
            "safety": {
                "enabled": False,
                "commands_checked": 0,
                "commands_refused": 0,
                "violations": [],
            },
        }
