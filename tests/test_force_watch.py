"""Contact detection on a noisy wrist force (behaviours.force_watch), on generated readings."""

from __future__ import annotations

import numpy as np
import pytest

from behaviours.force_watch import (
    PooledNoise,
    PushCusum,
    RestForce,
    RestNoise,
    ScanTare,
    paced_speed,
    rest_count,
)


def test_rest_noise_measures_the_tare_and_spread_with_a_floor() -> None:
    rng = np.random.default_rng(1)
    rest = RestNoise()
    for fx, fy in rng.normal([1.5, -0.5], 1.2, size=(400, 2)):
        rest.add(fx, fy)
    assert rest.mean() == pytest.approx([1.5, -0.5], abs=0.2)
    assert rest.sigma() == pytest.approx(1.2, rel=0.1)
    quiet = RestNoise()
    quiet.add(0.0, 0.0)
    quiet.add(0.01, 0.0)
    assert quiet.sigma() == quiet.min_sigma  # a handful of quiet readings is not believed


def test_pooled_noise_is_the_spread_about_each_measurements_own_mean() -> None:
    rng = np.random.default_rng(2)
    pooled = PooledNoise()
    for tare in ([5.0, 0.0], [-3.0, 2.0], [0.0, 0.0]):  # the tare differs after each zero
        rest = RestNoise()
        for fx, fy in rng.normal(tare, 0.8, size=(12, 2)):
            rest.add(fx, fy)
        pooled.add(rest)
    assert pooled.dof == 3 * 2 * 11
    assert pooled.sigma() == pytest.approx(0.8, rel=0.2)


def test_cusum_catches_a_steady_light_push_and_dates_it_back() -> None:
    rng = np.random.default_rng(3)
    cusum = PushCusum(drift=2.0, limit=8 * 1.2, spike=5 * 1.2)
    pushes = list(rng.normal(0.0, 1.2, 50)) + list(rng.normal(4.4, 1.2, 50))  # a can slides
    alarm = next(i for i, f in enumerate(pushes) if cusum.update(f, abs(f)))
    assert 50 <= alarm < 60
    assert 50 - 3 <= alarm - cusum.run_start <= 50 + 1  # where the push began
    quiet = PushCusum(drift=2.0, limit=8 * 1.2, spike=5 * 1.2)
    assert not any(quiet.update(f, abs(f)) for f in rng.normal(0.0, 1.2, 2000))


def test_rest_force_guard_sits_above_the_measured_noise() -> None:
    rng = np.random.default_rng(4)
    rest = RestForce()
    for f in rng.normal([0.5, 0.0, -1.0], 2.7, size=(12, 3)):
        rest.add(tuple(f))
    noisy = rng.normal([0.5, 0.0, -1.0], 2.7, size=(500, 3))
    # a fixed 6 N guard fires on this noise; the measured one does not, and still stops on 25 N
    assert sum(float(np.linalg.norm(f)) > 6.0 for f in noisy) > 50
    assert sum(rest.exceeded(tuple(f), 6.0, 6.0) for f in noisy) <= 2
    assert rest.exceeded((0.5, 0.0, 24.0), 6.0, 6.0)
    assert not RestForce().exceeded((0.0, 0.0, 5.9), 6.0, 6.0)  # unmeasured: the floor alone


def test_a_noisy_sensor_paces_the_scan_so_the_push_before_the_alarm_stays_the_same() -> None:
    assert paced_speed(0.08, 1.2, 1.5, 0.02) == 0.08  # the UR10e's own noise: full speed
    slow = paced_speed(0.08, 3.6, 1.5, 0.02)
    assert slow == pytest.approx(0.08 * 1.5 / 3.6)
    assert slow * 3.6 == pytest.approx(0.08 * 1.5)  # speed x noise: the distance pushed
    assert paced_speed(0.08, 50.0, 1.5, 0.02) == 0.02
    assert paced_speed(0.01, 50.0, 1.5, 0.02) == 0.01  # never faster than asked
    assert paced_speed(0.08, 3.6, 0.0, 0.02) == 0.08


def test_a_noisy_sensor_reads_longer_at_rest_so_the_tare_stays_as_good() -> None:
    assert rest_count(12, 1.2, 1.5, 120) == 12  # the UR10e's own noise: as before
    n = rest_count(12, 3.6, 1.5, 120)
    assert n == 70  # ceil(12 * 2.4^2 = 69.12)
    assert 3.6 / n**0.5 <= 1.5 / 12**0.5  # the tare's error: no worse than at 1.5 N
    assert rest_count(12, 50.0, 1.5, 120) == 120
    assert rest_count(12, 3.6, 1.5, 12) == 12  # max_rest_samples = rest_samples: never more
    assert rest_count(12, 3.6, 0.0, 120) == 12


def test_pooled_noise_can_be_read_with_a_measurement_not_yet_added() -> None:
    rng = np.random.default_rng(3)
    pooled, rest = PooledNoise(), RestNoise()
    for fx, fy in rng.normal(0.0, 1.0, (30, 2)):
        rest.add(fx, fy)
    before = (pooled.squares, pooled.dof)
    s = pooled.sigma_with(rest)
    assert (pooled.squares, pooled.dof) == before  # not added
    pooled.add(rest)
    assert s == pytest.approx(pooled.sigma())


def test_the_scan_tare_learns_the_offset_from_the_scans_own_readings() -> None:
    rng = np.random.default_rng(6)
    offset = np.array([1.0, -0.8])
    rest = RestNoise()
    for fx, fy in rng.normal(offset, 3.6, size=(12, 2)):
        rest.add(fx, fy)
    rest_error = np.linalg.norm(rest.mean() - offset)
    tare = ScanTare(rest, lag=50)
    for fx, fy in rng.normal(offset, 3.6, size=(800, 2)):
        tare.tared(fx, fy)
    assert tare.count == 12 + 800 - 50  # the newest 50 readings wait
    assert np.linalg.norm(tare.tare() - offset) < 0.5 < rest_error
    still = ScanTare(rest, lag=0)
    for fx, fy in rng.normal(offset, 3.6, size=(800, 2)):
        still.tared(fx, fy)
    assert still.count == 12 and np.allclose(still.tare(), rest.mean())


def test_a_push_is_not_tared_away_before_the_cusum_has_summed_it() -> None:
    rng = np.random.default_rng(7)
    rest = RestNoise()
    for fx, fy in rng.normal(0.0, 3.6, size=(70, 2)):
        rest.add(fx, fy)
    tare = ScanTare(rest, lag=50)
    cusum = PushCusum(drift=2.0, limit=8 * 3.6, spike=5 * 3.6)
    readings = np.vstack([rng.normal(0.0, 3.6, (300, 2)), rng.normal([0.0, 4.5], 3.6, (200, 2))])
    alarm = None
    for i, (fx, fy) in enumerate(readings):
        f = tare.tared(fx, fy)
        if cusum.update(float(f[1]), float(np.hypot(*f))):
            alarm = i
            break
    assert alarm is not None and 300 <= alarm < 350  # the push, within a second of ticks
