"""``bt-blind emulate [--config FILE] [--scene FILE | --object TYPE:X,Y[,YAW]]``: the rig at the wire.

Serves the UR controller (RTDE, dashboard), the RG6's Compute Box (Modbus TCP)
and the AIRSKIN controller (UDP) on the rig config's addresses, over one
simulated world in real time (:mod:`hardware.emulate`), so ``check-rig`` and
the real rig's drivers can be rehearsed against it before the robot. Fault
commands on stdin (docs/real-robot.md, "Rehearsing on the emulator"). Exit
code 2 for a bad config or scene, 3 when an address cannot be bound.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

from bt_blind.errors import EXIT_HARDWARE, ConfigError, UsageError
from hardware.errors import HardwareInputError

__all__ = ["register"]

#: The shipped config that points the real rig at the emulator.
EMULATED = Path(__file__).resolve().parents[1] / "configs" / "emulated.yaml"


def register(subparsers: Any) -> None:
    """Add the ``emulate`` subcommand."""
    p = subparsers.add_parser(
        "emulate",
        help="emulate the rig's devices at the wire over the simulation (for check-rig, rehearsals)",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument(
        "--config",
        default=str(EMULATED),
        help="rig config whose addresses to serve (default: configs/emulated.yaml)",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scene", default=None, help="scene file (default: the default scene)")
    where.add_argument(
        "--object",
        action="append",
        default=[],
        metavar="TYPE:X,Y[,YAW]",
        help="an object to place (repeatable)",
    )
    p.add_argument(
        "--polyscope",
        default=None,
        metavar="X.Y",
        help="the PolyScope version the controller reports (default 5.11; before 5.10 its "
        "script has no get_inverse_kin_has_solution)",
    )
    p.set_defaults(func=_cmd_emulate)


def _cmd_emulate(args: argparse.Namespace) -> int:
    from bt_blind.rigs import located
    from hardware.emulate import RigEmulator, serve
    from hardware.rig_config import load_rig_config
    from hardware.sim import Scene, SimRig, load_scene, parse_object_spec

    try:
        config = load_rig_config(args.config)
    except HardwareInputError as e:
        raise located(e, ConfigError) from None
    try:
        if args.scene:
            scene = load_scene(args.scene)
        elif args.object:
            import dataclasses

            objects = [parse_object_spec(s) for s in args.object]
            scene = dataclasses.replace(Scene.default(), objects=objects)
        else:
            scene = Scene.default()
    except HardwareInputError as e:
        raise located(e, ConfigError) from None
    except ValueError as e:
        raise UsageError(f"--object: {e}") from None
    version = None
    if args.polyscope is not None:
        m = re.fullmatch(r"(\d+)\.(\d+)(?:\.(\d+))?", args.polyscope.strip())
        if m is None or int(m[1]) != 5:
            raise UsageError(
                f"--polyscope expects a PolyScope 5 version like 5.9 (got {args.polyscope!r})"
            )
        version = (5, int(m[2]), int(m[3] or 0), 0)
    rig = SimRig(scene, limits=None)  # the robot itself: the safety envelope is the client's
    try:
        emulator = RigEmulator(config, rig, version=version)
    except OSError as e:
        rig.close()
        print(f"bt-blind emulate: cannot bind the config's addresses: {e}", file=sys.stderr)
        return EXIT_HARDWARE
    try:
        return serve(emulator)
    finally:
        rig.close()
