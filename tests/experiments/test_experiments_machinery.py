"""Campaigns, seeds, the results store and the executors, with a fake (simulator-free) run function."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from exp_fakes import fake_run, fake_run_json

from bt_blind.errors import UsageError
from bt_blind.experiments import CAMPAIGNS, ResultStore, get_campaign, read_results, run_campaign
from bt_blind.experiments.campaigns import GRID_X, GRID_Y
from bt_blind.experiments.executors import DaskExecutor, InlineExecutor, LocalExecutor
from bt_blind.experiments.seeds import run_seed

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
MANIFEST = {"campaign": "shapes", "seed": 0, "tree": "clear_table"}


def _strip(rows: list[dict]) -> list[dict]:
    """Results without what legitimately differs between executors (who ran it, how long)."""
    keep = []
    for r in sorted(rows, key=lambda r: r["run_id"]):
        r = dict(r)
        r.pop("worker", None)
        r.pop("wall_time_s", None)
        r.pop("cpu_time_s", None)
        keep.append(r)
    return keep


# --------------------------------------------------------------------------- campaigns and seeds


def test_campaign_sizes_match_the_paper():
    sizes = {name: len(c.runs()) for name, c in CAMPAIGNS.items()}
    assert sizes == {
        "position-grid": 256 * 5,
        "shapes": 21 * 10,
        "clutter-2": 20 * 10,
        "clutter-3": 60 * 10,
        "baseline": 4 * 5,
        "robustness": 18 * 2 * 2,  # 18 factor values, two trees, 2 repetitions
        "heldout": 20,
        "tuning": 30,
    }
    assert len(GRID_X) == len(GRID_Y) == 16
    assert GRID_X[0] == -0.30 and GRID_X[-1] == 0.30 and GRID_Y[0] == 0.30 and GRID_Y[-1] == 0.90
    shapes = CAMPAIGNS["shapes"].configs()
    assert [c.factors["rotation"] for c in shapes if c.factors["object"] == "can"] == [0.0]
    assert all(p.x == 0.0 and p.y == 0.6 for c in shapes for p in c.objects)
    pairs = CAMPAIGNS["clutter-2"].configs()
    assert len({tuple(c.factors["objects"]) for c in pairs}) == 20
    assert all([(p.x, p.y) for p in c.objects] == [(0.25, 0.75), (-0.2, 0.55)] for c in pairs)
    baseline = CAMPAIGNS["baseline"].runs(reps=1)
    assert [s.tree for s in baseline] == ["clear_table", "baseline_ee_only"] * 2
    assert all(s.max_time > 600 for s in baseline)


def test_runs_are_rep_major_and_more_reps_keep_existing_runs():
    c = get_campaign("shapes")
    five = c.runs(reps=5, seed=7)
    ten = c.runs(reps=10, seed=7)
    assert [s.identity() for s in ten[: len(five)]] == [s.identity() for s in five]
    assert [s.rep for s in five[:22]] == [0] * 21 + [1]
    assert len({s.label for s in c.runs(limit=21)}) == 21  # a limit still covers every config
    assert len({s.seed for s in ten}) == len(ten)
    assert c.runs(tree="my_tree", limit=1)[0].tree == "my_tree"


def test_seeds_are_deterministic_and_independent_of_process():
    code = "from bt_blind.experiments.seeds import run_seed; print(run_seed(3, 41))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert int(out.stdout) == run_seed(3, 41)
    assert run_seed(3, 41) != run_seed(4, 41) != run_seed(3, 42)
    assert 0 <= run_seed(2**40, 10**6) < 2**31
    with pytest.raises(ValueError):
        run_seed(-1, 0)


def test_unknown_campaign_and_bad_counts_are_usage_errors():
    with pytest.raises(UsageError, match="did you mean 'shapes'"):
        get_campaign("shape")
    with pytest.raises(UsageError, match="--reps"):
        get_campaign("shapes").runs(reps=0)
    with pytest.raises(UsageError, match="--limit"):
        get_campaign("shapes").runs(limit=0)


def test_spec_json_round_trip():
    spec = get_campaign("clutter-3").runs(limit=5)[-1]
    again = type(spec).from_json(json.loads(json.dumps(spec.to_json())))
    assert again == spec and again.run_id == "clutter-3-00004"


# --------------------------------------------------------------------------- store


def test_store_appends_flushes_and_never_duplicates(tmp_path):
    spec = get_campaign("shapes").runs(limit=1)[0]
    with ResultStore(tmp_path, MANIFEST) as st:
        assert st.append(fake_run(spec))
        assert not st.append(fake_run(spec))
        # Flushed: another reader sees the line while the store is still open.
        assert len(read_results(tmp_path / "results.jsonl")) == 1
    with ResultStore(tmp_path, MANIFEST) as st:
        assert list(st.done) == [spec.run_id]
        assert not st.append(fake_run(spec))
    assert len((tmp_path / "results.jsonl").read_text().splitlines()) == 1


def test_store_repairs_a_truncated_last_line(tmp_path):
    specs = get_campaign("shapes").runs(limit=3)
    with ResultStore(tmp_path, MANIFEST) as st:
        for s in specs[:2]:
            st.append(fake_run(s))
    path = tmp_path / "results.jsonl"
    line = json.dumps(fake_run(specs[2]))
    with path.open("a") as f:
        f.write(line[: len(line) // 2])  # a kill in the middle of a write
    assert len(read_results(path)) == 2
    with ResultStore(tmp_path, MANIFEST) as st:
        assert st.repaired_bytes == len(line) // 2
        assert [s.run_id for s in st.pending(specs)] == [specs[2].run_id]
        st.append(fake_run(specs[2]))
    rows = [json.loads(x) for x in path.read_text().splitlines()]
    assert [r["run_id"] for r in rows] == [s.run_id for s in specs]


def test_store_refuses_a_second_writer_and_a_different_campaign(tmp_path):
    with ResultStore(tmp_path, MANIFEST):
        with pytest.raises(UsageError, match="another bt-blind experiment is writing"):
            ResultStore(tmp_path, MANIFEST).open()
    with pytest.raises(UsageError, match="seed 0, not 1|seed"):
        ResultStore(tmp_path, {**MANIFEST, "seed": 1}).open()
    # The failed open released nothing it did not hold: the right manifest opens again.
    with ResultStore(tmp_path, MANIFEST) as st:
        assert st.done == {}


def test_store_refuses_results_of_a_changed_campaign_definition(tmp_path):
    spec = get_campaign("shapes").runs(limit=1)[0]
    row = fake_run(spec)
    row["seed"] += 1
    with ResultStore(tmp_path, MANIFEST) as st:
        st.append(row)
        with pytest.raises(UsageError, match="was recorded with seed"):
            st.pending([spec])


# --------------------------------------------------------------------------- driver and executors


def test_inline_campaign_end_to_end_then_resume_skips_everything(tmp_path):
    specs = get_campaign("clutter-2").runs(limit=6)
    seen = []
    s1 = run_campaign(
        specs[:4], tmp_path, InlineExecutor(fake_run), manifest=MANIFEST, on_progress=seen.append
    )
    assert (s1.new, s1.skipped, s1.complete) == (4, 0, True)
    assert [p.done for p in seen] == [0, 1, 2, 3, 4]
    s2 = run_campaign(specs, tmp_path, InlineExecutor(fake_run), manifest=MANIFEST)
    assert (s2.new, s2.skipped, s2.total) == (2, 4, 6)
    rows = read_results(tmp_path / "results.jsonl")
    assert sorted(r["run_id"] for r in rows) == sorted(s.run_id for s in specs)
    assert s2.success == pytest.approx(
        sum(r["objects_in_bin"] for r in rows) / sum(r["objects_total"] for r in rows)
    )
    row = rows[0]
    for key in (
        "scene",
        "objects",
        "success",
        "rig_time_s",
        "grasp_attempts",
        "reason",
        "seed",
        "tree",
    ):
        assert key in row


def test_a_run_that_raises_is_recorded_as_error_and_retried(tmp_path):
    specs = [
        type(s)(**{**s.__dict__, "overrides": {"explode": "1"}})
        for s in get_campaign("shapes").runs(limit=3)
    ]
    s1 = run_campaign(specs, tmp_path, InlineExecutor(fake_run), manifest=MANIFEST)
    assert (s1.new, s1.errors, s1.complete) == (2, 1, False)
    err = json.loads((tmp_path / "errors.jsonl").read_text())
    assert err["run_id"] == "shapes-00001" and "boom in run 1" in err["error"]
    fixed = get_campaign("shapes").runs(limit=3)
    s2 = run_campaign(fixed, tmp_path, InlineExecutor(fake_run), manifest=MANIFEST)
    assert (s2.new, s2.skipped, s2.complete) == (1, 2, True)


def test_local_pool_matches_inline(tmp_path):
    specs = get_campaign("clutter-3").runs(limit=6)
    a = run_campaign(specs, tmp_path / "a", InlineExecutor(fake_run), manifest=MANIFEST)
    b = run_campaign(specs, tmp_path / "b", LocalExecutor(2, fake_run), manifest=MANIFEST)
    assert _strip(a.results) == _strip(b.results)
    workers = {r["worker"] for r in read_results(tmp_path / "b" / "results.jsonl")}
    assert os.getpid() not in {int(w.split(":")[1]) for w in workers}


def test_dask_local_cluster_matches_local(tmp_path):
    specs = get_campaign("shapes").runs(limit=5)
    a = run_campaign(specs, tmp_path / "a", InlineExecutor(fake_run), manifest=MANIFEST)
    dask = DaskExecutor(1, processes=False, fn=fake_run_json)
    b = run_campaign(specs, tmp_path / "b", dask, manifest=MANIFEST)
    assert b.complete and _strip(a.results) == _strip(b.results)


def test_resume_after_kill_loses_and_duplicates_nothing(tmp_path):
    """A campaign process is SIGKILLed mid-run; the rerun completes with every run exactly once."""
    out = tmp_path / "out"
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(HERE)!r})
        from exp_fakes import fake_run
        from bt_blind.experiments import get_campaign, run_campaign
        from bt_blind.experiments.executors import LocalExecutor
        specs = get_campaign("shapes").runs(limit=12, overrides={{"sleep": "0.25"}})
        run_campaign(specs, {str(out)!r}, LocalExecutor(2, fake_run),
                     manifest={{"campaign": "shapes", "seed": 0, "tree": "clear_table"}})
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=REPO, start_new_session=True)
    results = out / "results.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if results.exists() and len(results.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, 9)  # the whole group: the parent and its pool workers
    proc.wait()
    before = read_results(results)
    assert 3 <= len(before) < 12
    specs = get_campaign("shapes").runs(limit=12, overrides={"sleep": "0.25"})
    summary = run_campaign(specs, out, InlineExecutor(fake_run), manifest=MANIFEST)
    lines = [json.loads(x) for x in results.read_text().splitlines() if x.strip()]
    ids = [r["run_id"] for r in lines]
    assert summary.complete and summary.skipped == len(before)
    assert sorted(ids) == sorted(s.run_id for s in specs) and len(ids) == len(set(ids))


def test_real_runner_on_the_null_rig_in_a_process_pool(tmp_path):
    """run_spec end to end (loader, runner, events -> result) in pool workers, no simulator."""
    from bt_blind.experiments.campaigns import RunSpec

    tree = str(REPO / "tests" / "data" / "experiments_null_tree.yaml")
    specs = [
        RunSpec(
            "nulltest",
            i,
            i,
            0,
            f"fail={i % 2 == 1}",
            tree,
            (),
            run_seed(0, i),
            rig="null",
            max_time=5.0,
            overrides={"fail": str(i % 2 == 1).lower()},
        )
        for i in range(4)
    ]
    s = run_campaign(specs, tmp_path, LocalExecutor(2), manifest={"campaign": "nulltest"})
    assert s.complete and s.errors == 0
    rows = sorted(s.results, key=lambda r: r["index"])
    assert [r["status"] for r in rows] == ["SUCCESS", "FAILURE"] * 2
    assert [r["reason"] for r in rows] == [None, "no object found"] * 2
    assert all(r["grasp_attempts"] == 2 and r["rig_time_s"] == pytest.approx(2.02) for r in rows)
    assert all(r["success"] is None for r in rows)  # the null rig has no objects


def test_a_grasp_candidate_planned_again_before_closing_is_not_another_attempt():
    from types import SimpleNamespace

    from bt_blind.experiments.runone import _attempts

    def ev(kind, **data):
        return SimpleNamespace(kind=kind, data=data)

    events = [
        ev("grasp_attempt", index=0),  # refused before moving: planned again as number 1
        ev("grasp_attempt", index=0),
        ev("grasp_result", success=False),
        ev("grasp_attempt", index=1),
        ev("grasp_result", success=True),
        ev("grasp_attempt", index=0),  # the next object's first attempt
        ev("grasp_result", success=True),
    ]
    assert _attempts(events) == 3
    assert _attempts([ev("grasp_attempt"), ev("grasp_attempt")]) == 2  # no numbers: each counts
