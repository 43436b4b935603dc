"""The ``bt-blind plot`` subcommand: a top-down picture of a run from its tick log (:mod:`bt_blind.plot`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from bt_blind.errors import EXIT_OK, UsageError

__all__ = ["register", "cmd_plot"]


def register(subparsers: Any) -> None:
    """Add ``plot RUN.jsonl [-o FILE.png]`` to an argparse subparsers object."""
    p = subparsers.add_parser(
        "plot",
        help="draw a run from its tick log: contacts, scans, estimates, grasps, true outlines",
        description="Draw a top-down PNG of a run from the tick log of 'bt-blind run --log': "
        "the contacting pad's footprint, the scan lines, the F/T contacts and their directions, "
        "fitted outlines, the centre estimate, every grasp attempt and the basket; in simulation "
        "also the objects' true outlines at the start, when touched and at the end.",
    )
    p.add_argument("log", metavar="RUN.jsonl", help="the tick log")
    p.add_argument(
        "-o",
        "--output",
        metavar="FILE.png",
        default=None,
        help="where to write the picture (default: the log's path with .png)",
    )
    p.set_defaults(func=cmd_plot)


def cmd_plot(args: argparse.Namespace) -> int:
    """Read the log (a located error, exit 2, if it is not one), draw it, say where."""
    from bt_blind.plot import plot_run
    from bt_blind.ticklog import read_log

    out = Path(args.output) if args.output else Path(args.log).with_suffix(".png")
    if out.suffix.lower() != ".png":
        raise UsageError(f"-o {out}: the picture is a PNG; give a name ending in .png")
    if not out.resolve().parent.is_dir():
        raise UsageError(f"-o {out}: no such folder {out.resolve().parent}")
    log = read_log(args.log)
    if log.truncated:
        print(
            f"{args.log}:{len(log.ticks) + len(log.truth) + 2}:1: warning: the last line was cut "
            "short (the run was killed); drawing the lines before it",
            file=sys.stderr,
        )
    plot_run(log, out)
    print(f"wrote {out}")
    return EXIT_OK
