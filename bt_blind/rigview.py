"""What a behaviour may use of a rig: the arm, skin, F/T, gripper, clock and workspace.

A rig object carries more than a robot can know: the simulated rig has every
object's true pose (``info()``, ``object_poses()``, ``truth()``,
``placements``), a camera (``render()``) and its own lifecycle (``advance``,
``reset``, ``close``). Those belong to the runner, the evaluator and the
recorder. Behaviours get a :class:`RigView` instead, which offers each part
only through the methods of its protocol in :mod:`hardware.interfaces`, so a
behaviour that reaches for ground truth fails with an AttributeError in
simulation exactly as it would on the real robot, and a strategy cannot be
tuned on what the robot cannot sense.

Python cannot make an attribute truly private; the view keeps the part under a
mangled name and offers nothing else, which is what tests and review can hold
behaviours to.
"""

from __future__ import annotations

from typing import Any

from hardware.interfaces import Arm, Clock, ForceTorque, Gripper, Skin

__all__ = ["RigView", "PartView", "api_of"]


def api_of(protocol: type, extra: tuple[str, ...] = ()) -> frozenset[str]:
    """The public names of a protocol class: its methods and its annotated attributes."""
    names = {n for n in vars(protocol) if not n.startswith("_")}
    names |= {n for n in getattr(protocol, "__annotations__", {}) if not n.startswith("_")}
    return frozenset(names | set(extra))


#: What each part offers. The arm also offers its ``envelope`` (the safety limits a
#: behaviour plans inside: the same on the real robot); nothing offers ground truth.
APIS: dict[str, frozenset[str]] = {
    "arm": api_of(Arm, ("envelope",)),
    "skin": api_of(Skin),
    "ft": api_of(ForceTorque),
    "gripper": api_of(Gripper),
    "clock": api_of(Clock),
}


class PartView:
    """One rig part seen through its protocol: other attributes raise AttributeError."""

    def __init__(self, part: Any, what: str, allowed: frozenset[str]) -> None:
        """Wrap ``part`` (the rig's ``what``), offering only the names in ``allowed``."""
        self.__part = part
        self.__what = what
        self.__allowed = allowed

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_PartView__") or name not in self.__allowed:
            raise AttributeError(
                f"a behaviour's rig {self.__what} has no '{name}' (it offers: "
                f"{', '.join(sorted(self.__allowed))})"
            )
        value = getattr(self.__part, name)
        if callable(value):
            self.__dict__[name] = value  # bound methods: looked up once
        return value

    def __repr__(self) -> str:
        return f"<{self.__what} view of {type(self.__part).__name__}>"


class RigView:
    """The rig as behaviours see it: ``name``, ``clock``, ``arm``, ``skin``, ``ft``,
    ``gripper`` (each None where the rig has none), ``workspace``, and ``realtime``
    (whether its clock is the wall's: the real rig, whose control loop must not wait)."""

    __slots__ = ("name", "clock", "arm", "skin", "ft", "gripper", "workspace", "realtime")

    def __init__(self, rig: Any) -> None:
        """A view of ``rig``; a view of a view is the same view's parts."""
        self.name = getattr(rig, "name", type(rig).__name__)
        self.realtime = bool(getattr(rig, "realtime", False))
        self.workspace = getattr(rig, "workspace", None)
        for part in ("clock", "arm", "skin", "ft", "gripper"):
            obj = getattr(rig, part, None)
            if obj is not None and not isinstance(obj, PartView):
                obj = PartView(obj, part, APIS[part])
            setattr(self, part, obj)

    def __repr__(self) -> str:
        parts = [p for p in ("arm", "skin", "ft", "gripper") if getattr(self, p) is not None]
        return f"<RigView of the {self.name} rig: {', '.join(parts) or 'clock only'}>"
