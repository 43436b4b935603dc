"""A reader of composed YAML nodes that converts values and collects located errors.

The rig config (:mod:`hardware.rig_config`) walks its file with it: each value
is checked for its type and range where it is read, and every mistake is kept
with its ``path:line:col`` (from the YAML node marks), so one pass reports them
all.
"""

from __future__ import annotations

import difflib
import ipaddress
import math
import re
from typing import Any

import yaml

from hardware.errors import HardwareInputError

__all__ = ["BAD", "ConfigReader", "node_kind", "show_value"]

#: A host name (RFC 1123 labels).
_HOST_RE = re.compile(
    r"^(?=.{1,253}$)[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*$"
)

BAD = object()  # a value YAML could not construct (already reported)


class ConfigReader:
    """Walks the composed YAML nodes, converting values and collecting located errors."""

    def __init__(self, path: str, loader: yaml.SafeLoader) -> None:
        self.path = path
        self.loader = loader
        self.errors: list[HardwareInputError] = []
        self._reported: set[int] = set()

    def error(self, node: yaml.Node | None, message: str) -> None:
        if node is None:
            self.errors.append(HardwareInputError(message, self.path))
            return
        if id(node) in self._reported:
            return  # one mistake per value: the first says it
        self._reported.add(id(node))
        m = node.start_mark
        self.errors.append(HardwareInputError(message, self.path, m.line + 1, m.column + 1))

    def value(self, node: yaml.Node) -> Any:
        try:
            return self.loader.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            # e.g. a !!python/... tag: safe loading refuses to build objects
            problem = getattr(exc, "problem", None) or str(exc)
            self.error(node, f"cannot read this value: {problem}")
            return BAD

    def mapping(
        self, node: yaml.Node, where: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()
    ) -> dict[str, yaml.Node] | None:
        if not isinstance(node, yaml.MappingNode):
            self.error(node, f"{where} must be a mapping of keys to values (got {node_kind(node)})")
            return None
        out: dict[str, yaml.Node] = {}
        for knode, vnode in node.value:
            key = self.value(knode) if isinstance(knode, yaml.ScalarNode) else None
            if not isinstance(key, str):
                self.error(knode, f"{where}: keys must be names (got {node_kind(knode)})")
                continue
            if key in out:
                self.error(knode, f"{where}: key '{key}' appears twice")
                continue
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = (
                    f"; did you mean '{close[0]}'?"
                    if close
                    else f"; expected one of: {', '.join(allowed)}"
                )
                self.error(knode, f"{where}: unknown key '{key}'{hint}")
                continue
            out[key] = vnode
        missing = [k for k in required if k not in out]
        if missing:
            keys = ", ".join(f"'{k}'" for k in missing)
            self.error(
                node, f"{where}: missing required key{'s' if len(missing) > 1 else ''} {keys}"
            )
        return out

    def number(
        self,
        m: dict[str, yaml.Node],
        key: str,
        where: str,
        default: float | None,
        *,
        lo: float | None = None,
        hi: float | None = None,
        positive: bool = False,
        integer: bool = False,
    ) -> Any:
        node = m.get(key)
        if node is None:
            return default
        v = self.value(node) if isinstance(node, yaml.ScalarNode) else None
        ok_type = isinstance(v, int) if integer else isinstance(v, (int, float))
        if isinstance(v, bool) or not ok_type:
            self.error(
                node,
                f"{where}.{key} must be {'an integer' if integer else 'a number'} (got {show_value(v, node)})",
            )
            return default
        if not integer and not math.isfinite(float(v)):
            self.error(node, f"{where}.{key} must be finite (got {v})")
            return default
        if positive and not v > 0:
            self.error(node, f"{where}.{key} must be positive (got {v})")
            return default
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            self.error(node, f"{where}.{key} must be in [{lo}, {hi}] (got {v})")
            return default
        return v if integer else float(v)

    def string(
        self, m: dict[str, yaml.Node], key: str, where: str, default: str | None
    ) -> str | None:
        node = m.get(key)
        if node is None:
            return default
        v = self.value(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(v, str) or not v:
            self.error(
                node, f"{where}.{key} must be a non-empty string (got {show_value(v, node)})"
            )
            return default
        return v

    def boolean(self, m: dict[str, yaml.Node], key: str, where: str, default: bool) -> bool:
        node = m.get(key)
        if node is None:
            return default
        v = self.value(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(v, bool):
            self.error(node, f"{where}.{key} must be true or false (got {show_value(v, node)})")
            return default
        return v

    def host(
        self, m: dict[str, yaml.Node], key: str, where: str, default: str | None
    ) -> str | None:
        node = m.get(key)
        v = self.string(m, key, where, default)
        if node is None or v is None:
            return v
        try:
            ipaddress.ip_address(v)
            return v
        except ValueError:
            if _HOST_RE.match(v) and not re.fullmatch(r"[0-9.]+", v):
                return v
        self.error(node, f"{where}.{key} must be an IP address or host name (got '{v}')")
        return default

    def vector(
        self,
        m: dict[str, yaml.Node],
        key: str,
        where: str,
        n: int,
        default: tuple[float, ...] | None,
    ) -> tuple[float, ...] | None:
        node = m.get(key)
        if node is None:
            return default
        return self.vector_node(node, f"{where}.{key}", n, default)

    def vector_node(self, node: yaml.Node, where: str, n: int, default: Any) -> Any:
        if not isinstance(node, yaml.SequenceNode) or len(node.value) != n:
            got = (
                f"{len(node.value)} items"
                if isinstance(node, yaml.SequenceNode)
                else node_kind(node)
            )
            self.error(node, f"{where} must be a list of {n} numbers (got {got})")
            return default
        out = []
        for item in node.value:
            v = self.value(item) if isinstance(item, yaml.ScalarNode) else None
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(float(v))
            ):
                self.error(
                    item, f"{where}: items must be finite numbers (got {show_value(v, item)})"
                )
                return default
            out.append(float(v))
        return tuple(out)

    def interval(
        self, m: dict[str, yaml.Node], key: str, where: str, default: tuple[float, float]
    ) -> tuple[float, float]:
        v = self.vector(m, key, where, 2, None)
        if v is None:
            return default
        if not v[0] < v[1]:
            self.error(
                m[key],
                f"{where}.{key}: the lower bound {v[0]} must be below the upper bound {v[1]}",
            )
            return default
        return (v[0], v[1])


def node_kind(node: yaml.Node) -> str:
    """What a YAML node is, for an error message."""
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return f"'{node.value}'" if isinstance(node, yaml.ScalarNode) else "nothing"


def show_value(v: Any, node: yaml.Node) -> str:
    """A value as an error message shows it."""
    if not isinstance(node, yaml.ScalarNode):
        return node_kind(node)
    return repr(v)
