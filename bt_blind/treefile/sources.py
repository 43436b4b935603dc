"""Where tree files come from: paths, the trees shipped in the ``trees`` package, and how a
path is shown in errors."""

from __future__ import annotations

import difflib
import importlib.resources
import os
from pathlib import Path

from bt_blind.errors import Location, TreeFileError, TreeLoadErrors
from hardware.textfile import utf8_error_position

__all__ = ["bundled_trees", "resolve_source", "read_tree_text", "display_path"]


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


def read_tree_text(path: Path, display: str) -> tuple[str | None, TreeFileError | None]:
    try:
        data = path.read_bytes()
    except OSError as e:
        return None, TreeFileError(f"cannot read: {e.strerror or e}", Location(display))
    try:
        return data.decode("utf-8"), None
    except UnicodeDecodeError as e:
        line, col = utf8_error_position(data, e)
        return None, TreeFileError("not UTF-8 text", Location(display, line, col))


def display_path(path: Path) -> str:
    """The path as errors show it: as given, or relative to the working directory if inside it."""
    if not path.is_absolute():
        return str(path)
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(path) if rel.startswith("..") else rel
