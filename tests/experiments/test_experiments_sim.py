"""Campaigns in the real simulator: the CLI end to end, resume, and Dask against the local pool.

Kept small (a few runs of the shipped clear_table tree) so that the file stays
well under a minute on a 2-core machine.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_run import run_cli as _cli

from bt_blind.experiments import get_campaign, read_results, run_campaign
from bt_blind.experiments.executors import DaskExecutor, InlineExecutor, LocalExecutor

REPO = Path(__file__).resolve().parents[2]
MANIFEST = {"campaign": "shapes", "seed": 0, "tree": "clear_table"}


def _comparable(rows: list[dict]) -> list[dict]:
    out = []
    for r in sorted(rows, key=lambda r: r["run_id"]):
        r = dict(r)
        for k in ("worker", "wall_time_s", "cpu_time_s"):
            r.pop(k, None)
        out.append(r)
    return out


def test_cli_campaign_end_to_end_resume_and_report(tmp_path):
    out = tmp_path / "shapes"
    first = _cli("experiment", "shapes", "--limit", "2", "--workers", "2", "--out", str(out))
    assert first.returncode == 0, first.stderr
    rows = read_results(out / "results.jsonl")
    assert sorted(r["run_id"] for r in rows) == ["shapes-00000", "shapes-00001"]
    can = next(r for r in rows if r["index"] == 0)
    assert can["scene"]["objects"] == [{"type": "can", "xy": [0.0, 0.6], "yaw_deg": 0.0}]
    # The traced run: the can at the paper's (0, 0.6) with the campaign's seed is binned.
    assert can["objects_total"] == 1 and can["status"] == "SUCCESS", can
    assert can["objects_in_bin"] == 1 and can["success"] == 1.0
    assert 0 < can["rig_time_s"] <= 600 and can["tree"] == "clear_table"
    assert isinstance(can["grasp_attempts"], int)
    # The simulation's final pose of each object, for the report's tipped-or-slid count.
    final = can["objects"][0]["final"]
    assert set(final) == {"xy", "z", "tilt_deg"} and 0.0 <= final["tilt_deg"] <= 180.0
    # Non-TTY: one line per run, then the summary.
    assert "2/2 runs recorded (2 new, 0 already there)" in first.stderr
    again = _cli("experiment", "shapes", "--limit", "3", "--workers", "1", "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert "resuming: 2 of 3 runs already recorded" in again.stderr
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 3 and len({json.loads(x)["run_id"] for x in lines}) == 3
    other = _cli("experiment", "shapes", "--limit", "1", "--seed", "5", "--out", str(out))
    assert other.returncode == 2 and "use another --out" in other.stderr
    rep = _cli("report", str(out))
    assert rep.returncode == 0, rep.stderr
    text = (out / "report.md").read_text()
    assert "75.7 %" in text and (out / "shapes.png").exists()
    assert "By object (one-object runs)" in text and "objects left behind by failed runs" in text


def test_dask_local_cluster_and_process_pool_give_the_inline_results(tmp_path):
    """Same specs, three executors: identical results (a run depends only on its spec and seed).

    Inline runs reuse this process's rig (``reset`` per run), the pool's
    workers start fresh ones, Dask runs in-process threads: all must agree.
    """
    specs = get_campaign("clutter-2").runs(limit=2, max_time=40.0)
    a = run_campaign(specs, tmp_path / "inline", InlineExecutor(), manifest=MANIFEST)
    b = run_campaign(specs, tmp_path / "dask", DaskExecutor(1, processes=False), manifest=MANIFEST)
    c = run_campaign(specs, tmp_path / "pool", LocalExecutor(2), manifest=MANIFEST)
    assert a.complete and b.complete and c.complete
    assert _comparable(a.results) == _comparable(b.results) == _comparable(c.results)
    assert all(r["ticks"] > 0 for r in a.results)


def test_bad_tree_is_refused_before_any_run(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tree: bad\nroot:\n  behaviour: NoSuchThing\n")
    res = _cli(
        "experiment", "shapes", "--limit", "1", "--tree", str(bad), "--out", str(tmp_path / "o")
    )
    assert res.returncode == 2 and "bad.yaml:3" in res.stderr
    assert not (tmp_path / "o" / "results.jsonl").exists()


@pytest.fixture(autouse=True)
def _close_rigs():
    yield
    from bt_blind.experiments.runone import close_worker_rigs

    close_worker_rigs()
