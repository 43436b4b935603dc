"""A checked tree file: its nodes (NodeInfo), parameters (ParamDecl), and the builder of
fresh py_trees trees (LoadedTree)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import py_trees

from bt_blind.account import Goal
from bt_blind.errors import BtBlindError, Location, TreeFileError
from bt_blind.treefile.types import TypeSpec

Behaviour = py_trees.behaviour.Behaviour


@dataclass
class NodeInfo:
    """One node of a loaded tree, in pre-order.

    ``path`` joins node names from the root (``clear_table/Sweep/Descend``);
    ``kind`` is ``behaviour`` or the YAML kind (``sequence``, ``retry``...);
    ``type_name`` the behaviour NAME or py_trees class (``Wait``, ``Sequence``);
    ``behaviour`` the py_trees node in the tree this list describes.
    """

    path: str
    kind: str
    type_name: str
    behaviour: Behaviour | None
    location: Location | None = None
    namespace: str = "/"
    params: dict[str, Any] = field(default_factory=dict)
    ports: dict[str, str] = field(default_factory=dict)
    subtree: str | None = None


@dataclass(frozen=True)
class ParamDecl:
    """A tree parameter: type, default (if any), doc and where it is declared."""

    name: str
    type: TypeSpec
    default: Any
    required: bool
    doc: str
    location: Location


@dataclass(eq=False)
class NodeSpec:
    """A checked node, ready to build any number of times."""

    kind: str
    type_name: str
    name: str
    explicit: bool
    location: Location
    name_loc: Location
    make: Callable[[str, list[Behaviour]], Behaviour]
    children: list[NodeSpec] = field(default_factory=list)
    namespace: str = "/"
    params: dict[str, Any] = field(default_factory=dict)
    ports: dict[str, str] = field(default_factory=dict)
    subtree: str | None = None
    path: str = ""


class LoadedTree:
    """A checked tree file: its name, params, keys and nodes, and a builder of fresh trees."""

    def __init__(
        self,
        name: str,
        description: str,
        path: str,
        params: dict[str, Any],
        param_decls: dict[str, ParamDecl],
        keys: dict[str, str],
        includes: list[str],
        spec: NodeSpec,
        goal: Goal = Goal.TREE,
    ) -> None:
        """Built by :func:`load_tree`; builds the first tree (``root``/``nodes``) at once."""
        self.name = name
        self.description = description
        self.goal = goal
        self.path = path
        self.params = params
        self.param_decls = param_decls
        self.keys = keys
        self.includes = includes
        self._spec = spec
        self.root, self.nodes = self.instantiate()
        self._root_taken = False

    def instantiate(self) -> tuple[Behaviour, list[NodeInfo]]:
        """A new py_trees tree and its NodeInfo list (pre-order)."""
        nodes: list[NodeInfo] = []

        def build(spec: NodeSpec) -> Behaviour:
            info = NodeInfo(
                spec.path,
                spec.kind,
                spec.type_name,
                None,
                spec.location,
                spec.namespace,
                spec.params,
                spec.ports,
                spec.subtree,
            )
            nodes.append(info)
            children = [build(c) for c in spec.children]
            try:
                node = spec.make(spec.name, children)
            except BtBlindError:
                raise
            except (ValueError, TypeError, KeyError) as e:
                raise TreeFileError(
                    f"{spec.type_name} '{spec.name}' could not be built: {type(e).__name__}: {e}",
                    spec.location,
                ) from e
            node.bt_path = spec.path  # type: ignore[attr-defined]
            node.bt_location = spec.location  # type: ignore[attr-defined]
            info.behaviour = node
            return node

        return build(self._spec), nodes

    def build(self) -> Behaviour:
        """A fresh py_trees root (new behaviour objects) for one more run of this tree."""
        return self.instantiate()[0]

    def take_root(self) -> tuple[Behaviour, list[NodeInfo]]:
        """The tree to run: ``root``/``nodes`` the first time, a fresh build afterwards."""
        if not self._root_taken:
            self._root_taken = True
            return self.root, self.nodes
        return self.instantiate()

    def node(self, path: str) -> NodeInfo:
        """The NodeInfo at a path (KeyError if none)."""
        for n in self.nodes:
            if n.path == path:
                return n
        raise KeyError(path)

    def __repr__(self) -> str:
        return f"LoadedTree({self.name!r}, path={self.path!r}, nodes={len(self.nodes)})"
