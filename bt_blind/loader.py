"""Load YAML tree files into py_trees trees, checking everything first.

A tree file names a tree, its parameters and a root node (format reference:
``docs/tree-format.md``)::

    tree: hello
    params:
      pause: 0.5
    root:
      sequence:
        memory: true
        children:
          - behaviour: Log
            params: {message: "hello"}
          - behaviour: Wait
            params: {duration: "${pause}"}

:func:`load_tree` reads the file and every file it includes, checks every
node, parameter, port remap and include, and reports *all* mistakes of one
pass as a :class:`~bt_blind.errors.TreeLoadErrors` whose items each carry
``path:line:col``. Only then is the py_trees tree built. The returned
:class:`LoadedTree` can build a fresh tree any number of times.

Naming: a node's ``name:`` must be unique among its siblings (a duplicate is
an error). An unnamed node is named after its behaviour or kind (``Wait``,
``Sequence``); if a sibling already has that name it gets the first free
suffix ``_2``, ``_3``... The top-level root is named after the tree unless it
has a name; a subtree instance's root takes the instance's name. Node paths
join names with ``/`` from the root: ``clear_table/Sweep/Descend``.

Blackboard keys without a leading ``/`` are relative to the namespace of the
file they are written in: ``/`` for the top-level tree, ``/<instance>/`` for a
subtree instance (nested instances nest: ``/outer/inner/``). A subtree's
``remap: {inner: outer}`` sends the key ``inner`` as written inside the
subtree to ``outer`` resolved in the including file.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bt_blind.account import Goal
from bt_blind.errors import BtBlindError, Location, TreeFileError, TreeLoadErrors
from bt_blind.registry import Registry
from bt_blind.treefile.common import (
    BAD,
    KEY_RE,
    MAX_DEPTH,
    MAX_NODES,
    TOP_LEVEL_KEYS,
    Scope,
    describe,
    did_you_mean,
    fmt_loc,
    tree_stem,
)
from bt_blind.treefile.kinds import KINDS
from bt_blind.treefile.loaded import (
    LoadedTree,
    NodeInfo,
    NodeSpec,
    ParamDecl,
)
from bt_blind.treefile.nodes import NodeReader
from bt_blind.treefile.params import ParamsReader
from bt_blind.treefile.sources import bundled_trees, display_path, read_tree_text, resolve_source
from bt_blind.treefile.steps import StepsReader
from bt_blind.treefile.subtrees import SubtreeReader
from bt_blind.treefile.types import TypeMismatch, TypeSpec
from bt_blind.treefile.yamlsrc import YNode, parse_yaml

__all__ = [
    "load_tree",
    "load_tree_text",
    "LoadedTree",
    "NodeInfo",
    "ParamDecl",
    "bundled_trees",
    "resolve_source",
    "TOP_LEVEL_KEYS",
]


class _Loader(ParamsReader, NodeReader, SubtreeReader, StepsReader):
    """One pass over a tree file and its includes, collecting every error."""

    def __init__(self, registry: Registry) -> None:
        self.registry = registry
        self.errors: list[TreeFileError] = []
        self._seen: set[tuple[str, str]] = set()
        self.keys: dict[str, tuple[str, Location, str]] = {}
        self.includes: list[str] = []
        self.namespaces: dict[str, Location] = {}
        self.parsed: dict[str, tuple[YNode | None, bool]] = {}
        self.count = 0
        self.too_big = False
        self.goal = Goal.TREE

    # ---------------------------------------------------------------- errors

    def error(self, message: str, loc: Location) -> None:
        key = (str(loc), message)
        if key in self._seen:
            return
        self._seen.add(key)
        self.errors.append(TreeFileError(message, loc))

    # ---------------------------------------------------------------- files

    def parse_file(self, path: Path, display: str) -> tuple[YNode | None, bool]:
        """Parse once per file; returns (document, ok)."""
        try:
            real = str(path.resolve())
        except OSError:
            real = display
        if real in self.parsed:
            return self.parsed[real]
        text, err = read_tree_text(path, display)
        if err is not None:
            self.errors.append(err)
            self.parsed[real] = (None, False)
            return None, False
        result = self.parse_text(text or "", display)
        self.parsed[real] = result
        return result

    def parse_text(self, text: str, display: str) -> tuple[YNode | None, bool]:
        doc, problems = parse_yaml(text, display)
        for p in problems:
            self.error(p.message, p.location)
        if doc is None and not problems:
            self.error(
                "empty tree file (expected 'tree', 'params' and 'root')", Location(display, 1, 1)
            )
        return doc, doc is not None

    # ---------------------------------------------------------------- values

    def check(self, y: YNode, spec: TypeSpec, scope: Scope, what: str) -> Any:
        """Substitute and type-check one value; BAD (error recorded) if it does not fit."""
        v = self.subst(y, scope)
        if v is BAD:
            return BAD
        try:
            return spec.coerce(v)
        except TypeMismatch as e:
            self.error(f"{what}: {e}", y.loc())
            return BAD

    # ---------------------------------------------------------------- keys

    def resolve_key(self, key: str, scope: Scope) -> str:
        """The absolute blackboard key of ``key`` as written in ``scope``."""
        if key.startswith("/"):
            return key
        if key in scope.remap and scope.parent is not None:
            scope.remap_used.add(key)
            return self.resolve_key(scope.remap[key][0], scope.parent)
        scope.used.add(key)
        return scope.namespace + key

    def key_value(self, y: YNode, scope: Scope, what: str) -> str | None:
        v = self.subst(y, scope)
        if v is BAD:
            return None
        if not isinstance(v, str) or not KEY_RE.match(v):
            self.error(
                f"{what}: expected a blackboard key (names separated by '/', like 'p1' or '/shared/p1'), got {describe(y) if not isinstance(v, str) else repr(v)}",
                y.loc(),
            )
            return None
        return v

    def record_key(self, key: str, type_name: str, loc: Location, desc: str) -> None:
        prev = self.keys.get(key)
        if prev is None:
            self.keys[key] = (type_name, loc, desc)
            return
        ptype, ploc, pdesc = prev
        if type_name == "any" or ptype == type_name:
            return
        if ptype == "any":
            self.keys[key] = (type_name, loc, desc)
            return
        self.error(
            f"key '{key}' has type '{type_name}' here ({desc}) but type '{ptype}' "
            f"at {fmt_loc(ploc, loc)} ({pdesc})",
            loc,
        )

    # ---------------------------------------------------------------- document

    def goal_of(self, y: YNode) -> Goal:
        """The ``goal:`` of a tree file (the default, ``tree``, after a located error)."""
        names = [g.value for g in Goal]
        if y.kind == "scalar" and isinstance(y.value, str) and y.value in names:
            return Goal(y.value)
        word = y.value if y.kind == "scalar" and isinstance(y.value, str) else ""
        self.error(
            f"'goal' must be one of {', '.join(names)}, got {describe(y)}{did_you_mean(word, names)}",
            y.loc(),
        )
        return Goal.TREE

    def document(
        self,
        doc: YNode,
        scope: Scope,
        incoming: Mapping[str, Any] | None,
        incoming_locs: Mapping[str, Location] | None,
        overrides: Mapping[str, Any] | None,
        instance_loc: Location | None,
    ) -> tuple[str, str, NodeSpec | None]:
        """Check a tree document; fills scope.values/decls; returns (name, description, root)."""
        if doc.bad:
            return tree_stem(scope.path), "", None
        if doc.kind != "map":
            self.error(
                f"a tree file is a mapping with keys {', '.join(TOP_LEVEL_KEYS)}, got {describe(doc)}",
                doc.loc(),
            )
            return tree_stem(scope.path), "", None
        body: dict[str, YNode] = doc.value
        for k in body:
            if k not in TOP_LEVEL_KEYS:
                self.error(
                    f"unknown top-level key '{k}'{did_you_mean(k, TOP_LEVEL_KEYS)} "
                    f"(allowed: {', '.join(TOP_LEVEL_KEYS)})",
                    doc.key_loc(k),
                )
        name = tree_stem(scope.path)
        if "tree" in body:
            y = body["tree"]
            if y.kind == "scalar" and isinstance(y.value, str) and y.value and "/" not in y.value:
                name = y.value
            else:
                self.error(f"'tree' must be a name without '/', got {describe(y)}", y.loc())
        description = ""
        if "description" in body:
            y = body["description"]
            if y.kind == "scalar" and isinstance(y.value, str):
                description = y.value
            elif not (y.kind == "scalar" and y.value is None):
                self.error(f"'description' must be text, got {describe(y)}", y.loc())
        if "goal" in body and instance_loc is None:  # an included tree's goal is its includer's
            self.goal = self.goal_of(body["goal"])
        declared = self.steps_params(body, scope) if "steps_of" in body else None
        self.params(
            body.get("params"),
            scope,
            incoming,
            incoming_locs,
            overrides,
            instance_loc,
            doc,
            declared,
        )
        if "root" not in body:
            self.error("missing 'root' (the tree's top node)", doc.loc())
            return name, description, None
        root = self.node(body["root"], scope, 0)
        return name, description, root

    def node(self, y: YNode, scope: Scope, depth: int) -> NodeSpec | None:
        """Check one node (recursively); None if it cannot be built (errors recorded)."""
        if y.bad:
            return None
        self.count += 1
        if self.count > MAX_NODES:
            if not self.too_big:
                self.too_big = True
                self.error(f"tree too large (more than {MAX_NODES} nodes)", y.loc())
            return None
        if depth > MAX_DEPTH:
            self.error(f"nodes nested too deeply (more than {MAX_DEPTH} levels)", y.loc())
            return None
        if y.kind != "map":
            msg = f"expected a node (a mapping like 'sequence: ...' or 'behaviour: Name'), got {describe(y)}"
            if y.kind == "scalar" and isinstance(y.value, str) and y.value in self.registry:
                msg += f"; write 'behaviour: {y.value}'"
            self.error(msg, y.loc())
            return None
        keys = list(y.value)
        if "behaviour" in y.value:
            return self.behaviour_node(y, scope)
        if len(keys) != 1:
            if not keys:
                self.error(
                    "empty node: expected a kind (sequence, selector, retry, ...) or 'behaviour'",
                    y.loc(),
                )
            else:
                self.error(
                    f"a node has exactly one kind key (sequence, retry, subtree, ...) or a 'behaviour' key; "
                    f"found {', '.join(repr(k) for k in keys)}",
                    y.loc(),
                )
            return None
        kind = keys[0]
        if kind == "subtree":
            return self.subtree_node(y, scope, depth)
        if kind in KINDS:
            return self.kind_node(KINDS[kind], y, scope, depth)
        options = [*KINDS, "subtree", "behaviour"]
        msg = f"unknown node kind '{kind}'"
        if kind in self.registry:
            msg += f"; '{kind}' is a behaviour: write 'behaviour: {kind}'"
        else:
            hint = did_you_mean(kind, options)
            if not hint:
                close = self.registry.suggest(kind)
                hint = f"; did you mean 'behaviour: {close}'?" if close else ""
            msg += hint or f" (kinds: {', '.join(options)})"
        self.error(msg, y.key_loc(kind))
        return None

    def _name(self, y: YNode | None, scope: Scope, what: str) -> str | None:
        if y is None:
            return None
        v = self.subst(y, scope)
        if v is BAD:
            return None
        if isinstance(v, (bool, int, float)) and y.raw:
            v = y.raw  # names are text: "name: On" is "On", not true
        if not isinstance(v, str) or not v.strip() or "/" in v:
            shown = repr(v) if isinstance(v, str) else describe(y)
            self.error(f"{what}: 'name' must be non-empty text without '/', got {shown}", y.loc())
            return None
        return v

    def _name_children(self, children: list[NodeSpec]) -> None:
        """Check explicit sibling names are unique; give unnamed nodes free default names."""
        used: dict[str, Location] = {}
        for c in children:
            if c.explicit:
                if c.name in used:
                    first = used[c.name]
                    self.error(
                        f"duplicate node name '{c.name}' among siblings (also at {fmt_loc(first, c.name_loc)})",
                        c.name_loc,
                    )
                else:
                    used[c.name] = c.name_loc
        for c in children:
            if not c.explicit:
                base = c.name
                n, cand = 1, base
                while cand in used:
                    n += 1
                    cand = f"{base}_{n}"
                c.name = cand
                used[cand] = c.name_loc
                c.explicit = True  # named now: a second pass leaves it alone

    def assign_paths(self, spec: NodeSpec, prefix: str) -> None:
        spec.path = f"{prefix}/{spec.name}" if prefix else spec.name
        self._name_children(spec.children)
        for c in spec.children:
            self.assign_paths(c, spec.path)


# --------------------------------------------------------------------------- entry points


def _load(
    text: str | None,
    display: str,
    base_dir: Path,
    real: str | None,
    overrides: Mapping[str, Any] | None,
    registry: Registry | None,
    path_obj: Path | None = None,
) -> LoadedTree:
    loader = _Loader(registry or Registry.default())
    if path_obj is not None:
        doc, ok = loader.parse_file(path_obj, display)
    else:
        doc, ok = loader.parse_text(text or "", display)
    scope = Scope(display, base_dir, "/", {}, {}, {}, None, (real,) if real else ())
    name, description, root = (tree_stem(display), "", None)
    if doc is not None and ok:
        name, description, root = loader.document(doc, scope, None, None, overrides or {}, None)
    if root is not None:
        if not root.explicit:
            root.name = name
            root.explicit = True
        loader.assign_paths(root, "")
    if loader.errors or root is None:
        if not loader.errors:  # pragma: no cover - every None root records an error
            loader.error("the tree could not be built", Location(display))
        raise TreeLoadErrors(loader.errors)
    keys = {k: t for k, (t, _, _) in loader.keys.items()}
    try:
        return LoadedTree(
            name,
            description,
            display,
            dict(scope.values),
            dict(scope.decls),
            keys,
            loader.includes,
            root,
            goal=loader.goal,
        )
    except BtBlindError as e:
        raise TreeLoadErrors([TreeFileError(e.message, e.location or Location(display))]) from None


def load_tree(
    source: str | os.PathLike[str],
    overrides: Mapping[str, Any] | None = None,
    registry: Registry | None = None,
) -> LoadedTree:
    """Load and check a tree file (a path or a bundled name like ``clear_table``).

    ``overrides`` sets top-level params (``--set k=v``: string values are parsed
    by the param's type). Raises :class:`~bt_blind.errors.TreeLoadErrors` with
    every mistake found, each located ``path:line:col``.
    """
    path = resolve_source(source)
    display = display_path(path)
    try:
        real = str(path.resolve())
    except OSError:
        real = display
    return _load(None, display, path.parent, real, overrides, registry, path_obj=path)


def load_tree_text(
    text: str,
    path: str = "<string>",
    overrides: Mapping[str, Any] | None = None,
    registry: Registry | None = None,
    base_dir: str | os.PathLike[str] | None = None,
) -> LoadedTree:
    """Load a tree from YAML text; ``path`` names it in errors, includes are relative to ``base_dir``."""
    base = (
        Path(base_dir)
        if base_dir is not None
        else (Path(path).parent if path != "<string>" else Path.cwd())
    )
    return _load(text, path, base, None, overrides, registry)
