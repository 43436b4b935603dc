"""The real setup's YAML config: addresses, tool, table, basket, safety limits, skin pads.

``load_rig_config(path)`` reads a file like ``configs/ur10e_airskin.yaml`` and
returns a :class:`RigConfig`. Every mistake (YAML syntax, unknown or missing
key, wrong type, value out of range, a basket outside the workspace box) is
reported with its place, ``path:line:col: message``, and all mistakes of a
file come in one :class:`RigConfigError` (a
:class:`~hardware.errors.HardwareInputError` whose ``errors`` holds each).
Lines come from the YAML node marks, so they point at the offending value.

The format is documented key by key in ``docs/real-robot.md``; the defaults
here are the ones documented there.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from hardware.airskin.geometry import PAD_LINKS
from hardware.config_reader import ConfigReader, node_kind
from hardware.errors import HardwareInputError, HardwareInputErrors
from hardware.interfaces import PadGeometry, Workspace, quat_from_euler
from hardware.safety import SafetyLimits
from hardware.touch import TouchParams

__all__ = [
    "RigConfig",
    "RobotConfig",
    "GripperConfig",
    "SkinConfig",
    "WatchdogConfig",
    "FtConfig",
    "FT_GUARDS",
    "RigConfigError",
    "load_rig_config",
    "parse_rig_config",
    "PAD_LINKS",
]


@dataclass(frozen=True)
class RobotConfig:
    """The UR10e: where it is and how ur_rtde talks to it."""

    ip: str
    rtde_frequency: float = 500.0
    connect_timeout: float = 3.0
    tcp_offset: tuple[float, ...] = (0.0, 0.0, 0.2, 0.0, 0.0, 0.0)
    payload: float | None = None
    watchdog_hz: float = 4.0
    home_speed: float = 0.5
    #: Seconds without a new RTDE state before the rig stops (the stream runs at 500 Hz).
    state_timeout: float = 0.1
    #: Metres between the controller's TCP and the FK of its joints with tcp_offset, at most.
    tcp_tolerance: float = 0.002


@dataclass(frozen=True)
class GripperConfig:
    """The OnRobot RG6 behind its Compute Box (Modbus TCP)."""

    ip: str
    port: int = 502
    unit: int = 65
    timeout: float = 1.0
    model: str = "rg6"
    max_width: float = 0.15
    max_force: float = 120.0
    effective_width: float = 0.06
    empty_width: float = 0.012
    use_fingertip_offset: bool = True


@dataclass(frozen=True)
class SkinConfig:
    """The AIRSKIN pads: transport, detector and geometry."""

    transport: str = "udp"
    host: str = "127.0.0.1"
    port: int = 50100
    rate_hz: float = 30.0
    stale_timeout: float = 0.5
    detector: TouchParams = field(default_factory=TouchParams)
    pads: tuple[PadGeometry, ...] = ()
    #: The skin controller's address; datagrams from any other are dropped (None: any).
    sender: str | None = None


@dataclass(frozen=True)
class WatchdogConfig:
    """The host-side watchdog: the longest the control loop may go without a cycle."""

    timeout: float = 0.5


@dataclass(frozen=True)
class FtConfig:
    """The wrist F/T sensor at rest as ``bt-blind calibrate ft`` measured it (all optional).

    ``guards`` maps the trees' F/T guard params (``force_threshold``,
    ``landing_threshold``) to the values derived from that noise; a run on the
    real rig (or its dry run) uses them for a tree that declares those params
    and is not given them with ``--set``.
    """

    force_std: tuple[float, ...] | None = None
    torque_std: tuple[float, ...] | None = None
    drift_per_s: tuple[float, ...] | None = None
    guards: dict[str, float] = field(default_factory=dict)


#: The tree params an F/T calibration may set (``ft.guards``).
FT_GUARDS = ("force_threshold", "landing_threshold")


@dataclass(frozen=True)
class RigConfig:
    """A whole real-rig config, validated."""

    path: str
    name: str
    robot: RobotConfig
    gripper: GripperConfig
    skin: SkinConfig
    workspace: Workspace
    limits: SafetyLimits
    watchdog: WatchdogConfig
    ft: FtConfig = field(default_factory=FtConfig)


class RigConfigError(HardwareInputErrors):
    """Every mistake in one rig config; ``errors`` lists them, the first one gives the location."""


_TOP = ("name", "robot", "gripper", "skin", "workspace", "safety", "watchdog", "ft")


def load_rig_config(path: str | Path) -> RigConfig:
    """Read and validate a rig config file; raises :class:`RigConfigError` (or HardwareInputError)."""
    from hardware.textfile import read_text

    return parse_rig_config(read_text(path, "rig config"), str(path))


def parse_rig_config(text: str, path: str = "<config>") -> RigConfig:
    """Validate a rig config given as YAML text (``path`` names it in errors)."""
    loader = yaml.SafeLoader(text)
    try:
        try:
            root = loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            msg = f"YAML syntax error: {exc.problem or exc.context}"
            if mark is None:
                raise HardwareInputError(msg, path) from None
            raise HardwareInputError(msg, path, mark.line + 1, mark.column + 1) from None
        except yaml.YAMLError as exc:
            raise HardwareInputError(f"YAML error: {exc}", path) from None
        if root is None:
            raise HardwareInputError("the rig config is empty", path, 1, 1)
        r = ConfigReader(path, loader)
        cfg = _parse(r, root)
    finally:
        loader.dispose()
    if r.errors:
        raise RigConfigError(r.errors)
    assert cfg is not None
    return cfg


def _parse(r: ConfigReader, root: yaml.Node) -> RigConfig | None:
    top = r.mapping(
        root, "config", _TOP, required=("robot", "gripper", "skin", "workspace", "safety")
    )
    if top is None:
        return None
    name = r.string(top, "name", "config", "real rig") or "real rig"
    robot = _robot(r, top.get("robot"))
    gripper = _gripper(r, top.get("gripper"))
    skin = _skin(r, top.get("skin"))
    limits = _safety(r, top.get("safety"))
    tool = robot.tcp_offset if robot is not None else None
    workspace, limits = _workspace(r, top.get("workspace"), limits, tool)
    wd = WatchdogConfig()
    if "watchdog" in top:
        m = r.mapping(top["watchdog"], "watchdog", ("timeout",))
        if m is not None:
            wd = WatchdogConfig(timeout=r.number(m, "timeout", "watchdog", 0.5, lo=0.05, hi=10.0))
    ft = _ft(r, top.get("ft"))
    if robot is None or gripper is None or skin is None or limits is None or workspace is None:
        return None
    return RigConfig(
        path=r.path,
        name=name,
        robot=robot,
        gripper=gripper,
        skin=skin,
        workspace=workspace,
        limits=limits,
        watchdog=wd,
        ft=ft,
    )


def _ft(r: ConfigReader, node: yaml.Node | None) -> FtConfig:
    if node is None:
        return FtConfig()
    m = r.mapping(node, "ft", ("force_std", "torque_std", "drift_per_s", "guards"))
    if m is None:
        return FtConfig()
    guards: dict[str, float] = {}
    if "guards" in m:
        g = r.mapping(m["guards"], "ft.guards", FT_GUARDS)
        for key in g or {}:
            guards[key] = r.number(g, key, "ft.guards", None, positive=True, hi=200.0)
    return FtConfig(
        force_std=r.vector(m, "force_std", "ft", 3, None),
        torque_std=r.vector(m, "torque_std", "ft", 3, None),
        drift_per_s=r.vector(m, "drift_per_s", "ft", 3, None),
        guards={k: v for k, v in guards.items() if v is not None},
    )


def _robot(r: ConfigReader, node: yaml.Node | None) -> RobotConfig | None:
    if node is None:
        return None
    keys = (
        "ip",
        "rtde_frequency",
        "connect_timeout",
        "tcp_offset",
        "payload",
        "watchdog_hz",
        "home_speed",
        "state_timeout",
        "tcp_tolerance",
    )
    m = r.mapping(node, "robot", keys, required=("ip",))
    if m is None:
        return None
    ip = r.host(m, "ip", "robot", None)
    cfg = RobotConfig(
        ip=ip or "",
        rtde_frequency=r.number(m, "rtde_frequency", "robot", 500.0, lo=1.0, hi=500.0),
        connect_timeout=r.number(m, "connect_timeout", "robot", 3.0, lo=0.1, hi=60.0),
        tcp_offset=r.vector(m, "tcp_offset", "robot", 6, (0.0, 0.0, 0.2, 0.0, 0.0, 0.0)),
        payload=r.number(m, "payload", "robot", None, lo=0.0, hi=12.5),
        watchdog_hz=r.number(m, "watchdog_hz", "robot", 4.0, lo=1.0, hi=500.0),
        home_speed=r.number(m, "home_speed", "robot", 0.5, positive=True),
        state_timeout=r.number(m, "state_timeout", "robot", 0.1, lo=0.01, hi=5.0),
        tcp_tolerance=r.number(m, "tcp_tolerance", "robot", 0.002, lo=0.0001, hi=0.05),
    )
    return cfg if ip else None


def _gripper(r: ConfigReader, node: yaml.Node | None) -> GripperConfig | None:
    if node is None:
        return None
    keys = (
        "ip",
        "port",
        "unit",
        "timeout",
        "model",
        "max_width",
        "max_force",
        "effective_width",
        "empty_width",
        "use_fingertip_offset",
    )
    m = r.mapping(node, "gripper", keys, required=("ip",))
    if m is None:
        return None
    ip = r.host(m, "ip", "gripper", None)
    model = r.string(m, "model", "gripper", "rg6") or "rg6"
    if model not in ("rg2", "rg6"):
        r.error(m["model"], f"gripper.model must be 'rg2' or 'rg6' (got '{model}')")
        model = "rg6"
    hw_width, hw_force = (0.110, 40.0) if model == "rg2" else (0.160, 120.0)
    cfg = GripperConfig(
        ip=ip or "",
        port=r.number(m, "port", "gripper", 502, lo=1, hi=65535, integer=True),
        unit=r.number(m, "unit", "gripper", 65, lo=0, hi=255, integer=True),
        timeout=r.number(m, "timeout", "gripper", 1.0, lo=0.05, hi=30.0),
        model=model,
        max_width=r.number(m, "max_width", "gripper", min(0.15, hw_width), lo=0.0, hi=hw_width),
        max_force=r.number(m, "max_force", "gripper", hw_force, lo=0.0, hi=hw_force),
        effective_width=r.number(m, "effective_width", "gripper", 0.06, positive=True),
        empty_width=r.number(m, "empty_width", "gripper", 0.012, lo=0.0, hi=hw_width),
        use_fingertip_offset=r.boolean(m, "use_fingertip_offset", "gripper", True),
    )
    return cfg if ip else None


def _skin(r: ConfigReader, node: yaml.Node | None) -> SkinConfig | None:
    if node is None:
        return None
    keys = ("transport", "host", "port", "sender", "rate_hz", "stale_timeout", "detector", "pads")
    m = r.mapping(node, "skin", keys, required=("pads",))
    if m is None:
        return None
    transport = r.string(m, "transport", "skin", "udp") or "udp"
    if transport != "udp":
        r.error(
            m["transport"],
            f"skin.transport must be 'udp' (the one transport implemented; got '{transport}')",
        )
    detector = TouchParams()
    if "detector" in m:
        dm = r.mapping(
            m["detector"],
            "skin.detector",
            ("k", "threshold", "window", "min_std", "warmup", "release_ratio", "rest"),
        )
        if dm is not None:
            d0 = TouchParams()
            vals = dict(
                k=r.number(dm, "k", "skin.detector", d0.k, lo=0.0),
                threshold=r.number(dm, "threshold", "skin.detector", d0.threshold, lo=0.0),
                window=r.number(
                    dm, "window", "skin.detector", d0.window, lo=2, hi=10000, integer=True
                ),
                min_std=r.number(dm, "min_std", "skin.detector", d0.min_std, lo=0.0),
                warmup=r.number(
                    dm, "warmup", "skin.detector", d0.warmup, lo=1, hi=10000, integer=True
                ),
                release_ratio=r.number(
                    dm, "release_ratio", "skin.detector", d0.release_ratio, lo=0.0, hi=1.0
                ),
                rest=r.number(dm, "rest", "skin.detector", d0.rest),
            )
            try:
                detector = TouchParams(**vals)
            except ValueError as exc:
                r.error(m["detector"], f"skin.detector: {exc}")
    pads = _pads(r, m.get("pads"))
    return SkinConfig(
        transport=transport,
        host=r.host(m, "host", "skin", "127.0.0.1") or "127.0.0.1",
        port=r.number(m, "port", "skin", 50100, lo=1, hi=65535, integer=True),
        rate_hz=r.number(m, "rate_hz", "skin", 30.0, lo=1.0, hi=1000.0),
        stale_timeout=r.number(m, "stale_timeout", "skin", 0.5, lo=0.01, hi=60.0),
        detector=detector,
        pads=tuple(pads),
        sender=r.host(m, "sender", "skin", None),
    )


def _pads(r: ConfigReader, node: yaml.Node | None) -> list[PadGeometry]:
    if node is None:
        return []
    if not isinstance(node, yaml.SequenceNode) or not node.value:
        r.error(node, f"skin.pads must be a non-empty list of pads (got {node_kind(node)})")
        return []
    pads: list[PadGeometry] = []
    seen: set[str] = set()
    for i, item in enumerate(node.value):
        where = f"skin.pads[{i}]"
        m = r.mapping(
            item,
            where,
            ("name", "link", "offset", "rpy_deg", "size", "thickness"),
            ("name", "link", "offset", "size"),
        )
        if m is None:
            continue
        name = r.string(m, "name", where, None)
        if name is not None:
            where = f"skin.pads[{i}] ({name})"
            if name in seen:
                r.error(m["name"], f"{where}: pad name '{name}' is used twice")
            seen.add(name)
        link = r.string(m, "link", where, None)
        if link is not None and link not in PAD_LINKS:
            close = difflib.get_close_matches(link, PAD_LINKS, n=1)
            hint = (
                f"; did you mean '{close[0]}'?"
                if close
                else f"; expected one of: {', '.join(PAD_LINKS)}"
            )
            r.error(m["link"], f"{where}.link: unknown link '{link}'{hint}")
            link = None
        offset = r.vector(m, "offset", where, 3, None)
        rpy = r.vector(m, "rpy_deg", where, 3, (0.0, 0.0, 0.0))
        size = r.vector(m, "size", where, 2, None)
        if size is not None and not (size[0] > 0 and size[1] > 0):
            r.error(
                m["size"], f"{where}.size: length and width must be positive (got {list(size)})"
            )
            size = None
        thickness = r.number(m, "thickness", where, 0.02, positive=True)
        if name and link and offset is not None and size is not None and rpy is not None:
            q = quat_from_euler(*(math.radians(a) for a in rpy))
            pads.append(
                PadGeometry(
                    name=name,
                    link=link,
                    offset=offset,
                    quat=tuple(float(v) for v in q),
                    size=(size[0], size[1]),
                    thickness=thickness,
                )
            )
    return pads


def _safety(r: ConfigReader, node: yaml.Node | None) -> SafetyLimits | None:
    if node is None:
        return None
    keys = (
        "box",
        "arm_clearance",
        "tool_clearance",
        "base_radius",
        "slow_zone_height",
        "slow_speed",
        "max_linear_speed",
        "max_linear_accel",
        "max_joint_speed",
        "max_joint_accel",
        "force_limit",
        "stop_decel",
    )
    m = r.mapping(node, "safety", keys, required=("box",))
    if m is None:
        return None
    d = SafetyLimits()
    box_min, box_max = d.box_min, d.box_max
    if "box" in m:
        bm = r.mapping(m["box"], "safety.box", ("x", "y", "z"), ("x", "y", "z"))
        if bm is not None:
            ivs = [
                r.interval(bm, a, "safety.box", (d.box_min[i], d.box_max[i]))
                for i, a in enumerate("xyz")
            ]
            box_min = tuple(iv[0] for iv in ivs)
            box_max = tuple(iv[1] for iv in ivs)
    vals = dict(
        box_min=box_min,
        box_max=box_max,
        arm_clearance=r.number(m, "arm_clearance", "safety", d.arm_clearance, lo=0.005, hi=0.5),
        tool_clearance=r.number(m, "tool_clearance", "safety", d.tool_clearance, lo=0.002, hi=0.5),
        base_radius=r.number(m, "base_radius", "safety", d.base_radius, lo=0.095, hi=0.6),
        slow_zone_height=r.number(
            m, "slow_zone_height", "safety", d.slow_zone_height, lo=0.01, hi=1.0
        ),
        slow_speed=r.number(m, "slow_speed", "safety", d.slow_speed, lo=0.001, hi=1.0),
        max_linear_speed=r.number(
            m, "max_linear_speed", "safety", d.max_linear_speed, lo=0.001, hi=1.0
        ),
        max_linear_accel=r.number(
            m, "max_linear_accel", "safety", d.max_linear_accel, lo=0.001, hi=5.0
        ),
        max_joint_speed=r.number(
            m, "max_joint_speed", "safety", d.max_joint_speed, lo=0.001, hi=2.09
        ),
        max_joint_accel=r.number(
            m, "max_joint_accel", "safety", d.max_joint_accel, lo=0.001, hi=10.0
        ),
        force_limit=r.number(m, "force_limit", "safety", d.force_limit, lo=1.0, hi=150.0),
        stop_decel=r.number(m, "stop_decel", "safety", d.stop_decel, lo=0.1, hi=20.0),
    )
    try:
        return SafetyLimits(**vals)
    except ValueError as exc:
        r.error(node, f"safety: {exc}")
        return None


def _workspace(
    r: ConfigReader,
    node: yaml.Node | None,
    limits: SafetyLimits | None,
    tcp_offset: tuple[float, ...] | None,
) -> tuple[Workspace | None, SafetyLimits | None]:
    """The workspace section; the table height also goes into the safety limits."""
    if node is None:
        return None, limits
    keys = ("table_z", "safety_height", "scan_x", "scan_y", "basket", "home_q")
    m = r.mapping(node, "workspace", keys, required=("table_z", "basket"))
    if m is None:
        return None, limits
    d = Workspace()
    table_z = r.number(m, "table_z", "workspace", d.table_z)
    safety_height = r.number(m, "safety_height", "workspace", d.safety_clearance, lo=0.02, hi=0.5)
    if limits is not None:
        limits = replace(limits, table_z=table_z)
    scan_x = r.interval(m, "scan_x", "workspace", d.x_range)
    scan_y = r.interval(m, "scan_y", "workspace", d.y_range)
    home_q = r.vector(m, "home_q", "workspace", 6, tuple(d.home_q))
    basket_xy, drop_z, basket_size = d.basket_xy, d.basket_drop_z, d.basket_size
    if "basket" in m:
        bm = r.mapping(m["basket"], "workspace.basket", ("xy", "drop_z", "size"), ("xy", "drop_z"))
        if bm is not None:
            xy = r.vector(bm, "xy", "workspace.basket", 2, None)
            dz = r.number(bm, "drop_z", "workspace.basket", None)
            if "size" in bm:
                size = r.vector(bm, "size", "workspace.basket", 2, None)
                if size is not None and min(size) <= 0:
                    r.error(bm["size"], "workspace.basket.size must be two positive lengths (m)")
                elif size is not None:
                    basket_size = (size[0], size[1])
            if xy is not None:
                basket_xy = (xy[0], xy[1])
            if dz is not None:
                drop_z = dz
            if limits is not None and xy is not None and dz is not None:
                problem = limits.check_point(np.array([xy[0], xy[1], dz]), "basket drop point")
                if problem is not None:
                    r.error(
                        m["basket"],
                        f"workspace.basket: {problem[1]}; the arm could never drop there",
                    )
    if limits is not None and tcp_offset is not None and "home_q" in m and home_q is not None:
        from hardware import kinematics
        from hardware.interfaces import Pose

        tool = Pose.from_ur(list(tcp_offset))
        T = kinematics.fk(np.asarray(home_q), kinematics.pose_to_matrix(tool.xyz, tool.q))
        problem = limits.check_point(T[:3, 3], "the TCP at home_q")
        if problem is not None:
            r.error(
                m["home_q"], f"workspace.home_q: {problem[1]}; every move home would be refused"
            )
    if limits is not None:
        for axis, iv, i in (("scan_x", scan_x, 0), ("scan_y", scan_y, 1)):
            if iv[0] < limits.box_min[i] or iv[1] > limits.box_max[i]:
                r.error(
                    m.get(axis, node),
                    f"workspace.{axis} {list(iv)} is not inside the safety box "
                    f"[{limits.box_min[i]}, {limits.box_max[i]}]",
                )
    return Workspace(
        table_z=table_z,
        safety_clearance=safety_height,
        x_range=scan_x,
        y_range=scan_y,
        basket_xy=basket_xy,
        basket_size=basket_size,
        basket_drop_z=drop_z,
        home_q=home_q,
    ), limits
