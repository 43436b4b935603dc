"""A tree states what success means; the runner checks it on the robot's own account."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from bt_blind.account import Goal, account_of, goal_problem
from bt_blind.cli import main
from bt_blind.errors import TreeLoadErrors
from bt_blind.events import Event
from bt_blind.loader import load_tree, load_tree_text

ROOT = Path(__file__).resolve().parents[1]


def ev(kind: str, **data) -> Event:
    return Event(0.0, kind, "n", kind, data)


def test_the_account_counts_what_the_robot_sensed() -> None:
    a = account_of(
        [
            ev("skin_contact"),
            ev("object_localized", center=[0.0, 0.6]),
            ev("object_localized", center=[0.02, 0.61]),  # the same can, found again
            ev("grasp_result", success=False),
            ev("grasp_result", success=True),
            ev("object_binned"),
            ev("object_localized", shape={"center": [0.25, 0.75]}),
        ]
    )
    assert (a.touched, a.localized, a.grasped, a.binned) == (1, 2, 1, 1)
    assert a.open == [(0.25, 0.75)]
    assert "1 of the 2 object(s) it localized did not end in the basket" in goal_problem(
        Goal.ALL_LOCALIZED_BINNED, a
    )
    assert goal_problem(Goal.ANY_LOCALIZED, a) is None
    assert goal_problem(Goal.TREE, a) is None
    assert goal_problem(Goal.ANY_LOCALIZED, account_of([])) is not None


GOAL_TREE = """\
tree: found_but_left
goal: all_localized_binned
root:
  sequence:
    memory: true
    children:
      - behaviour: Event
        params: {kind: object_localized, message: "found one", data: {center: [0.1, 0.6]}}
      - behaviour: Succeed
"""


def test_a_tree_that_left_a_localized_object_fails_with_exit_1(capsys, tmp_path: Path) -> None:
    tree = tmp_path / "t.yaml"
    tree.write_text(GOAL_TREE)
    rc = main(["run", str(tree), "--rig", "null", "--json", "--viz", "none"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 1 and result["status"] == "FAILURE" and result["exit_code"] == 1
    assert result["goal"] == "all_localized_binned"
    assert "did not end in the basket" in result["reason"]
    assert result["account"]["localized"] == 1 and result["account"]["binned"] == 0
    tree.write_text(GOAL_TREE.replace("all_localized_binned", "any_localized"))
    assert main(["run", str(tree), "--rig", "null", "--viz", "none"]) == 0


def test_a_goal_typo_is_located() -> None:
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree_text(GOAL_TREE.replace("all_localized_binned", "all_localised_binned"), "t.yaml")
    (e,) = ei.value.errors
    assert (e.location.line, e.location.col) == (2, 7)
    assert (
        "'goal' must be one of" in e.message and "did you mean 'all_localized_binned'" in e.message
    )


def test_the_clearing_trees_state_their_goal() -> None:
    for name in ("clear_table", "clear_table_plus", "baseline_ee_only"):
        assert load_tree(name).goal is Goal.ALL_LOCALIZED_BINNED
    assert load_tree("examples/localize_only").goal is Goal.ANY_LOCALIZED
    assert load_tree("examples/hello").goal is Goal.TREE


def test_a_can_found_and_not_grasped_is_not_a_cleared_table(capsys, tmp_path: Path) -> None:
    pytest.importorskip("hardware.sim")
    # The paper's tree, from the user's own folder, with a grasp that gives up at once:
    # the sweep completes (the tree's root succeeds), the can stays on the table.
    text = (ROOT / "trees" / "clear_table.yaml").read_text()
    text = text.replace(
        "                                    file: grasp_and_bin.yaml\n",
        "                                    file: grasp_and_bin.yaml\n"
        "                                    params: {max_attempts: 0}\n",
    )
    tree = tmp_path / "give_up.yaml"
    tree.write_text(text)
    rc = main(["run", str(tree), "--json", "--viz", "none"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 1 and result["status"] == "FAILURE", result["reason"]
    # the sweep may touch and localize the pushed can again further on: n of n
    assert re.search(r"(\d+) of the \1 object\(s\) it localized did not end in the basket",
                     result["reason"]), result["reason"]  # fmt: skip
    assert result["objects_in_bin"] == 0  # the simulator agrees
