"""``bt-blind trees``: the bundled trees with their descriptions and interfaces.

A tree's interface is what an including tree needs to know: its parameters
(type, default, doc) and its blackboard keys, read (``in``: read by a node and
written by none) and written (``out``: written by a node and read by none);
keys both written and read inside the tree are its own business. Any bundled
tree can be included from a tree in any folder by its file name
(``subtree: {file: localize.yaml}``).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from bt_blind.loader import LoadedTree, bundled_trees, load_tree
from bt_blind.registry import Registry

__all__ = ["register", "tree_interface"]


def tree_interface(tree: LoadedTree, registry: Registry | None = None) -> dict[str, Any]:
    """Name, description, params and the keys in and out of a loaded tree (JSON-ready)."""
    reg = registry or Registry.default()
    read: set[str] = set()
    written: set[str] = set()
    for node in tree.nodes:
        if node.kind != "behaviour" or node.type_name not in reg:
            continue
        cls = reg.get(node.type_name)
        for port, key in node.ports.items():
            if port in cls.INPUTS:
                read.add(key)
            if port in cls.OUTPUTS:
                written.add(key)
    return {
        "name": tree.name,
        "description": " ".join(tree.description.split()),
        "params": {
            name: {"type": d.type.name, "default": tree.params.get(name), "doc": d.doc}
            for name, d in tree.param_decls.items()
        },
        "in": {k: tree.keys.get(k, "any") for k in sorted(read - written)},
        "out": {k: tree.keys.get(k, "any") for k in sorted(written - read)},
    }


def _cmd_trees(args: argparse.Namespace) -> int:
    bundled = bundled_trees()
    names = list(args.names) or list(bundled)
    docs = [tree_interface(load_tree(name)) | {"file": _file(bundled, name)} for name in names]
    if args.json:
        print(json.dumps({"trees": docs}, indent=2, default=str))
        return 0
    out = sys.stdout
    for d in docs:
        print(f"{d['file']} - {d['description']}", file=out)
        for pname, p in d["params"].items():
            doc = f"  {p['doc']}" if p["doc"] else ""
            print(f"    param  {pname}: {p['type']} = {p['default']!r}{doc}", file=out)
        for section in ("in", "out"):
            for key, kind in d[section].items():
                print(f"    {section:<6} {key}: {kind}", file=out)
    return 0


def _file(bundled: dict[str, Any], name: str) -> str:
    path = bundled.get(name)
    return f"{name}.yaml" if path is not None else name


def register(subparsers: Any) -> None:
    """Add ``trees`` to the CLI."""
    p = subparsers.add_parser(
        "trees",
        help="list the bundled trees and their interfaces",
        description="The bundled trees, each with its description, params and the "
        "blackboard keys it reads (in) and writes (out). Any of them can be included "
        "from a tree in any folder: subtree: {file: NAME.yaml}.",
    )
    p.add_argument("names", nargs="*", metavar="TREE", help="only these trees")
    p.add_argument("--json", action="store_true", help="as JSON")
    p.set_defaults(func=_cmd_trees)
