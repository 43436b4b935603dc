"""Shape fitting from simulated probe contacts (behaviours.shape_fit): pure numpy, fast."""

import math

import numpy as np
import pytest

from behaviours import grasp_plan as gp
from behaviours import shape_fit as sf
from behaviours.free_space import FreeSpace
from behaviours.probe_plan import converging_lines


def _probe(shape, start, end, half=0.03, noise=0.0, rng=None):
    """Run one ideal probe against a known shape (the test's ground truth)."""
    d = sf._u(np.asarray(end) - np.asarray(start))
    length = float(np.linalg.norm(np.asarray(end) - np.asarray(start)))
    s = sf.predict_stop(shape, start, d, half, half)
    if s == math.inf or s > length:
        return sf.ProbeRecord(tuple(start), tuple(d), tuple(np.asarray(end, float)), False)
    s = max(s, 0.0) + (rng.normal(0, noise) if rng is not None else 0.0)
    stop = np.asarray(start, float) + d * s
    return sf.ProbeRecord(tuple(start), tuple(d), tuple(stop), True)


def _probes(shape, guess, dirs=(0, 45, 90, 135, 180, 225, 270, 315), **kw):
    return [_probe(shape, s, e, **kw) for s, e in converging_lines(guess, dirs, standoff=0.15)]


def _yaw_err(a, b):
    """Rectangle yaw difference modulo 180 degrees (deg)."""
    d = (math.degrees(a - b) + 90.0) % 180.0 - 90.0
    return abs(d)


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, 45.0, -45.0, 90.0])
@pytest.mark.parametrize("dims", [(0.105, 0.08), (0.102, 0.05), (0.093, 0.053)])
def test_rectangle_recovered(yaw_deg, dims):
    true = sf.Shape("rect", (0.02, 0.61), math.radians(yaw_deg), *dims)
    fit = sf.fit_shape(_probes(true, (0.0, 0.6)))
    assert fit is not None and fit.shape.kind == "rect"
    assert np.linalg.norm(fit.shape.c - true.c) < 0.006
    assert abs(fit.shape.length - dims[0]) < 0.01
    assert abs(fit.shape.width - dims[1]) < 0.01
    assert _yaw_err(fit.shape.yaw, true.yaw) < 6.0


def test_square_block_at_45_degrees_is_a_rectangle_with_the_right_yaw():
    true = sf.Shape("rect", (0.0, 0.6), math.radians(45), 0.085, 0.085)
    fit = sf.fit_shape(_probes(true, (0.01, 0.59)))
    assert fit.shape.kind == "rect"
    # A square's yaw is defined modulo 90 degrees.
    err = abs((math.degrees(fit.shape.yaw) - 45.0 + 45.0) % 90.0 - 45.0)
    assert err < 5.0
    assert abs(fit.shape.width - 0.085) < 0.01


def test_circle_recovered_and_preferred():
    true = sf.Shape("circle", (-0.01, 0.62), 0.0, 0.102, 0.102)
    fit = sf.fit_shape(_probes(true, (0.0, 0.6)))
    assert fit.shape.kind == "circle"
    assert np.linalg.norm(fit.shape.c - true.c) < 0.004
    assert abs(fit.shape.length - 0.102) < 0.006


def test_noisy_contacts_still_give_a_usable_centre():
    rng = np.random.default_rng(3)
    true = sf.Shape("rect", (0.0, 0.6), math.radians(-30), 0.102, 0.05)
    fit = sf.fit_shape(_probes(true, (0.02, 0.58), noise=0.003, rng=rng))
    assert np.linalg.norm(fit.shape.c - true.c) < 0.012
    assert _yaw_err(fit.shape.yaw, true.yaw) < 12.0


def test_too_few_contacts_give_none():
    true = sf.Shape("circle", (0.0, 0.6), 0.0, 0.1, 0.1)
    probes = _probes(true, (0.0, 0.6), dirs=(0, 90))
    assert sf.fit_shape(probes) is None


def test_predict_stop_band_and_miss():
    box = sf.Shape("rect", (0.0, 0.0), 0.0, 0.10, 0.10)
    # Straight at the face: the probe's front (0.03 ahead) meets x = -0.05.
    assert sf.predict_stop(box, (-0.3, 0.0), (1, 0)) == pytest.approx(0.3 - 0.05 - 0.03)
    # Band beside the box: no contact.
    assert sf.predict_stop(box, (-0.3, 0.2), (1, 0)) == math.inf
    circ = sf.Shape("circle", (0.0, 0.0), 0.0, 0.10, 0.10)
    assert sf.predict_stop(circ, (-0.3, 0.0), (1, 0)) == pytest.approx(0.22)
    # Off-centre by more than the band: the band's edge meets the circle later.
    s = sf.predict_stop(circ, (-0.3, 0.06), (1, 0))
    assert s == pytest.approx(0.3 - math.sqrt(0.05**2 - 0.03**2) - 0.03)


def test_miss_probes_constrain_the_fit():
    true = sf.Shape("rect", (0.0, 0.6), 0.0, 0.10, 0.06)
    probes = _probes(true, (0.0, 0.6), dirs=(0, 90, 180, 270))
    # A probe passing just above the box's top side found nothing.
    probes.append(_probe(true, (-0.2, 0.665), (0.2, 0.665)))
    assert not probes[-1].hit
    fit = sf.fit_rectangle(probes)
    assert fit.misses == 1
    assert fit.shape.c[1] + fit.shape.extent_along((0, 1)) < 0.665 - 0.03 + 0.005


def test_free_space_carve_and_cover():
    fs = FreeSpace(resolution=0.01)
    fs.carve(sf.rect_polygon((0.0, 0.5), 0.0, 0.2, 0.2))
    fs.carve_band((0.1, 0.4), (0.3, 0.4), 0.03)
    assert fs.contains((0.05, 0.55))
    assert fs.contains((0.25, 0.41))
    assert not fs.contains((0.25, 0.5))
    assert fs.covers(sf.rect_polygon((0.0, 0.5), 0.0, 0.1, 0.1))
    assert not fs.covers(sf.rect_polygon((0.1, 0.5), 0.0, 0.1, 0.1))


def test_grasp_candidates_close_across_the_narrow_side_and_stay_radial():
    bleach = sf.Shape("rect", (0.0, 0.6), 0.0, 0.102, 0.05)  # long axis along x
    cands = gp.grasp_candidates(bleach, max_off_radial_deg=75.0)
    best = cands[0]
    # Approach along +y (radial from the base at the origin) closes across x (the 10.2 cm side)
    # or along x closes across the 5 cm side; the narrow side wins unless tangential.
    assert best.across == pytest.approx(0.102, abs=1e-6) or best.across == pytest.approx(0.05)
    for c in cands:
        d = np.asarray(c.approach)
        off = math.degrees(math.acos(np.clip(d @ np.array([0, 1.0]), -1, 1)))
        assert off <= 75.0 + 12.0 + 1e-6
        assert c.clearance >= 0.01
    # Rotated 45 degrees: the best approach is along one of the faces' normals.
    block = sf.Shape("rect", (0.0, 0.6), math.radians(45), 0.085, 0.085)
    b = gp.grasp_candidates(block, max_off_radial_deg=75.0)[0]
    assert b.across == pytest.approx(0.085, abs=1e-6)
    ang = math.degrees(math.atan2(b.approach[1], b.approach[0]))
    assert min(abs(ang - 45), abs(ang - 135)) < 1e-6


def test_grasp_candidates_drop_what_does_not_fit():
    wide = sf.Shape("rect", (0.0, 0.6), 0.0, 0.20, 0.145)
    assert gp.grasp_candidates(wide) == []


def test_circle_candidates_start_radial_without_the_reach_term():
    can = sf.Shape("circle", (0.3, 0.6), 0.0, 0.102, 0.102)
    c = gp.grasp_candidates(can, reach_weight=0.0)[0]
    r = np.array([0.3, 0.6]) / np.linalg.norm([0.3, 0.6])
    assert np.asarray(c.approach) @ r == pytest.approx(1.0)
    # With it, the approach turned left of radial ranks first.
    c2 = gp.grasp_candidates(can)[0]
    a = np.asarray(c2.approach)
    assert float(r[0] * a[1] - r[1] * a[0]) > 0
    # The object's centre sits behind the fingertips, its far side short of the bridges.
    assert 0.02 <= c.depth and c.depth + 0.051 <= 0.08
