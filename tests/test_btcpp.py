"""`bt-blind show --format btcpp`: BehaviorTree.CPP v4 XML that parses back to the same tree."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from bt_blind.btcpp import to_btcpp_xml
from bt_blind.cli import main
from bt_blind.loader import bundled_trees, load_tree

BUILTIN = {
    "Sequence",
    "ReactiveSequence",
    "Fallback",
    "ReactiveFallback",
    "Parallel",
    "RetryUntilSuccessful",
    "Repeat",
    "Inverter",
    "Timeout",
    "ForceSuccess",
    "ForceFailure",
}


@pytest.mark.parametrize("name", sorted(bundled_trees()))
def test_every_bundled_tree_parses_back_node_for_node(name: str) -> None:
    tree = load_tree(name)
    doc = ET.fromstring(to_btcpp_xml(tree))
    assert doc.tag == "root" and doc.get("BTCPP_format") == "4"
    (bt,) = doc.findall("BehaviorTree")
    assert bt.get("ID") == tree.name == doc.get("main_tree_to_execute")
    elements = list(bt.iter())[1:]
    assert len(elements) == len(tree.nodes)
    # the same names in the same (pre-)order
    assert [e.get("name") for e in elements] == [n.path.rsplit("/", 1)[-1] for n in tree.nodes]
    model = {e.get("ID"): e for e in doc.find("TreeNodesModel")}
    for e in elements:
        assert e.tag in BUILTIN or e.tag in model, e.tag


def test_the_paper_tree_maps_to_btcpp_nodes_and_ports(capsys) -> None:
    assert main(["show", "clear_table", "--format", "btcpp"]) == 0
    doc = ET.fromstring(capsys.readouterr().out)
    bt = doc.find("BehaviorTree")
    sweep = bt.find(".//Fallback[@name='Sweep']")
    assert sweep is not None and sweep.find("Repeat").get("num_cycles") == "-1"
    retry = bt.find(".//RetryUntilSuccessful[@name='UntilBothContacts']")
    assert retry.get("num_attempts") == "8"
    # LinearScanFT is made of steps: the export shows each of them.
    steps = retry.find(".//Sequence[@name='ScanLines']")
    plan = steps.find("PlanScanLines")
    assert plan.get("footprint") == "{footprint}"
    scan = steps.find(".//ScanAlongLine")
    assert scan.get("scan_speed") == "0.08"
    result = steps.find("ScanResult")
    assert result.get("p1") == "{Localize/p1}"  # a subtree's own key, namespaced
    model = doc.find("TreeNodesModel/Action[@ID='PlanScanLines']")
    ports = {p.get("name"): p for p in model}
    assert ports["footprint"].tag == "input_port" and ports["footprint"].get("type") == "Footprint"
    model = doc.find("TreeNodesModel/Action[@ID='ScanResult']")
    ports = {p.get("name"): p for p in model}
    assert ports["p1"].tag == "output_port"
    model = doc.find("TreeNodesModel/Action[@ID='ScanAlongLine']")
    assert {p.get("name"): p for p in model}["scan_speed"].get("default") == "0.08"
    assert doc.find("TreeNodesModel/Action[@ID='LinearScanFT']") is None


def test_a_behaviour_named_like_a_builtin_is_not_read_as_the_builtin() -> None:
    """Our SetBlackboard (a 'key' output, value/overwrite params) is not BT.CPP's SetBlackboard."""
    from bt_blind.btcpp import BTCPP_BUILTINS

    tree = load_tree("examples/hello")
    doc = ET.fromstring(to_btcpp_xml(tree))
    bt = doc.find("BehaviorTree")
    assert bt.find(".//SetBlackboard") is None
    node = bt.find(".//BtBlindSetBlackboard")
    assert node is not None and node.get("key", "").startswith("{")
    model = doc.find("TreeNodesModel/Action[@ID='BtBlindSetBlackboard']")
    assert {p.get("name") for p in model} >= {"value", "key"}
    models = {e.get("ID") for e in doc.find("TreeNodesModel")}
    assert not models & BTCPP_BUILTINS  # no model redefines a built-in
