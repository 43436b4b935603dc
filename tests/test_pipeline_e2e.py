"""End to end in the PyBullet simulator: the shipped pipeline trees clear the paper's scenes.

Each test builds a fresh SimRig with the realistic sensor model, runs a bundled
tree through the Runner on one traced scene and checks the mechanism: the
physics' own count of objects in the basket (``rig.info()``) and the events
that led there. Rates and times against the paper's are campaign claims, made
in tests/test_campaign_rates.py (marked ``campaign``) over many runs, never
here on one seed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import py_trees
import pytest

from bt_blind.loader import load_tree
from bt_blind.runner import Runner

ROOT = Path(__file__).resolve().parents[1]
sim = pytest.importorskip("hardware.sim")
if not hasattr(sim, "SimRig"):
    pytest.skip("hardware.sim has no SimRig yet", allow_module_level=True)


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def _run(tree: str, scene, max_time: float = 900.0):
    rig = sim.SimRig(scene)
    try:
        result = Runner(load_tree(tree), rig, max_time=max_time).run()
        info = rig.info()
    finally:
        rig.close()
    return result, info


def _kinds(result, kind: str) -> list:
    return [e for e in result.events if e.kind == kind]


def _describe(result) -> str:
    lines = [f"{result.status} after {result.rig_time_s:.1f} s rig time"]
    lines += [f"{e.t:7.2f} {e.kind} {e.node}: {e.message}" for e in result.events][-40:]
    return "\n".join(lines)


def test_default_scene_is_cleared() -> None:
    res, info = _run("clear_table", sim.Scene.default())
    assert res.status == "SUCCESS", _describe(res)
    assert info["objects_in_bin"] == 1, _describe(res)
    assert _kinds(res, "skin_contact") and _kinds(res, "object_binned")
    assert len(_kinds(res, "ft_contact")) >= 2  # p1 on a scan line, p2 orthogonal to it


def test_empty_table_is_swept_without_contact() -> None:
    scene = dataclasses.replace(sim.Scene.default(), objects=[])
    res, info = _run("clear_table", scene)
    assert res.status == "SUCCESS", _describe(res)
    assert not _kinds(res, "skin_contact"), _describe(res)
    assert not _kinds(res, "ft_contact")
    assert info["objects_in_bin"] == 0


def test_two_objects_are_both_cleared() -> None:
    # The mechanism: the sweep goes on after a bin and finds the second object. The
    # shipped two-object scene (the paper's two positions), realistic sensors.
    from bt_blind.rigs import load_scene

    res, info = _run("clear_table", load_scene(str(ROOT / "scenes" / "two_objects.yaml")))
    assert res.status == "SUCCESS", _describe(res)
    assert info["objects_in_bin"] == 2, _describe(res)
    assert len(_kinds(res, "object_binned")) == 2


def test_baseline_finds_and_bins_the_can() -> None:
    res, info = _run("baseline_ee_only", sim.Scene.default(), max_time=2400.0)
    assert res.status == "SUCCESS", _describe(res)
    assert info["objects_in_bin"] == 1, _describe(res)
    assert not _kinds(res, "skin_contact")


def test_the_baseline_scans_an_empty_table_without_false_contacts() -> None:
    # The paper lowered the F/T sensitivity for the baseline's long moves. Under the
    # realistic noise a whole table scanned at clear_table's 6 N sees false contacts; at
    # the baseline's own 9 N it sees none. (At 6 N a false contact may be followed by a
    # false orthogonal one: the run then "localizes" an object that is not there and ends
    # FAILURE, its grasps empty; that outcome is the false contacts', so only they count.)
    scene = dataclasses.replace(sim.Scene.default(), objects=[]).with_seed(1)
    counts = {}
    for thresholds in ({}, {"force_threshold": "6", "landing_threshold": "6"}):
        rig = sim.SimRig(scene)
        try:
            tree = load_tree("baseline_ee_only", overrides=thresholds or None)
            res = Runner(tree, rig, max_time=2400.0).run()
        finally:
            rig.close()
        if not thresholds:
            assert res.status == "SUCCESS", _describe(res)
        counts[bool(thresholds)] = len(_kinds(res, "ft_contact"))
        py_trees.blackboard.Blackboard.clear()
    assert counts[False] == 0 and counts[True] >= 1, counts


@pytest.mark.parametrize(
    "spec",
    [("block", 0.0), ("windex", 90.0)],
    ids=["block_0deg", "windex_90deg"],
)
def test_tall_objects_are_localized_and_grasped(spec) -> None:
    # The wood block (20 cm) and the Windex bottle (27 cm) at the paper's (0, 0.6): felt
    # by the skin, localized by F/T (both contacts), grasped. Whether the carry then bins
    # them is a rate (the shapes campaign's, where the block at 0 deg is binned in about
    # six runs of ten), not this one seed's.
    kind, yaw = spec
    scene = dataclasses.replace(
        sim.Scene.default(), objects=[sim.ObjectSpec(kind, (0.0, 0.6), yaw)]
    )
    res, info = _run("clear_table", scene)
    assert _kinds(res, "skin_contact") and len(_kinds(res, "ft_contact")) >= 2, _describe(res)
    (localized,) = _kinds(res, "object_localized")
    assert [e.data["success"] for e in _kinds(res, "grasp_result")][-1] is True, _describe(res)
