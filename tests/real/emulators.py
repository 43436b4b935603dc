"""The emulated UR controller in a process of its own, for the wire tests.

ur_rtde's constructors hold the GIL, so the emulator cannot share the test's
process; each one binds a loopback address of its own (127.0.0.0/8 is all
loopback), so tests run side by side on ur_rtde's fixed ports.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest


class URControllerProcess:
    """``python -m hardware.ur.controller_emulator`` on a fresh loopback address; stdin commands."""

    def __init__(self) -> None:
        self.host = f"127.{random.randint(2, 250)}.{os.getpid() % 250 + 1}.{random.randint(2, 250)}"
        self.log = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hardware.ur.controller_emulator", "--host", self.host],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.log,
            text=True,
        )
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if line.startswith("ready"):
                return
            if not line and self.proc.poll() is not None:
                break
        raise RuntimeError("the emulator did not start")

    def say(self, command: str) -> str:
        """Send one stdin command; its one-line answer."""
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def messages(self) -> str:
        """What the controller printed on stderr so far (program stops and their reasons)."""
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def close(self) -> None:
        """Quit the emulator (kill it if it does not quit)."""
        try:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.flush()
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
        self.log.close()

    def state(self) -> dict[str, Any]:
        """The emulated controller's state (``state`` on stdin)."""
        return json.loads(self.say("state"))


@pytest.fixture
def ur_emulator() -> Iterator[URControllerProcess]:
    """An emulated UR controller over the simulated default scene."""
    emu = URControllerProcess()
    try:
        yield emu
    finally:
        emu.close()


ROOT = Path(__file__).resolve().parents[2]


def emulated_config(tmp_path: Path) -> tuple[Path, str]:
    """A copy of configs/emulated.yaml on a loopback address and ports of this test's own."""
    from hardware.emulate import loopback_config

    return loopback_config(ROOT / "configs" / "emulated.yaml", tmp_path)


#: Held while a whole emulated rig runs: at most :data:`RIG_SLOTS` at a time on this
#: machine. One rig (a PyBullet world at 150 Hz and a 500 Hz RTDE server, with a client
#: beside it) takes about a third of one core here (measured: 5.4 s of CPU for the
#: emulator and 11.1 s for the run over a 50 s run), so two fit beside each other for the
#: CPU; but a real-time run's outcome rests on its cycles' timing, and with two rigs side
#: by side the paper's tree through the drivers ended FAILURE once in 13 suites (it
#: otherwise clears the can). One at a time, then, unless asked for more.
RIG_LOCK = Path(tempfile.gettempdir()) / "bt-blind-rig-emulator.lock"  # slot i: .i.lock

#: How many emulated rigs may run at once (``BT_BLIND_TEST_RIGS=2``: the suite in about
#: 265 s instead of about 385 s here, at the risk above).
RIG_SLOTS = int(os.environ.get("BT_BLIND_TEST_RIGS", "1"))

_slot_depth = 0  # how deep this process holds a rig slot


@contextlib.contextmanager
def rig_slot() -> Iterator[None]:
    """Hold one of :data:`RIG_SLOTS` rig slots (once per process: a holder may enter it again)."""
    global _slot_depth
    if _slot_depth:
        _slot_depth += 1
        try:
            yield
        finally:
            _slot_depth -= 1
        return
    import fcntl

    files = [RIG_LOCK.with_suffix(f".{i}.lock") for i in range(max(RIG_SLOTS, 1))]
    while True:
        for path in files:
            lock = path.open("w")
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                lock.close()
                continue
            _slot_depth = 1
            try:
                yield
            finally:
                _slot_depth = 0
                lock.close()  # closing the file releases the lock
            return
        time.sleep(0.1)


@pytest.fixture
def emulated_rig_slot() -> Iterator[None]:
    """The rig slot, taken in the test's setup: the wait for it is the setup's time in
    ``--durations``, not the test's own."""
    with rig_slot():
        yield


class RigEmulator:
    """``bt-blind emulate`` on a config of this test's own; stdin commands.

    Holds the rig slot (:func:`rig_slot`) until :meth:`close` or :meth:`kill`.
    """

    def __init__(self, tmp_path: Path, *args: str) -> None:
        self._slot = contextlib.ExitStack()
        self._slot.enter_context(rig_slot())
        self.config, self.host = emulated_config(tmp_path)
        err = tmp_path / "emulate.stderr"
        with err.open("w") as stderr:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "bt_blind", "emulate", "--config", str(self.config), *args],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=stderr,
                text=True,
                cwd=ROOT,
            )
        self.ready = self.proc.stdout.readline()
        self.stderr = err
        if not self.ready.startswith("ready:"):
            self.kill()  # and free the slot for the next rig
            raise AssertionError((self.ready, err.read_text()[-2000:]))

    def program_stops(self) -> list[str]:
        """Why the controller stopped each control program so far (its log, in order)."""
        marker = "controller: program stopped: "
        return [
            line.split(marker, 1)[1]
            for line in self.stderr.read_text().splitlines()
            if marker in line
        ]

    def say(self, command: str) -> str:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def kill(self) -> None:
        """Kill it (a test that froze or killed it) and let the next emulated rig start."""
        try:
            self.proc.kill()
            self.proc.wait(10)
        finally:
            self._slot.close()

    def close(self) -> dict:
        """Quit (and let the next emulated rig start); the ground truth it printed."""
        try:
            out = self.proc.communicate("quit\n", timeout=20)[0]
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return {}
        finally:
            self._slot.close()
        return json.loads(out.split("truth: ", 1)[1])
