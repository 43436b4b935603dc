"""Tree parameters: declarations, values, overrides and ``${param}`` substitution."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from bt_blind.errors import Location
from bt_blind.treefile.common import (
    BAD,
    FULL_PLACEHOLDER,
    IDENT,
    PARAM_DECL_KEYS,
    PLACEHOLDER,
    Scope,
    describe,
    did_you_mean,
    yaml_text,
)
from bt_blind.treefile.loaded import (
    ParamDecl,
)
from bt_blind.treefile.types import TypeMismatch, TypeSpec, spec_from_name, spec_of_value
from bt_blind.treefile.yamlsrc import YNode


class ParamsReader:
    """Tree parameters: declarations, values, overrides and ``${param}`` substitution. (a part of the tree-file reader, ``bt_blind.loader``)."""

    def subst(self, y: YNode, scope: Scope) -> Any:
        """The plain value of ``y`` with ``${param}`` substituted; BAD after an error."""
        if y.bad:
            return BAD
        if y.kind == "map":
            out = {}
            bad = False
            for k, v in y.value.items():
                r = self.subst(v, scope)
                bad = bad or r is BAD
                out[k] = r
            return BAD if bad else out
        if y.kind == "seq":
            items = [self.subst(v, scope) for v in y.value]
            return BAD if any(i is BAD for i in items) else items
        v = y.value
        if not isinstance(v, str) or "$" not in v:
            return v
        m = FULL_PLACEHOLDER.match(v)
        if m:
            return self._param_value(m.group(1), y, scope)
        out_s: list[str] = []
        pos = 0
        bad = False
        for m2 in PLACEHOLDER.finditer(v):
            out_s.append(v[pos : m2.start()])
            pos = m2.end()
            tok = m2.group(0)
            if tok == "$${":
                out_s.append("${")
                continue
            if m2.group(1) is None:
                self.error(f"unclosed '${{' in {v!r} (write '$${{' for a literal '${{')", y.loc())
                return BAD
            name = m2.group(1).strip()
            r = self._param_value(name, y, scope)
            if r is BAD:
                bad = True
                continue
            out_s.append(yaml_text(r))
        out_s.append(v[pos:])
        return BAD if bad else "".join(out_s)

    def _param_value(self, name: str, y: YNode, scope: Scope) -> Any:
        if name in scope.values:
            return scope.values[name]
        if name in scope.decls:  # declared but unusable (its own error is reported)
            return BAD
        known = sorted(scope.decls)
        msg = f"unknown param '${{{name}}}'"
        hint = did_you_mean(name, known)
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
        return BAD

    def params(
        self,
        y: YNode | None,
        scope: Scope,
        incoming: Mapping[str, Any] | None,
        incoming_locs: Mapping[str, Location] | None,
        overrides: Mapping[str, Any] | None,
        instance_loc: Location | None,
        doc: YNode,
        declared: Mapping[str, ParamDecl] | None = None,
    ) -> None:
        """Read a file's param declarations (or take ``declared``: a steps file's) and set
        their values: defaults, ``--set`` overrides, an including node's values."""
        decls: dict[str, ParamDecl] = dict(declared or {})
        if declared is not None and y is not None:
            self.error(
                "a steps file takes its params from the behaviour it is the steps of; "
                "remove 'params:'",
                doc.key_loc("params"),
            )
            y = None
        if y is not None and not (y.kind == "scalar" and y.value is None):
            if y.kind != "map":
                self.error(
                    f"'params' must be a mapping of name: default, got {describe(y)}", y.loc()
                )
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
                    msg = f"unknown param '{k}'{did_you_mean(k, known)}"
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
                    msg = f"the subtree has no param '{k}'{did_you_mean(k, known)}"
                    msg += (
                        f" (its params: {', '.join(known)})"
                        if known
                        else " (it declares no params)"
                    )
                    self.error(msg, where)
                    continue
                if k not in decls or v is BAD:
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
        if not IDENT.match(pname):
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
                    f"unknown key '{k}' in the declaration of param '{pname}'{did_you_mean(k, PARAM_DECL_KEYS)} "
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
                    f"param '{pname}': 'type' must be a type name like float, got {describe(t)}",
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
