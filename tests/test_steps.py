"""Behaviours made of steps: a tree names TryGraspLattice, the loader puts its steps there.

The steps file's params are the behaviour's (defaults from its parameter class),
its keys the behaviour's ports; mistakes are reported where the tree wrote them.
The lattice's pure planner and its skip rule are checked on their own.
"""

from __future__ import annotations

import textwrap

import numpy as np
import py_trees
import pytest
from pipeline_fakes import Cyl, FakeRig, bb, bb_set, run_behaviour, steps_of
from py_trees.common import Status

from behaviours import geometry as geo
from behaviours.grasp import TryGraspLattice, TryGraspLatticeParams
from behaviours.lattice_grasp import LatticeGrasp, next_lattice_pose
from behaviours.motion import orientation_quat
from behaviours.scan_line import ScanHeightParams, scan_heights
from bt_blind.errors import TreeLoadErrors
from bt_blind.loader import load_tree, load_tree_text
from bt_blind.registry import Registry
from hardware.interfaces import Footprint, Pose


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def _errors(text: str) -> list[str]:
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree_text(textwrap.dedent(text).lstrip("\n"), "t.yaml")
    return [str(e) for e in ei.value.errors]


def test_the_paper_tree_shows_the_steps_of_its_grasp_lattice() -> None:
    tree = load_tree("clear_table")
    grasp = tree.node("clear_table/Sweep/EachStep/Step/IfContact/HandleContact/GraspAndBin/Grasp")
    assert grasp.kind == "sequence" and "the steps of TryGraspLattice" in grasp.subtree
    below = [n.type_name for n in tree.nodes if n.path.startswith(grasp.path + "/")]
    for step in ("PlanGraspLattice", "NextLatticePose", "ToPreGrasp", "ApproachGrasp"):
        assert step in below
    assert below.count("LatticeJaws") == 2
    # The params the including tree gave reach the steps that use them; the others keep
    # the parameter class's defaults.
    nxt = next(n for n in tree.nodes if n.type_name == "NextLatticePose")
    assert nxt.params["max_attempts"] == 8
    approach = next(n for n in tree.nodes if n.type_name == "ApproachGrasp")
    assert approach.params["speed"] == 0.08
    lift = next(n for n in tree.nodes if n.type_name == "LiftGrasp")
    assert lift.params["lift"] == TryGraspLatticeParams().lift
    # Its state lives in the node's namespace; its ports on the keys the tree gave.
    plan = next(n for n in tree.nodes if n.type_name == "PlanGraspLattice")
    assert plan.ports["lattice"] == "/GraspAndBin/Grasp/lattice"
    assert plan.ports["center"] == "/center"
    result = next(n for n in tree.nodes if n.type_name == "GraspLatticeResult")
    assert result.ports["grasp_attempts"] == "/GraspAndBin/grasp_attempts"


def test_a_steps_file_loads_on_its_own_with_the_behaviours_defaults() -> None:
    tree = load_tree("steps/try_grasp_lattice", overrides={"max_attempts": "3"})
    assert tree.params["max_attempts"] == 3
    assert tree.params["tcp_depth"] == TryGraspLatticeParams().tcp_depth
    nxt = next(n for n in tree.nodes if n.type_name == "NextLatticePose")
    assert nxt.params["max_attempts"] == 3


def test_a_behaviour_made_of_steps_is_checked_like_any_other() -> None:
    errs = _errors(
        """
        tree: t
        root:
          behaviour: TryGraspLattice
          params: {max_atempts: 3, lift: fast}
          outputs: {grasp_pos: p}
        """
    )
    assert any(
        "t.yaml:4:" in e and "unknown param 'max_atempts'" in e and "max_attempts" in e
        for e in errs
    ), errs
    assert any("t.yaml:4:" in e and "'lift'" in e for e in errs), errs
    assert any("t.yaml:5:" in e and "no output port 'grasp_pos'" in e for e in errs), errs


def test_two_lattices_in_one_scope_keep_their_state_apart() -> None:
    text = """
        tree: t
        root:
          selector:
            memory: true
            children:
              - behaviour: TryGraspLattice
              - sequence:
                  memory: true
                  children:
                    - behaviour: TryGraspLattice
                      name: grasp it, again
        """
    tree = load_tree_text(textwrap.dedent(text).lstrip("\n"), "t.yaml")
    plans = [n for n in tree.nodes if n.type_name == "PlanGraspLattice"]
    assert [n.ports["lattice"] for n in plans] == [
        "/TryGraspLattice/lattice",
        "/grasp_it__again/lattice",
    ]
    # Both write their outputs where the tree said (here: the ports' own keys).
    assert {n.ports["center"] for n in plans} == {"/center"}
    same = load_tree_text(
        "tree: t\nroot:\n  sequence:\n    memory: true\n    children:\n"
        "      - {behaviour: TryGraspLattice}\n      - {behaviour: TryGraspLattice}\n",
        "t.yaml",
    )
    plans = [n for n in same.nodes if n.type_name == "PlanGraspLattice"]
    assert [n.ports["lattice"] for n in plans] == [
        "/TryGraspLattice/lattice",
        "/TryGraspLattice_2/lattice",
    ]


def test_a_steps_file_takes_no_params_and_names_a_behaviour_made_of_steps(tmp_path) -> None:
    bad = tmp_path / "mine.yaml"
    bad.write_text(
        "tree: mine\nsteps_of: TryGraspLattice\nparams: {x: 1}\nroot:\n  behaviour: Succeed\n"
    )
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree(bad)
    assert any("mine.yaml:3:1" in str(e) and "remove 'params:'" in str(e) for e in ei.value.errors)
    bad.write_text("tree: mine\nsteps_of: EstimateCenter\nroot:\n  behaviour: Succeed\n")
    with pytest.raises(TreeLoadErrors) as ei:
        load_tree(bad)
    (err,) = ei.value.errors
    assert "mine.yaml:2:" in str(err) and "not one made of steps" in str(err)


def test_the_registry_lists_it_with_its_steps_file() -> None:
    info = Registry.default().describe("TryGraspLattice")
    assert info["steps"] == "trees/steps/try_grasp_lattice.yaml"
    assert set(info["inputs"]) == {"center", "approach", "grasp_z"}
    assert TryGraspLattice.STEPS == "steps/try_grasp_lattice"


# ------------------------------------------------------------------ the lattice's steps


def _probe_rig(objects) -> FakeRig:
    rig = FakeRig(objects=objects)
    q = tuple(float(v) for v in orientation_quat("down"))
    rig.arm.pose = Pose((-0.1, 0.65, 0.12), q)
    return rig


def _inputs(center=(0.0, 0.6)) -> None:
    bb_set("/center", np.array(center))
    bb_set("/approach", np.array([1.0, 0.0]))
    bb_set("/grasp_z", 0.08)


def test_a_pose_refused_on_the_way_is_skipped_and_the_next_starts_with_a_rise() -> None:
    can = Cyl(0.0, 0.6)
    rig = _probe_rig([can])
    _inputs()
    move = rig.arm.move_linear
    lines: list[float] = []

    def refuse_the_first_line_over_the_pre_grasp(target, speed, accel):
        lines.append(float(target.xyz[2]))
        cmd = move(target, speed, accel)
        if len(lines) == 2:  # rise, then the line over the first pre-grasp
            rig.arm.target, rig.arm.error = None, "refused by the safety layer: a singularity"
        return cmd

    rig.arm.move_linear = refuse_the_first_line_over_the_pre_grasp
    st, events = run_behaviour(steps_of("TryGraspLattice"), rig)
    assert st == Status.SUCCESS and can.held
    attempts = events.of_kind("grasp_attempt")
    assert [e.data["index"] for e in attempts] == [0, 1]
    assert [e.message.split(" (")[0] for e in attempts] == ["grasp attempt 1"] * 2
    assert bb("/grasp_attempts") == 1  # the refused pose does not count
    # The second pose starts again from high up: rise and over before the way down.
    high = max(lines)
    assert lines[2] == pytest.approx(high) and lines[3] == pytest.approx(high)
    (note,) = [e for e in events.of_kind("info") if "grasp attempt 1" in e.message]
    assert "singularity" in note.message


def test_an_empty_grasp_backs_out_along_the_approach_before_the_next_pose() -> None:
    rig = _probe_rig([])
    _inputs()
    st, events = run_behaviour(steps_of("TryGraspLattice", max_attempts=2), rig)
    assert st == Status.FAILURE
    results = events.of_kind("grasp_result")
    assert [e.message for e in results] == ["empty grasp", "empty grasp"]
    assert "empty grasp after 2 attempts" in events.of_kind("failure")[-1].message
    assert bb("/grasp_attempts") == 2 and bb("/grasp_pose") is None


def _state(n: int = 45) -> LatticeGrasp:
    lattice = geo.grasp_lattice()[:n]
    return LatticeGrasp(np.array([0.0, 0.6]), np.array([1.0, 0.0]), 0.08, lattice)


def test_the_next_pose_skips_what_the_arm_cannot_take_and_stops_at_max_attempts() -> None:
    s = _state()
    pose, index, skipped = next_lattice_pose(s, 8, 0.08, 0.14, 0.0, lambda p: True, lambda p: p)
    assert (pose.index, index, skipped) == (0, 0, 0)
    # The TCP 8 cm past the centre along the approach, the pre-grasp 14 cm before it.
    assert pose.grasp.xyz[:2] == pytest.approx([0.08, 0.6])
    assert pose.pre.xyz[:2] == pytest.approx([-0.06, 0.6])
    # Every pose with its pre-grasp left of x = 0 refused: skipped, counted as such.
    left = lambda p: float(p.xyz[0]) >= -0.05  # noqa: E731
    pose, index, skipped = next_lattice_pose(s, 8, 0.08, 0.14, 0.0, left, lambda p: p)
    assert pose is not None and skipped == pose.index >= 1
    # Seven attempts made, none skipped: the eighth is the last one allowed.
    s.index, s.skipped = 6, 0
    pose, index, skipped = next_lattice_pose(s, 8, 0.08, 0.14, 0.0, lambda p: True, lambda p: p)
    assert pose.index == 7
    s.index = 7
    pose, index, skipped = next_lattice_pose(s, 8, 0.08, 0.14, 0.0, lambda p: True, lambda p: p)
    assert pose is None and index == 8
    # The lattice spent.
    s = _state(3)
    s.index = 2
    assert next_lattice_pose(s, 8, 0.08, 0.14, 0.0, lambda p: True, lambda p: p)[0] is None


def test_the_wrist_rule_skips_approaches_across_the_radial_direction() -> None:
    # At (0, 0.6) an approach along +x is perpendicular to the radial (+y): with a
    # 15 degree margin the first pose taken is turned 30 degrees.
    s = _state()
    pose, _, skipped = next_lattice_pose(s, 8, 0.08, 0.14, 15.0, lambda p: True, lambda p: p)
    assert skipped >= 1 and abs(np.degrees(pose.offset.yaw)) == pytest.approx(30.0)


# ------------------------------------------------------------------ the scans' steps


def _scan_footprint() -> Footprint:
    r = geo.Rect(-0.12, 0.12, 0.45, 0.75)
    return Footprint("forearm_1", r.corners(), 0.14)


def test_a_line_whose_descent_lands_on_the_object_restarts_further_back() -> None:
    fp = _scan_footprint()
    first = geo.scan_lines(geo.Rect.from_corners(fp.corners), 0.1, start_margin=0.04)[0]
    # An object right under the first line's start: the descent lands on its top.
    can = Cyl(float(first.s[0]), float(first.s[1]), r=0.05, h=0.14)
    rig = FakeRig(objects=[can])
    bb_set("/footprint", fp)
    st, events = run_behaviour(steps_of("LinearScanFT", spacing=0.1), rig)
    assert st == Status.SUCCESS
    scans = events.of_kind("scan")
    assert len(scans) == 1  # the landing is no scan; the restarted line met the can
    (contact,) = events.of_kind("ft_contact")
    assert "scan line 1" in contact.message
    # The restart began 8 cm (landing_backoff) further back along the line.
    start = np.array(scans[0].data["start"][:2])
    assert start == pytest.approx(first.s - first.direction * 0.08, abs=1e-3)
    assert bb("/p1")[1] > can.y + can.r  # on the can's rear side
    progress = bb("/scan_state")
    assert progress.backoffs == 1 and progress.next == 1 and progress.skipped == []


def test_a_line_that_keeps_landing_is_skipped_and_said() -> None:
    fp = _scan_footprint()
    lines = geo.scan_lines(geo.Rect.from_corners(fp.corners), 0.1, start_margin=0.04)
    # A long flat object under the first line's start and every restart (2 of them).
    tall = [
        Cyl(float(lines[0].s[0]), float(lines[0].s[1]) + k * 0.08, r=0.05, h=0.3) for k in range(3)
    ]
    rig = FakeRig(objects=tall)
    bb_set("/footprint", fp)
    st, events = run_behaviour(steps_of("LinearScanFT", spacing=0.1), rig)
    assert st == Status.FAILURE
    (failure,) = events.of_kind("failure")
    assert "line 1 landed on something" in failure.message
    assert f"{len(lines)} scan lines" in failure.message


def test_scan_heights_follow_alg1_with_the_cap_and_the_floor() -> None:
    p = ScanHeightParams()
    probe, transit = scan_heights(p, 0.0, 0.14, 0.25)
    assert probe == pytest.approx(0.06)  # capped 6 cm above the table, not 0.14 - 0.02
    assert transit == pytest.approx(0.28)  # above the pad's highest point
    probe, _ = scan_heights(ScanHeightParams(max_probe_height=None), 0.0, 0.14)
    assert probe == pytest.approx(0.12)  # Alg. 1: probe_drop below the pad's lowest point
    probe, transit = scan_heights(ScanHeightParams(max_probe_height=None), 0.0, 0.03)
    assert probe == pytest.approx(0.02)  # never nearer the table than min_clearance
    assert transit == pytest.approx(0.09)


def test_every_behaviour_made_of_steps_loads_and_its_steps_use_all_its_ports() -> None:
    from bt_blind.behaviour import StepTree

    reg = Registry.default()
    made = [n for n in reg.names() if issubclass(reg.get(n), StepTree)]
    assert {"TryGraspLattice", "LinearScanFT", "OrthogonalProbe", "DropInBin"} <= set(made)
    for name in made:
        cls = reg.get(name)
        tree = load_tree(cls.STEPS)
        assert set(tree.params) == set(reg.params(name)), name
        keys = {k for n in tree.nodes for k in n.ports.values()}
        for port in {**cls.INPUTS, **cls.OUTPUTS}:
            assert f"/{port}" in keys, (name, port)
