"""Pictures of a run: ground-truth lines in the tick log, ``bt-blind plot`` and ``--record`` video."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_run import run_cli as _cli
from PIL import Image

from bt_blind.loader import load_tree
from bt_blind.plot import draw_run, plot_run, run_items
from bt_blind.runner import Runner
from bt_blind.ticklog import TickLogger, read_log

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def can_log(tmp_path_factory) -> Path:
    """The paper's tree on the default scene up to its first grasp (70 s of rig time), logged."""
    from hardware.sim import Scene, SimRig

    path = tmp_path_factory.mktemp("plot") / "run.jsonl"
    with SimRig(Scene.default()) as rig:
        Runner(load_tree("clear_table"), rig, max_time=70.0, observers=[TickLogger(path)]).run()
    return path


def test_the_log_holds_what_the_plot_needs(can_log):
    log = read_log(can_log)
    items = run_items(log)
    assert [f["pad"] for f in items["footprints"]] == ["upper_arm_bottom"]
    # The lines ran empty until one met the can (p1), then the orthogonal probe met it (p2).
    touched = [s["touched"] for s in items["scans"]]
    assert len(touched) >= 3 and touched[-2:] == [True, True] and not any(touched[:-2])
    assert len(items["contacts"]) == 2  # p1 on a scan line, p2 on the orthogonal probe
    assert len(items["centres"]) == 1 and len(items["grasps"]) == 1
    assert items["grasps"][0]["success"] is True
    # Ground truth: at the start, after each touch, at the end; never on the blackboard.
    whys = [t["why"] for t in log.truth]
    assert whys[0] == "start" and whys[-1] == "end" and "touched" in whys
    can = log.truth[0]["objects"][0]
    assert can["type"] == "can" and np.hypot(can["xy"][0], can["xy"][1] - 0.6) < 0.01
    bb_text = json.dumps([line.get("bb", {}) for line in log.ticks])
    assert '"outline"' not in bb_text and '"tilt_deg"' not in bb_text  # truth stays off the bb
    # The estimate the robot made is within 3 cm of where the can stood.
    est = np.asarray(items["centres"][0]["center"])
    assert np.linalg.norm(est - np.asarray(can["xy"])) < 0.03


def test_the_plot_draws_the_logs_marks_where_the_log_puts_them(can_log, tmp_path):
    """Each mark of the figure against the data behind it: the footprint's corners, one
    dot per F/T contact at its point, the centre estimate's cross, the grasp's triangle,
    the true outlines, and a legend naming each kind of mark."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    log = read_log(can_log)
    items = run_items(log)
    fig = draw_run(log)
    try:
        (ax,) = fig.axes
        polys = [p.get_xy()[:-1] for p in ax.patches if isinstance(p, Polygon)]

        def has_polygon(points) -> bool:
            want = np.asarray([q[:2] for q in points], dtype=float)
            return any(
                got.shape == want.shape and np.allclose(got, want, atol=1e-9) for got in polys
            )

        assert has_polygon(items["footprints"][0]["corners"])
        for line in log.truth:
            for obj in line["objects"]:
                assert has_polygon(obj["outline"]), (line["why"], obj["type"])
        marks = {"o": [], "x": [], "^": []}
        for line in ax.lines:
            if line.get_marker() in marks and len(line.get_xdata()) == 1:
                marks[line.get_marker()].append((line.get_xdata()[0], line.get_ydata()[0]))
        assert np.allclose(marks["o"], [c["p"][:2] for c in items["contacts"]])
        assert np.allclose(marks["x"], [c["center"][:2] for c in items["centres"]])
        assert np.allclose(marks["^"], [g["pose"][:2] for g in items["grasps"]])
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        for label in ("pad footprint", "scan line", "F/T contact, v", "centre estimate"):
            assert label in labels, labels
        assert "grasp held" in labels and "true outline, start" in labels
        arrows = [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
        assert len(arrows) >= len(items["scans"]) + len(items["contacts"])
    finally:
        plt.close(fig)
    out = plot_run(log, tmp_path / "run.png")
    with Image.open(out) as img:
        assert img.size == (1125, 1125)  # 7.5 in at 150 dpi


def test_plot_cli_default_output_and_a_cut_log(can_log, tmp_path):
    log = tmp_path / "run.jsonl"
    log.write_text(can_log.read_text())
    res = _cli("plot", str(log))
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "run.png").is_file() and "wrote" in res.stdout
    # A run killed while writing: the last line cut mid-way is drawn without it, and said.
    lines = can_log.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(lines[:1000]) + lines[1000][:25])
    res = _cli("plot", str(cut), "-o", str(tmp_path / "cut.png"))
    assert res.returncode == 0 and (tmp_path / "cut.png").is_file()
    assert res.stderr.strip() == (
        f"{cut}:1001:1: warning: the last line was cut short (the run was killed); "
        "drawing the lines before it"
    )
    # A line broken in the middle of the file is not a tick log: located, one line, exit 2.
    bad = tmp_path / "bad.jsonl"
    bad.write_text("".join(lines[:10]) + lines[10][:25] + "\n" + "".join(lines[11:20]))
    res = _cli("plot", str(bad))
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and f"{bad}:11:" in res.stderr
    res = _cli("plot", str(log), "-o", str(tmp_path / "run.svg"))
    assert res.returncode == 2 and "ending in .png" in res.stderr


def test_a_version_1_log_without_truth_still_reads(can_log, tmp_path):
    lines = [json.loads(x) for x in can_log.read_text().splitlines()]
    lines[0]["version"] = 1
    old = tmp_path / "v1.jsonl"
    old.write_text("".join(json.dumps(x) + "\n" for x in lines if x["type"] != "truth"))
    log = read_log(old)
    assert log.truth == [] and log.complete and log.version == 1
    assert run_items(log)["grasps"]


def test_record_gif_and_mp4_in_rig_time(tmp_path):
    gif = tmp_path / "run.gif"
    res = _cli(
        "run", "clear_table", "--viz", "none", "--max-time", "4", "--record", str(gif), "--fps", "5"
    )
    assert res.returncode == 1, res.stderr  # a 4 s run times out: exit 1
    with Image.open(gif) as img:
        assert img.n_frames == 4 * 5 + 1 + 1  # t = 0, 0.2, ..., 4.0, and the end frame
        img.seek(3)
        frame = np.asarray(img.convert("RGB"))
    assert frame.shape == (240, 320, 3) and frame[20:].std() > 5
    mp4 = tmp_path / "run.mp4"
    res = _cli("run", "clear_table", "--viz", "none", "--max-time", "2", "--record", str(mp4))
    assert res.returncode == 1, res.stderr  # times out too
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    frames = list(reader)
    assert tuple(meta["size"]) == (480, 360) and meta["fps"] == 10
    assert len(frames) == 2 * 10 + 1 + 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--record", "x.avi"], "must end in .mp4 or .gif"),
        (["--record", "x.gif", "--fps", "0"], "--fps must be in (0, 60]"),
        (["--record", "x.gif", "--rig", "null"], "needs a simulated rig"),
        (["--record", "/no/such/folder/x.gif"], "no such folder"),
    ],
)
def test_record_refuses_what_it_cannot_record(tmp_path, args, message):
    res = _cli("run", "clear_table", "--viz", "none", *args, cwd=tmp_path)
    assert res.returncode == 2
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1
