"""The plus strategy's planners on their own: probe lines, the trimmed fit, grasp ranking,
the jaw-width verdict, outline corrections and the drop spot's turns (no rig, no tree)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from behaviours import basket
from behaviours import grasp_plan as gp
from behaviours import probe_plan as pp
from behaviours import shape_fit as sf
from behaviours.free_space import FreeSpace
from behaviours.geometry import Rect
from hardware.interfaces import Workspace

GEOMETRY = pp.ProbeGeometry(0.03, 0.105)
TRIM = {"refine_rms": 0.006, "max_length": 0.2, "max_dropped": 4, "cluster_radius": 0.14}


def _record(shape: sf.Shape, start, direction) -> sf.ProbeRecord:
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    s = sf.predict_stop(shape, start, d, GEOMETRY.half_width, GEOMETRY.half_depth)
    stop = np.asarray(start, dtype=float) + d * s
    return sf.ProbeRecord(tuple(map(float, start)), tuple(map(float, d)), tuple(stop), True)


def test_search_lines_cover_the_footprint_centre_first_and_skip_known_free_strips() -> None:
    rect = Rect(-0.15, 0.15, 0.5, 0.7)
    free = FreeSpace()
    lines, notes = pp.search_lines(rect, 0.25, 0.105, 0.03, 0.14, free)
    xs = [float(line.start[0]) for line in lines]
    assert (
        len(xs) == 3
        and xs[0] == pytest.approx(0.0)
        and sorted(xs) == pytest.approx([-0.105, 0.0, 0.105])
    )
    assert all(line.kind is pp.ProbeKind.SEARCH for line in lines)
    assert all(line.start[1] == pytest.approx(0.84) and line.end[1] < 0.5 for line in lines)
    assert notes == []
    free.carve_band(np.array([0.105, 0.9]), np.array([0.105, 0.3]), 0.06)
    lines, notes = pp.search_lines(rect, 0.25, 0.105, 0.03, 0.14, free)
    assert [float(line.start[0]) for line in lines] == pytest.approx([0.0, -0.105])
    assert notes == ["line x=0.105 skipped (known free)"]


def test_first_estimate_lies_behind_a_square_face_and_beside_a_side_graze() -> None:
    rec = sf.ProbeRecord((0.0, 0.8), (0.0, -1.0), (0.0, 0.75), True, (0.0, 1.0))
    assert pp.first_estimate(rec, False, GEOMETRY) == pytest.approx([0.0, 0.75 - 0.105 - 0.045])
    graze = sf.ProbeRecord((0.0, 0.8), (0.0, -1.0), (0.0, 0.75), True, (1.0, 0.0))
    c = pp.first_estimate(graze, True, GEOMETRY)
    assert c[0] == pytest.approx(-(0.03 + 0.045))  # beside the band, against the force


def test_contact_record_tells_a_side_graze_from_a_face() -> None:
    line = pp.QueuedLine(np.array([0.0, 0.8]), np.array([0.0, 0.4]), pp.ProbeKind.ROUND1)
    rec, side = pp.contact_record(line, np.array([0.0, 0.7]), np.array([0.0, 5.0]), 0.5)
    assert rec.hit and rec.normal == pytest.approx((0.0, 1.0)) and not side
    _, side = pp.contact_record(line, np.array([0.0, 0.7]), np.array([5.0, 0.5]), 0.5)
    assert side


def test_round_lines_converge_on_the_centre_from_each_direction() -> None:
    lines = pp.round_lines(
        np.array([0.0, 0.6]), math.pi / 2, [0.0, 180.0], pp.ProbeKind.ROUND2, 0.22, 0.07
    )
    assert len(lines) == 2 and all(line.kind is pp.ProbeKind.ROUND2 for line in lines)
    for line in lines:
        d = (line.end - line.start) / np.linalg.norm(line.end - line.start)
        to_centre = np.array([0.0, 0.6]) - line.start
        assert float(d @ to_centre) == pytest.approx(np.linalg.norm(to_centre), abs=1e-6)


def test_trimmed_fit_sets_a_neighbours_contacts_aside() -> None:
    box = sf.Shape("rect", (0.0, 0.6), 0.0, 0.08, 0.06)
    c = np.array([0.0, 0.6])
    recs = [_record(box, c - 0.3 * np.array(d), d) for d in ((0, -1), (1, 0), (-1, 0), (0, 1))]
    recs += [_record(box, c - 0.3 * np.array(d), d) for d in ((1, 1), (-1, 1), (1, -1))]
    good, notes = pp.trimmed_fit(recs, recs[0], GEOMETRY, **TRIM)
    assert good is not None and notes == []
    assert good.shape.length == pytest.approx(0.08, abs=0.01)
    # A neighbour 30 cm away stopped one more probe: it is set aside, the box stays.
    other = sf.Shape("circle", (0.3, 0.6), 0.0, 0.1, 0.1)
    recs2 = [
        *recs,
        _record(other, (0.6, 0.6), (-1.0, 0.0)),
        _record(other, (0.3, 0.9), (0.0, -1.0)),
    ]
    fit, notes = pp.trimmed_fit(recs2, recs[0], GEOMETRY, **TRIM)
    assert fit is not None and fit.shape.length < 0.2
    assert math.dist(fit.shape.c, (0.0, 0.6)) < 0.01
    assert any("neighbour set aside" in n or "dropped" in n for n in notes)


RANKING = gp.Ranking(max_opening=0.15)


def test_a_long_rectangle_is_grasped_from_above_first_jaws_across_its_width() -> None:
    lying = sf.Shape("rect", (0.0, 0.6), 0.0, 0.19, 0.06)
    tops = gp.top_candidates(lying, RANKING)
    assert len(tops) == 5 and all(c.kind is gp.GraspKind.TOP for c in tops)
    assert abs(tops[0].approach[0]) == pytest.approx(0.0, abs=1e-9)  # jaws across the length axis x
    standing = sf.Shape("rect", (0.0, 0.6), 0.0, 0.08, 0.06)
    assert gp.top_candidates(standing, RANKING) == []
    assert len(gp.top_candidates(standing, RANKING, lying=True)) == 5


def test_a_standing_object_drops_the_grasps_from_above_not_tried_yet() -> None:
    lying = sf.Shape("rect", (0.0, 0.6), 0.0, 0.19, 0.06)
    lateral = gp.grasp_candidates(lying, max_opening=0.15, min_clearance=0.012)
    cands = gp.top_candidates(lying, RANKING) + lateral
    s = gp.GraspSession(lying, 0.09, RANKING, list(cands), index=0)
    assert gp.without_top(s) == 4
    assert s.cands == [cands[0], *lateral]
    assert gp.without_top(s) == 0


def test_an_approach_through_the_basket_ranks_last() -> None:
    ws = Workspace()
    to_basket = gp.GraspCandidate((-1.0, 0.0), (0.3, 0.35), 0.06, 0.04, 1.0, "towards basket")
    away = gp.GraspCandidate((1.0, 0.0), (0.3, 0.35), 0.06, 0.04, 0.5, "away")
    ranked = gp.rank_by_free_space([to_basket, away], RANKING, FreeSpace(), ws)
    assert [c.label for c in ranked] == ["away", "towards basket"]


def test_jaw_verdict_lifts_a_fit_and_names_each_misfit() -> None:
    shape = sf.Shape("rect", (0.0, 0.6), 0.0, 0.10, 0.06)
    cand = gp.GraspCandidate((1.0, 0.0), (0.0, 0.6), 0.06, 0.045, 1.0, "along-long")
    kw = dict(max_opening=0.15, width_ratio=0.55, max_width_excess=0.03, other_side_tol=0.015)
    assert gp.jaw_verdict(cand, shape, 0.058, True, **kw).lift
    assert gp.jaw_verdict(cand, shape, 0.099, True, **kw).lift  # closed on the other side
    assert gp.jaw_verdict(cand, shape, 0.002, False, **kw).empty
    assert gp.jaw_verdict(cand, shape, 0.02, True, **kw).why == "jaws on an edge"
    assert gp.jaw_verdict(cand, shape, 0.13, True, **kw).diagonal


def test_outline_corrections_from_the_jaws() -> None:
    square = sf.Shape("rect", (0.0, 0.6), 0.0, 0.08, 0.075)
    turned = gp.turned_square(square)
    assert turned is not None and turned.yaw == pytest.approx(math.pi / 4)
    assert gp.turned_square(sf.Shape("rect", (0.0, 0.6), 0.0, 0.15, 0.05)) is None
    # Jaws across the width (approach along the long x axis) measured 4 cm, not 7.5.
    fixed = gp.measured_outline(square, (1.0, 0.0), 0.04)
    assert fixed is not None and (fixed.length, fixed.width) == pytest.approx((0.08, 0.04))
    # Across the length (approach along y): the x side is measured; the axes stay.
    fixed = gp.measured_outline(square, (0.0, 1.0), 0.12)
    assert (fixed.length, fixed.width, fixed.yaw) == pytest.approx((0.12, 0.075, 0.0))
    # The width measured longer than the length: the axes swap.
    fixed = gp.measured_outline(square, (1.0, 0.0), 0.12)
    assert (fixed.length, fixed.width, fixed.yaw) == pytest.approx((0.12, 0.08, math.pi / 2))
    assert gp.depth_along(sf.Shape("rect", (0, 0), 0.0, 0.1, 0.04), (0.0, 1.0)) == pytest.approx(
        0.04
    )


def test_replanned_keeps_the_tried_candidates_and_adds_the_new_outlines() -> None:
    shape = sf.Shape("rect", (0.0, 0.6), 0.0, 0.10, 0.06)
    cands = gp.grasp_candidates(shape, max_opening=0.15, min_clearance=0.012)
    s = gp.GraspSession(shape, 0.09, RANKING, cands, index=1)
    new = gp.replanned(s, sf.Shape("rect", (0.0, 0.6), 0.3, 0.10, 0.06), None, None)
    assert new[:2] == cands[:2]
    assert {c.label for c in new[2:]}.isdisjoint({c.label for c in cands[:2]})


def test_drop_turns_point_along_the_basket_axes_first() -> None:
    assert basket.drop_turns((1.0, 0.0), (0.65, 0.35), 0.0, 30.0) == [0.0]
    turns = basket.drop_turns((0.0, 1.0), (0.65, 0.35), 90.0, 30.0)
    assert turns[:3] == pytest.approx([-90.0, 0.0, 0.0])  # +x (further from the robot), then +y
    assert turns[3:] == pytest.approx([30.0, -30.0, 60.0, -60.0, 90.0, -90.0])


def test_choose_drop_takes_the_first_clear_turn_and_skips_unreachable_ones() -> None:
    gaps = {0.0: -0.01, 30.0: 0.02, -30.0: 0.05}

    def spot_for(approach):
        turn = round(math.degrees(math.atan2(approach[1], approach[0])))
        return np.array([0.65, 0.35]), gaps[turn]

    def reachable(turn, spot, approach):
        return True

    choice = basket.choose_drop([0.0, 30.0, -30.0], (1.0, 0.0), reachable, spot_for)
    assert choice.turn == 30.0 and choice.gap == pytest.approx(0.02)
    choice = basket.choose_drop([0.0, 30.0, -30.0], (1.0, 0.0), lambda t, s, a: t != 30.0, spot_for)
    assert choice.turn == -30.0
    choice = basket.choose_drop([30.0, 0.0], (1.0, 0.0), lambda t, s, a: False, spot_for)
    assert choice.turn == 0.0  # the grasp's own approach needs no check
    with pytest.raises(ValueError):
        basket.choose_drop([30.0], (1.0, 0.0), lambda t, s, a: False, spot_for)


def test_sessions_show_a_summary_on_the_blackboard() -> None:
    from bt_blind.viz.model import to_jsonable

    s = pp.ProbeSession(
        GEOMETRY, 0.05, 0.32, [pp.QueuedLine(np.zeros(2), np.ones(2), pp.ProbeKind.ROUND1)]
    )
    s.records.append(sf.ProbeRecord((0.0, 0.0), (1.0, 0.0), (0.1, 0.0), True))
    assert to_jsonable(s) == {
        "_type": "ProbeSession",
        "queued": ["round-1"],
        "probes": 1,
        "hits": 1,
        "notes": 0,
    }
    g = gp.GraspSession(sf.Shape("circle", (0.0, 0.6), 0.0, 0.1, 0.1), 0.09, RANKING, [])
    assert to_jsonable(g)["candidate"] is None and to_jsonable(g)["left"] == 0
