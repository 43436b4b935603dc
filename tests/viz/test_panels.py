"""The panels render into a fixed-width console without colour: assert on their text."""

from __future__ import annotations

import io
import re

from rich.console import Console

from bt_blind.viz.live import frame
from bt_blind.viz.model import NodeSpec, TreeSpec, ViewState, format_value, to_jsonable
from bt_blind.viz.panels import (
    BlackboardPanel,
    EventsPanel,
    HeaderPanel,
    TimingPanel,
    TreePanel,
    TreeView,
    cut_key,
)
from hardware.interfaces import Pose


def render(renderable, width: int = 80, height: int = 40) -> str:
    """Text of a renderable in a plain console."""
    buf = io.StringIO()
    console = Console(file=buf, width=width, height=height, no_color=True, color_system=None)
    console.print(renderable)
    return buf.getvalue()


def spec_from(rows: list[tuple[str, str, int | None]], keys=None) -> TreeSpec:
    """Nodes from (name, kind, parent) rows in pre-order."""
    children: dict[int, list[int]] = {i: [] for i in range(len(rows))}
    for i, (_, _, p) in enumerate(rows):
        if p is not None:
            children[p].append(i)
    nodes, depth, paths = [], {}, {}
    for i, (name, kind, p) in enumerate(rows):
        depth[i] = 0 if p is None else depth[p] + 1
        paths[i] = name if p is None else f"{paths[p]}/{name}"
        nodes.append(
            NodeSpec(i, paths[i], name, kind, kind.title(), p, depth[i], tuple(children[i]))
        )
    return TreeSpec("demo", nodes, keys or {})


def big_spec() -> TreeSpec:
    """A root with a 'Localize' subtree of 12 leaves and a 'Grasp' subtree of 12 leaves."""
    rows: list[tuple[str, str, int | None]] = [("clear_table", "sequence", None)]
    for sub in ("Localize", "Grasp"):
        rows.append((sub, "subtree", 0))
        at = len(rows) - 1
        for k in range(12):
            rows.append((f"{sub[:3]}{k}", "behaviour", at))
    rows.append(("Bin", "behaviour", 0))
    return spec_from(rows)


def test_tree_glyphs_types_and_running_path():
    spec = spec_from(
        [
            ("root", "sequence", None),
            ("A", "behaviour", 0),
            ("sel", "selector", 0),
            ("B", "behaviour", 2),
            ("C", "behaviour", 2),
        ]
    )
    state = ViewState.initial(spec)
    state.status = ["RUNNING", "SUCCESS", "RUNNING", "FAILURE", "RUNNING"]
    text = render(TreePanel(state))
    lines = text.splitlines()
    assert lines[0].startswith(" ▶ ▾ → root ◀")
    assert "├─ ✔ A" in lines[1]
    assert "└─ ▶ ▾ ? sel ◀" in lines[2]
    assert "   ├─ ✘ B" in lines[3] and "◀" not in lines[3]
    assert "   └─ ▶ C ◀" in lines[4]
    # a RUNNING node under a parent that is not running is not on the running path
    state.status = ["SUCCESS", "SUCCESS", "INVALID", "INVALID", "RUNNING"]
    assert "◀" not in render(TreePanel(state))


def test_tree_folds_subtrees_when_it_does_not_fit():
    spec = big_spec()
    state = ViewState.initial(spec)
    # running inside the Grasp subtree
    state.status[0] = "RUNNING"
    grasp = spec.by_name("Grasp")[0]
    state.status[grasp] = "RUNNING"
    leaf = spec.by_name("Gra4")[0]
    state.status[leaf] = "RUNNING"
    full = render(TreePanel(state, height=None))
    assert "Loc11" in full and "Gra4" in full  # unlimited height: everything shown
    folded = render(TreePanel(state, height=10)).splitlines()
    assert len(folded) == 4
    assert "▸ ▣ Localize" in folded[1] and "(+12)" in folded[1]
    assert "▸ ▣ Grasp ◀" in folded[2] and "(+12) ▶ Gra4" in folded[2]
    assert "Bin" in folded[3]


def test_tree_user_folding_and_window():
    spec = big_spec()
    state = ViewState.initial(spec)
    view = TreeView(spec)
    view.expand_all()
    lines = render(TreePanel(state, view, height=8)).splitlines()
    assert len(lines) == 8
    assert "↓" in lines[-1] and "more" in lines[-1]
    # fold the Localize subtree with the cursor
    view.cursor = spec.by_name("Localize")[0]
    view.toggle(view.cursor)
    text = render(TreePanel(state, view, height=None))
    assert "Loc3" not in text and "Gra3" in text
    assert "›" in text  # cursor marker
    view.move(1)
    assert view.cursor == spec.by_name("Grasp")[0]


def test_blackboard_panel_marks_changed_keys():
    spec = spec_from(
        [("root", "sequence", None)], keys={"/p1": "Pose", "/width": "float", "/v1": "Vector2"}
    )
    state = ViewState.initial(spec)
    state.bb = {"/p1": to_jsonable(Pose((0.1, 0.6, 0.05))), "/width": 0.0857}
    state.bb_changed = {"/width"}
    text = render(BlackboardPanel(state))
    lines = {
        ln.split()[1] if ln.split()[0] == "*" else ln.split()[0]: ln for ln in text.splitlines()[1:]
    }
    assert "Pose(0.1, 0.6, 0.05)" in lines["/p1"] and not lines["/p1"].lstrip().startswith("*")
    assert lines["/width"].lstrip().startswith("*") and "0.0857" in lines["/width"]
    assert "–" in lines["/v1"]  # declared, never written


def test_long_blackboard_keys_are_cut_from_the_left():
    assert cut_key("/clear_table/Localize/p1", 16) == "…/Localize/p1"
    assert cut_key("/p1", 16) == "/p1"
    assert len(cut_key("/a" * 40, 12)) <= 12 and cut_key("/a" * 40, 12).endswith("/a")
    long = "/clear_table/HandleContact/GraspAndBin/grasp_attempts"
    spec = spec_from([("root", "sequence", None)], keys={long: "int", "/w": "float"})
    state = ViewState.initial(spec)
    state.bb = {long: 3}
    text = render(BlackboardPanel(state), width=50)
    row = next(ln for ln in text.splitlines() if "grasp_attempts" in ln)
    assert "…/" in row and "/clear_table" not in row  # the end of the key is what shows


def test_events_header_timing_panels():
    spec = spec_from([("root", "sequence", None), ("Descend", "behaviour", 0)])
    state = ViewState.initial(spec)
    state.status = ["RUNNING", "RUNNING"]
    state.tick, state.rig_time, state.wall_time = 120, 2.4, 0.3
    state.events.append(
        {
            "t": 2.38,
            "kind": "skin_contact",
            "node": "Descend",
            "message": "contact",
            "data": {"pad": "forearm_3"},
        }
    )
    state.events.append({"t": 2.4, "kind": "failure", "node": "Descend", "message": "no object"})
    ev = render(EventsPanel(state))
    assert "skin_contact" in ev and "[pad forearm_3]" in ev and "no object" in ev
    head = render(HeaderPanel(state, hint="q: quit"))
    assert "tick 120" in head and "rig 2.40 s" in head and "RTF 8.0×" in head and "q: quit" in head
    state.timing = {
        0: {
            "ticks": 10,
            "running_ticks": 9,
            "running_rig_s": 0.18,
            "wall_us_total": 500.0,
            "wall_us_max": 90.0,
        },
        1: {
            "ticks": 10,
            "running_ticks": 9,
            "running_rig_s": 0.18,
            "wall_us_total": 300.0,
            "wall_us_max": 60.0,
        },
    }
    tim = render(TimingPanel(state))
    assert "Descend" in tim and "30.0" in tim and "0.18" in tim


def test_full_frame_fits_the_screen():
    spec = big_spec()
    spec.keys.update({"/p1": "Pose", "/width": "float"})
    state = ViewState.initial(spec)
    state.tick = 7
    text = render(frame(state, TreeView(spec), width=120, height=30, hint="p: pause"), 120, 30)
    lines = text.splitlines()
    assert len(lines) == 30
    assert "tick 7" in lines[0] and "p: pause" in lines[1]
    assert "tree" in lines[2] and "blackboard" in lines[2]
    assert "Localize" in text and "events" in text and "/p1" in text
    narrow = render(frame(state, TreeView(spec), width=70, height=40), 70, 40)
    assert len(narrow.splitlines()) == 40 and "blackboard" in narrow


def test_format_value():
    assert format_value([0.123456, 2.0]) == "(0.1235, 2)"
    assert (
        format_value({"_type": "Footprint", "pad": "p1", "min_z": 0.1})
        == "Footprint(pad='p1', min_z=0.1)"
    )
    assert format_value("x" * 100, 10).endswith("…") and len(format_value("x" * 100, 10)) == 10


def test_no_color_env_turns_colour_off_even_on_a_terminal(monkeypatch):
    spec = spec_from([("root", "sequence", None), ("A", "behaviour", 0)])
    state = ViewState.initial(spec)
    state.status = ["RUNNING", "FAILURE"]
    buf = io.StringIO()
    Console(file=buf, force_terminal=True, width=60).print(TreePanel(state))
    colour = re.compile(r"\x1b\[[0-9;]*3[1-7]m")
    assert colour.search(buf.getvalue())  # red FAILURE, yellow RUNNING on a colour terminal
    monkeypatch.setenv("NO_COLOR", "1")
    buf = io.StringIO()
    Console(file=buf, force_terminal=True, width=60).print(TreePanel(state))
    assert not colour.search(buf.getvalue())
    assert "✘ A" in buf.getvalue()
