"""The behaviour registry: every behaviour a tree file may name, found through entry points.

Behaviours register the way a third-party package would, through the entry
point group ``bt_blind.behaviours``. An entry point's value is a module (every
:class:`~bt_blind.behaviour.BlindBehaviour` subclass defined in it with a
``NAME`` of its own, or the classes in its ``BEHAVIOURS`` list) or a class.
Only registered behaviours can be named in a tree, so a tree file cannot
reach arbitrary Python code.

A broken entry point (it fails to import) or a name registered twice does not
stop the rest: it is recorded in :attr:`Registry.problems`, shown by
``bt-blind behaviours``, and naming a duplicated behaviour is a load error.
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import importlib.metadata
import inspect
import textwrap
import types
import typing
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, ClassVar

from bt_blind.behaviour import BlindBehaviour, Port, StepTree
from bt_blind.errors import BtBlindError
from bt_blind.treefile.types import TypeSpec, spec_from_annotation

__all__ = ["Registry", "RegistryError", "ParamInfo", "ENTRY_POINT_GROUP"]

ENTRY_POINT_GROUP = "bt_blind.behaviours"

_REQUIRED = object()


class RegistryError(BtBlindError):
    """An unknown, duplicated or malformed behaviour."""


@dataclass(frozen=True)
class ParamInfo:
    """One parameter of a behaviour: its type, default (if any) and one-line doc."""

    name: str
    type: TypeSpec
    default: Any
    required: bool
    doc: str

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready description (``bt-blind behaviours --json``)."""
        d: dict[str, Any] = {"type": self.type.name, "required": self.required, "doc": self.doc}
        if not self.required:
            d["default"] = _jsonable(self.default)
        if self.type.kind == "literal":
            d["choices"] = list(self.type.choices)
        return d


def _jsonable(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    return repr(v)


def _first_line(doc: str | None) -> str:
    if not doc:
        return ""
    for line in inspect.cleandoc(doc).splitlines():
        if line.strip():
            return line.strip()
    return ""


def _attribute_docs(cls: type) -> dict[str, str]:
    """Docstrings written under dataclass fields (``x: float = 1.0`` then ``"doc"``)."""
    try:
        src = textwrap.dedent(inspect.getsource(cls))
        tree = ast.parse(src)
    except (OSError, TypeError, SyntaxError, IndentationError):
        return {}
    out: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef) and node.name == cls.__name__:
            body = node.body
            for a, b in zip(body, body[1:], strict=False):
                if (
                    isinstance(a, ast.AnnAssign)
                    and isinstance(a.target, ast.Name)
                    and isinstance(b, ast.Expr)
                    and isinstance(b.value, ast.Constant)
                    and isinstance(b.value.value, str)
                ):
                    out[a.target.id] = _first_line(b.value.value)
            break
    return out


def param_infos(params_cls: type) -> dict[str, ParamInfo]:
    """The parameters of a ``Params`` dataclass, with types resolved from its annotations."""
    try:
        hints = typing.get_type_hints(params_cls)
    except Exception:  # unresolvable forward references: fall back to "any"
        hints = {}
    docs = _attribute_docs(params_cls)
    out: dict[str, ParamInfo] = {}
    for f in dataclasses.fields(params_cls):
        if not f.init:
            continue
        ann = hints.get(f.name, Any)
        spec = spec_from_annotation(ann)
        if f.default is not dataclasses.MISSING:
            default, required = f.default, False
        elif f.default_factory is not dataclasses.MISSING:
            default, required = f.default_factory(), False
        else:
            default, required = _REQUIRED, True
        doc = str(f.metadata.get("doc", "")) if f.metadata else ""
        out[f.name] = ParamInfo(f.name, spec, default, required, doc or docs.get(f.name, ""))
    return out


class Registry:
    """Behaviour classes by ``NAME``, with their parameter and port descriptions."""

    _default: ClassVar[Registry | None] = None

    def __init__(self, behaviours: Iterable[type] = (), source: str = "") -> None:
        """A registry holding ``behaviours`` (classes); entry points are read by :meth:`default`."""
        self._classes: dict[str, type[BlindBehaviour] | type[StepTree]] = {}
        self._sources: dict[str, str] = {}
        self._dupes: dict[str, list[str]] = {}
        self._params: dict[str, dict[str, ParamInfo]] = {}
        #: Human-readable problems found while registering (import failures, duplicates).
        self.problems: list[str] = []
        for cls in behaviours:
            self.add(cls, source)

    # ------------------------------------------------------------------ building

    @classmethod
    def default(cls) -> Registry:
        """The registry of every installed ``bt_blind.behaviours`` entry point (cached)."""
        if cls._default is None:
            cls._default = cls.from_entry_points()
        return cls._default

    @classmethod
    def reset_default(cls) -> None:
        """Forget the cached default registry (tests, or after installing a package)."""
        cls._default = None

    @classmethod
    def from_entry_points(
        cls, entry_points: Iterable[importlib.metadata.EntryPoint] | None = None
    ) -> Registry:
        """A registry filled from entry points (those of the group ``bt_blind.behaviours`` if None)."""
        reg = cls()
        if entry_points is None:
            entry_points = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
        seen: set[tuple[str, str]] = set()
        for ep in entry_points:
            if (ep.name, ep.value) in seen:
                continue
            seen.add((ep.name, ep.value))
            dist = getattr(getattr(ep, "dist", None), "name", None) or "unknown distribution"
            where = f"entry point '{ep.name} = {ep.value}' of distribution '{dist}'"
            try:
                obj = ep.load()
            except Exception as e:  # a broken plug-in must not break the framework
                reg.problems.append(f"{where} failed to import: {type(e).__name__}: {e}")
                continue
            reg.add_object(obj, where)
        return reg

    def add_object(self, obj: Any, source: str = "") -> None:
        """Register a module's behaviours (its ``BEHAVIOURS`` list or its own classes) or one class."""
        if isinstance(obj, types.ModuleType):
            listed = getattr(obj, "BEHAVIOURS", None)
            if listed is not None:
                classes = list(listed)
            else:
                classes = [
                    v
                    for v in vars(obj).values()
                    if isinstance(v, type)
                    and issubclass(v, (BlindBehaviour, StepTree))
                    and v.__module__ == obj.__name__
                    and v.__dict__.get("NAME")
                ]
            if not classes:
                self.problems.append(f"{source} names a module with no behaviours")
            for c in classes:
                self.add(c, source)
        elif isinstance(obj, type):
            self.add(obj, source)
        else:
            self.problems.append(f"{source} is neither a module nor a behaviour class")

    def add(self, cls: type, source: str = "") -> None:
        """Register one behaviour class under its ``NAME``."""
        label = f"{getattr(cls, '__module__', '?')}.{getattr(cls, '__qualname__', cls)}"
        where = f" ({source})" if source else ""
        if not (isinstance(cls, type) and issubclass(cls, (BlindBehaviour, StepTree))):
            self.problems.append(f"{label}{where} is not a BlindBehaviour or StepTree subclass")
            return
        if issubclass(cls, StepTree) and not cls.STEPS:
            self.problems.append(f"{label}{where} is a StepTree without STEPS")
            return
        name = cls.NAME
        if not name or not isinstance(name, str):
            self.problems.append(f"{label}{where} has no NAME")
            return
        if not dataclasses.is_dataclass(cls.Params):
            self.problems.append(f"behaviour '{name}' ({label}): Params is not a dataclass")
            return
        bad_ports = [p for p, v in {**cls.INPUTS, **cls.OUTPUTS}.items() if not isinstance(v, Port)]
        if bad_ports:
            self.problems.append(f"behaviour '{name}' ({label}): ports {bad_ports} are not Port()s")
            return
        if name in self._classes:
            if self._classes[name] is cls:
                return
            first = self._sources[name]
            self._dupes.setdefault(name, [first]).append(f"{label}{where}")
            self.problems.append(
                f"behaviour name '{name}' is registered twice: by {first} and by {label}{where}"
            )
            return
        self._classes[name] = cls
        self._sources[name] = f"{label}{where}"

    # ------------------------------------------------------------------ queries

    def __contains__(self, name: object) -> bool:
        return name in self._classes and name not in self._dupes

    def names(self) -> list[str]:
        """Every registered behaviour name, sorted."""
        return sorted(self._classes)

    def suggest(self, name: str) -> str | None:
        """The closest registered name, if one is close."""
        close = difflib.get_close_matches(name, self.names(), n=1)
        return close[0] if close else None

    def get(self, name: str) -> type[BlindBehaviour] | type[StepTree]:
        """The class registered as ``name``; RegistryError (with a did-you-mean) otherwise."""
        if name in self._dupes:
            raise RegistryError(
                f"behaviour '{name}' is registered twice, by {' and by '.join(self._dupes[name])}; "
                "uninstall one of the packages"
            )
        try:
            return self._classes[name]
        except KeyError:
            pass
        msg = f"unknown behaviour '{name}'"
        close = self.suggest(name)
        if close:
            msg += f"; did you mean '{close}'?"
        else:
            msg += " (run 'bt-blind behaviours' for the list)"
        raise RegistryError(msg)

    def source(self, name: str) -> str:
        """Where a behaviour came from (class path and entry point)."""
        return self._sources.get(name, "")

    def params(self, name: str) -> dict[str, ParamInfo]:
        """The behaviour's parameters by name."""
        if name not in self._params:
            self._params[name] = param_infos(self.get(name).Params)
        return self._params[name]

    def describe(self, name: str) -> dict[str, Any]:
        """Everything about a behaviour for ``bt-blind behaviours`` and the JSON Schema."""
        cls = self.get(name)

        def ports(d: dict[str, Port]) -> dict[str, Any]:
            return {p: {"type": v.type, "doc": v.doc, "key": v.key or p} for p, v in d.items()}

        return {
            "name": name,
            "doc": _first_line(cls.__doc__),
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "source": self._sources.get(name, ""),
            "params": {p: info.to_json() for p, info in self.params(name).items()},
            "inputs": ports(cls.INPUTS),
            "outputs": ports(cls.OUTPUTS),
            "needs": list(cls.NEEDS),
            **({"steps": f"trees/{cls.STEPS}.yaml"} if issubclass(cls, StepTree) else {}),
        }
