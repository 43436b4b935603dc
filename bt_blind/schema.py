"""The JSON Schema (draft 2020-12) of tree files, generated from the registry.

``bt-blind schema > tree.schema.json`` and point an editor's YAML language
server at it (``# yaml-language-server: $schema=tree.schema.json`` on the first
line of a tree file) to get completion and checking of node kinds, behaviour
names, parameters with their types, defaults and docs, and port names.

The schema accepts every value the loader accepts, with one allowance the
loader checks later: any parameter may be a ``${param}`` placeholder.
"""

from __future__ import annotations

from typing import Any

from bt_blind.account import GOAL_DOCS, Goal
from bt_blind.registry import Registry
from bt_blind.treefile.kinds import KINDS, Kind
from bt_blind.treefile.types import TYPE_NAMES, TypeSpec

__all__ = ["tree_schema", "SCHEMA_DIALECT"]

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

_PLACEHOLDER = r"^\$\{[A-Za-z_][A-Za-z0-9_]*\}$"
_KEY = r"^(/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*|.*\$\{.*)$"
_IDENT = r"^[A-Za-z_][A-Za-z0-9_]*$"


def _ref(name: str) -> dict[str, str]:
    return {"$ref": f"#/$defs/{name}"}


def _nullable_object(schema: dict[str, Any]) -> dict[str, Any]:
    return {"anyOf": [schema, {"type": "null"}]}


def _value(
    spec: TypeSpec, doc: str = "", default: Any = None, has_default: bool = False
) -> dict[str, Any]:
    """A property accepting the type, or a ``${param}`` placeholder."""
    base = spec.json_schema()
    if not base:
        out: dict[str, Any] = {}
    elif spec.kind == "str":
        out = dict(base)
    else:
        out = {"anyOf": [base, _ref("placeholder")]}
    if doc:
        out["description"] = doc
    if has_default:
        out["default"] = list(default) if isinstance(default, tuple) else default
    return out


def _jsonable_default(v: Any) -> tuple[Any, bool]:
    if isinstance(v, tuple):
        v = list(v)
    if isinstance(v, (str, int, float, bool, list, dict)) or v is None:
        return v, True
    return None, False


def _kind_schema(kind: Kind) -> dict[str, Any]:
    props: dict[str, Any] = {}
    required: list[str] = []
    for name, arg in kind.args.items():
        if name == "name":
            props[name] = _ref("name")
            continue
        if arg.key_type is not None:
            props[name] = {**_ref("key"), "description": arg.doc}
        else:
            default, ok = _jsonable_default(arg.default)
            props[name] = _value(
                arg.type, arg.doc, default, ok and not arg.required and arg.default is not None
            )
        if arg.required:
            required.append(name)
    if kind.category == "composite":
        props["children"] = {"type": "array", "minItems": 1, "items": _ref("node")}
        required.append("children")
    else:
        props["child"] = _ref("node")
        required.append("child")
    body = {
        "type": "object",
        "description": kind.doc,
        "properties": props,
        "required": required,
        "additionalProperties": False,
    }
    return {
        "type": "object",
        "description": f"{kind.type_name}: {kind.doc}",
        "properties": {kind.name: body},
        "required": [kind.name],
        "additionalProperties": False,
    }


def _behaviour_schema(registry: Registry, name: str) -> dict[str, Any]:
    cls = registry.get(name)
    info = registry.describe(name)
    params: dict[str, Any] = {}
    required: list[str] = []
    for pname, p in registry.params(name).items():
        default, ok = _jsonable_default(p.default)
        params[pname] = _value(p.type, p.doc, default, ok and not p.required)
        if p.required:
            required.append(pname)
    params_schema: dict[str, Any] = {
        "type": "object",
        "properties": params,
        "additionalProperties": False,
    }
    if required:
        params_schema["required"] = required

    def ports(decl: dict[str, Any]) -> dict[str, Any]:
        return _nullable_object(
            {
                "type": "object",
                "properties": {
                    p: {**_ref("key"), "description": f"{v.type}: {v.doc}".rstrip(": ")}
                    for p, v in decl.items()
                },
                "additionalProperties": False,
            }
        )

    out: dict[str, Any] = {
        "description": info["doc"],
        "properties": {
            "params": params_schema if required else _nullable_object(params_schema),
            "inputs": ports(cls.INPUTS),
            "outputs": ports(cls.OUTPUTS),
        },
    }
    if required:
        out["required"] = ["params"]
    return out


def tree_schema(registry: Registry | None = None) -> dict[str, Any]:
    """The JSON Schema of tree files for the behaviours in ``registry`` (default: installed)."""
    reg = registry or Registry.default()
    names = [n for n in reg.names() if n in reg]
    defs: dict[str, Any] = {
        "placeholder": {
            "type": "string",
            "pattern": _PLACEHOLDER,
            "description": "a tree parameter, substituted at load time",
        },
        "key": {
            "type": "string",
            "pattern": _KEY,
            "description": "blackboard key: relative to the file's namespace, or absolute with a leading '/'",
        },
        "name": {"type": "string", "minLength": 1, "pattern": "^[^/]+$"},
        "param_decl": {
            "anyOf": [
                {"type": ["string", "number", "boolean", "array", "null"]},
                {
                    "type": "object",
                    "properties": {
                        "type": {"enum": list(TYPE_NAMES)},
                        "default": {},
                        "doc": {"type": "string"},
                        "choices": {"type": "array", "minItems": 1},
                    },
                    "additionalProperties": False,
                },
            ]
        },
    }
    node_refs = []
    for kname, kind in KINDS.items():
        defs[f"kind_{kname}"] = _kind_schema(kind)
        node_refs.append(_ref(f"kind_{kname}"))
    defs["subtree"] = {
        "type": "object",
        "description": "include another tree file as a subtree with its own blackboard namespace",
        "properties": {
            "subtree": {
                "type": "object",
                "properties": {
                    "file": {
                        "type": "string",
                        "description": "tree file, relative to this file, else a bundled tree",
                    },
                    "name": _ref("name"),
                    "namespace": {"type": "string", "pattern": _IDENT},
                    "params": _nullable_object({"type": "object"}),
                    "remap": _nullable_object(
                        {
                            "type": "object",
                            "propertyNames": {"pattern": _KEY},
                            "additionalProperties": _ref("key"),
                        }
                    ),
                },
                "required": ["file"],
                "additionalProperties": False,
            }
        },
        "required": ["subtree"],
        "additionalProperties": False,
    }
    node_refs.append(_ref("subtree"))
    for n in names:
        defs[f"behaviour_{n}"] = _behaviour_schema(reg, n)
    defs["behaviour_node"] = {
        "type": "object",
        "description": "a registered behaviour with parameters and port remaps",
        "properties": {
            "behaviour": {"enum": names},
            "name": _ref("name"),
            "params": {"type": ["object", "null"]},
            "inputs": {"type": ["object", "null"]},
            "outputs": {"type": ["object", "null"]},
        },
        "required": ["behaviour"],
        "additionalProperties": False,
        "allOf": [
            {
                "if": {"properties": {"behaviour": {"const": n}}, "required": ["behaviour"]},
                "then": _ref(f"behaviour_{n}"),
            }
            for n in names
        ],
    }
    node_refs.append(_ref("behaviour_node"))
    defs["node"] = {"anyOf": node_refs}
    return {
        "$schema": SCHEMA_DIALECT,
        "$id": "urn:bt-blind:tree-file",
        "title": "bt_blind tree file",
        "description": "A behaviour tree for bt_blind (see docs/tree-format.md).",
        "type": "object",
        "properties": {
            "tree": {"type": "string", "pattern": "^[^/]+$", "description": "the tree's name"},
            "description": {"type": ["string", "null"]},
            "goal": {
                "enum": [g.value for g in Goal],
                "description": "what success means, checked on the robot's own account: "
                + "; ".join(f"{g.value}: {doc}" for g, doc in GOAL_DOCS.items()),
            },
            "steps_of": {
                "type": "string",
                "description": "this file is the steps of that behaviour: its params and ports "
                "are the behaviour's (docs/tree-format.md, 'Steps files')",
            },
            "params": _nullable_object(
                {
                    "type": "object",
                    "propertyNames": {"pattern": _IDENT},
                    "additionalProperties": _ref("param_decl"),
                }
            ),
            "root": _ref("node"),
        },
        "required": ["root"],
        "additionalProperties": False,
        "$defs": defs,
    }
