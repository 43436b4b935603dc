"""How long a run on the emulated robot takes to end after a fault, and how the program stopped.

Usage::

    python benchmarks/bench_stop_time.py                      # every fault below, once
    python benchmarks/bench_stop_time.py frozen sigterm --repeat 3

For each fault: ``bt-blind emulate`` on a loopback copy of ``configs/emulated.yaml``, then
``bt-blind run clear_table --rig real`` against it; ``--after`` seconds into the run (the
first sweep) the fault comes, and the time until the run's process exits is taken, with
its exit code, its one ``bt-blind:`` line and the emulator's log of program stops. The
faults: ``frozen`` (SIGSTOP to the emulator: controller, skin and gripper all freeze),
``killed`` (SIGKILL to it), ``sigterm`` (to the run), ``ctrl-c`` (SIGINT to the run's
process group, as a terminal sends it), and any command of the emulator's stdin
(``"skin stop"``, ``"gripper delay 1.5"``, ``reset``, ``"script restart"``, ...).

Targets (docs/real-robot.md): a frozen or killed controller ends the run within 5 s with
exit 3; a stopped skin or a gripper slower than its timeout within 2 s of that limit;
SIGTERM or Ctrl-C within 2 s, the arm stopped by the host (``Received stop script!``), not
by the controller's watchdog. Wall-clock figures: they live here, not in the tests.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hardware.emulate import loopback_config  # noqa: E402

FAULTS = (
    "frozen",
    "killed",
    "sigterm",
    "ctrl-c",
    "skin stop",
    "gripper delay 1.5",
    "reset",
    "script restart",
)


def _program_stops(log: Path) -> list[str]:
    marker = "program stopped: "
    return [line.split(marker, 1)[1].strip() for line in log.open() if marker in line]


def stop_time(fault: str, after: float = 9.0, tree: str = "clear_table") -> dict:
    """One run with ``fault`` ``after`` seconds in: exit code, seconds to exit, line, stops."""
    tmp = Path(tempfile.mkdtemp(prefix="bt_blind_stop_"))
    config, _host = loopback_config(ROOT / "configs" / "emulated.yaml", tmp)
    err_log = tmp / "emulate.stderr"
    with err_log.open("w") as emu_err:
        emu = subprocess.Popen(
            [sys.executable, "-m", "bt_blind", "emulate", "--config", str(config)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=emu_err,
            text=True,
            cwd=ROOT,
        )
    try:
        ready = emu.stdout.readline()
        if not ready.startswith("ready:"):
            raise RuntimeError(f"the emulator did not start: {ready!r}")
        run = subprocess.Popen(
            [sys.executable, "-m", "bt_blind", "run", tree, "--rig", "real"]
            + ["--config", str(config), "--viz", "none", "--json"],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        time.sleep(after)
        t0 = time.monotonic()
        if fault == "frozen":
            os.kill(emu.pid, signal.SIGSTOP)
        elif fault == "killed":
            os.kill(emu.pid, signal.SIGKILL)
        elif fault == "sigterm":
            os.kill(run.pid, signal.SIGTERM)
        elif fault == "ctrl-c":
            os.killpg(run.pid, signal.SIGINT)
        else:
            emu.stdin.write(fault + "\n")
            emu.stdin.flush()
        _out, err = run.communicate(timeout=60)
        seconds = time.monotonic() - t0
    finally:
        if fault == "frozen":
            os.kill(emu.pid, signal.SIGCONT)
            time.sleep(1.0)  # thawed, the controller's watchdog sees the kicks have stopped
        try:
            emu.stdin.write("quit\n")
            emu.stdin.flush()
            emu.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            emu.kill()
    lines = [line for line in err.splitlines() if line.startswith("bt-blind")]
    return {
        "fault": fault,
        "exit": run.returncode,
        "seconds": seconds,
        "line": lines[-1] if lines else "",
        "stops": _program_stops(err_log),
    }


def main(argv: list[str] | None = None) -> int:
    """Run each fault ``--repeat`` times and print one row per run, then the medians."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("faults", nargs="*", default=list(FAULTS), help="faults (default: all)")
    ap.add_argument("--repeat", type=int, default=1, metavar="N")
    ap.add_argument("--after", type=float, default=9.0, metavar="S", help="seconds into the run")
    args = ap.parse_args(argv)
    times: dict[str, list[float]] = {}
    for fault in args.faults:
        for _ in range(max(args.repeat, 1)):
            r = stop_time(fault, args.after)
            times.setdefault(fault, []).append(r["seconds"])
            print(
                f"{fault:18s} exit {r['exit']:>3}  {r['seconds']:5.2f} s  stops {r['stops']}"
                f"  | {r['line'][:140]}",
                flush=True,
            )
    if max(args.repeat, 1) > 1:
        for fault, ts in times.items():
            print(f"{fault:18s} median {statistics.median(ts):.2f} s over {len(ts)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
