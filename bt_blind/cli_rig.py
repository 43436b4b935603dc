"""``bt-blind check-rig CONFIG``: connect to every device of a real rig and print live readings.

Nothing moves. For each part, with bounded timeouts:

* skin: listens on the configured UDP address for ``--duration`` seconds and
  reports the datagram rate, drops, malformed datagrams, and each pad's
  latest pressure and contact flag (through the same touch detector as runs);
* gripper: connects over Modbus TCP and reads width, fingertip offset, busy,
  grip detected and the safety bits;
* robot: checks the RTDE handshake, then opens ur_rtde's *receive* interface
  only (no control script is uploaded) and reads the TCP pose, joint angles,
  the wrist wrench, the safety mode and the protective-stop flag.

Each part is also checked for readiness, every miss named under ``problems``:
the robot in RUNNING mode, safety mode NORMAL, neither protective- nor
emergency-stopped, the speed slider at 100 %, in remote control (the dashboard
server) and on PolyScope 5 (the e-Series'); the gripper's safety bits clear; the skin's ``sender`` set
and its fault flag clear.

A part that fails does not stop the others. Exit code 0 when every checked
part answered and is ready, 3 when one did not answer or is not ready, 2 for a
bad config (``path:line:col``).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from typing import Any, TextIO

from bt_blind.errors import EXIT_HARDWARE, EXIT_OK, ConfigError, UsageError
from hardware.errors import HardwareInputError
from hardware.interfaces import RigFault
from hardware.real_rig import PAYLOAD_TOLERANCE

__all__ = ["register", "check_rig", "record_skin", "PARTS"]

PARTS = ("skin", "gripper", "robot")


def register(subparsers: Any) -> None:
    """Add the ``check-rig`` subcommand."""
    p = subparsers.add_parser(
        "check-rig",
        help="connect to the real rig's devices, print live readings, check each is ready (no motion)",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument(
        "config", metavar="CONFIG", help="rig configuration YAML (e.g. configs/ur10e_airskin.yaml)"
    )
    p.add_argument(
        "--only",
        metavar="PARTS",
        default=",".join(PARTS),
        help="comma-separated parts to check: skin, gripper, robot (default all)",
    )
    p.add_argument(
        "--duration", type=float, default=1.0, help="seconds to listen to the skin (default 1.0)"
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        help="connection timeout in seconds (default: the config's)",
    )
    p.add_argument("--json", action="store_true", help="print the readings as one JSON object")
    p.set_defaults(func=_cmd_check_rig)


def _cmd_check_rig(args: argparse.Namespace) -> int:
    from bt_blind.rigs import located
    from hardware.rig_config import load_rig_config

    parts = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [s for s in parts if s not in PARTS]
    if unknown or not parts:
        raise UsageError(
            f"--only: unknown part(s) {', '.join(unknown) or '(none)'}; choose from {', '.join(PARTS)}"
        )
    if not 0.05 <= args.duration <= 60.0:
        raise UsageError(f"--duration must be between 0.05 and 60 s (got {args.duration})")
    if args.timeout is not None and not 0.05 <= args.timeout <= 60.0:
        raise UsageError(f"--timeout must be between 0.05 and 60 s (got {args.timeout})")
    try:
        config = load_rig_config(args.config)
    except HardwareInputError as e:
        raise located(e, ConfigError) from None
    report = check_rig(config, parts=parts, duration=args.duration, timeout=args.timeout)
    if args.json:
        print(json.dumps(report), flush=True)
    else:
        print_report(report, sys.stdout)
    return EXIT_OK if report["ok"] else EXIT_HARDWARE


def check_rig(
    config: Any,
    *,
    parts: list[str] | tuple[str, ...] = PARTS,
    duration: float = 1.0,
    timeout: float | None = None,
) -> dict:
    """Check each part of a :class:`~hardware.rig_config.RigConfig`; a JSON-ready report."""
    checks = {"skin": _check_skin, "gripper": _check_gripper, "robot": _check_robot}
    out: dict[str, Any] = {"config": config.path, "name": config.name, "parts": {}}
    for part in parts:
        t0 = time.monotonic()
        try:
            data = checks[part](config, duration=duration, timeout=timeout)
            problems = data.pop("problems", [])
            entry = {"ok": not problems, **data, "problems": problems}
            if problems:
                entry["error"] = "not ready: " + "; ".join(problems)
        except RigFault as exc:
            entry = {"ok": False, "error": str(exc)}
        except Exception as exc:  # a driver bug must not hide the other parts
            entry = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        entry["seconds"] = round(time.monotonic() - t0, 3)
        out["parts"][part] = entry
    out["ok"] = all(p["ok"] for p in out["parts"].values())
    return out


def record_skin(config: Any, seconds: float) -> tuple[list, dict]:
    """Listen to the config's skin for ``seconds``: the frames received and the receiver's stats."""
    from hardware.airskin import UdpSkinReceiver

    sc = config.skin
    receiver = UdpSkinReceiver(sc.host, sc.port, len(sc.pads), sender=sc.sender)
    receiver.start()
    try:
        time.sleep(seconds)
        return receiver.drain(), receiver.stats()
    finally:
        receiver.close()


def _check_skin(config: Any, *, duration: float, timeout: float | None) -> dict:
    from hardware.touch import TouchBank

    sc = config.skin
    names = [p.name for p in sc.pads]
    frames, stats = record_skin(config, duration)
    if not frames:
        hint = (
            f"; {stats['malformed']} malformed: {stats['last_error']}" if stats["malformed"] else ""
        )
        if stats["foreign"]:
            hint += (
                f"; {stats['foreign']} from other hosts (last {stats['last_foreign']}), "
                f"dropped: skin.sender is {stats['sender']}"
            )
        raise RigFault(f"skin: no datagram on udp {stats['address']} within {duration:.1f} s{hint}")
    bank = TouchBank(names, sc.detector)
    for f in frames:
        bank.update(dict(zip(names, f.pressures, strict=False)))
    last = frames[-1]
    span = frames[-1].received - frames[0].received
    rate = (len(frames) - 1) / span if span > 0 else None
    problems = []
    if stats["sender"] is None:
        problems.append(
            "skin.sender is not set: datagrams from any host would be taken for the skin's"
        )
    if last.flags & 1:
        problems.append("the skin controller's fault flag is set")
    return {
        "problems": problems,
        "address": stats["address"],
        "frames": len(frames),
        "rate_hz": round(rate, 1) if rate is not None else None,
        "expected_hz": sc.rate_hz,
        "dropped": stats["dropped"],
        "malformed": stats["malformed"],
        "sender": stats["sender"],
        "foreign": stats["foreign"],
        "fault_flag": bool(last.flags & 1),
        "pads": {
            n: {"pressure": round(float(v), 4), "contact": n in bank.contacts()}
            for n, v in zip(names, last.pressures, strict=False)
        },
    }


def _check_gripper(config: Any, *, duration: float, timeout: float | None) -> dict:
    from hardware.onrobot import RGGripper

    gc = config.gripper
    g = RGGripper(
        gc.ip,
        gc.port,
        gc.unit,
        model=gc.model,
        timeout=timeout if timeout is not None else gc.timeout,
        use_fingertip_offset=gc.use_fingertip_offset,
    )
    try:
        g.connect()
        s = g.poll()
    finally:
        g.close()
    safety = s.safety_message()
    return {
        "problems": [f"safety bits set: {safety}"] if safety else [],
        "address": g.where,
        "width_m": round(s.width_with_offset if gc.use_fingertip_offset else s.width, 4),
        "fingertip_offset_m": round(s.fingertip_offset, 4),
        "busy": s.busy,
        "grip_detected": s.grip_detected,
        "status_register": s.raw_status,
        "safety": s.safety_message(),
    }


def _check_robot(config: Any, *, duration: float, timeout: float | None) -> dict:
    from hardware.ur import RTDE_PORT, probe_rtde

    rc = config.robot
    t = timeout if timeout is not None else rc.connect_timeout
    probe_rtde(rc.ip, RTDE_PORT, t)
    import rtde_receive

    try:
        receive = rtde_receive.RTDEReceiveInterface(rc.ip, rc.rtde_frequency)
    except RuntimeError as exc:
        raise RigFault(f"UR at {rc.ip}: RTDE receive interface failed: {exc}") from None
    try:
        data = {
            "address": f"{rc.ip}:{RTDE_PORT}",
            "tcp_pose": [round(v, 4) for v in receive.getActualTCPPose()],
            "q": [round(v, 4) for v in receive.getActualQ()],
            "wrench": [round(v, 3) for v in receive.getActualTCPForce()],
            "safety_mode": int(receive.getSafetyMode()),
            "robot_mode": int(receive.getRobotMode()),
            "protective_stop": bool(receive.isProtectiveStopped()),
            "emergency_stop": bool(receive.isEmergencyStopped()),
            "speed_slider": round(float(receive.getTargetSpeedFraction()), 3),
            "payload_kg": round(float(receive.getPayload()), 3),
        }
    finally:
        receive.disconnect()
    data.update(_dashboard(rc.ip, t))
    problems = robot_problems(data)
    if not problems:  # a control program starts only on a robot that can run one
        data.update(_check_tool(config, t))
        problems = robot_problems(data)
    data["problems"] = problems
    return data


def _check_tool(config: Any, timeout: float) -> dict:
    """The config's tool as the controller takes it: set it in a control program, read it back.

    What a run does first (``setTcp``, ``setPayload``), then the controller's TCP offset
    and payload against the config's, and the forward kinematics of its actual joints
    with the config's tool against its actual TCP pose: a real arm's calibrated
    kinematics that stray from the nominal ones, or a TCP the controller does not take,
    show here before a run trips on them. Nothing moves; the program ends at once.
    """
    from hardware.real_rig import bounded
    from hardware.ur import URArm, connect_ur
    from hardware.ur.adapter import serialized

    rc = config.robot
    try:
        raw, receive = connect_ur(rc.ip, frequency=rc.rtde_frequency, timeout=timeout)
    except RigFault as exc:
        return {"tool_error": f"setting the config's tool: {exc}"}
    control = serialized(raw)  # one lock for the tool's calls and the cleanup's
    try:
        arm = URArm(control, receive, tcp_offset=rc.tcp_offset, payload=rc.payload)
        # the state read back must come after setTcp and setPayload: a few RTDE periods on
        settled = float(receive.getTimestamp()) + 3.0 / rc.rtde_frequency
        deadline = time.monotonic() + max(timeout, 0.5)
        while (
            float(receive.getTimestamp()) <= settled
            or abs(float(receive.getPayload()) - rc.payload) > PAYLOAD_TOLERANCE
        ) and time.monotonic() < deadline:
            time.sleep(0.01)
        tcp = [float(v) for v in arm.control.getTCPOffset()]
        off = None
        while off is None and time.monotonic() < deadline + 0.5:  # one state for both reads
            off = arm.tcp_error()
        if off is None:
            return {
                "tool_error": f"UR at {rc.ip}: no RTDE state gave the joints and the TCP together"
            }
        return {
            "tcp_offset_set": [round(v, 5) for v in tcp],
            "tcp_offset_config": [round(float(v), 5) for v in rc.tcp_offset],
            "payload_set_kg": round(float(receive.getPayload()), 3),
            "payload_config_kg": round(float(rc.payload), 3),
            "fk_tcp_mm": round(1000.0 * off, 2),
            "fk_tcp_limit_mm": round(1000.0 * rc.tcp_tolerance, 2),
        }
    except (RuntimeError, RigFault) as exc:
        return {"tool_error": f"UR at {rc.ip}: setting the config's tool failed: {exc}"}
    finally:  # each bounded: a link that stops answering must not hold the command
        bounded(control.stopScript, 2.0)
        bounded(control.disconnect, 2.0)
        bounded(receive.disconnect, 0.5)


#: UR's robot and safety modes (the RTDE guide's numbers) that check-rig names.
_ROBOT_MODES = {-1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY", 2: "BOOTING",
                3: "POWER_OFF", 4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE", 7: "RUNNING"}  # fmt: skip
_SAFETY_MODES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY",
                 5: "SAFEGUARD_STOP", 6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP",
                 8: "VIOLATION", 9: "FAULT"}  # fmt: skip
#: The oldest PolyScope ur_rtde's control script runs on for an e-Series arm.
MIN_POLYSCOPE = (5, 0)


def _dashboard(ip: str, timeout: float) -> dict:
    """Remote control and the PolyScope version, from the dashboard server (bounded)."""
    import dashboard_client

    d = dashboard_client.DashboardClient(ip)
    try:
        d.connect(int(max(timeout, 0.1) * 1000))
    except RuntimeError as exc:
        return {"dashboard_error": f"dashboard server at {ip}:29999: {exc}"}
    try:
        return {
            "remote_control": bool(d.isInRemoteControl()),
            "polyscope": str(d.polyscopeVersion()).strip(),
        }
    except RuntimeError as exc:
        return {"dashboard_error": f"dashboard server at {ip}:29999: {exc}"}
    finally:
        d.disconnect()


def robot_problems(data: dict) -> list[str]:
    """What keeps the robot of a check-rig reading from running a tree, each named."""
    out = []
    mode = data.get("robot_mode")
    if mode != 7:
        out.append(
            f"robot mode {_ROBOT_MODES.get(mode, mode)}, not RUNNING "
            "(power on and release the brakes on the teach pendant)"
        )
    safety = data.get("safety_mode")
    if safety != 1:
        out.append(f"safety mode {_SAFETY_MODES.get(safety, safety)}, not NORMAL")
    if data.get("protective_stop"):
        out.append("in a protective stop (find its cause, then unlock it on the teach pendant)")
    if data.get("emergency_stop"):
        out.append("emergency-stopped (release the emergency stop, then power on)")
    slider = data.get("speed_slider")
    if slider is not None and slider < 0.999:
        out.append(
            f"the speed slider is at {100 * slider:.0f} %, not 100 % "
            "(the envelope's speeds and the trees' timeouts assume it)"
        )
    if "tool_error" in data:
        out.append(data["tool_error"])
    if "tcp_offset_set" in data:
        got, want = data["tcp_offset_set"], data["tcp_offset_config"]
        if max(abs(a - b) for a, b in zip(got, want, strict=True)) > 1e-4:
            out.append(f"the controller took TCP {got}, not the config's robot.tcp_offset {want}")
        if abs(data["payload_set_kg"] - data["payload_config_kg"]) > PAYLOAD_TOLERANCE:
            out.append(
                f"the controller's payload reads {data['payload_set_kg']:g} kg after "
                f"setPayload({data['payload_config_kg']:g} kg)"
            )
        if data["fk_tcp_mm"] > data["fk_tcp_limit_mm"]:
            out.append(
                f"the controller's TCP is {data['fk_tcp_mm']:g} mm from where the nominal "
                f"kinematics put it with the config's tool (limit {data['fk_tcp_limit_mm']:g} mm, "
                "robot.tcp_tolerance): a run would trip on it; is the arm's calibration far "
                "from the nominal UR10e?"
            )
    if "dashboard_error" in data:
        out.append(data["dashboard_error"])
    else:
        if not data.get("remote_control"):
            out.append("remote control is off (switch the teach pendant to remote control)")
        version = re.search(r"(\d+)\.(\d+)", data.get("polyscope", ""))
        if version is None:
            out.append(f"unknown PolyScope version {data.get('polyscope')!r}")
        elif (int(version[1]), int(version[2])) < MIN_POLYSCOPE:
            out.append(
                f"PolyScope {version[1]}.{version[2]}: the e-Series' PolyScope 5 is needed "
                "(ur_rtde's control script for a UR10e)"
            )
    return out


def print_report(report: dict, out: TextIO) -> None:
    """The report as plain text, one block per part."""
    print(f"check-rig {report['name']} ({report['config']})", file=out)
    for part, e in report["parts"].items():
        status = "OK  " if e["ok"] else "FAIL"
        print(f"  [{status}] {part} ({e['seconds']:.2f} s)", file=out)
        if not e["ok"] and not e.get("problems"):
            print(f"         {e['error']}", file=out)  # it did not answer
            continue
        for problem in e.get("problems", []):
            print(f"         not ready: {problem}", file=out)
        for k, v in e.items():
            if k in ("ok", "seconds", "pads", "problems", "error"):
                continue
            print(f"         {k}: {v}", file=out)
        for name, pad in e.get("pads", {}).items():
            mark = "  CONTACT" if pad["contact"] else ""
            print(f"         pad {name:<20} {pad['pressure']:>9.4f}{mark}", file=out)
    verdict = "every part answered and is ready" if report["ok"] else "some parts are not ready"
    print(f"  -> {verdict}", file=out, flush=True)
