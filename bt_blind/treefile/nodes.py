"""Composite, decorator and behaviour nodes: their arguments, params and ports."""

from __future__ import annotations

from typing import Any

from bt_blind.behaviour import StepTree
from bt_blind.errors import Location
from bt_blind.registry import RegistryError
from bt_blind.treefile.common import (
    BAD,
    BEHAVIOUR_KEYS,
    Behaviour,
    Scope,
    describe,
    did_you_mean,
)
from bt_blind.treefile.kinds import Kind
from bt_blind.treefile.loaded import (
    NodeSpec,
)
from bt_blind.treefile.yamlsrc import YNode


class NodeReader:
    """Composite, decorator and behaviour nodes: their arguments, params and ports. (a part of the tree-file reader, ``bt_blind.loader``)."""

    def kind_node(self, kind: Kind, y: YNode, scope: Scope, depth: int) -> NodeSpec | None:
        body_y = y.value[kind.name]
        kloc = y.key_loc(kind.name)
        child_key = "children" if kind.category == "composite" else "child"
        if body_y.kind != "map":
            self.error(
                f"'{kind.name}' takes a mapping of arguments ({', '.join([*kind.args, child_key])}), got {describe(body_y)}",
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
                    hint = did_you_mean(k, allowed)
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
            if v is BAD:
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
        children: list[NodeSpec] = []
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
                    f"{kind.name} 'children' must be a list of nodes, got {describe(cy)}", cy.loc()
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
                        f"parallel 'selected': no child named '{sname}'{did_you_mean(sname, child_names)} "
                        f"(children: {', '.join(child_names)})",
                        sel_y.loc() if sel_y else kloc,
                    )
                    return None
        build_fn = kind.build
        assert build_fn is not None
        frozen = dict(values)

        def make(n: str, kids: list[Behaviour], _b: Any = build_fn, _v: dict = frozen) -> Behaviour:
            return _b(n, _v, kids)

        return NodeSpec(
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

    def behaviour_node(self, y: YNode, scope: Scope) -> NodeSpec | None:
        body: dict[str, YNode] = y.value
        ok = True
        for k in body:
            if k not in BEHAVIOUR_KEYS:
                hint = did_you_mean(k, BEHAVIOUR_KEYS)
                self.error(
                    f"unknown key '{k}' in a behaviour node{hint} (allowed: {', '.join(BEHAVIOUR_KEYS)})",
                    y.key_loc(k),
                )
                ok = False
        by = body["behaviour"]
        bname = self.subst(by, scope)
        if bname is BAD:
            return None
        if not isinstance(bname, str):
            self.error(f"'behaviour' must be a behaviour name, got {describe(by)}", by.loc())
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
                    f"{label} 'params' must be a mapping of name: value, got {describe(py_)}",
                    py_.loc(),
                )
                ok = False
            else:
                for pname, vy in py_.value.items():
                    if pname not in infos:
                        known = list(infos)
                        msg = f"unknown param '{pname}' of {bname}{did_you_mean(pname, known)}"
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
                    if v is BAD:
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
                    f"{bname} '{section}' must map port names to blackboard keys, got {describe(sy)}",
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
                        msg = f"{bname} has no {section[:-1]} port '{port}'{did_you_mean(port, declared)}"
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
        if issubclass(cls, StepTree):
            return self.steps_node(cls, params_obj, ports_written, name, scope, y)
        frozen_ports = dict(resolved)

        def make(n: str, kids: list[Behaviour], _c: Any = cls, _p: Any = params_obj) -> Behaviour:
            return _c(name=n, params=_p, ports=frozen_ports)

        return NodeSpec(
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
