"""Subtree includes: files, instances, namespaces, params and remaps."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from bt_blind.errors import Location
from bt_blind.treefile.common import (
    BAD,
    IDENT,
    KEY_RE,
    MAX_INCLUDE_DEPTH,
    SUBTREE_KEYS,
    Scope,
    describe,
    did_you_mean,
    fmt_loc,
)
from bt_blind.treefile.loaded import (
    NodeSpec,
)
from bt_blind.treefile.sources import bundled_trees, display_path
from bt_blind.treefile.yamlsrc import YNode


class SubtreeReader:
    """Subtree includes: files, instances, namespaces, params and remaps. (a part of the tree-file reader, ``bt_blind.loader``)."""

    def subtree_node(self, y: YNode, scope: Scope, depth: int) -> NodeSpec | None:
        body_y = y.value["subtree"]
        kloc = y.key_loc("subtree")
        if body_y.kind != "map":
            self.error(
                f"'subtree' takes a mapping ({', '.join(SUBTREE_KEYS)}), got {describe(body_y)}",
                body_y.loc(),
            )
            return None
        body: dict[str, YNode] = body_y.value
        ok = True
        for k in body:
            if k not in SUBTREE_KEYS:
                self.error(
                    f"unknown argument '{k}' of subtree{did_you_mean(k, SUBTREE_KEYS)} "
                    f"(arguments: {', '.join(SUBTREE_KEYS)})",
                    body_y.key_loc(k),
                )
                ok = False
        if "file" not in body:
            self.error("subtree needs 'file:' (a tree file, relative to this one)", kloc)
            return None
        fy = body["file"]
        fv = self.subst(fy, scope)
        if fv is BAD:
            return None
        if not isinstance(fv, str) or not fv.strip():
            self.error(f"subtree 'file' must be a file name, got {describe(fy)}", fy.loc())
            return None
        target = Path(fv) if os.path.isabs(fv) else scope.base_dir / fv
        display = display_path(Path(os.path.normpath(str(target))))
        if not target.is_file() and not os.path.isabs(fv):
            # Not next to the including file: a shipped subtree (localize.yaml) of that name.
            shipped = bundled_trees().get(fv.replace("\\", "/").removesuffix(".yaml"))
            if shipped is not None:
                target = shipped
                display = display_path(shipped)
        if not target.is_file():
            msg = (
                f"included file '{fv}' not found (looked for {display}, "
                "and among the bundled trees)"
            )
            try:
                siblings = [p.name for p in target.parent.glob("*.yaml")]
            except OSError:
                siblings = []
            msg += did_you_mean(Path(fv).name, siblings) or did_you_mean(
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
                    if incoming[k] is BAD:
                        ok = False
            elif not (py_.kind == "scalar" and py_.value is None):
                self.error(
                    f"subtree 'params' must be a mapping of name: value, got {describe(py_)}",
                    py_.loc(),
                )
                ok = False
        remap: dict[str, tuple[str, Location]] = {}
        if "remap" in body:
            ry = body["remap"]
            if ry.kind == "map":
                for inner, oy in ry.value.items():
                    if not KEY_RE.match(inner) or inner.startswith("/"):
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
                    f"subtree 'remap' must map inner keys to outer keys, got {describe(ry)}",
                    ry.loc(),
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
            if nv is BAD:
                return None
            ns_name, ns_loc = nv, ny.loc()
        if not isinstance(ns_name, str) or not IDENT.match(ns_name):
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
                f"blackboard namespace '{namespace}' is already used by the subtree at {fmt_loc(first, ns_loc)}; "
                "give each instance its own 'name' (or 'namespace')",
                ns_loc,
            )
            return None
        self.namespaces[namespace] = ns_loc
        inner = Scope(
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
                msg = f"remap '{key}': the subtree uses no key '{key}'{did_you_mean(key, used)}"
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
