"""What every viewer shows, independent of where it comes from: a live run or a tick log.

A :class:`TreeSpec` is the tree's static structure (node ids in pre-order, their
paths, kinds, type names, parents), a :class:`ViewState` the dynamic state at one
tick (each node's status, the blackboard, recent events, timing). The live view,
the plain view and the replay all render a ``ViewState`` with the same panels, so
a replayed tick looks exactly like the live one did.

The trackers turn a running py_trees tree into per-tick changes: they are shared
by the viewers and the tick logger so that both see the same statuses and values.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import Status

__all__ = [
    "NodeSpec",
    "TreeSpec",
    "ViewState",
    "TreeTracker",
    "BlackboardTracker",
    "to_jsonable",
    "format_value",
    "running_path",
]

#: Status names as py_trees spells them (``Status.X.value``).
STATUSES = ("INVALID", "RUNNING", "SUCCESS", "FAILURE")


@dataclass(frozen=True)
class NodeSpec:
    """One node of the tree: its pre-order id, path, display name, kind and type.

    ``kind`` is ``behaviour``, ``sequence``, ``selector``, ``parallel``,
    ``decorator`` or ``subtree`` (a subtree's root as the loader reports it);
    ``type_name`` is the behaviour's registered name or the py_trees class.
    """

    id: int
    path: str
    name: str
    kind: str
    type_name: str
    parent: int | None
    depth: int
    children: tuple[int, ...] = ()
    subtree: str | None = None

    @property
    def is_subtree(self) -> bool:
        """Whether the node is the root of an included subtree (the view folds those first)."""
        return bool(self.subtree) or self.kind == "subtree"

    def to_json(self) -> dict[str, Any]:
        """The header's representation of the node."""
        d: dict[str, Any] = {
            "id": self.id,
            "path": self.path,
            "name": self.name,
            "kind": self.kind,
            "type": self.type_name,
            "parent": self.parent,
        }
        if self.subtree:
            d["subtree"] = self.subtree
        return d


@dataclass
class TreeSpec:
    """The static tree: nodes in pre-order (id == index) and the declared blackboard keys."""

    name: str
    nodes: list[NodeSpec]
    keys: dict[str, str] = field(default_factory=dict)
    description: str = ""
    path: str | None = None

    def by_name(self, name: str) -> list[int]:
        """Ids of the nodes whose name (or path) is ``name``."""
        return [n.id for n in self.nodes if n.name == name or n.path == name]

    def subtree_ids(self, node_id: int) -> list[int]:
        """``node_id`` and all its descendants, in pre-order."""
        out: list[int] = []
        stack = [node_id]
        while stack:
            i = stack.pop()
            out.append(i)
            stack.extend(reversed(self.nodes[i].children))
        return out

    def to_json(self) -> dict[str, Any]:
        """The header's ``tree`` object."""
        return {
            "name": self.name,
            "description": self.description,
            "path": self.path,
            "nodes": [n.to_json() for n in self.nodes],
            "keys": dict(self.keys),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> TreeSpec:
        """Rebuild from a tick log header's ``tree`` object (children and depth derived)."""
        raw = d["nodes"]
        children: dict[int, list[int]] = {int(n["id"]): [] for n in raw}
        for n in raw:
            if n.get("parent") is not None:
                children[int(n["parent"])].append(int(n["id"]))
        depth: dict[int, int] = {}
        nodes = []
        for n in raw:
            i, p = int(n["id"]), n.get("parent")
            depth[i] = 0 if p is None else depth[int(p)] + 1
            nodes.append(
                NodeSpec(
                    id=i,
                    path=str(n["path"]),
                    name=str(n["name"]),
                    kind=str(n.get("kind", "behaviour")),
                    type_name=str(n.get("type", "")),
                    parent=None if p is None else int(p),
                    depth=depth[i],
                    children=tuple(children[i]),
                    subtree=n.get("subtree"),
                )
            )
        return cls(
            name=str(d.get("name", "")),
            nodes=nodes,
            keys=dict(d.get("keys") or {}),
            description=str(d.get("description") or ""),
            path=d.get("path"),
        )


# --------------------------------------------------------------------------- values


def to_jsonable(v: Any) -> Any:
    """A JSON-ready copy of a blackboard value.

    A value with a ``blackboard_view()`` method is shown as what that returns (a
    large working value such as a probe session, which changes every tick, is
    summed up instead of copied whole). Dataclasses (``Pose``, ``Footprint``, ...)
    become objects with a ``_type`` field, numpy arrays lists, numpy scalars numbers; anything else unknown its
    ``repr``. Used both for change detection and for the tick log.
    """
    if v is None or isinstance(v, (bool, int, str)):
        return v
    if isinstance(v, float):
        return v
    if isinstance(v, Status):
        return v.value
    view = getattr(v, "blackboard_view", None)
    if callable(view) and not isinstance(v, type):
        # A large working value (a probe or grasp session) says what is worth showing.
        return {"_type": type(v).__name__, **to_jsonable(view())}
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        d: dict[str, Any] = {"_type": type(v).__name__}
        for f in dataclasses.fields(v):
            d[f.name] = to_jsonable(getattr(v, f.name))
        return d
    if isinstance(v, dict):
        return {str(k): to_jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, set, frozenset)):
        return [to_jsonable(x) for x in v]
    if hasattr(v, "tolist"):  # numpy arrays and scalars
        return to_jsonable(v.tolist())
    return repr(v)


def _fmt_number(x: float) -> str:
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int):
        return str(x)
    if math.isnan(x) or math.isinf(x):
        return str(x)
    return f"{x:.4g}"


def format_value(v: Any, limit: int = 60) -> str:
    """A short one-line rendering of a JSON-ready value for the blackboard panel."""
    s = _format(v)
    if len(s) > limit:
        s = s[: limit - 1] + "…"
    return s


def _format(v: Any) -> str:
    if isinstance(v, float) or isinstance(v, int) and not isinstance(v, bool):
        return _fmt_number(v)
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, list):
        return "(" + ", ".join(_format(x) for x in v) + ")"
    if isinstance(v, dict):
        t = v.get("_type")
        items = [(k, x) for k, x in v.items() if k != "_type"]
        if t:
            if t == "Pose" and "position" in v:  # the quaternion rarely matters at a glance
                return f"Pose{_format(v['position'])}"
            return f"{t}(" + ", ".join(f"{k}={_format(x)}" for k, x in items) + ")"
        return "{" + ", ".join(f"{k}: {_format(x)}" for k, x in items) + "}"
    return str(v)


# --------------------------------------------------------------------------- state


@dataclass
class ViewState:
    """Everything a viewer draws at one tick."""

    spec: TreeSpec
    status: list[str]
    tick: int = 0
    rig_time: float = 0.0
    wall_time: float = 0.0
    bb: dict[str, Any] = field(default_factory=dict)
    bb_changed: set[str] = field(default_factory=set)
    events: deque = field(default_factory=lambda: deque(maxlen=200))
    new_events: int = 0
    timing: dict[int, dict[str, float]] | None = None
    result: str | None = None
    mode: str = ""
    message: str = ""

    @classmethod
    def initial(cls, spec: TreeSpec) -> ViewState:
        """All nodes INVALID at tick 0."""
        return cls(spec=spec, status=["INVALID"] * len(spec.nodes))

    @property
    def real_time_factor(self) -> float | None:
        """Rig seconds per wall second (None before any wall time passed)."""
        if self.wall_time <= 0:
            return None
        return self.rig_time / self.wall_time


def running_path(spec: TreeSpec, status: list[str]) -> set[int]:
    """Ids of the nodes on the running path: RUNNING nodes whose ancestors all run."""
    out: set[int] = set()
    for n in spec.nodes:
        if status[n.id] != "RUNNING":
            continue
        if n.parent is None or n.parent in out:
            out.add(n.id)
    return out


# --------------------------------------------------------------------------- trackers


_COMPOSITE_KINDS = (
    (py_trees.composites.Sequence, "sequence"),
    (py_trees.composites.Selector, "selector"),
    (py_trees.composites.Parallel, "parallel"),
    (py_trees.decorators.Decorator, "decorator"),
)


def _kind_of(node: py_trees.behaviour.Behaviour) -> str:
    for cls, kind in _COMPOSITE_KINDS:
        if isinstance(node, cls):
            return kind
    return "behaviour"


def _type_of(node: py_trees.behaviour.Behaviour) -> str:
    name = getattr(type(node), "NAME", "") or ""
    return name or type(node).__name__


def _preorder(root: py_trees.behaviour.Behaviour) -> list[tuple[Any, int | None, int]]:
    out: list[tuple[Any, int | None, int]] = []
    stack: list[tuple[Any, int | None, int]] = [(root, None, 0)]
    while stack:
        node, parent, depth = stack.pop()
        idx = len(out)
        out.append((node, parent, depth))
        for child in reversed(list(getattr(node, "children", []) or [])):
            stack.append((child, idx, depth + 1))
    return out


def _loaded_infos(infos: list[Any], flat: list[Any]) -> list[Any] | None:
    """The loader's NodeInfo per py_trees node, matched by identity, else by pre-order position."""
    if not infos:
        return None
    by_obj = {id(getattr(i, "behaviour", None)): i for i in infos}
    matched = [by_obj.get(id(n)) for n in flat]
    if all(m is not None for m in matched):
        return matched
    if len(infos) == len(flat):
        return infos
    return None


class TreeTracker:
    """Builds the :class:`TreeSpec` of a running tree and reports status changes per tick."""

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        loaded: Any = None,
        infos: list[Any] | None = None,
    ) -> None:
        """``root`` is the py_trees root being ticked; ``loaded`` the LoadedTree, if any;
        ``infos`` the loader's NodeInfo list for this very root (default: ``loaded.nodes``)."""
        flat = _preorder(root)
        self.behaviours = [n for n, _, _ in flat]
        if infos is None:
            infos = list(getattr(loaded, "nodes", None) or [])
        infos = _loaded_infos(list(infos), self.behaviours)
        children: dict[int, list[int]] = {i: [] for i in range(len(flat))}
        for i, (_, parent, _) in enumerate(flat):
            if parent is not None:
                children[parent].append(i)
        paths: list[str] = []
        nodes: list[NodeSpec] = []
        for i, (node, parent, depth) in enumerate(flat):
            info = infos[i] if infos else None
            subtree = getattr(info, "subtree", None) if info is not None else None
            if info is not None and getattr(info, "path", None):
                path = str(info.path)
                kind = str(getattr(info, "kind", None) or _kind_of(node))
                type_name = str(getattr(info, "type_name", None) or _type_of(node))
            else:
                base = node.name if parent is None else f"{paths[parent]}/{node.name}"
                path, k = base, 2
                while path in paths:  # siblings of equal name stay distinct
                    path, k = f"{base}#{k}", k + 1
                kind, type_name = _kind_of(node), _type_of(node)
            paths.append(path)
            nodes.append(
                NodeSpec(
                    id=i,
                    path=path,
                    name=node.name,
                    kind=kind,
                    type_name=type_name,
                    parent=parent,
                    depth=depth,
                    children=tuple(children[i]),
                    subtree=str(subtree) if subtree else None,
                )
            )
        keys = dict(getattr(loaded, "keys", None) or {})
        if not keys:
            for node in self.behaviours:
                for client in getattr(node, "blackboards", []):
                    for attr in ("read", "write", "exclusive"):
                        for key in object.__getattribute__(client, attr):
                            keys.setdefault(key, "any")
        self.spec = TreeSpec(
            name=str(getattr(loaded, "name", None) or root.name),
            nodes=nodes,
            keys=dict(sorted(keys.items())),
            description=str(getattr(loaded, "description", "") or ""),
            path=str(loaded.path) if getattr(loaded, "path", None) else None,
        )
        self.last = ["INVALID"] * len(nodes)
        self._last_raw: list[Any] = [Status.INVALID] * len(nodes)

    @classmethod
    def of_runner(cls, runner: Any) -> TreeTracker:
        """The tracker of a runner's tree (``runner.root``, ``runner.nodes``, ``runner.loaded``)."""
        return cls(runner.root, getattr(runner, "loaded", None), getattr(runner, "nodes", None))

    def statuses(self) -> list[str]:
        """Every node's current status name, by id."""
        return [b.status.value for b in self.behaviours]

    def changes(self) -> dict[int, str]:
        """Nodes whose status differs from the previous call, with the new status."""
        now = [b.status for b in self.behaviours]
        if now == self._last_raw:  # the common case, compared without building strings
            return {}
        self._last_raw = now
        names = [s.value for s in now]
        out = {i: s for i, (s, old) in enumerate(zip(names, self.last, strict=True)) if s != old}
        self.last = names
        return out


_IMMUTABLE = (str, int, float, bool, type(None), tuple, frozenset)


def _is_immutable(v: Any) -> bool:
    if isinstance(v, _IMMUTABLE):
        return True
    params = getattr(type(v), "__dataclass_params__", None)
    return bool(params is not None and params.frozen)


class BlackboardTracker:
    """Watches a set of blackboard keys and reports the ones whose value changed.

    Values are compared in their JSON-ready form (so numpy arrays compare by
    content); a value that is the very same immutable object as before is not
    converted again, which keeps the per-tick cost small.
    """

    _UNSET = object()

    def __init__(self, keys: Iterable[str]) -> None:
        """``keys`` are absolute blackboard keys (``/p1``)."""
        self.keys = list(keys)
        self._obj: dict[str, Any] = {}
        self.values: dict[str, Any] = {}

    def changes(self) -> tuple[dict[str, Any], list[str]]:
        """(changed key -> new JSON-ready value, keys that became unset) since the last call."""
        storage = py_trees.blackboard.Blackboard.storage
        changed: dict[str, Any] = {}
        unset: list[str] = []
        for key in self.keys:
            obj = storage.get(key, self._UNSET)
            if obj is self._UNSET:
                if key in self.values:
                    del self.values[key]
                    self._obj.pop(key, None)
                    unset.append(key)
                continue
            prev = self._obj.get(key, self._UNSET)
            if prev is obj and _is_immutable(obj):
                continue
            jv = to_jsonable(obj)
            self._obj[key] = obj
            if key not in self.values or self.values[key] != jv:
                self.values[key] = jv
                changed[key] = jv
        return changed, unset
