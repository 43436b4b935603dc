"""Shared fixtures: a clean py_trees blackboard around every test, a null rig, a tree-file writer."""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path

import py_trees
import pytest

from hardware.null import NullRig


def _clean_blackboard() -> None:
    py_trees.blackboard.Blackboard.clear()
    py_trees.blackboard.Blackboard.disable_activity_stream()


@pytest.fixture(autouse=True)
def clean_blackboard() -> Iterator[None]:
    """py_trees' blackboard is process-global: empty it before and after each test."""
    _clean_blackboard()
    yield
    _clean_blackboard()


@pytest.fixture
def null_rig() -> Iterator[NullRig]:
    """A rig with only a simulated clock."""
    rig = NullRig()
    yield rig
    rig.close()


@pytest.fixture
def tree_file(tmp_path: Path) -> Callable[..., Path]:
    """``tree_file(text, name="tree.yaml")`` writes dedented YAML under tmp_path and returns its path."""

    def write(text: str, name: str = "tree.yaml") -> Path:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
        return path

    return write


#: Modules whose tests run whole simulated or emulated runs (10-60 s each). They are
#: handed out first, so that ``-n auto`` does not end on one worker finishing a long
#: test while the others are idle; the order of everything else is kept.
LONG_MODULES = (
    "tests/real/test_emulate.py",
    "tests/real/test_calibrate.py",
    "tests/test_plus_behaviours.py",
    "tests/experiments/test_experiments_sim.py",
    "tests/experiments/test_campaign_file.py",
    "tests/test_pipeline_e2e.py",
    "tests/test_envelope.py",
    "tests/test_goal.py",
    "tests/real/test_ur_control_wire.py",
)


#: The longest tests (whole runs through the emulated drivers, in real time) and about how
#: long each takes here (s). The xdist scheduler (``--dist worksteal``) hands each worker a
#: contiguous share of the collection; these are dealt to the shares, each to the one with
#: the least so far, at their heads, so the emulated rigs run side by side from the start
#: (with ``BT_BLIND_TEST_RIGS=2``: ``tests/real/emulators.py``'s rig slots) instead of one
#: after another.
LONGEST_TESTS = {
    "test_the_paper_tree_clears_the_default_can_through_the_drivers": 130.0,
    "test_calibration_measures_the_emulated_sensors_and_finds_the_table": 70.0,
    "test_a_tree_runs_end_to_end_through_the_drivers": 50.0,
}


def pytest_configure(config: pytest.Config) -> None:
    """Compile the project's modules once, before any test (the controller process only).

    Where ``PYTHONDONTWRITEBYTECODE`` is set (as on the development machine), no process
    caches its bytecode, and every process the suite starts (the xdist workers, each
    ``bt-blind`` run and emulator) compiled the project's 150-odd modules again: about
    0.4 s each. Compiled here, they all load the cached bytecode (checked against the
    sources' modification times, as any import is).
    """
    if hasattr(config, "workerinput"):
        return
    import compileall

    root = Path(str(config.rootpath))
    for package in ("bt_blind", "hardware", "behaviours", "trees", "tests"):
        compileall.compile_dir(root / package, quiet=1, workers=1)


@pytest.hookimpl(trylast=True)  # after ``-m``'s deselection: the shares count what runs
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Long tests first, the longest dealt to the workers' shares (a stable sort: the same
    order on every xdist worker, which the scheduler checks)."""
    root = Path(str(config.rootpath))

    def long(item: pytest.Item) -> bool:
        try:
            rel = Path(str(item.path)).relative_to(root).as_posix()
        except ValueError:
            return False
        return rel in LONG_MODULES

    items.sort(key=lambda item: not long(item))
    from tests.real.emulators import RIG_SLOTS

    workers = int(getattr(config, "workerinput", {}).get("workercount", 1))
    longest = sorted(
        (i for i in items if i.name in LONGEST_TESTS), key=lambda i: -LONGEST_TESTS[i.name]
    )
    if workers < 2 or RIG_SLOTS < 2 or not longest:
        return  # one rig at a time: a second worker would wait for the slot, not work
    heads: list[list[pytest.Item]] = [[] for _ in range(workers)]
    load = [0.0] * workers
    for item in longest:
        k = load.index(min(load))
        heads[k].append(item)
        load[k] += LONGEST_TESTS[item.name]
    rest = [i for i in items if i.name not in LONGEST_TESTS]
    order: list[pytest.Item] = []
    left = len(items)
    for k in range(workers):  # worksteal's first shares: len // nodes_left items each
        size = left // (workers - k)
        left -= size
        take = max(size - len(heads[k]), 0) if k < workers - 1 else len(rest)
        order += heads[k] + rest[:take]
        del rest[:take]
    items[:] = order
