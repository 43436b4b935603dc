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

import difflib
import importlib.resources
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees

from bt_blind.account import Goal
from bt_blind.errors import BtBlindError, Location, TreeFileError, TreeLoadErrors
from bt_blind.registry import Registry, RegistryError
from bt_blind.treefile.kinds import KINDS, Kind
from bt_blind.treefile.types import TypeMismatch, TypeSpec, spec_from_name, spec_of_value
from bt_blind.treefile.yamlsrc import YNode, parse_yaml
from hardware.textfile import utf8_error_position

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

Behaviour = py_trees.behaviour.Behaviour

TOP_LEVEL_KEYS = ("tree", "description", "goal", "params", "root")
BEHAVIOUR_KEYS = ("behaviour", "name", "params", "inputs", "outputs")
SUBTREE_KEYS = ("file", "name", "namespace", "params", "remap")
PARAM_DECL_KEYS = ("type", "default", "doc", "choices")

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_KEY = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")
_PLACEHOLDER = re.compile(r"\$\$\{|\$\{([^{}]*)\}|\$\{")
_FULL_PLACEHOLDER = re.compile(r"^\$\{([A-Za-z_][A-Za-z0-9_]*)\}$")

MAX_DEPTH = 100
MAX_NODES = 20_000
MAX_INCLUDE_DEPTH = 32

_BAD = object()  # a value that failed its check (the error is already recorded)


# --------------------------------------------------------------------------- results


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
class _Spec:
    """A checked node, ready to build any number of times."""

    kind: str
    type_name: str
    name: str
    explicit: bool
    location: Location
    name_loc: Location
    make: Callable[[str, list[Behaviour]], Behaviour]
    children: list[_Spec] = field(default_factory=list)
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
        spec: _Spec,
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

        def build(spec: _Spec) -> Behaviour:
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


# --------------------------------------------------------------------------- sources


def _trees_dir() -> Path:
    return Path(str(importlib.resources.files("trees")))


def bundled_trees() -> dict[str, Path]:
    """The tree files shipped in the ``trees`` package, by name (``examples/hello``)."""
    root = _trees_dir()
    out: dict[str, Path] = {}
    for p in sorted(root.rglob("*.yaml")):
        out[p.relative_to(root).with_suffix("").as_posix()] = p
    return out


def resolve_source(source: str | os.PathLike[str]) -> Path:
    """The file of a tree given as a path or a bundled name; TreeLoadErrors if neither."""
    text = os.fspath(source)
    p = Path(text)
    if p.is_file():
        return p
    if p.is_dir():
        raise TreeLoadErrors([TreeFileError("is a directory, not a tree file", Location(text))])
    bundled = bundled_trees()
    name = text[:-5] if text.endswith(".yaml") else text
    name = name.replace("\\", "/").removeprefix("trees/")
    if name in bundled:
        return bundled[name]
    msg = f"no tree file '{text}' and no bundled tree of that name"
    close = difflib.get_close_matches(name, list(bundled), n=1)
    if close:
        msg += f"; did you mean '{close[0]}'?"
    elif bundled:
        msg += f" (bundled: {', '.join(bundled)})"
    raise TreeLoadErrors([TreeFileError(msg, Location(text))])


def _read(path: Path, display: str) -> tuple[str | None, TreeFileError | None]:
    try:
        data = path.read_bytes()
    except OSError as e:
        return None, TreeFileError(f"cannot read: {e.strerror or e}", Location(display))
    try:
        return data.decode("utf-8"), None
    except UnicodeDecodeError as e:
        line, col = utf8_error_position(data, e)
        return None, TreeFileError("not UTF-8 text", Location(display, line, col))


# --------------------------------------------------------------------------- helpers


def _did_you_mean(word: str, options: Any) -> str:
    close = difflib.get_close_matches(word, list(options), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def _what(y: YNode) -> str:
    if y.kind == "map":
        return "a mapping"
    if y.kind == "seq":
        return "a list"
    v = y.value
    if v is None:
        return "null"
    return f"{type(v).__name__} {v!r}" if not isinstance(v, str) else f"'{v}'"


def _fmt_loc(loc: Location, here: Location) -> str:
    if loc.path == here.path and loc.line is not None:
        return f"line {loc.line}"
    return str(loc)


@dataclass(eq=False)
class _Scope:
    """Where a node is: its file, namespace, param values and the remaps of its instance."""

    path: str
    base_dir: Path
    namespace: str
    values: dict[str, Any]
    decls: dict[str, ParamDecl]
    remap: dict[str, tuple[str, Location]]
    parent: _Scope | None
    chain: tuple[str, ...]
    used: set[str] = field(default_factory=set)
    remap_used: set[str] = field(default_factory=set)


class _Loader:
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
        text, err = _read(path, display)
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

    def subst(self, y: YNode, scope: _Scope) -> Any:
        """The plain value of ``y`` with ``${param}`` substituted; _BAD after an error."""
        if y.bad:
            return _BAD
        if y.kind == "map":
            out = {}
            bad = False
            for k, v in y.value.items():
                r = self.subst(v, scope)
                bad = bad or r is _BAD
                out[k] = r
            return _BAD if bad else out
        if y.kind == "seq":
            items = [self.subst(v, scope) for v in y.value]
            return _BAD if any(i is _BAD for i in items) else items
        v = y.value
        if not isinstance(v, str) or "$" not in v:
            return v
        m = _FULL_PLACEHOLDER.match(v)
        if m:
            return self._param_value(m.group(1), y, scope)
        out_s: list[str] = []
        pos = 0
        bad = False
        for m2 in _PLACEHOLDER.finditer(v):
            out_s.append(v[pos : m2.start()])
            pos = m2.end()
            tok = m2.group(0)
            if tok == "$${":
                out_s.append("${")
                continue
            if m2.group(1) is None:
                self.error(f"unclosed '${{' in {v!r} (write '$${{' for a literal '${{')", y.loc())
                return _BAD
            name = m2.group(1).strip()
            r = self._param_value(name, y, scope)
            if r is _BAD:
                bad = True
                continue
            out_s.append(_as_text(r))
        out_s.append(v[pos:])
        return _BAD if bad else "".join(out_s)

    def _param_value(self, name: str, y: YNode, scope: _Scope) -> Any:
        if name in scope.values:
            return scope.values[name]
        if name in scope.decls:  # declared but unusable (its own error is reported)
            return _BAD
        known = sorted(scope.decls)
        msg = f"unknown param '${{{name}}}'"
        hint = _did_you_mean(name, known)
        msg += (
            hint
            if hint
            else (
                f" (this file's params: {', '.join(known)})"
                if known
                else " (this file declares no params)"
            )
        )
        self.error(msg, y.loc())
        return _BAD

    def check(self, y: YNode, spec: TypeSpec, scope: _Scope, what: str) -> Any:
        """Substitute and type-check one value; _BAD (error recorded) if it does not fit."""
        v = self.subst(y, scope)
        if v is _BAD:
            return _BAD
        try:
            return spec.coerce(v)
        except TypeMismatch as e:
            self.error(f"{what}: {e}", y.loc())
            return _BAD

    # ---------------------------------------------------------------- keys

    def resolve_key(self, key: str, scope: _Scope) -> str:
        """The absolute blackboard key of ``key`` as written in ``scope``."""
        if key.startswith("/"):
            return key
        if key in scope.remap and scope.parent is not None:
            scope.remap_used.add(key)
            return self.resolve_key(scope.remap[key][0], scope.parent)
        scope.used.add(key)
        return scope.namespace + key

    def key_value(self, y: YNode, scope: _Scope, what: str) -> str | None:
        v = self.subst(y, scope)
        if v is _BAD:
            return None
        if not isinstance(v, str) or not _KEY.match(v):
            self.error(
                f"{what}: expected a blackboard key (names separated by '/', like 'p1' or '/shared/p1'), got {_what(y) if not isinstance(v, str) else repr(v)}",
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
            f"at {_fmt_loc(ploc, loc)} ({pdesc})",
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
            f"'goal' must be one of {', '.join(names)}, got {_what(y)}{_did_you_mean(word, names)}",
            y.loc(),
        )
        return Goal.TREE

    def document(
        self,
        doc: YNode,
        scope: _Scope,
        incoming: Mapping[str, Any] | None,
        incoming_locs: Mapping[str, Location] | None,
        overrides: Mapping[str, Any] | None,
        instance_loc: Location | None,
    ) -> tuple[str, str, _Spec | None]:
        """Check a tree document; fills scope.values/decls; returns (name, description, root)."""
        if doc.bad:
            return _stem(scope.path), "", None
        if doc.kind != "map":
            self.error(
                f"a tree file is a mapping with keys {', '.join(TOP_LEVEL_KEYS)}, got {_what(doc)}",
                doc.loc(),
            )
            return _stem(scope.path), "", None
        body: dict[str, YNode] = doc.value
        for k in body:
            if k not in TOP_LEVEL_KEYS:
                self.error(
                    f"unknown top-level key '{k}'{_did_you_mean(k, TOP_LEVEL_KEYS)} "
                    f"(allowed: {', '.join(TOP_LEVEL_KEYS)})",
                    doc.key_loc(k),
                )
        name = _stem(scope.path)
        if "tree" in body:
            y = body["tree"]
            if y.kind == "scalar" and isinstance(y.value, str) and y.value and "/" not in y.value:
                name = y.value
            else:
                self.error(f"'tree' must be a name without '/', got {_what(y)}", y.loc())
        description = ""
        if "description" in body:
            y = body["description"]
            if y.kind == "scalar" and isinstance(y.value, str):
                description = y.value
            elif not (y.kind == "scalar" and y.value is None):
                self.error(f"'description' must be text, got {_what(y)}", y.loc())
        if "goal" in body and instance_loc is None:  # an included tree's goal is its includer's
            self.goal = self.goal_of(body["goal"])
        self.params(
            body.get("params"), scope, incoming, incoming_locs, overrides, instance_loc, doc
        )
        if "root" not in body:
            self.error("missing 'root' (the tree's top node)", doc.loc())
            return name, description, None
        root = self.node(body["root"], scope, 0)
        return name, description, root

    def params(
        self,
        y: YNode | None,
        scope: _Scope,
        incoming: Mapping[str, Any] | None,
        incoming_locs: Mapping[str, Location] | None,
        overrides: Mapping[str, Any] | None,
        instance_loc: Location | None,
        doc: YNode,
    ) -> None:
        decls: dict[str, ParamDecl] = {}
        if y is not None and not (y.kind == "scalar" and y.value is None):
            if y.kind != "map":
                self.error(f"'params' must be a mapping of name: default, got {_what(y)}", y.loc())
            else:
                for pname, py in y.value.items():
                    d = self.param_decl(pname, py, y.key_loc(pname))
                    if d is not None:
                        decls[pname] = d
                    else:  # declared, but broken: keep the name known to ${} (no second error)
                        scope.decls[pname] = ParamDecl(
                            pname, TypeSpec("any"), None, True, "", y.key_loc(pname)
                        )
        scope.decls.update(decls)
        values: dict[str, Any] = {n: d.default for n, d in decls.items() if not d.required}
        if overrides:
            for k, raw in overrides.items():
                where = Location(f"--set {k}")
                if k not in decls:
                    if k in scope.decls:
                        continue
                    known = sorted(decls)
                    msg = f"unknown param '{k}'{_did_you_mean(k, known)}"
                    msg += (
                        f" (tree params: {', '.join(known)})"
                        if known
                        else " (the tree declares no params)"
                    )
                    self.error(msg, where)
                    continue
                spec = decls[k].type
                try:
                    values[k] = spec.parse_text(raw) if isinstance(raw, str) else spec.coerce(raw)
                except TypeMismatch as e:
                    self.error(f"param '{k}' ({spec.name}): {e}", where)
        if incoming is not None:
            for k, v in incoming.items():
                where = (incoming_locs or {}).get(k) or instance_loc or doc.loc()
                if k not in scope.decls:
                    known = sorted(decls)
                    msg = f"the subtree has no param '{k}'{_did_you_mean(k, known)}"
                    msg += (
                        f" (its params: {', '.join(known)})"
                        if known
                        else " (it declares no params)"
                    )
                    self.error(msg, where)
                    continue
                if k not in decls or v is _BAD:
                    continue
                try:
                    values[k] = decls[k].type.coerce(v)
                except TypeMismatch as e:
                    vloc = (incoming_locs or {}).get(f"{k}=") or where
                    self.error(f"subtree param '{k}': {e}", vloc)
        for n, d in decls.items():
            if n not in values and d.required:
                if instance_loc is not None:
                    if not (incoming and n in incoming):
                        self.error(
                            f"the subtree needs param '{n}' ({d.type.name}): give it under 'params:'",
                            instance_loc,
                        )
                elif not (overrides and n in overrides):
                    self.error(
                        f"param '{n}' has no default: give it with --set {n}=VALUE", d.location
                    )
        scope.values.update(values)

    def param_decl(self, pname: str, y: YNode, kloc: Location) -> ParamDecl | None:
        if not _IDENT.match(pname):
            self.error(f"param name '{pname}' must be an identifier (letters, digits, _)", kloc)
            return None
        if y.kind != "map":
            value = y.to_python()
            return ParamDecl(pname, spec_of_value(value), value, False, "", kloc)
        body = y.value
        ok = True
        for k in body:
            if k not in PARAM_DECL_KEYS:
                self.error(
                    f"unknown key '{k}' in the declaration of param '{pname}'{_did_you_mean(k, PARAM_DECL_KEYS)} "
                    f"(allowed: {', '.join(PARAM_DECL_KEYS)})",
                    y.key_loc(k),
                )
                ok = False
        spec: TypeSpec | None = None
        if "type" in body:
            t = body["type"]
            if t.kind == "scalar" and isinstance(t.value, str):
                try:
                    spec = spec_from_name(t.value)
                except TypeMismatch as e:
                    self.error(f"param '{pname}': {e}", t.loc())
                    return None
            else:
                self.error(
                    f"param '{pname}': 'type' must be a type name like float, got {_what(t)}",
                    t.loc(),
                )
                return None
        if "choices" in body:
            c = body["choices"]
            choices = c.to_python()
            if (
                c.kind != "seq"
                or not choices
                or not all(isinstance(x, (str, int, float, bool)) for x in choices)
            ):
                self.error(
                    f"param '{pname}': 'choices' must be a non-empty list of plain values", c.loc()
                )
                return None
            if spec is not None:
                try:
                    choices = [spec.coerce(x) for x in choices]
                except TypeMismatch as e:
                    self.error(f"param '{pname}' choices: {e}", c.loc())
                    return None
            spec = TypeSpec("literal", choices=tuple(choices))
        doc = ""
        if "doc" in body:
            dy = body["doc"]
            if dy.kind == "scalar" and isinstance(dy.value, str):
                doc = dy.value
            else:
                self.error(f"param '{pname}': 'doc' must be text", dy.loc())
        if "default" in body:
            dv = body["default"].to_python()
            if spec is None:
                spec = spec_of_value(dv)
            try:
                dv = spec.coerce(dv)
            except TypeMismatch as e:
                self.error(f"param '{pname}' default: {e}", body["default"].loc())
                return None
            return ParamDecl(pname, spec, dv, False, doc, kloc) if ok else None
        if spec is None:
            self.error(f"param '{pname}' needs a 'type' or a 'default'", y.loc())
            return None
        return ParamDecl(pname, spec, None, True, doc, kloc) if ok else None

    # ---------------------------------------------------------------- nodes

    def node(self, y: YNode, scope: _Scope, depth: int) -> _Spec | None:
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
            msg = f"expected a node (a mapping like 'sequence: ...' or 'behaviour: Name'), got {_what(y)}"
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
            hint = _did_you_mean(kind, options)
            if not hint:
                close = self.registry.suggest(kind)
                hint = f"; did you mean 'behaviour: {close}'?" if close else ""
            msg += hint or f" (kinds: {', '.join(options)})"
        self.error(msg, y.key_loc(kind))
        return None

    def _name(self, y: YNode | None, scope: _Scope, what: str) -> str | None:
        if y is None:
            return None
        v = self.subst(y, scope)
        if v is _BAD:
            return None
        if isinstance(v, (bool, int, float)) and y.raw:
            v = y.raw  # names are text: "name: On" is "On", not true
        if not isinstance(v, str) or not v.strip() or "/" in v:
            shown = repr(v) if isinstance(v, str) else _what(y)
            self.error(f"{what}: 'name' must be non-empty text without '/', got {shown}", y.loc())
            return None
        return v

    def kind_node(self, kind: Kind, y: YNode, scope: _Scope, depth: int) -> _Spec | None:
        body_y = y.value[kind.name]
        kloc = y.key_loc(kind.name)
        child_key = "children" if kind.category == "composite" else "child"
        if body_y.kind != "map":
            self.error(
                f"'{kind.name}' takes a mapping of arguments ({', '.join([*kind.args, child_key])}), got {_what(body_y)}",
                body_y.loc(),
            )
            return None
        body: dict[str, YNode] = body_y.value
        values: dict[str, Any] = {}
        ok = True
        for k, vy in body.items():
            if k == child_key:
                continue
            if k not in kind.args:
                allowed = [*kind.args, child_key]
                alt = "child" if child_key == "children" else "children"
                if k == alt:
                    hint = f"; '{kind.name}' takes '{child_key}'"
                else:
                    hint = _did_you_mean(k, allowed)
                self.error(
                    f"unknown argument '{k}' of {kind.name}{hint} (arguments: {', '.join(allowed)})",
                    body_y.key_loc(k),
                )
                ok = False
                continue
            arg = kind.args[k]
            if k == "name":
                continue
            if arg.key_type is not None:
                key = self.key_value(vy, scope, f"{kind.name} '{k}'")
                if key is None:
                    ok = False
                    continue
                values[k] = key
                continue
            v = self.check(vy, arg.type, scope, f"{kind.name} '{k}'")
            if v is _BAD:
                ok = False
            else:
                values[k] = v
        for k, arg in kind.args.items():
            if arg.required and k not in body:
                example = "true|false" if arg.type.kind == "bool" else arg.type.name
                self.error(f"{kind.name} needs '{k}: {example}' ({arg.doc})", kloc)
                ok = False
            elif k not in body and k != "name":
                values.setdefault(k, arg.default)
        if kind.check is not None and ok:
            for arg_name, msg in kind.check(values):
                loc = body[arg_name].loc() if arg_name in body else kloc
                self.error(f"{kind.name} '{arg_name}': {msg}", loc)
                ok = False
        name = self._name(body.get("name"), scope, kind.name)
        if "name" in body and name is None:
            ok = False
        # children
        children: list[_Spec] = []
        if child_key not in body:
            self.error(
                f"{kind.name} needs '{child_key}:' ({'a list of nodes' if child_key == 'children' else 'one node'})",
                kloc,
            )
            return None
        cy = body[child_key]
        if kind.category == "composite":
            if cy.kind != "seq":
                self.error(
                    f"{kind.name} 'children' must be a list of nodes, got {_what(cy)}", cy.loc()
                )
                return None
            if not cy.value:
                self.error(f"{kind.name} has no children", cy.loc())
                ok = False
            for c in cy.value:
                s = self.node(c, scope, depth + 1)
                if s is None:
                    ok = False
                else:
                    children.append(s)
        else:
            if cy.kind == "seq":
                self.error(
                    f"{kind.name} 'child' takes one node (wrap several in a sequence), got a list",
                    cy.loc(),
                )
                return None
            s = self.node(cy, scope, depth + 1)
            if s is None:
                return None
            children.append(s)
        if not ok:
            return None
        # key arguments are resolved and typed after the children so that errors read in order
        ports: dict[str, str] = {}
        for k, arg in kind.args.items():
            if arg.key_type is not None and k in values:
                absk = self.resolve_key(values[k], scope)
                values[k] = absk
                ports[k] = absk
                self.record_key(absk, arg.key_type, body[k].loc(), f"'{k}' of {kind.name}")
        if kind.name == "parallel" and values.get("policy") == "selected":
            self._name_children(children)
            child_names = [c.name for c in children]
            sel_y = body.get("selected")
            for sname in values.get("selected") or ():
                if sname not in child_names:
                    self.error(
                        f"parallel 'selected': no child named '{sname}'{_did_you_mean(sname, child_names)} "
                        f"(children: {', '.join(child_names)})",
                        sel_y.loc() if sel_y else kloc,
                    )
                    return None
        build_fn = kind.build
        assert build_fn is not None
        frozen = dict(values)

        def make(n: str, kids: list[Behaviour], _b: Any = build_fn, _v: dict = frozen) -> Behaviour:
            return _b(n, _v, kids)

        return _Spec(
            kind.name,
            kind.type_name,
            name or kind.type_name,
            name is not None,
            y.loc(),
            body["name"].loc() if "name" in body else y.loc(),
            make,
            children,
            scope.namespace,
            {k: v for k, v in values.items() if k not in ports},
            ports,
        )

    def behaviour_node(self, y: YNode, scope: _Scope) -> _Spec | None:
        body: dict[str, YNode] = y.value
        ok = True
        for k in body:
            if k not in BEHAVIOUR_KEYS:
                hint = _did_you_mean(k, BEHAVIOUR_KEYS)
                self.error(
                    f"unknown key '{k}' in a behaviour node{hint} (allowed: {', '.join(BEHAVIOUR_KEYS)})",
                    y.key_loc(k),
                )
                ok = False
        by = body["behaviour"]
        bname = self.subst(by, scope)
        if bname is _BAD:
            return None
        if not isinstance(bname, str):
            self.error(f"'behaviour' must be a behaviour name, got {_what(by)}", by.loc())
            return None
        try:
            cls = self.registry.get(bname)
            infos = self.registry.params(bname)
        except RegistryError as e:
            self.error(e.message, by.loc())
            return None
        label = f"{bname}"
        name = self._name(body.get("name"), scope, bname)
        if "name" in body and name is None:
            ok = False
        # params
        values: dict[str, Any] = {}
        py_ = body.get("params")
        if py_ is not None and not (py_.kind == "scalar" and py_.value is None):
            if py_.kind != "map":
                self.error(
                    f"{label} 'params' must be a mapping of name: value, got {_what(py_)}",
                    py_.loc(),
                )
                ok = False
            else:
                for pname, vy in py_.value.items():
                    if pname not in infos:
                        known = list(infos)
                        msg = f"unknown param '{pname}' of {bname}{_did_you_mean(pname, known)}"
                        msg += (
                            f" (params: {', '.join(known)})"
                            if known
                            else f" ({bname} takes no params)"
                        )
                        self.error(msg, py_.key_loc(pname))
                        ok = False
                        continue
                    info = infos[pname]
                    v = self.check(vy, info.type, scope, f"{bname} param '{pname}'")
                    if v is _BAD:
                        ok = False
                    else:
                        values[pname] = v
        for pname, info in infos.items():
            if (
                info.required
                and pname not in values
                and not (py_ is not None and py_.kind == "map" and pname in py_.value)
            ):
                self.error(
                    f"{bname} needs param '{pname}' ({info.type.name}): {info.doc}".rstrip(": "),
                    y.loc(),
                )
                ok = False
        params_obj: Any = None
        if ok:
            try:
                params_obj = cls.Params(**values)
            except (ValueError, TypeError) as e:
                where = py_.loc() if py_ is not None else y.loc()
                self.error(f"{bname} params: {e}", where)
                ok = False
        # ports
        ports_written: dict[str, tuple[str, Location]] = {}
        for section, declared, other in (
            ("inputs", cls.INPUTS, cls.OUTPUTS),
            ("outputs", cls.OUTPUTS, cls.INPUTS),
        ):
            sy = body.get(section)
            if sy is None or (sy.kind == "scalar" and sy.value is None):
                continue
            if sy.kind != "map":
                self.error(
                    f"{bname} '{section}' must map port names to blackboard keys, got {_what(sy)}",
                    sy.loc(),
                )
                ok = False
                continue
            for port, ky in sy.value.items():
                if port not in declared:
                    if port in other:
                        other_section = "outputs" if section == "inputs" else "inputs"
                        msg = f"'{port}' is one of {bname}'s {other_section}, not its {section}"
                    else:
                        msg = f"{bname} has no {section[:-1]} port '{port}'{_did_you_mean(port, declared)}"
                        msg += (
                            f" ({section}: {', '.join(declared)})"
                            if declared
                            else f" ({bname} has no {section})"
                        )
                    self.error(msg, sy.key_loc(port))
                    ok = False
                    continue
                key = self.key_value(ky, scope, f"{bname} {section[:-1]} '{port}'")
                if key is None:
                    ok = False
                    continue
                ports_written[port] = (key, ky.loc())
        resolved: dict[str, str] = {}
        for section, declared in (("input", cls.INPUTS), ("output", cls.OUTPUTS)):
            for port, decl in declared.items():
                key, loc = ports_written.get(port, (decl.key or port, y.loc()))
                absk = self.resolve_key(key, scope)
                resolved[port] = absk
                self.record_key(absk, decl.type, loc, f"{section} '{port}' of {bname}")
        if not ok:
            return None
        frozen_ports = dict(resolved)

        def make(n: str, kids: list[Behaviour], _c: Any = cls, _p: Any = params_obj) -> Behaviour:
            return _c(name=n, params=_p, ports=frozen_ports)

        return _Spec(
            "behaviour",
            bname,
            name or bname,
            name is not None,
            y.loc(),
            body["name"].loc() if "name" in body else y.loc(),
            make,
            [],
            scope.namespace,
            dict(values),
            frozen_ports,
        )

    def subtree_node(self, y: YNode, scope: _Scope, depth: int) -> _Spec | None:
        body_y = y.value["subtree"]
        kloc = y.key_loc("subtree")
        if body_y.kind != "map":
            self.error(
                f"'subtree' takes a mapping ({', '.join(SUBTREE_KEYS)}), got {_what(body_y)}",
                body_y.loc(),
            )
            return None
        body: dict[str, YNode] = body_y.value
        ok = True
        for k in body:
            if k not in SUBTREE_KEYS:
                self.error(
                    f"unknown argument '{k}' of subtree{_did_you_mean(k, SUBTREE_KEYS)} "
                    f"(arguments: {', '.join(SUBTREE_KEYS)})",
                    body_y.key_loc(k),
                )
                ok = False
        if "file" not in body:
            self.error("subtree needs 'file:' (a tree file, relative to this one)", kloc)
            return None
        fy = body["file"]
        fv = self.subst(fy, scope)
        if fv is _BAD:
            return None
        if not isinstance(fv, str) or not fv.strip():
            self.error(f"subtree 'file' must be a file name, got {_what(fy)}", fy.loc())
            return None
        target = Path(fv) if os.path.isabs(fv) else scope.base_dir / fv
        display = _display(Path(os.path.normpath(str(target))))
        if not target.is_file() and not os.path.isabs(fv):
            # Not next to the including file: a shipped subtree (localize.yaml) of that name.
            shipped = bundled_trees().get(fv.replace("\\", "/").removesuffix(".yaml"))
            if shipped is not None:
                target = shipped
                display = _display(shipped)
        if not target.is_file():
            msg = (
                f"included file '{fv}' not found (looked for {display}, "
                "and among the bundled trees)"
            )
            try:
                siblings = [p.name for p in target.parent.glob("*.yaml")]
            except OSError:
                siblings = []
            msg += _did_you_mean(Path(fv).name, siblings) or _did_you_mean(
                fv, [f"{name}.yaml" for name in bundled_trees()]
            )
            self.error(msg, fy.loc())
            return None
        try:
            real = str(target.resolve())
        except OSError:
            real = display
        if real in scope.chain:
            names = [Path(p).name for p in scope.chain[scope.chain.index(real) :]] + [
                Path(real).name
            ]
            self.error(f"include cycle: {' -> '.join(names)}", fy.loc())
            return None
        if len(scope.chain) >= MAX_INCLUDE_DEPTH:
            self.error(
                f"subtrees nested too deeply (more than {MAX_INCLUDE_DEPTH} levels)", fy.loc()
            )
            return None
        if display not in self.includes:
            self.includes.append(display)
        doc, parsed_ok = self.parse_file(target, display)
        # instance params and remaps (in this file's scope)
        incoming: dict[str, Any] = {}
        incoming_locs: dict[str, Location] = {}
        if "params" in body:
            py_ = body["params"]
            if py_.kind == "map":
                for k, vy in py_.value.items():
                    incoming[k] = self.subst(vy, scope)
                    incoming_locs[k] = py_.key_loc(k)
                    incoming_locs[f"{k}="] = vy.loc()  # where the value is, for type errors
                    if incoming[k] is _BAD:
                        ok = False
            elif not (py_.kind == "scalar" and py_.value is None):
                self.error(
                    f"subtree 'params' must be a mapping of name: value, got {_what(py_)}",
                    py_.loc(),
                )
                ok = False
        remap: dict[str, tuple[str, Location]] = {}
        if "remap" in body:
            ry = body["remap"]
            if ry.kind == "map":
                for inner, oy in ry.value.items():
                    if not _KEY.match(inner) or inner.startswith("/"):
                        self.error(
                            f"remap '{inner}': the left side is a key as the subtree writes it (relative, like 'p1')",
                            ry.key_loc(inner),
                        )
                        ok = False
                        continue
                    outer = self.key_value(oy, scope, f"remap '{inner}'")
                    if outer is None:
                        ok = False
                        continue
                    remap[inner] = (outer, ry.key_loc(inner))
            elif not (ry.kind == "scalar" and ry.value is None):
                self.error(
                    f"subtree 'remap' must map inner keys to outer keys, got {_what(ry)}", ry.loc()
                )
                ok = False
        if doc is None or not parsed_ok:
            return None
        # instance name and namespace
        inst_name = self._name(body.get("name"), scope, "subtree")
        if "name" in body and inst_name is None:
            return None
        default_name = Path(display).stem
        if doc.kind == "map" and "tree" in doc.value:
            t = doc.value["tree"]
            if t.kind == "scalar" and isinstance(t.value, str) and t.value and "/" not in t.value:
                default_name = t.value
        name = inst_name or default_name
        ns_name = name
        ns_loc = body["name"].loc() if "name" in body else kloc
        if "namespace" in body:
            ny = body["namespace"]
            nv = self.subst(ny, scope)
            if nv is _BAD:
                return None
            ns_name, ns_loc = nv, ny.loc()
        if not isinstance(ns_name, str) or not _IDENT.match(ns_name):
            self.error(
                f"subtree namespace '{ns_name}' must be an identifier (letters, digits, _): "
                "set 'name' or 'namespace'",
                ns_loc,
            )
            return None
        namespace = f"{scope.namespace}{ns_name}/"
        if namespace in self.namespaces:
            first = self.namespaces[namespace]
            self.error(
                f"blackboard namespace '{namespace}' is already used by the subtree at {_fmt_loc(first, ns_loc)}; "
                "give each instance its own 'name' (or 'namespace')",
                ns_loc,
            )
            return None
        self.namespaces[namespace] = ns_loc
        inner = _Scope(
            display,
            target.parent,
            namespace,
            {},
            {},
            remap,
            scope,
            (*scope.chain, real),
        )
        errors_before = len(self.errors)
        _, _, root = self.document(doc, inner, incoming, incoming_locs, None, kloc)
        if len(self.errors) > errors_before:  # unused remaps may only be a follow-on error
            remap = {}
        for key, (_, rloc) in remap.items():
            if key not in inner.used and key not in inner.remap_used:
                used = sorted(inner.used | inner.remap_used)
                msg = f"remap '{key}': the subtree uses no key '{key}'{_did_you_mean(key, used)}"
                msg += f" (its keys: {', '.join(used)})" if used else ""
                self.error(msg, rloc)
                ok = False
        if root is None or not ok:
            return None
        root.name = name
        root.explicit = inst_name is not None
        root.name_loc = body["name"].loc() if "name" in body else y.loc()
        root.subtree = display
        return root

    # ---------------------------------------------------------------- naming

    def _name_children(self, children: list[_Spec]) -> None:
        """Check explicit sibling names are unique; give unnamed nodes free default names."""
        used: dict[str, Location] = {}
        for c in children:
            if c.explicit:
                if c.name in used:
                    first = used[c.name]
                    self.error(
                        f"duplicate node name '{c.name}' among siblings (also at {_fmt_loc(first, c.name_loc)})",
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

    def assign_paths(self, spec: _Spec, prefix: str) -> None:
        spec.path = f"{prefix}/{spec.name}" if prefix else spec.name
        self._name_children(spec.children)
        for c in spec.children:
            self.assign_paths(c, spec.path)


def _stem(path: str) -> str:
    """A tree's default name: its file name without .yaml (``tree`` for text without a file)."""
    stem = Path(path).stem
    return "tree" if not stem or stem.startswith("<") else stem


def _as_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    return str(v)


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
    scope = _Scope(display, base_dir, "/", {}, {}, {}, None, (real,) if real else ())
    name, description, root = (_stem(display), "", None)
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


def _display(path: Path) -> str:
    """The path as errors show it: as given, or relative to the working directory if inside it."""
    if not path.is_absolute():
        return str(path)
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(path) if rel.startswith("..") else rel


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
    display = _display(path)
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
