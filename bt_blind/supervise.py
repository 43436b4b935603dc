"""A run on the robot in a child process, so a crash inside a driver library still ends as a fault.

ur_rtde (1.6.5, the newest) reconnects by itself from its control interface's
receive thread when the link resets. When the controller takes the new
connection at once, that reconnect can take the whole process down with
SIGSEGV (seen in 3 of about 50 emulated link resets, with no call of ours
under way), and Python cannot catch it: the user would see no report and an
exit code no script expects. So the ``bt-blind`` command runs a tree on the
real rig (``run --rig real`` without ``--dry-run``) in a child process of the
same command and waits on it, as a process supervisor does:

* the child's output is the run's own (it inherits stdin, stdout and stderr, so
  the terminal views and stepping work as before) and its exit code is passed on;
* the first SIGINT, SIGTERM or SIGHUP is forwarded to the child as SIGTERM (the
  child stops the arm and ends, exit 130); should the child not end within
  :data:`STOP_BOUND_S` seconds it is killed;
* a child that died of a signal (or was killed) is a rig fault: the controller's
  program is stopped through its dashboard server (the child may have died
  before it stopped the arm), one line names what happened, ``--json`` gets a
  result object, and the exit code is 3.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from typing import TextIO

from bt_blind.status import RunStatus

__all__ = ["SUPERVISED_ENV", "STOP_BOUND_S", "is_supervised", "wants_supervisor", "supervise"]

#: Set (to "1") in the child's environment: the child runs the tree itself.
SUPERVISED_ENV = "BT_BLIND_SUPERVISED"
#: How long (s) the child may take to end after a forwarded stop signal before it is killed
#: (it stops the arm and ends within 2 s whatever the link does; this is the backstop).
STOP_BOUND_S = 10.0
#: How long (s) the dashboard stop after a crash may take.
DASHBOARD_BOUND_S = 2.0

_EXIT_FAULT = RunStatus.FAULT.exit_code
_SIGNALS = tuple(
    s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None
)


def is_supervised() -> bool:
    """Whether this process is a supervised run's child."""
    return os.environ.get(SUPERVISED_ENV) == "1"


def wants_supervisor(argv: Sequence[str]) -> bool:
    """Whether ``argv`` is a run on the real robot (not a dry run) and this process is not
    already the child: argument mistakes are left to the command itself to report."""
    if is_supervised():
        return False
    from bt_blind.cli import build_parser

    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        try:
            args = build_parser().parse_args(list(argv))
        except SystemExit:
            return False
    return (
        getattr(args, "command", None) == "run"
        and getattr(args, "rig", None) == "real"
        and not getattr(args, "dry_run", False)
    )


def supervise(argv: Sequence[str], *, err: TextIO | None = None, out: TextIO | None = None) -> int:
    """Run ``bt-blind ARGV`` in a child process and wait on it; its exit code, or 3 if it
    died of a signal (see the module docstring)."""
    err = err or sys.stderr
    out = out or sys.stdout
    env = dict(os.environ, **{SUPERVISED_ENV: "1"})
    child = subprocess.Popen([sys.executable, "-m", "bt_blind", *argv], env=env)
    forwarded: list[float] = []

    def forward(_signum: int, _frame: object) -> None:
        if forwarded:
            return  # one stop: a second signal must not cut the child's stop short
        forwarded.append(time.monotonic())
        with contextlib.suppress(ProcessLookupError):
            child.send_signal(signal.SIGTERM)

    previous = {s: signal.signal(s, forward) for s in _SIGNALS}
    killed = False
    try:
        while True:
            try:
                code = child.wait(timeout=0.2)
                break
            except subprocess.TimeoutExpired:
                if forwarded and time.monotonic() - forwarded[0] > STOP_BOUND_S:
                    child.kill()
                    killed = True
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if code >= 0 and not killed:
        return code
    if killed:
        what = f"did not end within {STOP_BOUND_S:g} s of the stop signal and was killed"
    elif forwarded:
        what = f"ended by {signal.Signals(-code).name} before it took the signal itself"
    else:
        what = f"died of {signal.Signals(-code).name} (a crash inside a driver library)"
    stopped = _dashboard_stop(argv)
    message = f"the run's process {what}; {stopped}"
    print(f"bt-blind: error: rig fault: {message}", file=err, flush=True)
    if "--json" in argv:
        result = {
            "status": RunStatus.FAULT.value,
            "reason": f"rig fault: {message}",
            "exit_code": _EXIT_FAULT,
            "rig": "real",
            "info": {"rig": "real", "fault": {"device": None, "message": message, "doing": None}},
        }
        print(json.dumps(result), file=out, flush=True)
    return _EXIT_FAULT


def _dashboard_stop(argv: Sequence[str]) -> str:
    """Stop the controller's program through its dashboard server; what happened, in words."""
    from bt_blind.cli import build_parser
    from hardware.rig_config import load_rig_config
    from hardware.ur.dashboard import dashboard_stop

    try:
        args = build_parser().parse_args(list(argv))
        ip = load_rig_config(args.config).robot.ip
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - reported in words
        return f"the controller's program was not stopped by the host (no robot address: {exc})"
    outcome = dashboard_stop(ip, DASHBOARD_BOUND_S)
    if outcome == "stopped":
        return f"the controller's program was stopped through its dashboard server at {ip}"
    return f"the dashboard stop at {ip} was {outcome}; the controller's RTDE watchdog stops the program"
