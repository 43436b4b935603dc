"""The report on a fixed results file (tests/data/experiments_results.jsonl).

The file holds 350 result lines of every campaign (200 position-grid runs, 42
shapes, 40 two-object, 60 three-object, 8 baseline), made once with the fake
run function of exp_fakes.py and committed, so the numbers below are fixed.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from bt_blind.errors import UsageError
from bt_blind.experiments.figures import _pair_matrix, plot_position_grid
from bt_blind.experiments.report import wilson, write_report

DATA = Path(__file__).resolve().parents[1] / "data" / "experiments_results.jsonl"


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    shutil.copy(DATA, d / "results.jsonl")
    write_report(d)
    return d


def _rows(campaign: str) -> list[dict]:
    rows = [json.loads(x) for x in DATA.read_text().splitlines()]
    return [r for r in rows if r["campaign"] == campaign]


def _rate(rows: list[dict]) -> float:
    return sum(r["objects_in_bin"] for r in rows) / sum(r["objects_total"] for r in rows)


def test_report_puts_the_papers_numbers_beside_ours(report_dir):
    text = (report_dir / "report.md").read_text()
    for paper in (
        "83.1 %",
        "75.7 %",
        "85.7 %",
        "85.5 %",
        "89.0 %",
        "81.5 %",
        "88.0 %",
        "1135 s",
        "87 s",
        "1198 s",
        "197 s",
        "262 s vs 311 s",
        "2.2 ± 1.9",
    ):
        assert paper in text, paper
    for campaign in ("position-grid", "shapes", "clutter-2", "clutter-3"):
        ours = f"**{100 * _rate(_rows(campaign)):.1f} %**"
        assert ours in text, (campaign, ours)
    skin_empty = [
        r["rig_time_s"]
        for r in _rows("baseline")
        if r["factors"] == {"table": "empty", "method": "skin"}
    ]
    assert f"{np.mean(skin_empty):.0f} ± {np.std(skin_empty, ddof=1):.0f} s" in text
    for section in (
        "## Position variability",
        "## Shape variability",
        "## Two objects",
        "## Three objects",
        "## Baseline",
    ):
        assert section in text


def test_report_writes_the_figures(report_dir):
    for name in ("position_grid", "shapes", "clutter_pairs", "clutter_triples", "baseline"):
        path = report_dir / f"{name}.png"
        img = imread(path)
        assert img.ndim == 3 and img.shape[0] > 400 and img.shape[1] > 400, name
        assert f"({name}.png)" in (report_dir / "report.md").read_text()


def test_heatmap_and_pair_matrix_values(tmp_path):
    rows = _rows("position-grid")
    grid = plot_position_grid(rows, tmp_path / "g.png")
    assert grid.shape == (16, 16)
    assert np.isnan(grid).sum() == 256 - len(rows)  # 200 runs, one per position, rest blank
    first = rows[0]  # x -0.30, y 0.30 is the grid's lower-left cell
    assert grid[0, 0] == pytest.approx(100 * first["success"])
    m, n = _pair_matrix(_rows("clutter-2"))
    assert np.isnan(np.diag(m)).all() and n.sum() == 40
    can_block = [r for r in _rows("clutter-2") if r["factors"]["objects"] == ["can", "block"]]
    assert m[0, 1] == pytest.approx(100 * _rate(can_block))


def test_wilson_interval():
    lo, hi = wilson(83, 100)
    assert lo < 0.83 < hi and hi - lo == pytest.approx(0.146, abs=0.01)
    assert all(math.isnan(v) for v in wilson(0, 0))


def test_report_on_a_partial_directory_and_errors(tmp_path):
    sub = tmp_path / "shapes"
    sub.mkdir()
    lines = [x for x in DATA.read_text().splitlines() if '"campaign":"shapes"' in x][:5]
    (sub / "results.jsonl").write_text("\n".join(lines) + "\n" + lines[0][:40])  # truncated tail
    text = write_report(tmp_path).read_text()
    assert "not run" in text and "| 5 |" in text
    assert (tmp_path / "shapes.png").exists() and not (tmp_path / "position_grid.png").exists()
    with pytest.raises(UsageError, match="no results.jsonl"):
        write_report(_empty(tmp_path))
    with pytest.raises(UsageError, match="not a directory"):
        write_report(tmp_path / "missing")


def _empty(tmp_path: Path) -> Path:
    d = tmp_path / "empty"
    d.mkdir()
    return d


def test_one_campaign_in_two_folders_is_not_merged(tmp_path):
    lines = [x for x in DATA.read_text().splitlines() if '"campaign":"shapes"' in x]
    for sub, rows in (("shapes", lines[:4]), ("my_try", lines[:10])):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "results.jsonl").write_text("\n".join(rows) + "\n")
    text = write_report(tmp_path).read_text()
    assert "| shapes | 4 |" in text  # the folder named after the campaign wins
    assert "not merged" in text and "my_try" in text and "(10 runs)" in text


def test_two_trees_and_a_fault_setting_of_one_campaign_are_compared(tmp_path):
    rows = _rows("shapes")
    plus = [dict(r, tree="clear_table_plus", objects_in_bin=1, success=1.0) for r in rows]
    faulty = [dict(r, tree="clear_table_plus", objects_in_bin=0, success=0.0) for r in rows]
    for sub, data, manifest in (
        ("shapes_paper", rows, {"campaign": "shapes", "seed": 0}),
        ("shapes_plus", plus, {"campaign": "shapes", "seed": 0}),
        ("faults_plus", faulty, {"campaign": "shapes", "seed": 0, "faults": {"ft_noise": 0.8}}),
    ):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in data))
        (tmp_path / sub / "campaign.json").write_text(json.dumps(manifest))
    text = write_report(tmp_path).read_text()
    assert "## Trees compared" in text
    section = text.split("## Trees compared")[1].split("\n## ")[0]
    lines = [x for x in section.splitlines() if x.startswith("| shapes |")]
    assert len(lines) == 3, section
    k = sum(r["objects_in_bin"] for r in rows)
    n = len(rows)
    assert f"| `clear_table` | – | {n} |" in lines[0] and f"{k}/{n}" in lines[0]
    assert f"| `clear_table_plus` | – | {n} |" in lines[1] and f"{n}/{n}" in lines[1]
    assert "**100.0 %**" in lines[1]
    assert "ft_noise=0.8" in lines[2] and f"0/{n}" in lines[2] and "0 % (0/" in lines[2]


def test_one_tree_alone_gets_no_comparison(report_dir):
    assert "## Trees compared" not in (report_dir / "report.md").read_text()


def test_left_behind_objects_are_told_tipped_slid_or_in_place():
    from bt_blind.experiments.stats import LeftBehind, left_behind, left_behind_counts

    def obj(final, in_bin=False):
        return {"type": "bleach", "xy": [0.0, 0.6], "in_bin": in_bin, "final": final}

    assert left_behind(obj({"xy": [0.0, 0.6], "z": 0.05, "tilt_deg": 90.0})) is LeftBehind.TIPPED
    assert left_behind(obj({"xy": [0.05, 0.6], "z": 0.1, "tilt_deg": 2.0})) is LeftBehind.SLID
    assert left_behind(obj({"xy": [0.005, 0.6], "z": 0.1, "tilt_deg": 2.0})) is LeftBehind.IN_PLACE
    assert left_behind(obj({"xy": [0.9, 0.6], "z": -0.4, "tilt_deg": 2.0})) is LeftBehind.OFF_TABLE
    assert left_behind(obj({"xy": [0.0, 0.6], "z": 0.1, "tilt_deg": 90.0}, in_bin=True)) is None
    assert left_behind({"type": "can", "xy": [0.0, 0.6], "in_bin": False}) is None  # no pose
    rows = [
        {"objects": [obj({"xy": [0.0, 0.6], "z": 0.05, "tilt_deg": 85.0})]},
        {"objects": [obj({"xy": [0.1, 0.6], "z": 0.1, "tilt_deg": 1.0}), {"in_bin": True}]},
    ]
    counts = left_behind_counts(rows)
    assert counts[LeftBehind.TIPPED] == 1 and counts[LeftBehind.SLID] == 1
