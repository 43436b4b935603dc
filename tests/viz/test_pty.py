"""The live view in a real pseudo-terminal: press keys, check what the screen shows."""

from __future__ import annotations

import io
import os
import re
import sys
import time
from pathlib import Path

import pytest

pexpect = pytest.importorskip("pexpect")

HERE = Path(__file__).resolve().parent
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b[()][A-Z0-9]|\x1b[=>]")


class Term:
    """A child process on a 110x30 pseudo-terminal, with everything it drew kept."""

    def __init__(self, args: list[str]) -> None:
        env = dict(os.environ, TERM="xterm-256color", COLUMNS="110", LINES="30")
        env.pop("NO_COLOR", None)
        self.child = pexpect.spawn(
            sys.executable,
            args,
            dimensions=(30, 110),
            env=env,
            encoding="utf-8",
            timeout=20,
            cwd=str(HERE.parent.parent),
        )
        self.out = io.StringIO()
        self.child.logfile_read = self.out
        self.mark = 0
        self.anchor = 0

    def press(self, keys: str) -> None:
        """Send keys; what is drawn from now on is the new screen."""
        self.mark = len(self.out.getvalue())
        self.anchor = 0
        self.child.send(keys)

    def wait(self, pattern: str, timeout: float = 20.0, after: bool = False) -> str:
        """Wait until ``pattern`` shows in the screen text drawn since the last key press
        (escape codes removed); returns that text. The match is in ``self.match``.

        A frame reaches the pty in pieces, so the text since a key press can end with the
        tail of the frame drawn before it. With ``after`` the search starts at the previous
        match and the text returned starts there too: waiting for a frame's header, then
        ``after`` for a line below it, sees only that frame.
        """
        start = self.anchor if after else 0
        deadline = time.monotonic() + timeout
        while True:
            text = ANSI.sub("", self.out.getvalue()[self.mark :])
            self.match = re.search(pattern, text[start:])
            if self.match:
                self.anchor = start + self.match.start()
                return text[start:]
            if time.monotonic() > deadline:
                raise AssertionError(f"{pattern!r} not drawn; the screen had: {text[-2000:]!r}")
            try:
                self.child.expect(r"[\s\S]+", timeout=0.2)
            except pexpect.TIMEOUT:
                pass
            except pexpect.EOF:
                if not re.search(pattern, ANSI.sub("", self.out.getvalue()[self.mark :])[start:]):
                    raise AssertionError(
                        f"{pattern!r} not drawn before the program ended: {text[-2000:]!r}"
                    ) from None

    def close(self) -> None:
        self.child.close(force=True)


def test_live_view_steps_folds_and_continues():
    term = Term([str(HERE / "_live_demo.py"), "--step"])
    try:
        drawn = term.wait("Enter: tick")
        assert "PAUSED" in drawn and "before the first tick" in drawn and "tick 0" in drawn
        term.press("\r")  # one tick
        term.wait("tick 1 ")
        term.wait("PAUSED", after=True)
        assert "step" in term.wait("Enter: tick", after=True)
        term.press("\r")
        term.wait("tick 2 ")  # the header of the frame after the key press
        drawn = term.wait("events", after=True)
        assert "▶ First ◀" in drawn and "/first" in drawn
        term.press("\x1b[B\x1b[B\x1b[B")  # cursor on the root, then First, then both
        term.press("o")  # fold it
        drawn = term.wait(r"\(\+2\)")
        assert "▸ ⇉ both" in drawn
        term.press("c")  # run to the end
        drawn = term.wait(r"DONE SUCCESS (\d+)")
        assert int(term.match.group(1)) > 2
        assert "per-node timing" in drawn and "Flaky" in drawn and "result: SUCCESS" in drawn
    finally:
        term.close()


def test_cli_run_breakpoint_then_q_stops_the_run(tmp_path):
    log = tmp_path / "run.jsonl"
    term = Term(
        [
            "-m",
            "bt_blind",
            "run",
            "examples/hello",
            "--rig",
            "null",
            "--break",
            "Wait",
            "--log",
            str(log),
        ]
    )
    try:
        drawn = term.wait("breakpoint: Wait started RUNNING")
        assert "PAUSED" in drawn and "Greet" in drawn
        term.press("q")
        drawn = term.wait(r"INTERRUPTED: stopped by the user \(q\) \(1 ticks")
        term.child.expect(pexpect.EOF)
        term.child.close()
        assert term.child.exitstatus == 130
    finally:
        term.close()
    # the log of the stopped run replays: right arrow, next event, quit
    term = Term(["-m", "bt_blind", "replay", str(log)])
    try:
        drawn = term.wait("REPLAY")
        assert "tick 0 " in drawn
        term.press("\x1b[C")
        term.wait("tick 1 ")
        drawn = term.wait("info +Greet: hello", after=True)  # the event feed at tick 1
        assert "✔ Greet" in drawn
        term.press("q")
        term.child.expect(pexpect.EOF)
    finally:
        term.close()
