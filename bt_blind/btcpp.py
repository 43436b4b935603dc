"""A loaded tree as BehaviorTree.CPP v4 XML, with a TreeNodesModel of our behaviours (for Groot2).

``bt-blind show TREE --format btcpp`` writes it. The mapping follows BehaviorTree.CPP 4's
own node library where it has the same semantics:

* ``sequence`` with ``memory: true`` is ``Sequence`` (a running child is resumed), with
  ``memory: false`` ``ReactiveSequence``; ``selector`` is ``Fallback`` / ``ReactiveFallback``;
  ``parallel`` is ``Parallel`` with ``success_count``/``failure_count`` from its policy;
* ``retry`` is ``RetryUntilSuccessful`` (``num_attempts``), ``repeat`` ``Repeat``
  (``num_cycles``, -1 for ever), ``inverter`` ``Inverter``, ``timeout`` ``Timeout``
  (``msec``, rig time here), ``failure_is_success`` ``ForceSuccess``,
  ``success_is_failure`` ``ForceFailure``;
* every other decorator keeps its name and its arguments, declared in the model as a
  ``Decorator``; every behaviour is an ``Action`` whose parameters are input ports with
  their values and whose ports are mapped to blackboard entries (``{key}``);
* a behaviour whose name is one of BehaviorTree.CPP's built-in nodes (our ``SetBlackboard``
  has other ports than its ``SetBlackboard``) is written ``BtBlind`` + its name, so that
  Groot2 does not read it as the built-in.

Subtrees are inlined as the loader builds them (their namespaced keys say where they came
from). The XML describes the structure for viewing and editing; it is not run by
BehaviorTree.CPP (our behaviours are Python).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from typing import Any

from bt_blind.loader import LoadedTree, NodeInfo
from bt_blind.registry import Registry

__all__ = ["to_btcpp_xml", "BTCPP_BUILTINS", "BUILTIN_PREFIX"]

_MEMORY = {
    "sequence": ("Sequence", "ReactiveSequence"),
    "selector": ("Fallback", "ReactiveFallback"),
}
#: BehaviorTree.CPP 4's built-in node IDs (its ``BehaviorTreeFactory`` registers them all).
BTCPP_BUILTINS = frozenset(
    """AlwaysFailure AlwaysSuccess Script ScriptCondition SetBlackboard UnsetBlackboard Sleep
    Sequence SequenceWithMemory ReactiveSequence Fallback ReactiveFallback Parallel ParallelAll
    IfThenElse WhileDoElse Switch2 Switch3 Switch4 Switch5 Switch6 Inverter ForceSuccess
    ForceFailure Repeat RetryUntilSuccessful KeepRunningUntilFailure Delay Timeout RunOnce
    Precondition SkipUnlessUpdated WaitValueUpdate LoopInt LoopBool LoopDouble LoopString
    EntryUpdated SubTree""".split()
)
#: The prefix of a behaviour whose name is a built-in's.
BUILTIN_PREFIX = "BtBlind"

_SAME = {
    "inverter": "Inverter",
    "failure_is_success": "ForceSuccess",
    "success_is_failure": "ForceFailure",
}


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v)
    return "" if v is None else str(v)


def _key(key: str) -> str:
    return "{" + key.lstrip("/") + "}"


def _element(node: NodeInfo, n_children: int) -> tuple[str, dict[str, str]]:
    """The XML tag and attributes of one node."""
    name = node.path.rsplit("/", 1)[-1]
    attrs = {"name": name}
    p = node.params
    if node.kind == "behaviour":
        attrs.update({k: _text(v) for k, v in p.items() if v is not None})
        attrs.update({port: _key(key) for port, key in node.ports.items()})
        tag = node.type_name
        return (BUILTIN_PREFIX + tag if tag in BTCPP_BUILTINS else tag), attrs
    if node.kind in _MEMORY:
        tag = _MEMORY[node.kind][0 if p.get("memory", True) else 1]
        return tag, attrs
    if node.kind == "parallel":
        policy = p.get("policy", "all")
        if policy == "one":
            attrs.update(success_count="1", failure_count="1")
        else:
            wanted = len(p.get("selected") or ()) if policy == "selected" else n_children
            attrs.update(success_count=str(wanted or n_children), failure_count="1")
        return "Parallel", attrs
    if node.kind == "retry":
        attrs["num_attempts"] = _text(p.get("num_failures"))
        return "RetryUntilSuccessful", attrs
    if node.kind == "repeat":
        attrs["num_cycles"] = _text(p.get("num_success"))
        return "Repeat", attrs
    if node.kind == "timeout":
        attrs["msec"] = str(round(1000.0 * float(p.get("duration", 0.0))))
        return "Timeout", attrs
    if node.kind in _SAME:
        return _SAME[node.kind], attrs
    attrs.update({k: _text(v) for k, v in p.items() if v is not None and k != "name"})
    return node.kind, attrs


def to_btcpp_xml(tree: LoadedTree, registry: Registry | None = None) -> str:
    """The tree as a BehaviorTree.CPP v4 XML document (``<root BTCPP_format="4">``)."""
    reg = registry or Registry.default()
    root = ET.Element("root", BTCPP_format="4", main_tree_to_execute=tree.name)
    bt = ET.SubElement(root, "BehaviorTree", ID=tree.name)
    if tree.description:
        bt.set("_description", " ".join(tree.description.split()))
    children: dict[str, list[NodeInfo]] = {}
    for n in tree.nodes[1:]:
        children.setdefault(n.path.rsplit("/", 1)[0], []).append(n)
    custom: dict[str, tuple[str, NodeInfo]] = {}

    def add(parent: ET.Element, node: NodeInfo) -> None:
        kids = children.get(node.path, [])
        tag, attrs = _element(node, len(kids))
        if node.kind == "behaviour":
            custom.setdefault(tag, ("Action", node))
        elif tag == node.kind:
            custom.setdefault(tag, ("Decorator" if kids and len(kids) == 1 else "Control", node))
        el = ET.SubElement(parent, tag, attrs)
        for k in kids:
            add(el, k)

    add(bt, tree.nodes[0])
    model = ET.SubElement(root, "TreeNodesModel")
    for tag, (kind, node) in sorted(custom.items()):
        el = ET.SubElement(model, kind, ID=tag)
        name = tag
        if kind == "Action" and tag.removeprefix(BUILTIN_PREFIX) in BTCPP_BUILTINS:
            name = tag.removeprefix(BUILTIN_PREFIX)
        if kind != "Action" or name not in reg:
            for k in node.params:
                if k != "name":
                    ET.SubElement(el, "input_port", name=k)
            continue
        d = reg.describe(name)
        if d.get("doc"):
            el.set("_description", d["doc"])
        for pname, info in d["params"].items():
            port = ET.SubElement(el, "input_port", name=pname, type=str(info["type"]))
            if not info["required"]:
                port.set("default", _text(info["default"]))
            port.text = info["doc"] or None
        for section, tagname in (("inputs", "input_port"), ("outputs", "output_port")):
            for pname, info in d[section].items():
                port = ET.SubElement(el, tagname, name=pname, type=str(info["type"]))
                port.set("default", _key(info["key"]))
                port.text = info["doc"] or None
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
