"""How a run ended (:class:`RunStatus`) and the exit code the CLI gives for it.

Its own small module: the supervisor of a run on the robot (``bt_blind.supervise``)
reports a crashed child's result without importing the runner and its tree machinery.
"""

from __future__ import annotations

from enum import Enum

from bt_blind.errors import EXIT_FAILURE, EXIT_HARDWARE, EXIT_OK

__all__ = ["RunStatus", "EXIT_INTERRUPTED", "TextEnum", "exit_code_for"]

#: Exit code of an interrupted run (Ctrl-C or a stop request), as shells report SIGINT.
EXIT_INTERRUPTED = 130


class TextEnum(str, Enum):
    """An enum whose members are their text values wherever text goes (``str()``, f-strings,
    JSON) and compare equal to them, so a value read back from a file is its member."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


class RunStatus(TextEnum):
    """How a run ended. A ``str`` whose value is the name, as ``--json``, the tick log and
    the campaigns' result files write it (so a status read back from them compares
    equal to its member)."""

    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"
    #: The run's max rig time was reached.
    TIMEOUT = "TIMEOUT"
    #: Ctrl-C, SIGTERM or a stop request.
    INTERRUPTED = "INTERRUPTED"
    #: A rig fault ended it (observers see this result; the runner raises HardwareError).
    FAULT = "FAULT"

    @property
    def exit_code(self) -> int:
        """The CLI's exit code for a run that ended so (SUCCESS 0, FAILURE and TIMEOUT 1,
        INTERRUPTED 130, FAULT 3)."""
        return _EXIT[self]


_EXIT = {
    RunStatus.SUCCESS: EXIT_OK,
    RunStatus.FAILURE: EXIT_FAILURE,
    RunStatus.TIMEOUT: EXIT_FAILURE,
    RunStatus.INTERRUPTED: EXIT_INTERRUPTED,
    RunStatus.FAULT: EXIT_HARDWARE,
}


def exit_code_for(status: RunStatus | str) -> int:
    """The CLI exit code of a run status, as read back from a result file too (an unknown
    one is a failure: 1)."""
    try:
        return RunStatus(status).exit_code
    except ValueError:
        return EXIT_FAILURE
