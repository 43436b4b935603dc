"""Rates, not single runs: the shipped trees on the shapes campaign, judged on their interval.

A claim about how often a tree clears the table, or how fast, is made here over a
campaign's runs and never on one seed (the end-to-end tests check mechanisms on
traced scenes). Each test runs the paper's shape-variability campaign once (21 runs:
five objects at the paper's (0, 0.6) in five rotations, the can once) on two workers
and asserts on the 95 % Wilson interval of the objects binned, against the paper's
own simulated figure, and on the median rig time of the cleared runs against the
paper's real-robot time for one object.

These take minutes, so they are marked ``campaign`` and left out of the default run
(``addopts`` in pyproject.toml); run them with ``python3 -m pytest -m campaign``.
"""

from __future__ import annotations

import statistics
from pathlib import Path

import pytest
from cli_run import run_cli as _cli

from bt_blind.experiments import read_results
from bt_blind.experiments.stats import PAPER, PAPER_TIMES, objects_binned, rig_times, wilson

pytestmark = pytest.mark.campaign


def _shapes(tree: str, out: Path) -> list[dict]:
    res = _cli(
        "experiment", "shapes", "--reps", "1", "--workers", "2", "--tree", tree, "--out", str(out)
    )
    assert res.returncode == 0, res.stderr
    rows = read_results(out / "results.jsonl")
    assert len(rows) == 21 and all(r["tree"] == tree for r in rows)
    return rows


def _summary(rows: list[dict]) -> tuple[int, int, float, float, float]:
    k, n = objects_binned(rows)
    lo, hi = wilson(k, n)
    return k, n, lo, hi, statistics.median(rig_times(rows, only_success=True))


def test_the_papers_tree_is_not_worse_than_the_paper_on_the_shapes(tmp_path: Path) -> None:
    k, n, lo, hi, median_s = _summary(_shapes("clear_table", tmp_path / "paper"))
    paper = PAPER["shapes"]["sim"] / 100.0
    # Not worse than the paper's 75.7 % in simulation at 95 %: its figure is under our
    # interval's upper end. (Measured: 18/21 and 36/42 at earlier commits.)
    assert hi >= paper, (k, n, lo, hi)
    assert lo >= 0.5, (k, n, lo, hi)
    assert median_s < PAPER_TIMES[("one object", "skin")], median_s


def test_the_plus_tree_beats_the_paper_on_the_shapes(tmp_path: Path) -> None:
    k, n, lo, hi, median_s = _summary(_shapes("clear_table_plus", tmp_path / "plus"))
    # Better than the paper's 75.7 % at 95 %: the interval's lower end is above it.
    assert lo > PAPER["shapes"]["sim"] / 100.0, (k, n, lo, hi)
    assert median_s < PAPER_TIMES[("one object", "skin")], median_s
