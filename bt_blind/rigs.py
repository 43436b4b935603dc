"""Pick a concrete rig: the only place (with the experiment runner) that knows sim from real.

``make_rig("null")`` is a clock only; ``make_rig("sim", scene=...)`` is the
PyBullet rig of :mod:`hardware.sim`; ``make_rig("real", config=...)`` the UR10e
with its gripper and skin, configured by a YAML file (``dry_run`` runs the
simulated twin behind the real safety checks). Simulator and drivers are
imported only when asked for, so the null rig works without them. Hardware
input mistakes come back as located :class:`~bt_blind.errors.BtBlindError`\\ s.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
from typing import Any

from bt_blind.errors import ConfigError, HardwareError, Location, SceneError, UsageError
from bt_blind.status import TextEnum
from hardware.errors import HardwareInputError, RigFault

__all__ = [
    "make_rig",
    "RigKind",
    "RIG_KINDS",
    "sim_available",
    "load_scene",
    "parse_object",
    "scene_of",
    "located",
]


class RigKind(TextEnum):
    """The rigs a tree runs on (``--rig``): the simulation, a clock only, the robot."""

    SIM = "sim"
    NULL = "null"
    REAL = "real"


#: ``--rig``'s choices, the default first.
RIG_KINDS = tuple(k.value for k in RigKind)


def located(e: HardwareInputError, cls: type = SceneError) -> Any:
    """A hardware input mistake as a framework error with the same location."""
    loc = Location(e.path, e.line, e.col) if e.path else None
    return cls(e.message, loc)


def _sim() -> Any:
    """The hardware.sim module, or UsageError (exit 2) when the simulator is not available."""
    try:
        sim = importlib.import_module("hardware.sim")
    except ImportError as e:
        raise UsageError(f"the simulated rig cannot be loaded ({e}); try --rig null") from None
    if not hasattr(sim, "SimRig"):
        raise UsageError("the simulated rig cannot be loaded (hardware.sim has no SimRig)")
    return sim


def sim_available() -> bool:
    """Whether ``--rig sim`` can work in this installation."""
    try:
        _sim()
    except UsageError:
        return False
    return True


def load_scene(path: str | os.PathLike[str]) -> Any:
    """A scene file, through hardware.sim.load_scene, with mistakes as located SceneErrors."""
    sim = _sim()
    try:
        return sim.load_scene(path)
    except HardwareInputError as e:
        raise located(e, SceneError) from None


def parse_object(text: str) -> Any:
    """One ``--object TYPE:X,Y[,YAW_DEG]`` argument as an ObjectSpec (SceneError if malformed)."""
    sim = _sim()
    try:
        return sim.parse_object_spec(text)
    except HardwareInputError as e:
        raise located(e, SceneError) from None


def scene_of(scene: str | os.PathLike[str] | None, objects: list[str] | None) -> Any:
    """The scene of ``--scene FILE`` and ``--object TYPE:X,Y[,YAW]...`` (the objects replace
    the scene's, or the default scene's without a file); None when neither is given."""
    if not scene and not objects:
        return None
    out = load_scene(scene) if scene else _sim().Scene.default()
    if objects:
        out = dataclasses.replace(out, objects=[parse_object(o) for o in objects])
    return out


def _limits(config: str | os.PathLike[str] | None) -> Any:
    """The safety limits of a rig config; None (no envelope) without one."""
    if config is None:
        return None
    from hardware.rig_config import load_rig_config

    try:
        return load_rig_config(os.fspath(config)).limits
    except HardwareInputError as e:
        raise located(e, ConfigError) from None


def make_rig(
    kind: RigKind | str,
    *,
    scene: Any = None,
    gui: bool = False,
    config: str | os.PathLike[str] | None = None,
    seed: int | None = None,
    dry_run: bool = False,
    safety: bool = True,
) -> Any:
    """A rig of the given kind (``null``, ``sim`` or ``real``).

    ``sim``: ``scene`` (default ``Scene.default()``), ``seed`` replaces the
    scene's seed, ``gui`` opens the PyBullet window; the arm runs behind the
    safety envelope of ``config`` (default: the shipped real-robot config's
    limits), or with ``safety=False`` behind none. ``real``: ``config`` (a rig
    YAML file) is required; ``dry_run`` never moves the robot (it simulates ``scene``,
    ``seed`` and ``gui`` as ``sim`` does, behind the config's envelope). Mistakes raise
    UsageError/SceneError/ConfigError (exit 2); a fault while connecting raises
    HardwareError (exit 3).
    """
    try:
        kind = RigKind(kind)
    except ValueError:
        raise UsageError(f"unknown rig '{kind}' (choose from {', '.join(RIG_KINDS)})") from None
    if kind is RigKind.NULL:
        from hardware.null import NullRig

        return NullRig()
    if kind is RigKind.SIM:
        sim = _sim()
        if scene is None:
            scene = sim.Scene.default()
        if seed is not None:
            scene = dataclasses.replace(scene, seed=int(seed))
        # no config: the simulator's default envelope, the shipped real-robot config's limits
        envelope = {} if safety and config is None else {"limits": _limits(config)}
        try:
            return sim.SimRig(scene, gui=gui, **envelope)
        except HardwareInputError as e:
            raise located(e, SceneError) from None
        except RigFault as e:
            raise HardwareError(f"simulator fault: {e}") from e
    # RigKind.REAL
    if config is None:
        raise UsageError("--rig real needs --config RIG.yaml (the robot's addresses and limits)")
    try:
        real = importlib.import_module("hardware.real_rig")
    except ImportError as e:
        raise UsageError(f"the real rig cannot be loaded ({e})") from None
    try:
        if dry_run and seed is not None:
            scene = dataclasses.replace(scene or _sim().Scene.default(), seed=int(seed))
        return real.make_real_rig(os.fspath(config), dry_run=dry_run, scene=scene, gui=gui)
    except HardwareInputError as e:
        raise located(e, ConfigError) from None
    except RigFault as e:
        raise HardwareError(f"rig fault: {e}") from e
