"""What the tree-file reader's parts share: the file format's keys and limits, the scope of a
node (its file, namespace, params and remaps) and the wording of errors."""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees

from bt_blind.errors import Location
from bt_blind.treefile.loaded import (
    ParamDecl,
)
from bt_blind.treefile.yamlsrc import YNode

Behaviour = py_trees.behaviour.Behaviour

TOP_LEVEL_KEYS = ("tree", "description", "goal", "steps_of", "params", "root")
BEHAVIOUR_KEYS = ("behaviour", "name", "params", "inputs", "outputs")
SUBTREE_KEYS = ("file", "name", "namespace", "params", "remap")
PARAM_DECL_KEYS = ("type", "default", "doc", "choices")

IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
KEY_RE = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")
PLACEHOLDER = re.compile(r"\$\$\{|\$\{([^{}]*)\}|\$\{")
FULL_PLACEHOLDER = re.compile(r"^\$\{([A-Za-z_][A-Za-z0-9_]*)\}$")

MAX_DEPTH = 100
MAX_NODES = 20_000
MAX_INCLUDE_DEPTH = 32

BAD = object()  # a value that failed its check (the error is already recorded)


def did_you_mean(word: str, options: Any) -> str:
    close = difflib.get_close_matches(word, list(options), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def describe(y: YNode) -> str:
    if y.kind == "map":
        return "a mapping"
    if y.kind == "seq":
        return "a list"
    v = y.value
    if v is None:
        return "null"
    return f"{type(v).__name__} {v!r}" if not isinstance(v, str) else f"'{v}'"


def fmt_loc(loc: Location, here: Location) -> str:
    if loc.path == here.path and loc.line is not None:
        return f"line {loc.line}"
    return str(loc)


@dataclass(eq=False)
class Scope:
    """Where a node is: its file, namespace, param values and the remaps of its instance."""

    path: str
    base_dir: Path
    namespace: str
    values: dict[str, Any]
    decls: dict[str, ParamDecl]
    remap: dict[str, tuple[str, Location]]
    parent: Scope | None
    chain: tuple[str, ...]
    used: set[str] = field(default_factory=set)
    remap_used: set[str] = field(default_factory=set)


def tree_stem(path: str) -> str:
    """A tree's default name: its file name without .yaml (``tree`` for text without a file)."""
    stem = Path(path).stem
    return "tree" if not stem or stem.startswith("<") else stem


def yaml_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    return str(v)
