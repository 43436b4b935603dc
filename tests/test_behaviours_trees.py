"""The shipped pipeline trees on the kinematic fake rig: fast checks of the tree logic.

The simulator end-to-end tests (tests/test_pipeline_e2e.py) check the same
trees with physics; these check the control flow alone in well under a second.
"""

from __future__ import annotations

import math

import py_trees
import pytest
from pipeline_fakes import Cyl, FakeRig

from bt_blind.loader import load_tree
from bt_blind.runner import Runner


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def _run(tree: str, objects: list[Cyl], **overrides: str):
    rig = FakeRig(objects=objects)
    result = Runner(load_tree(tree, overrides=overrides or None), rig, max_time=1500).run()
    return rig, result


def _kinds(result, kind: str) -> list:
    return [e for e in result.events if e.kind == kind]


def test_clear_table_bins_the_object_and_ends_at_the_left_end() -> None:
    rig, res = _run("clear_table", [Cyl(0.05, 0.6)])
    assert res.status == "SUCCESS"
    assert len(_kinds(res, "object_binned")) == 1
    assert rig.arm.q[0] + math.pi / 2 == pytest.approx(math.radians(48))  # leftmost pan


def test_clear_table_on_an_empty_table_reports_no_contact() -> None:
    rig, res = _run("clear_table", [])
    assert res.status == "SUCCESS"
    assert not _kinds(res, "skin_contact") and not _kinds(res, "grasp_attempt")
    assert rig.arm.pose.xyz[0] < -0.5


def test_clear_table_resumes_the_sweep_after_each_object() -> None:
    objs = [Cyl(0.25, 0.7), Cyl(-0.2, 0.65)]
    _, res = _run("clear_table", objs)
    assert res.status == "SUCCESS"
    assert len(_kinds(res, "object_binned")) == 2
    xs = [sum(c[0] for c in e.data["footprint"]) / 4 for e in _kinds(res, "skin_contact")]
    assert xs == sorted(xs, reverse=True)  # right to left, no step repeated from the start


def test_baseline_finds_the_object_with_the_end_effector_only() -> None:
    rig, res = _run("baseline_ee_only", [Cyl(0.05, 0.6)])
    assert res.status == "SUCCESS"
    assert len(_kinds(res, "object_binned")) == 1
    assert not _kinds(res, "skin_contact")
    assert rig.skin.resets == 0  # the skin is never consulted


def test_examples_run() -> None:
    _, res = _run("examples/rough_scan_only", [Cyl(0.0, 0.7)])
    assert res.status == "SUCCESS" and _kinds(res, "skin_contact")
    assert not _kinds(res, "ft_contact")
    py_trees.blackboard.Blackboard.clear()
    _, res = _run("examples/localize_only", [Cyl(0.0, 0.7)])
    assert res.status == "SUCCESS"
    c = py_trees.blackboard.Blackboard.get("/found_center")
    # One probe pair on a noiseless rig: the rays' crossing is 2.9 cm from the axis of this
    # 5 cm cylinder (the contacts are on its surface, not on lines through its centre).
    assert math.hypot(c[0], c[1] - 0.7) < 0.6 * 0.05, c
