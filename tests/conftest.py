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


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Long tests first (a stable sort: the same order on every xdist worker)."""
    root = Path(str(config.rootpath))

    def long(item: pytest.Item) -> bool:
        try:
            rel = Path(str(item.path)).relative_to(root).as_posix()
        except ValueError:
            return False
        return rel in LONG_MODULES

    items.sort(key=lambda item: not long(item))
