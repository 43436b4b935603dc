"""Run the ``bt-blind`` command line in a subprocess, as a user would (tests of the CLI end to end)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_cli(*args: str, cwd: Path = REPO, timeout: float = 280) -> subprocess.CompletedProcess:
    """``python -m bt_blind ARGS`` in ``cwd`` (the repository by default), output captured."""
    return subprocess.run(
        [sys.executable, "-m", "bt_blind", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, "COLUMNS": "120"},
    )
