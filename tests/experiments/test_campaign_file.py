"""Campaign files: the shipped campaigns as files, a user's file run and resumed, located errors."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from cli_run import run_cli as _cli

from bt_blind.errors import UsageError
from bt_blind.experiments import CAMPAIGNS, read_results
from bt_blind.experiments.campaignfile import grid_values, load_campaign_file, parse_campaign
from bt_blind.experiments.campaigns import (
    CLUTTER_POSITIONS,
    GRID_X,
    GRID_Y,
    OBJECTS,
    ROTATIONS,
)
from bt_blind.experiments.runone import scene_for
from bt_blind.experiments.shipped import shipped_campaigns
from bt_blind.status import exit_code_for
from bt_blind.ticklog import read_log

REPO = Path(__file__).resolve().parents[2]


def test_grid_values_include_both_ends_without_drift():
    assert grid_values(-0.30, 0.30, 0.04) == list(GRID_X)
    assert grid_values(0.6, 0.6, 0.1) == [0.6]
    assert grid_values(-0.1, 0.1, 0.2) == [-0.1, 0.1]
    assert grid_values(0.0, 0.5, 0.2) == [0.0, 0.2, 0.4]


def test_the_shipped_files_are_the_paper_layouts():
    assert set(shipped_campaigns()) == {
        "position-grid",
        "shapes",
        "clutter-2",
        "clutter-3",
        "baseline",
        "robustness",  # beyond the paper: one factor at a time
        "heldout",  # beyond the paper: random scenes held out from tuning
        "tuning",  # beyond the paper: random scenes, another seed, to tune on
    }
    grid = CAMPAIGNS["position-grid"].configs()
    assert [(c.objects[0].x, c.objects[0].y) for c in grid] == [
        (x, y) for y in GRID_Y for x in GRID_X
    ]
    assert grid[0].label == "can @ (-0.30, 0.30)" and CAMPAIGNS["position-grid"].reps == 5
    shapes = CAMPAIGNS["shapes"].configs()
    expected = [("can", 0.0)] + [(o, r) for o in OBJECTS[1:] for r in ROTATIONS]
    assert [(c.objects[0].type, c.objects[0].yaw_deg) for c in shapes] == expected
    assert [c.label for c in shapes[:3]] == ["can 0°", "block +90°", "block +45°"]
    for n in (2, 3):
        configs = CAMPAIGNS[f"clutter-{n}"].configs()
        assert len(configs) == {2: 20, 3: 60}[n]
        assert all([(p.x, p.y) for p in c.objects] == list(CLUTTER_POSITIONS[:n]) for c in configs)
        assert configs[0].label == " + ".join(OBJECTS[:n])
    base = CAMPAIGNS["baseline"]
    assert [c.label for c in base.configs()] == [
        "empty, skin",
        "empty, end-effector only",
        "one object, skin",
        "one object, end-effector only",
    ]
    assert base.max_time == 2400 and base.reps == 5
    # --tree replaces the tree under test, never the end-effector-only one.
    assert [s.tree for s in base.runs(reps=1, tree="clear_table_plus")] == [
        "clear_table_plus",
        "baseline_ee_only",
    ] * 2


def _write(tmp_path: Path, text: str, name: str = "mine.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_a_file_with_inline_scenes_files_and_a_grid(tmp_path):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "slippery.yaml").write_text(
        "friction: 0.3\nnoise: {ft: 0.8}\nobjects: [{type: block, xy: [0.1, 0.7], yaw_deg: 30}]\n"
    )
    path = _write(
        tmp_path,
        """\
        name: mine
        trees: [clear_table, {tree: clear_table_plus, label: plus}]
        reps: 2
        seed: 7
        max_time: 400
        params: {scan_speed: 0.06}
        faults: {pad_dropout: 0.05}
        scenes:
          - objects: [{type: can, xy: [0.12, 0.68]}]
          - scenes/slippery.yaml
        grid:
          object: can
          x: [-0.1, 0.1, 0.2]
          y: [0.6, 0.6, 0.1]
          yaw_deg: [0]
        """,
    )
    camp = load_campaign_file(path)
    assert camp.name == "mine" and camp.seed == 7 and camp.max_time == 400
    assert camp.overrides == {"scan_speed": "0.06"}
    labels = [c.label for c in camp.configs()]
    assert labels == [
        "scene 1, clear_table",
        "scene 1, plus",
        "slippery, clear_table",
        "slippery, plus",
        "can @ (-0.10, 0.60) 0°, clear_table",
        "can @ (-0.10, 0.60) 0°, plus",
        "can @ (+0.10, 0.60) 0°, clear_table",
        "can @ (+0.10, 0.60) 0°, plus",
    ]
    runs = camp.runs()
    assert len(runs) == 16 and runs[1].tree == "clear_table_plus" and runs[0].tree == "clear_table"
    assert all(s.faults == {"pad_dropout": 0.05} and s.max_time == 400 for s in runs)
    # A scene file keeps its settings besides the objects; the campaign's faults go over them.
    scene = scene_for(runs[2])
    assert scene.friction == 0.3 and scene.noise["ft"] == 0.8
    assert scene.faults["pad_dropout"] == 0.05 and scene.seed == runs[2].seed
    assert [(o.type, o.xy, o.yaw_deg) for o in scene.objects] == [("block", (0.1, 0.7), 30.0)]
    grid_scene = scene_for(runs[4])
    assert grid_scene.friction == 0.9 and grid_scene.objects[0].xy == (-0.1, 0.6)


def test_the_cli_runs_a_file_resumes_it_and_reports_it(tmp_path):
    path = _write(
        tmp_path,
        """\
        name: mine
        tree: clear_table
        seed: 3
        max_time: 200
        scenes:
          - {name: near can, objects: [{type: can, xy: [0.12, 0.68]}]}
        grid: {object: can, x: [-0.1, 0.1, 0.2], y: 0.6}
        """,
    )
    out = tmp_path / "out"
    first = _cli("experiment", str(path), "--limit", "2", "--workers", "2", "--out", str(out))
    assert first.returncode == 0, first.stderr
    again = _cli("experiment", str(path), "--workers", "1", "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert "resuming: 2 of 3 runs already recorded" in again.stderr
    rows = sorted(read_results(out / "results.jsonl"), key=lambda r: r["run_id"])
    assert [r["label"] for r in rows] == [
        "near can",
        "can @ (-0.10, 0.60) 0°",
        "can @ (+0.10, 0.60) 0°",
    ]
    assert all(r["objects_total"] == 1 and 0 < r["rig_time_s"] <= 200 for r in rows)
    assert rows[0]["scene"]["objects"] == [{"type": "can", "xy": [0.12, 0.68], "yaw_deg": 0.0}]
    assert _cli("report", str(out)).returncode == 0
    report = (out / "report.md").read_text()
    assert "## Campaign mine" in report and "| near can | clear_table | 1 |" in report


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("nmae: x\ngrid: {object: can, x: 0, y: 0.6}\n", "1:1", "did you mean 'name'"),
        ("grid: {object: cann, x: 0, y: 0.6}\n", "1:16", "did you mean 'can'"),
        ("grid:\n  object: can\n  x: [0, 0.3]\n  y: 0.6\n", "3:6", "[from, to, step]"),
        ("grid: {object: can, x: [0, 0.3, 0], y: 0.6}\n", "1:33", "step must be positive"),
        ("grid: {object: can, x: 0.9, y: 0.6}\n", "1:7", "off the table"),
        (
            "tree: clear_tabel\ngrid: {object: can, x: 0, y: 0.6}\n",
            "1:7",
            "did you mean 'clear_table'",
        ),
        (
            "params:\n  scan_sped: 0.1\ngrid: {object: can, x: 0, y: 0.6}\n",
            "2:3",
            "did you mean 'scan_speed'",
        ),
        ("faults: {ft_nosie: 0.1}\nscenes: [{objects: []}]\n", "1:10", "did you mean 'ft_noise'"),
        ("scenes: [nothere.yaml]\n", "1:10", "scene file 'nothere.yaml' not found"),
        ("scenes:\n  - {objects: [], frcition: 1}\n", "2:19", "did you mean 'friction'"),
        ("reps: 0\nscenes: [{objects: []}]\n", "1:7", "reps must be an integer >= 1"),
        ('grid: {object: can, x: 0, y: 0.6, label: "{obj}"}\n', "1:42", "grid.label"),
        ("scenes: [{name: a, objects: []}, {name: a, objects: []}]\n", "1:34", "labelled 'a'"),
        ("grid: {object: can, x: 0, y: [0.6\n", "2:1", "YAML syntax error"),
        ("name: nothing\n", "1:1", "no configurations"),
        (
            "permutations: {objects: [can], positions: [[0, 0.6], [0.2, 0.7]]}\n",
            "1:43",
            "2 positions",
        ),
    ],
)
def test_every_mistake_is_located(tmp_path, text, where, message):
    path = _write(tmp_path, text, "bad.yaml")
    with pytest.raises(UsageError) as e:
        load_campaign_file(path)
    assert str(e.value).startswith(f"{path}:{where}: "), str(e.value)
    assert message in str(e.value)


def test_the_cli_reports_a_typo_in_one_line_with_exit_2(tmp_path):
    path = _write(tmp_path, "grid: {object: can, x: 0, y: 0.6, yaw: [0]}\n", "typo.yaml")
    res = _cli("experiment", str(path), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"bt-blind: error: {path}:1:35: unknown key 'yaw' in a grid (did you mean 'yaw_deg'?); "
        "expected one of: object, x, y, yaw_deg, label"
    ]
    assert not (tmp_path / "o").exists()


def test_parse_names_an_unnamed_file_after_its_stem():
    camp = parse_campaign("scenes: [{objects: []}]\n", "somewhere/quick_check.yaml")
    assert camp.name == "quick_check" and camp.reps == 1 and camp.seed == 0


@pytest.fixture(autouse=True)
def _close_rigs():
    yield
    from bt_blind.experiments.runone import close_worker_rigs

    close_worker_rigs()


def test_logs_of_failed_runs_are_kept_and_plotted_others_get_a_command(tmp_path):
    """--logs failed keeps only the logs of runs that did not bin every object; the report
    plots those, and for a run without a log gives the command that replays it tick for tick."""
    path = _write(
        tmp_path,
        """\
        name: quick
        tree: clear_table
        max_time: 20
        scenes:
          - {name: empty table, objects: []}
          - {name: near can, objects: [{type: can, xy: [0.12, 0.68]}]}
        """,
    )
    out = tmp_path / "out"
    res = _cli("experiment", str(path), "--workers", "0", "--logs", "failed", "--out", str(out))
    assert res.returncode == 0, res.stderr
    rows = {r["label"]: r for r in read_results(out / "results.jsonl")}
    # The empty table's sweep is cut at 20 s too (TIMEOUT): a failed run, its log kept.
    assert rows["near can"]["status"] == "TIMEOUT" and Path(rows["near can"]["log"]).is_file()
    assert sorted(p.name for p in (out / "logs").iterdir()) == [
        f"{r['run_id']}.jsonl" for r in sorted(rows.values(), key=lambda r: r["run_id"])
    ]
    assert _cli("report", str(out)).returncode == 0
    report = (out / "report.md").read_text()
    assert (
        "[plot](plots/quick-00001.png)" in report and (out / "plots" / "quick-00001.png").is_file()
    )
    # Without logs: the report's command runs the same run again, event for event.
    plain = tmp_path / "plain"
    res = _cli("experiment", str(path), "--workers", "0", "--limit", "2", "--out", str(plain))
    assert res.returncode == 0, res.stderr
    assert not (plain / "logs").exists()
    assert _cli("report", str(plain)).returncode == 0
    report = (plain / "report.md").read_text()
    line = next(x for x in report.splitlines() if x.startswith("| quick-00001 "))
    cmd = line.split("`")[1]
    assert cmd.startswith("bt-blind run clear_table --object can:0.12,0.68,0.0 --seed ")
    args = cmd.split()[1:]  # after 'bt-blind'
    again = _cli(*args, "--viz", "none", cwd=tmp_path)
    recorded = next(
        r for r in read_results(plain / "results.jsonl") if r["run_id"] == "quick-00001"
    )
    assert again.returncode == exit_code_for(recorded["status"]), (recorded, again.stderr)
    replayed = read_log(tmp_path / "quick-00001.jsonl")
    kept = read_log(out / "logs" / "quick-00001.jsonl")  # the same run, logged by the campaign

    def story(log):
        events = [(e["t"], e["kind"], e["message"]) for t in log.ticks for e in t.get("events", [])]
        return len(log.ticks), events, [t["objects"] for t in log.truth]

    assert story(replayed) == story(kept) and story(kept)[1]


def test_an_edited_campaign_file_is_not_resumed_as_if_unchanged(tmp_path):
    path = _write(tmp_path, "max_time: 5\nscenes: [{name: a, objects: []}]\n")
    out = tmp_path / "out"
    assert _cli("experiment", str(path), "--workers", "0", "--out", str(out)).returncode == 0
    path.write_text("max_time: 5\nscenes: [{name: a, objects: [{type: can, xy: [0, 0.6]}]}]\n")
    res = _cli("experiment", str(path), "--workers", "0", "--out", str(out))
    assert res.returncode == 2 and "configs" in res.stderr and "use another --out" in res.stderr


def test_the_tuning_and_held_out_scenes_are_the_scripts_draws_with_different_seeds():
    import subprocess
    import sys

    def draw(*args: str) -> str:
        out = subprocess.run(
            [sys.executable, "campaigns/make_heldout.py", *args],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        )
        return out.stdout

    held = draw("--seed", "2027", "--n", "20")
    tune = draw("--seed", "7", "--n", "30", "--name", "tuning")
    assert held.strip() == (REPO / "campaigns" / "heldout.yaml").read_text().strip()
    assert tune.strip() == (REPO / "campaigns" / "tuning.yaml").read_text().strip()
    places = [{c.objects[0].to_json()["xy"].__repr__() for c in CAMPAIGNS[n].configs()}
              for n in ("heldout", "tuning")]  # fmt: skip
    assert not places[0] & places[1]


def test_every_part_of_a_file_reports_its_mistake_at_once(tmp_path):
    # A misspelt tree, a scene's object turned past a full turn and a grid's unknown
    # object: three mistakes, three located lines, in the order of the file.
    text = (
        "tree: clear_tabel\n"
        "scenes:\n"
        "  - {objects: [{type: can, xy: [0, 0.6], yaw_deg: 400}]}\n"
        "  - {objects: [], frcition: 1}\n"
        "grid: {object: cann, x: 0, y: 0.6}\n"
    )
    path = _write(tmp_path, text, "bad.yaml")
    with pytest.raises(UsageError) as e:
        load_campaign_file(path)
    lines = str(e.value).splitlines()
    assert [line.split(": ", 1)[0] for line in lines] == [
        f"{path}:1:7",
        f"{path}:3:51",
        f"{path}:4:19",
        f"{path}:5:16",
    ], lines
    assert "did you mean 'clear_table'" in lines[0] and "did you mean 'friction'" in lines[2]
    assert "did you mean 'can'" in lines[3]
