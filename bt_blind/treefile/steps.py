"""Steps files: a behaviour a tree names (``behaviour: TryGraspLattice``) made of a bundled
subtree of single steps (:class:`~bt_blind.behaviour.StepTree`).

A steps file is a tree file with ``steps_of: <Name>`` in place of ``params:``:
its params are the behaviour's ``Params`` fields (defaults from the parameter
class, so they live in one place) and its keys the behaviour's ports. Where a
tree writes the behaviour, :meth:`StepsReader.steps_node` puts the steps in its
place: params checked against the declaration first (the same errors as for any
behaviour), then the steps file read as a subtree instance in a namespace of the
node's name, its port keys remapped to the ones the tree gave.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

from bt_blind.behaviour import StepTree
from bt_blind.errors import Location
from bt_blind.registry import RegistryError
from bt_blind.treefile.common import MAX_INCLUDE_DEPTH, Scope, describe
from bt_blind.treefile.loaded import NodeSpec, ParamDecl
from bt_blind.treefile.sources import bundled_trees, display_path
from bt_blind.treefile.yamlsrc import YNode


class StepsReader:
    """Steps files and the behaviours made of them (a part of the tree-file reader,
    ``bt_blind.loader``)."""

    def steps_params(self, body: dict[str, YNode], scope: Scope) -> dict[str, ParamDecl]:
        """The params of a steps file: those of the behaviour its ``steps_of`` names."""
        y = body["steps_of"]
        name = y.value if y.kind == "scalar" else None
        if not isinstance(name, str):
            self.error(f"'steps_of' must be a behaviour name, got {describe(y)}", y.loc())
            return {}
        try:
            cls = self.registry.get(name)
        except RegistryError as e:
            self.error(f"steps_of: {e.message}", y.loc())
            return {}
        if not issubclass(cls, StepTree):
            self.error(f"steps_of: '{name}' is a single behaviour, not one made of steps", y.loc())
            return {}
        return {
            p: ParamDecl(p, info.type, info.default, info.required, info.doc, y.loc())
            for p, info in self.registry.params(name).items()
        }

    def steps_node(
        self,
        cls: type[StepTree],
        params: Any,
        ports: dict[str, tuple[str, Location]],
        name: str | None,
        scope: Scope,
        y: YNode,
    ) -> NodeSpec | None:
        """The steps of ``cls`` in place of the behaviour node ``y``.

        ``params`` is the checked ``Params`` instance; ``ports`` the port keys the
        node wrote (with where), the others keep their declared keys.
        """
        loc = y.key_loc("behaviour")
        target = bundled_trees().get(cls.STEPS)
        if target is None:
            self.error(
                f"behaviour '{cls.NAME}': its steps file trees/{cls.STEPS}.yaml is not installed",
                loc,
            )
            return None
        display = display_path(target)
        real = str(target.resolve())
        if real in scope.chain:
            self.error(f"behaviour '{cls.NAME}' is used inside its own steps", loc)
            return None
        if len(scope.chain) >= MAX_INCLUDE_DEPTH:
            self.error(f"subtrees nested too deeply (more than {MAX_INCLUDE_DEPTH} levels)", loc)
            return None
        if display not in self.includes:
            self.includes.append(display)
        doc, parsed_ok = self.parse_file(target, display)
        if doc is None or not parsed_ok:
            return None
        remap: dict[str, tuple[str, Location]] = {}
        for port, decl in {**cls.INPUTS, **cls.OUTPUTS}.items():
            remap[port] = ports.get(port, (decl.key or port, y.loc()))
        node_name = name or cls.NAME
        name_loc = y.key_loc("name") if name is not None else y.loc()
        namespace = self.steps_namespace(scope, node_name)
        self.namespaces[namespace] = name_loc
        inner = Scope(display, target.parent, namespace, {}, {}, remap, scope, (*scope.chain, real))
        incoming = {f.name: getattr(params, f.name) for f in dataclasses.fields(params) if f.init}
        _, _, root = self.document(doc, inner, incoming, {}, None, y.loc())
        if root is None:
            return None
        root.name = node_name
        root.explicit = name is not None
        root.name_loc = name_loc
        root.subtree = f"{display}, the steps of {cls.NAME}"
        return root

    def steps_namespace(self, scope: Scope, name: str) -> str:
        """The blackboard namespace of a behaviour's steps: its node's name as an identifier,
        with the first free suffix (``_2``, ...) where another node of the scope has it."""
        base = re.sub(r"\W", "_", name) or "steps"
        namespace, n = f"{scope.namespace}{base}/", 1
        while namespace in self.namespaces:
            n += 1
            namespace = f"{scope.namespace}{base}_{n}/"
        return namespace
