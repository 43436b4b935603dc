"""``bt-blind calibrate skin|ft|table CONFIG``: measure a real rig's sensors and table for its config.

* ``skin``: records the pads at rest (``--seconds``, default 10) and prints each
  pad's mean and standard deviation, and the touch detector's threshold at the
  config's ``k`` that keeps false alarms under ``--target`` per hour (default 1,
  all pads together), with the expected rate at the config's setting and at
  the proposal. Nothing moves; keep the arm still and nothing touching it.
* ``ft``: records the wrist F/T at rest (``--seconds``, default 5) through
  RTDE's receive interface and prints its noise and drift per axis, and the
  guards (the trees' ``force_threshold`` and ``landing_threshold``) that
  noise alone crosses less than ``--target`` times an hour, read as the guards
  read the sensor (every sample as a 20 ms mean). Nothing moves.
* ``table``: touches the table off with the fingertips at ``--points`` (3 to 5)
  points of the scan area, slowly and force-guarded, every motion inside the
  config's safety envelope with its floor ``--depth`` lower (so a table up to
  that much below the config's is found), and prints the table height at the
  scan area's centre and its tilt. ``--dry-run`` rehearses it in the
  simulation behind the same envelope (``--scene``, ``--object``: a scene's
  ``table_z`` puts its table off the config's).

``--write`` puts the result into the config (``skin.detector``, ``ft``,
``workspace.table_z``), keeping its comments; ``--json`` prints one JSON object.
Exit codes: 0 done, 2 a bad config or argument, 3 a device that does not
answer or a touch-off that could not be made, 130 interrupted (the arm stopped).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from typing import Any

import numpy as np

from bt_blind.errors import EXIT_OK, ConfigError, HardwareError, UsageError
from hardware.errors import HardwareInputError
from hardware.interfaces import RigFault

__all__ = ["register", "calibrate_skin", "calibrate_ft", "calibrate_table"]


def register(subparsers: Any) -> None:
    """Add the ``calibrate`` subcommand and its three targets."""
    p = subparsers.add_parser(
        "calibrate",
        help="measure a real rig's skin noise, F/T noise or table plane for its config",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    targets = p.add_subparsers(dest="what", metavar="TARGET", required=True)
    for name, seconds, text in (
        ("skin", 10.0, "the pads at rest: noise, and the touch detector's threshold"),
        ("ft", 5.0, "the wrist F/T at rest: noise, drift, and the guards they allow"),
        ("table", None, "guarded touch-offs of the table: its height and tilt"),
    ):
        t = targets.add_parser(name, help=text, description=text)
        t.add_argument("config", metavar="CONFIG", help="rig configuration YAML")
        if seconds is not None:
            t.add_argument(
                "--seconds", type=float, default=seconds, help=f"recording (default {seconds:g} s)"
            )
            t.add_argument(
                "--target",
                dest="per_hour",
                type=float,
                default=1.0,
                help="false alarms per hour the proposal keeps below (default 1)",
            )
        else:
            t.add_argument(
                "--points", type=int, default=4, help="touch-off points, 3 to 5 (default 4)"
            )
            t.add_argument(
                "--depth",
                type=float,
                default=0.03,
                help="how far below the config's table the search may go (m, default 0.03)",
            )
            t.add_argument("--dry-run", action="store_true", help="rehearse in the simulation")
            where = t.add_mutually_exclusive_group()
            where.add_argument("--scene", default=None, help="--dry-run: scene file")
            where.add_argument(
                "--object", action="append", default=[], metavar="TYPE:X,Y[,YAW]",
                help="--dry-run: an object to place (repeatable)",
            )  # fmt: skip
        t.add_argument("--json", action="store_true", help="print the result as one JSON object")
        t.add_argument("--write", action="store_true", help="put the result into CONFIG")
        t.set_defaults(func=_cmd_calibrate)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from bt_blind.rigs import located
    from hardware.rig_config import load_rig_config

    if args.what != "table":
        if not 0.5 <= args.seconds <= 600:
            raise UsageError(f"--seconds must be between 0.5 and 600 (got {args.seconds})")
        if not args.per_hour > 0:
            raise UsageError(f"--target must be a positive rate per hour (got {args.per_hour})")
    try:
        config = load_rig_config(args.config)
    except HardwareInputError as e:
        raise located(e, ConfigError) from None
    try:
        if args.what == "skin":
            result, updates = calibrate_skin(config, args.seconds, args.per_hour)
        elif args.what == "ft":
            result, updates = calibrate_ft(config, args.seconds, args.per_hour)
        else:
            result, updates = calibrate_table(config, args)
    except RigFault as exc:
        raise HardwareError(str(exc)) from None
    if args.write:
        from hardware.calibration import write_config

        write_config(config.path, updates)
        result["written"] = config.path
    if args.json:
        print(json.dumps(result), flush=True)
    else:
        _print_result(args.what, result)
    return EXIT_OK


# --------------------------------------------------------------------------- skin


def calibrate_skin(config: Any, seconds: float, per_hour: float = 1.0) -> tuple[dict, dict]:
    """Record the pads at rest for ``seconds``; the JSON-ready result and the config updates."""
    from bt_blind.cli_rig import record_skin
    from hardware.calibration import false_alarms_per_hour, pad_noise, propose_detector

    sc = config.skin
    names = [p.name for p in sc.pads]
    frames, stats = record_skin(config, seconds)
    if len(frames) < 10:
        raise RigFault(
            f"skin: {len(frames)} datagrams on udp {stats['address']} in {seconds:g} s "
            "(need at least 10; is the skin controller sending here?)"
        )
    pressures = np.array([f.pressures for f in frames], dtype=float)
    pads = pad_noise(names, pressures)
    span = frames[-1].received - frames[0].received
    rate = (len(frames) - 1) / span if span > 0 else sc.rate_hz
    det = sc.detector
    stds = [p.std for p in pads]
    common = {"window": det.window, "rate_hz": sc.rate_hz, "min_std": det.min_std}
    threshold, rate_at = propose_detector(stds, k=det.k, target=per_hour, **common)
    now = false_alarms_per_hour(stds, k=det.k, threshold=det.threshold, **common)
    result = {
        "config": config.path,
        "seconds": round(seconds, 3),
        "frames": len(frames),
        "rate_hz": round(rate, 2),
        "pads": [{"name": p.name, "mean": round(p.mean, 5), "std": round(p.std, 5)} for p in pads],
        "detector": {"k": det.k, "threshold": threshold},
        "false_alarms_per_hour": _rate(rate_at),
        "config_detector": {"k": det.k, "threshold": det.threshold},
        "config_false_alarms_per_hour": _rate(now),
        "target_per_hour": per_hour,
    }
    return result, {"skin": {"detector.k": det.k, "detector.threshold": threshold}}


def _rate(v: float) -> float:
    """A rate per hour, rounded to what it can mean (three significant digits)."""
    return float(f"{v:.3g}")


# --------------------------------------------------------------------------- F/T


def calibrate_ft(config: Any, seconds: float, per_hour: float = 1.0) -> tuple[dict, dict]:
    """Record the wrist wrench at rest for ``seconds``; the result and the config updates."""
    from hardware.calibration import ft_noise, propose_ft_guards
    from hardware.ur import RTDE_PORT, probe_rtde

    rc = config.robot
    probe_rtde(rc.ip, RTDE_PORT, rc.connect_timeout)
    import rtde_receive

    try:
        receive = rtde_receive.RTDEReceiveInterface(rc.ip, rc.rtde_frequency)
    except RuntimeError as exc:
        raise RigFault(f"UR at {rc.ip}: RTDE receive interface failed: {exc}") from None
    times, wrenches, speeds = [], [], []
    try:
        end = time.monotonic() + seconds
        last = None
        while time.monotonic() < end:
            stamp = float(receive.getTimestamp())
            if stamp != last:
                last = stamp
                times.append(stamp)
                wrenches.append(list(receive.getActualTCPForce()))
                speeds.append(float(np.abs(receive.getActualQd()).max()))
            time.sleep(0.5 / rc.rtde_frequency)
    finally:
        receive.disconnect()
    if len(times) < 10:
        raise RigFault(
            f"UR at {rc.ip}: {len(times)} fresh RTDE states in {seconds:g} s: the controller "
            "is not sending"
        )
    if max(speeds) > 0.01:
        raise RigFault(
            f"UR at {rc.ip}: the arm moved during the recording (a joint at "
            f"{max(speeds):.3f} rad/s): the F/T noise is measured at rest"
        )
    noise = ft_noise(np.array(times), np.array(wrenches))
    guards = propose_ft_guards(noise, target=per_hour)
    result = {
        "config": config.path,
        "seconds": round(noise.seconds, 3),
        "samples": noise.samples,
        "force_std": [round(v, 4) for v in noise.force_std],
        "guard_force_std": [round(v, 4) for v in noise.guard_force_std or noise.force_std],
        "torque_std": [round(v, 5) for v in noise.torque_std],
        "drift_per_s": [round(v, 5) for v in noise.drift_per_s],
        "guards": guards,
        "target_per_hour": per_hour,
    }
    updates = {
        "ft": {
            "force_std": result["force_std"],
            "torque_std": result["torque_std"],
            "drift_per_s": result["drift_per_s"],
            **{f"guards.{k}": v for k, v in guards.items()},
        }
    }
    return result, updates


# --------------------------------------------------------------------------- table


def calibrate_table(config: Any, args: argparse.Namespace) -> tuple[dict, dict]:
    """Touch the table off at ``args.points`` points; the result and the config updates."""
    from bt_blind.rigs import located, scene_of
    from bt_blind.touchoff import (
        TouchOffError,
        TouchOffParams,
        touch_points,
        touch_table,
        touchoff_limits,
    )
    from hardware.calibration import fit_table
    from hardware.real_rig import make_real_rig

    if not 3 <= args.points <= 5:
        raise UsageError(f"--points must be 3, 4 or 5 (got {args.points})")
    if not 0.0 < args.depth <= 0.10:
        raise UsageError(f"--depth must be in (0, 0.10] m (got {args.depth})")
    if (args.scene or args.object) and not args.dry_run:
        raise UsageError("--scene and --object apply to --dry-run only")
    scene = scene_of(args.scene, args.object)
    params = TouchOffParams(depth=float(args.depth))
    lowered = dataclasses.replace(config, limits=touchoff_limits(config.limits, params.depth))
    ws = config.workspace
    points = touch_points(ws.x_range, ws.y_range, args.points, params.inset)
    try:
        rig = make_real_rig(lowered, dry_run=args.dry_run, scene=scene)
    except HardwareInputError as e:
        raise located(e, ConfigError) from None
    try:
        if not args.json:
            print(
                f"calibrate table: {len(points)} touch-offs, force-guarded, "
                f"{params.slow_speed * 1000:.0f} mm/s at the table; keep clear of the arm",
                flush=True,
            )
        say = None if args.json else (lambda p: print(f"  touched at ({p[0]:+.3f}, {p[1]:.3f}): "
                                                      f"z = {p[2]:+.4f} m", flush=True))  # fmt: skip
        touched = touch_table(rig, points, params, report=say)
    except TouchOffError as exc:
        raise HardwareError(f"calibrate table: {exc}") from None
    finally:
        rig.safe_stop()
        rig.close()
    center = ((ws.x_range[0] + ws.x_range[1]) / 2.0, (ws.y_range[0] + ws.y_range[1]) / 2.0)
    plane = fit_table(touched, center)
    result = {
        "config": config.path,
        "rig": "dry run" if args.dry_run else "real",
        "table_z": round(plane.table_z, 5),
        "config_table_z": ws.table_z,
        "tilt_deg": round(plane.tilt_deg, 4),
        "gradient": [round(v, 6) for v in plane.gradient],
        "center": list(plane.center),
        "residual_m": round(plane.residual, 5),
        "points": [[round(v, 5) for v in p] for p in touched],
    }
    return result, {"workspace": {"table_z": result["table_z"]}}


# --------------------------------------------------------------------------- output


def _print_result(what: str, r: dict) -> None:
    out = sys.stdout
    if what == "skin":
        print(f"calibrate skin ({r['config']}): {r['frames']} frames in {r['seconds']:g} s, "
              f"{r['rate_hz']:g} Hz", file=out)  # fmt: skip
        for p in r["pads"]:
            print(f"  pad {p['name']:<20} mean {p['mean']:+.4f}  std {p['std']:.4f}", file=out)
        c, d = r["config_detector"], r["detector"]
        print(f"  config's detector k {c['k']:g}, threshold {c['threshold']:g}: "
              f"{r['config_false_alarms_per_hour']:g} false alarms per hour", file=out)  # fmt: skip
        print(f"  proposed  detector k {d['k']:g}, threshold {d['threshold']:g}: "
              f"{r['false_alarms_per_hour']:g} false alarms per hour "
              f"(target {r['target_per_hour']:g})", file=out)  # fmt: skip
    elif what == "ft":
        print(
            f"calibrate ft ({r['config']}): {r['samples']} states in {r['seconds']:g} s", file=out
        )
        print(f"  force std  (N)   {r['force_std']}", file=out)
        print(f"  20 ms mean (N)   {r['guard_force_std']}  (what the guards read)", file=out)
        print(f"  torque std (N m) {r['torque_std']}", file=out)
        print(f"  drift      (N/s) {r['drift_per_s']}", file=out)
        sets = " ".join(f"--set {k}={v:g}" for k, v in r["guards"].items())
        print(
            f"  guards with under {r['target_per_hour']:g} false alarm per hour: {sets}", file=out
        )
    else:
        print(f"  table at z = {r['table_z']:+.4f} m at ({r['center'][0]:g}, {r['center'][1]:g}) "
              f"(the config says {r['config_table_z']:+.4f}), tilt {r['tilt_deg']:.3f} deg, "
              f"largest residual {1000 * r['residual_m']:.1f} mm", file=out)  # fmt: skip
    if "written" in r:
        print(f"  written to {r['written']}", file=out)
    out.flush()
