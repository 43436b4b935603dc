"""The tick log: round trip through replay, versions, cut-short lines, a killed run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import py_trees
import pytest

from bt_blind.replay import Timeline
from bt_blind.ticklog import SCHEMA_VERSION, TickLogError, TickLogger, read_log
from bt_blind.timing import TimingObserver

from .conftest import FakeRunner, big_tree, make_tree

HERE = Path(__file__).resolve().parent


class Recorder:
    """Every node's status and the blackboard after every tick, straight from the tree."""

    def __init__(self):
        self.statuses: list[list[str]] = []
        self.bb: list[dict] = []

    def _snap(self, runner):
        nodes = [runner.root]
        out = []
        while nodes:  # pre-order, as the log numbers the nodes
            n = nodes.pop()
            out.append(n.status.value)
            nodes.extend(reversed(n.children))
        self.statuses.append(out)
        self.bb.append(dict(py_trees.blackboard.Blackboard.storage))

    def on_setup(self, runner):
        self._snap(runner)

    def on_tick(self, runner):
        self._snap(runner)


def test_round_trip_reproduces_every_status_at_every_tick(tmp_path):
    path = tmp_path / "run.jsonl"
    rec, timing = Recorder(), TimingObserver()
    logger = TickLogger(path, header_extra={"note": "test"}, timing=timing)
    result = FakeRunner(big_tree(), [timing, rec, logger]).run()
    assert result.status == "SUCCESS"
    log = read_log(path)
    assert log.complete and not log.truncated and log.header["note"] == "test"
    assert log.header["version"] == SCHEMA_VERSION and log.header["versions"]["py-trees"]
    assert [n.name for n in log.spec.nodes][:4] == ["main", "First", "both", "P1"]
    tl = Timeline(log)
    assert len(log.ticks) == result.ticks == len(rec.statuses) - 1
    for pos, expected in enumerate(rec.statuses):
        assert tl.statuses_at(pos) == expected, f"position {pos}"
        state = tl.state_at(pos)
        assert state.tick == pos
        assert state.bb == {k: v for k, v in rec.bb[pos].items() if k in log.spec.keys}
    # backwards works from any keyframe
    assert tl.statuses_at(3) == rec.statuses[3]
    assert log.end["status"] == "SUCCESS" and log.end["timing"]["0"]["ticks"] == result.ticks
    kinds = [e["kind"] for e in tl.events]
    assert kinds.count("failure") == 4  # Flaky fails 3 times (retry) + B


def test_each_line_is_flushed(tmp_path):
    path = tmp_path / "run.jsonl"
    logger = TickLogger(path)

    class Check:
        lines_seen: list[int] = []

        def on_tick(self, runner):
            self.lines_seen.append(len(path.read_text().splitlines()))

    check = Check()
    FakeRunner(make_tree(), [logger, check]).run()
    assert check.lines_seen == [2, 3, 4, 5, 6]  # header + one per tick, readable at once


def test_cut_short_last_line_is_skipped(tmp_path):
    path = tmp_path / "run.jsonl"
    FakeRunner(make_tree(), [TickLogger(path)]).run()
    lines = path.read_text().splitlines()
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join(lines[:4]) + "\n" + lines[4][:25])
    log = read_log(cut)
    assert log.truncated and not log.complete and len(log.ticks) == 3
    assert Timeline(log).state_at(3).result.startswith("log ends here")


def test_bad_logs_give_located_errors(tmp_path):
    p = tmp_path / "x.jsonl"
    p.write_text('{"type": "header"}\n')
    with pytest.raises(TickLogError, match=r"x.jsonl:1:1: not a bt_blind tick log"):
        read_log(p)
    good = tmp_path / "good.jsonl"
    FakeRunner(make_tree(), [TickLogger(good)]).run()
    lines = good.read_text().splitlines()
    p.write_text("\n".join([lines[0], lines[1], "{oops", lines[2]]) + "\n")
    with pytest.raises(TickLogError, match=r"x.jsonl:3:2: not valid JSON"):
        read_log(p)
    with pytest.raises(TickLogError, match="no such tick log"):
        read_log(tmp_path / "missing.jsonl")
    p.write_text("")
    with pytest.raises(TickLogError, match="empty tick log"):
        read_log(p)


@pytest.mark.parametrize(
    ("version", "message"),
    [
        (0, rf"version 0 is too old: this bt_blind reads versions 1\.\.{SCHEMA_VERSION}"),
        (SCHEMA_VERSION + 1, r"newer than this bt_blind reads .* upgrade bt_blind"),
    ],
)
def test_other_schema_versions_are_refused_clearly(tmp_path, version, message):
    good = tmp_path / "good.jsonl"
    FakeRunner(make_tree(), [TickLogger(good)]).run()
    lines = good.read_text().splitlines()
    header = json.loads(lines[0])
    header["version"] = version
    p = tmp_path / "other.jsonl"
    p.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    with pytest.raises(TickLogError, match=message):
        read_log(p)


def test_unwritable_log_path_is_a_usage_error(tmp_path):
    from bt_blind.errors import UsageError

    (tmp_path / "file").write_text("")
    with pytest.raises(UsageError, match="--log .*cannot write the tick log"):
        TickLogger(tmp_path / "file" / "run.jsonl")


def test_killed_run_leaves_a_loadable_prefix(tmp_path):
    path = tmp_path / "killed.jsonl"
    proc = subprocess.Popen(
        [sys.executable, str(HERE / "_forever.py"), str(path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if path.exists() and path.read_text().count("\n") >= 30:
                break
            time.sleep(0.05)
        else:
            pytest.fail(
                f"the run did not log 30 ticks: {proc.stderr.read() if proc.poll() else ''}"
            )
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    log = read_log(path)
    assert not log.complete and len(log.ticks) >= 29
    assert [t["tick"] for t in log.ticks] == list(range(1, len(log.ticks) + 1))
    tl = Timeline(log)
    last = tl.state_at(tl.last)
    assert last.status == ["RUNNING", "RUNNING"] and last.bb["/n"] == len(log.ticks)
