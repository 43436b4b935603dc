"""The real rig's control cycle through the emulated drivers, against the controller's watchdog.

Usage::

    python benchmarks/bench_cycle_time.py                       # clear_table, 30 s, delays 0/5/20 ms
    python benchmarks/bench_cycle_time.py --seconds 60 --delay 0 --delay 0.02

For each Modbus reply delay (``gripper delay S`` on the emulator's stdin: every reply
of the emulated Compute Box takes S seconds) the script starts ``bt-blind emulate`` on
its own loopback address, runs ``bt-blind run TREE --rig real`` through ur_rtde,
pymodbus and the UDP skin for ``--seconds`` of rig time with a tick log, and reads
the wall time of every tick from the log (``w``). A cycle is the wall time between
two ticks: the rig's ``advance`` (driver polls, health checks, the watchdog kick, the
wait for the 20 ms deadline) and one tick of the tree. Prints one JSON object: per
delay the ticks, the cycle's p50, p99 and max in ms, the cycles over the 20 ms period
and the share of the robot-side RTDE watchdog's period (``robot.watchdog_hz``: 250
ms) the longest cycle took. Timing lives here, never in a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hardware.emulate import loopback_config  # noqa: E402


def cycles_ms(log: Path) -> list[float]:
    """The wall time between consecutive ticks of a tick log, in ms."""
    walls = []
    for line in log.read_text().splitlines():
        row = json.loads(line)
        if row.get("type") == "tick" and "w" in row:
            walls.append(float(row["w"]))
    return [1000.0 * (b - a) for a, b in zip(walls, walls[1:], strict=False)]


def measure(tree: str, seconds: float, delay: float, tmp: Path) -> dict:
    """One emulated run with Modbus replies delayed by ``delay`` s: its cycle statistics."""
    config, _host = loopback_config(ROOT / "configs" / "emulated.yaml", tmp)
    emu = subprocess.Popen(
        [sys.executable, "-m", "bt_blind", "emulate", "--config", str(config)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=ROOT,
    )
    try:
        if not emu.stdout.readline().startswith("ready:"):
            raise RuntimeError("the emulator did not start")
        if delay > 0:
            emu.stdin.write(f"gripper delay {delay}\n")
            emu.stdin.flush()
            emu.stdout.readline()
        log = tmp / f"run-{delay}.jsonl"
        run = subprocess.run(
            [sys.executable, "-m", "bt_blind", "run", tree, "--rig", "real", "--config",
             str(config), "--viz", "none", "--max-time", str(seconds), "--log", str(log)],
            capture_output=True, text=True, cwd=ROOT, timeout=seconds * 3 + 60,
        )  # fmt: skip
    finally:
        emu.kill()
        emu.wait(10)
    c = sorted(cycles_ms(log))
    if not c:
        return {"delay_ms": 1000 * delay, "exit_code": run.returncode, "error": run.stderr[-500:]}
    return {
        "delay_ms": 1000 * delay,
        "exit_code": run.returncode,
        "ticks": len(c) + 1,
        "p50_ms": round(statistics.median(c), 2),
        "p99_ms": round(c[min(len(c) - 1, int(0.99 * len(c)))], 2),
        "max_ms": round(c[-1], 2),
        "over_20ms": sum(1 for v in c if v > 20.5),
        "max_share_of_watchdog": round(c[-1] / 250.0, 3),
    }


def main(argv: list[str] | None = None) -> int:
    """Measure each delay in turn and print the figures as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", default="clear_table")
    ap.add_argument("--seconds", type=float, default=30.0, help="rig seconds per run (default 30)")
    ap.add_argument(
        "--delay",
        type=float,
        action="append",
        help="Modbus reply delay, s (default 0, 0.005, 0.02)",
    )
    args = ap.parse_args(argv)
    delays = args.delay or [0.0, 0.005, 0.02]
    with tempfile.TemporaryDirectory() as d:
        out = [measure(args.tree, args.seconds, delay, Path(d)) for delay in delays]
    print(json.dumps({"tree": args.tree, "seconds": args.seconds, "runs": out}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
