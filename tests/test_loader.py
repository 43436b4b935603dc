"""The tree loader: every error class with its message and line:col, substitution, --set, subtrees."""

from __future__ import annotations

import textwrap
from dataclasses import dataclass, field
from typing import Literal

import py_trees
import pytest
from py_trees.common import Status

from behaviours import generic
from bt_blind.behaviour import BlindBehaviour, Port
from bt_blind.errors import TreeLoadErrors
from bt_blind.loader import bundled_trees, load_tree, load_tree_text
from bt_blind.registry import Registry
from bt_blind.runner import Runner


@dataclass(frozen=True)
class GoParams:
    target: tuple[float, float]
    "Where to go (x, y)."
    mode: Literal["fast", "slow"] = "slow"
    "How to go."
    tries: int = 1
    limit: float | None = None
    weights: list[float] = field(default_factory=list)


class Go(BlindBehaviour):
    """Write the target as a Pose-typed output."""

    NAME = "Go"
    Params = GoParams
    OUTPUTS = {"pose": Port("Pose", "where it went")}

    def update(self) -> Status:
        self.write("pose", self.params.target)
        return Status.SUCCESS


class Aim(BlindBehaviour):
    """Read a Vector2-typed input."""

    NAME = "Aim"
    INPUTS = {"direction": Port("Vector2", "a direction")}
    OUTPUTS = {"seen": Port("any", "what it read")}

    def update(self) -> Status:
        self.write("seen", self.read("direction", None))
        return Status.SUCCESS


def registry() -> Registry:
    """The generic behaviours plus the two test ones."""
    classes = [v for v in vars(generic).values() if isinstance(v, type) and v.__dict__.get("NAME")]
    return Registry([*classes, Go, Aim])


REG = registry()


def errors(text: str, path: str = "t.yaml", **kw) -> list[str]:
    """The error lines loading ``text`` gives (asserting that it fails)."""
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree_text(textwrap.dedent(text).lstrip("\n"), path, registry=REG, **kw)
    for e in ei.value.errors:
        assert e.location is not None and e.location.path
    return [str(e) for e in ei.value.errors]


def load(text: str, **kw):
    return load_tree_text(textwrap.dedent(text).lstrip("\n"), "t.yaml", registry=REG, **kw)


OK = """\
tree: ok
params:
  pause: 0.5
  label: {type: str, default: hi, doc: a label}
root:
  sequence:
    memory: true
    children:
      - behaviour: Log
        params: {message: "${label} after ${pause} s"}
      - behaviour: Wait
        params: {duration: "${pause}"}
      - behaviour: Wait
"""


# --------------------------------------------------------------------------- success


def test_loads_names_paths_params_and_keys():
    t = load(OK)
    assert t.name == "ok"
    assert t.params == {"pause": 0.5, "label": "hi"}
    assert [n.path for n in t.nodes] == ["ok", "ok/Log", "ok/Wait", "ok/Wait_2"]
    assert [n.kind for n in t.nodes] == ["sequence", "behaviour", "behaviour", "behaviour"]
    assert t.nodes[2].params == {"duration": 0.5}
    assert t.nodes[1].params == {"message": "hi after 0.5 s"}
    assert t.nodes[2].location.line == 11
    assert isinstance(t.root, py_trees.composites.Sequence)
    assert t.root.children[2].name == "Wait_2"
    assert t.root.children[2].bt_path == "ok/Wait_2"


def test_bundled_tree_by_name_and_path():
    assert "examples/hello" in bundled_trees()
    t = load_tree("examples/hello")
    assert t.name == "hello"
    assert t.keys == {"/done": "any"}
    assert load_tree(t.path).name == "hello"


def test_build_returns_fresh_trees(null_rig):
    t = load(OK)
    a, b = t.build(), t.build()
    assert a is not b and a is not t.root
    assert {id(n) for n in a.iterate()}.isdisjoint({id(n) for n in b.iterate()})
    r1 = Runner(t, null_rig).run()
    r2 = Runner(t, null_rig).run()
    assert r1.status == r2.status == "SUCCESS"
    assert r1.ticks == r2.ticks == 76  # 0.5 s + 1.0 s at 50 Hz, the first tick at 0.02 s


def test_typed_params_literal_tuple_optional_list():
    t = load(
        """
        root:
          behaviour: Go
          params: {target: [1, 2.5], mode: fast, limit: 3, weights: [1, 2]}
        """
    )
    p = t.root.params
    assert (
        p.target == (1.0, 2.5) and p.mode == "fast" and p.limit == 3.0 and p.weights == [1.0, 2.0]
    )
    assert t.keys == {"/pose": "Pose"}


def test_full_placeholder_keeps_the_type_and_partial_makes_text():
    t = load(
        """
        params: {xy: [0.1, 0.2], n: 3, fast: true}
        root:
          behaviour: Go
          name: "go ${n} times"
          params: {target: "${xy}", tries: "${n}", mode: slow}
        """
    )
    assert t.root.params.target == (0.1, 0.2) and t.root.params.tries == 3
    assert t.root.name == "go 3 times"
    t2 = load("root: {behaviour: Log, params: {message: 'cost $${x} ${y}'}}\nparams: {y: true}\n")
    assert t2.root.params.message == "cost ${x} true"


def test_set_overrides_are_parsed_by_type():
    t = load(OK, overrides={"pause": "2", "label": "yo"})
    assert t.params == {"pause": 2.0, "label": "yo"}
    assert t.root.children[1].params.duration == 2.0
    b = load("params: {on: false}\nroot: {behaviour: Succeed}\n", overrides={"on": "1"})
    assert b.params["on"] is True


def test_required_tree_param_can_come_from_set():
    text = "params: {d: {type: float, doc: needed}}\nroot: {behaviour: Wait, params: {duration: '${d}'}}\n"
    assert errors(text) == ["t.yaml:1:10: param 'd' has no default: give it with --set d=VALUE"]
    assert load(text, overrides={"d": "0.25"}).root.params.duration == 0.25


# --------------------------------------------------------------------------- error classes


def test_yaml_syntax_error_is_located():
    (e,) = errors("root:\n  sequence: [a, b\n")
    assert e.startswith("t.yaml:3:1: YAML syntax error")


def test_unknown_node_kind_with_did_you_mean():
    (e,) = errors("root:\n  sequnce: {memory: true, children: []}\n")
    assert e == "t.yaml:2:3: unknown node kind 'sequnce'; did you mean 'sequence'?"


def test_behaviour_name_used_as_kind_gets_a_hint():
    (e,) = errors("root:\n  Wait: {duration: 1}\n")
    assert (
        e == "t.yaml:2:3: unknown node kind 'Wait'; 'Wait' is a behaviour: write 'behaviour: Wait'"
    )


def test_unknown_behaviour_with_did_you_mean():
    (e,) = errors("root:\n  behaviour: Wiat\n")
    assert e == "t.yaml:2:14: unknown behaviour 'Wiat'; did you mean 'Wait'?"


def test_unknown_parameter_with_did_you_mean():
    (e,) = errors("root:\n  behaviour: Wait\n  params:\n    durration: 2\n")
    assert (
        e
        == "t.yaml:4:5: unknown param 'durration' of Wait; did you mean 'duration'? (params: duration)"
    )


def test_missing_parameter():
    (e,) = errors("root:\n  behaviour: Go\n  params: {mode: fast}\n")
    assert e == "t.yaml:2:3: Go needs param 'target' (tuple[float, float]): Where to go (x, y)."


def test_mistyped_parameters():
    errs = errors(
        """
        root:
          sequence:
            memory: true
            children:
              - behaviour: Wait
                params: {duration: soon}
              - behaviour: Go
                params: {target: [1, 2, 3], mode: fats}
              - behaviour: Go
                params: {target: [1, 2], tries: 1.5}
        """
    )
    assert errs == [
        "t.yaml:6:28: Wait param 'duration': expected a number (float), got str 'soon'",
        "t.yaml:8:26: Go param 'target': expected 2 items (tuple[float, float]), got 3",
        "t.yaml:8:43: Go param 'mode': expected one of 'fast' | 'slow', got str 'fats'; did you mean 'fast'?",
        "t.yaml:10:41: Go param 'tries': expected an integer, got float 1.5",
    ]


def test_params_validation_in_the_dataclass_is_reported():
    (e,) = errors("root:\n  behaviour: Wait\n  params: {duration: -1}\n")
    assert e == "t.yaml:3:11: Wait params: duration must be >= 0 seconds (got -1.0)"


def test_port_type_conflict_points_at_the_second_remap():
    (e,) = errors(
        """
        root:
          sequence:
            memory: true
            children:
              - behaviour: Go
                params: {target: [0, 0]}
                outputs: {pose: p1}
              - behaviour: Aim
                inputs: {direction: p1}
        """
    )
    assert e == (
        "t.yaml:9:29: key '/p1' has type 'Vector2' here (input 'direction' of Aim) "
        "but type 'Pose' at line 7 (output 'pose' of Go)"
    )


def test_any_typed_ports_share_keys_freely():
    t = load(
        """
        root:
          sequence:
            memory: true
            children:
              - {behaviour: Go, params: {target: [0, 0]}, outputs: {pose: k}}
              - {behaviour: CheckBlackboard, params: {op: exists}, inputs: {key: k}}
        """
    )
    assert t.keys == {"/k": "Pose"}


def test_wrong_port_section_and_unknown_port():
    errs = errors(
        """
        root:
          sequence:
            memory: true
            children:
              - {behaviour: Go, params: {target: [0, 0]}, inputs: {pose: a}}
              - {behaviour: Aim, inputs: {directon: b}}
        """
    )
    assert errs == [
        "t.yaml:5:60: 'pose' is one of Go's outputs, not its inputs",
        "t.yaml:6:35: Aim has no input port 'directon'; did you mean 'direction'? (inputs: direction)",
    ]


def test_bad_blackboard_key():
    (e,) = errors("root: {behaviour: SetBlackboard, outputs: {key: 'a.b'}}\n")
    assert e.startswith("t.yaml:1:49: SetBlackboard output 'key': expected a blackboard key")


def test_include_not_found(tree_file):
    p = tree_file(
        """
        root:
          subtree: {file: locallize.yaml}
        """
    )
    tree_file("tree: localize\nroot: {behaviour: Succeed}\n", "localize.yaml")
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree(p, registry=REG)
    (e,) = ei.value.errors
    assert e.location.line == 2 and e.location.col == 19
    assert "included file 'locallize.yaml' not found" in e.message
    assert e.message.endswith("did you mean 'localize.yaml'?")


def test_a_shipped_subtree_is_found_from_any_folder(tree_file):
    # A tree in the user's own folder reuses the paper's localization as shipped.
    p = tree_file(
        """
        tree: mine
        root:
          subtree:
            file: localize.yaml
            name: Localize
            remap: {footprint: footprint, min_z: min_z, center: center}
        """,
        "work/mine.yaml",
    )
    tree = load_tree(p)
    types = {n.type_name for n in tree.nodes}
    assert {"ScanAlongLine", "OrthogonalResult", "EstimateCenter"} <= types  # the steps


def test_a_local_file_wins_over_a_shipped_one(tree_file):
    tree_file("tree: localize\nroot: {behaviour: Succeed}\n", "localize.yaml")
    p = tree_file("root:\n  subtree: {file: localize.yaml}\n")
    tree = load_tree(p, registry=REG)
    assert [n.type_name for n in tree.nodes if n.type_name == "Succeed"] == ["Succeed"]


def test_an_include_found_nowhere_says_where_it_looked(tree_file):
    p = tree_file("root:\n  subtree: {file: localise.yaml}\n")
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree(p)
    (e,) = ei.value.errors
    assert "not found" in e.message and "among the bundled trees" in e.message
    assert e.message.endswith("did you mean 'localize.yaml'?")


def test_include_cycle_names_the_chain(tree_file):
    a = tree_file("root:\n  subtree: {file: b.yaml}\n", "a.yaml")
    tree_file(
        "root:\n  sequence:\n    memory: true\n    children:\n      - subtree: {file: a.yaml}\n",
        "b.yaml",
    )
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree(a, registry=REG)
    (e,) = ei.value.errors
    assert e.message == "include cycle: a.yaml -> b.yaml -> a.yaml"
    assert e.location.path.endswith("b.yaml") and (e.location.line, e.location.col) == (5, 25)


def test_duplicate_node_names():
    (e,) = errors(
        """
        root:
          sequence:
            memory: true
            children:
              - {behaviour: Succeed, name: Step}
              - {behaviour: Wait}
              - {behaviour: Succeed, name: Step}
        """
    )
    assert e == "t.yaml:7:36: duplicate node name 'Step' among siblings (also at line 5)"


def test_unnamed_nodes_get_free_suffixes():
    t = load(
        """
        root:
          sequence:
            memory: true
            children:
              - {behaviour: Wait}
              - {behaviour: Wait, name: Wait_2}
              - {behaviour: Wait}
        """
    )
    assert [c.name for c in t.root.children] == ["Wait", "Wait_2", "Wait_3"]


def test_every_error_of_a_file_in_one_pass():
    errs = errors(
        """
        tre: x
        root:
          sequence:
            children:
              - behaviour: Wiat
              - behaviour: Wait
                params: {duration: "${pase}"}
              - selecter: {memory: true, children: []}
        params: {pause: 1.0}
        """
    )
    assert errs == [
        "t.yaml:1:1: unknown top-level key 'tre'; did you mean 'tree'? (allowed: tree, description, goal, steps_of, params, root)",
        "t.yaml:3:3: sequence needs 'memory: true|false' (true: resume at the running child on the next tick; "
        "false: re-evaluate from the first child every tick)",
        "t.yaml:5:20: unknown behaviour 'Wiat'; did you mean 'Wait'?",
        "t.yaml:7:28: unknown param '${pase}'; did you mean 'pause'?",
        "t.yaml:8:9: unknown node kind 'selecter'; did you mean 'selector'?",
    ]


def test_object_constructing_tags_are_refused():
    (e,) = errors("root: !!python/object/apply:os.system ['echo pwned']\n")
    assert (
        e
        == "t.yaml:1:7: tag '!!python/object/apply:os.system' is not allowed in tree files (plain YAML only)"
    )
    (e,) = errors("root: !custom {behaviour: Succeed}\n")
    assert "tag '!custom' is not allowed" in e


def test_duplicate_yaml_keys_and_empty_file():
    (e,) = errors("root: {behaviour: Succeed}\nroot: {behaviour: Fail}\n")
    assert e == "t.yaml:2:1: duplicate key 'root' (first at line 1)"
    assert errors("") == ["t.yaml:1:1: empty tree file (expected 'tree', 'params' and 'root')"]
    assert errors("tree: x\n") == ["t.yaml:1:1: missing 'root' (the tree's top node)"]


def test_set_errors_name_the_argument():
    errs = errors(OK, overrides={"pause": "soon", "lable": "x"})
    assert errs == [
        "--set pause: param 'pause' (float): expected a number, got 'soon'",
        "--set lable: unknown param 'lable'; did you mean 'label'? (tree params: label, pause)",
    ]


def test_composite_and_decorator_arguments_are_checked():
    errs = errors(
        """
        root:
          sequence:
            memory: true
            children:
              - retry: {num_failures: 0, child: {behaviour: Succeed}}
              - timeout: {duration: 2, children: [{behaviour: Succeed}]}
              - parallel:
                  policy: selected
                  selected: [A, C]
                  children: [{behaviour: Succeed, name: A}, {behaviour: Succeed, name: B}]
              - inverter: {child: [{behaviour: Succeed}]}
              - repeat: {num_sucess: 2, child: {behaviour: Succeed}}
        """
    )
    assert errs == [
        "t.yaml:5:31: retry 'num_failures': must be at least 1 (got 0)",
        "t.yaml:6:32: unknown argument 'children' of timeout; 'timeout' takes 'child' "
        "(arguments: name, duration, child)",
        "t.yaml:6:9: timeout needs 'child:' (one node)",
        "t.yaml:9:21: parallel 'selected': no child named 'C' (children: A, B)",
        "t.yaml:11:27: inverter 'child' takes one node (wrap several in a sequence), got a list",
        "t.yaml:12:18: unknown argument 'num_sucess' of repeat; did you mean 'num_success'? "
        "(arguments: name, num_success, within_tick, child)",
        "t.yaml:12:9: repeat needs 'num_success: int' (successes to reach, -1 for forever)",
    ]


def test_every_decorator_kind_builds():
    from bt_blind.treefile.kinds import DECORATORS

    extra = {
        "retry": "num_failures: 2",
        "repeat": "num_success: 2",
        "timeout": "duration: 1.0",
        "eternal_guard": "key: flag",
        "condition": "status: success",
        "status_to_blackboard": "key: st",
        "for_each": "source_key: items, target_key: item",
    }
    children = "\n".join(
        f"      - {k}: {{{extra.get(k, '')}{', ' if k in extra else ''}child: {{behaviour: Succeed}}}}"
        for k in DECORATORS
    )
    t = load(f"root:\n  parallel:\n    policy: all\n    children:\n{children}\n")
    assert len(t.root.children) == len(DECORATORS)
    assert t.keys["/st"] == "Status"


def test_unknown_bundled_name():
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree("examples/helo")
    assert str(ei.value) == (
        "examples/helo: no tree file 'examples/helo' and no bundled tree of that name; "
        "did you mean 'examples/hello'?"
    )


# --------------------------------------------------------------------------- subtrees

SUB = """\
tree: counter
params:
  start: 0
  label: {type: str}
root:
  sequence:
    memory: true
    children:
      - behaviour: SetBlackboard
        name: Init
        params: {value: "${start}"}
        outputs: {key: count}
      - behaviour: SetBlackboard
        name: Tag
        params: {value: "${label}"}
        outputs: {key: result}
"""


def test_two_instances_of_a_subtree_get_their_own_namespaces(tree_file, null_rig):
    tree_file(SUB, "sub/counter.yaml")
    main = tree_file(
        """
        tree: main
        root:
          sequence:
            memory: true
            children:
              - subtree: {file: sub/counter.yaml, name: Left, params: {start: 1, label: l}}
              - subtree:
                  file: sub/counter.yaml
                  name: Right
                  params: {start: 2, label: r}
                  remap: {result: /shared_result}
        """,
        "main.yaml",
    )
    t = load_tree(main, registry=REG)
    assert [n.path for n in t.nodes] == [
        "main",
        "main/Left",
        "main/Left/Init",
        "main/Left/Tag",
        "main/Right",
        "main/Right/Init",
        "main/Right/Tag",
    ]
    assert set(t.keys) == {"/Left/count", "/Left/result", "/Right/count", "/shared_result"}
    assert t.nodes[1].subtree.endswith("counter.yaml") and t.nodes[1].namespace == "/Left/"
    assert len(t.includes) == 1
    assert Runner(t, null_rig).run().status == "SUCCESS"
    bb = py_trees.blackboard.Blackboard
    assert bb.get("/Left/count") == 1 and bb.get("/Right/count") == 2
    assert bb.get("/Left/result") == "l" and bb.get("/shared_result") == "r"


def test_subtree_param_and_remap_errors(tree_file):
    tree_file(SUB, "counter.yaml")
    main = tree_file(
        """
        root:
          sequence:
            memory: true
            children:
              - subtree: {file: counter.yaml, name: A, params: {strat: 1, label: x}}
              - subtree: {file: counter.yaml, name: B, params: {start: one}}
              - subtree: {file: counter.yaml, name: C, params: {label: c}, remap: {cont: x}}
              - subtree: {file: counter.yaml, name: A, params: {label: y}}
        """,
        "main.yaml",
    )
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree(main, registry=REG)
    msgs = [(e.location.line, e.location.col, e.message) for e in ei.value.errors]
    assert msgs == [
        (
            5,
            57,
            "the subtree has no param 'strat'; did you mean 'start'? (its params: label, start)",
        ),
        (6, 64, "subtree param 'start': expected an integer, got str 'one'"),
        (6, 9, "the subtree needs param 'label' (str): give it under 'params:'"),
        (
            7,
            76,
            "remap 'cont': the subtree uses no key 'cont'; did you mean 'count'? (its keys: count, result)",
        ),
        (
            8,
            45,
            "blackboard namespace '/A/' is already used by the subtree at line 5; "
            "give each instance its own 'name' (or 'namespace')",
        ),
    ]


def test_nested_subtree_remaps_chain_outwards(tree_file):
    tree_file(
        "root: {behaviour: SetBlackboard, params: {value: 1}, outputs: {key: out}}\n", "inner.yaml"
    )
    tree_file("root:\n  subtree: {file: inner.yaml, name: In, remap: {out: mid}}\n", "mid.yaml")
    main = tree_file(
        "root:\n  subtree: {file: mid.yaml, name: Mid, remap: {mid: /top}}\n", "main.yaml"
    )
    t = load_tree(main, registry=REG)
    assert t.keys == {"/top": "any"}
    assert t.nodes[0].path == "Mid" and t.nodes[-1].path == "Mid"  # one behaviour, renamed twice
