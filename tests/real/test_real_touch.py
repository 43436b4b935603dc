"""The shared touch detector: mean + k sigma over the last 30 samples, a threshold, latching."""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware.touch import TouchArray, TouchBank, TouchDetector, TouchParams


def feed(det: TouchDetector, values: list[float]) -> list[bool]:
    return [det.update(v) for v in values]


def test_flat_signal_never_fires_and_a_step_does() -> None:
    det = TouchDetector(TouchParams(k=4.0, threshold=0.5))
    assert not any(feed(det, [0.0] * 40))
    assert det.update(0.4) is False  # below the absolute threshold
    assert det.update(1.2) is True


def test_noise_needs_k_sigma_not_just_the_threshold() -> None:
    rng = random.Random(3)
    det = TouchDetector(TouchParams(k=4.0, threshold=0.1, window=30))
    # Warm the baseline up on noise (during warm-up the baseline is the rest pressure).
    feed(det, [rng.gauss(0.0, 0.3) for _ in range(30)])
    det.contact = False
    fired = sum(feed(det, [rng.gauss(0.0, 0.3) for _ in range(300)]))
    assert fired <= 2  # 4 sigma: essentially never on pure noise
    det.reset()
    feed(det, [rng.gauss(0.0, 0.3) for _ in range(30)])
    mean, std = det.baseline()
    assert abs(mean) < 0.3 and 0.15 < std < 0.5
    assert det.update(mean + 6 * std) is True


def test_contact_latches_and_releases_with_hysteresis() -> None:
    det = TouchDetector(TouchParams(k=3.0, threshold=1.0, release_ratio=0.5))
    feed(det, [0.0] * 30)
    # A long press stays a contact: its samples are kept out of the baseline.
    assert all(feed(det, [2.0] * 100))
    assert det.baseline()[0] == pytest.approx(0.0)
    assert det.update(0.7) is True  # above release level 0.5
    assert det.update(0.3) is False
    assert det.update(0.0) is False


def test_warmup_uses_the_rest_pressure_so_an_early_press_is_seen() -> None:
    det = TouchDetector(TouchParams(threshold=0.5, warmup=5, rest=0.0))
    assert det.update(1.0) is True


def test_non_finite_samples_are_ignored() -> None:
    det = TouchDetector()
    feed(det, [0.0] * 10)
    assert det.update(math.nan) is False
    assert det.update(math.inf) is False
    assert det.samples == 10


def test_reset_forgets_baseline_and_contact() -> None:
    det = TouchDetector(TouchParams(threshold=0.5))
    feed(det, [0.0] * 10 + [3.0])
    assert det.contact
    det.reset()
    assert not det.contact and det.baseline() == (0.0, det.params.min_std)


def test_bank_reports_pads_in_order_and_ignores_unknown_names() -> None:
    bank = TouchBank(["a", "b", "c"], TouchParams(threshold=0.5))
    for _ in range(10):
        bank.update({"a": 0.0, "b": 0.0, "c": 0.0})
    assert bank.update({"c": 2.0, "a": 2.0, "zzz": 9.0}) == ["a", "c"]
    bank.reset()
    assert bank.contacts() == []


@pytest.mark.parametrize(
    "kwargs",
    [{"window": 1}, {"warmup": 0}, {"warmup": 40}, {"k": -1.0}, {"release_ratio": 1.5}],
)
def test_bad_params_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        TouchParams(**kwargs)


def _reference(params: TouchParams, samples: list[list[float]]) -> list[list[bool]]:
    """The rule written out per pad in plain Python: the spec the vectorised array must meet."""
    n = len(samples[0])
    windows: list[list[float]] = [[] for _ in range(n)]
    contact = [False] * n
    out = []
    for row in samples:
        for i, x in enumerate(row):
            if not math.isfinite(x):
                continue
            w = windows[i]
            if params.kind == "threshold" or len(w) < params.warmup:
                mean, std = params.rest, params.min_std
            else:
                mean = math.fsum(w) / len(w)
                std = max(math.sqrt(math.fsum((v - mean) ** 2 for v in w) / len(w)), params.min_std)
            rise = x - mean
            if contact[i]:
                contact[i] = rise >= params.release_ratio * params.threshold
            else:
                contact[i] = rise > params.threshold and (
                    params.kind == "threshold" or rise > params.k * std
                )
            if not contact[i] and params.kind != "threshold":
                w.append(x)
                del w[: -params.window]
        out.append(list(contact))
    return out


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 4),
    st.integers(0, 2**31),
    st.sampled_from(["sigma", "threshold"]),
    st.floats(0.05, 1.0),
)
def test_vectorised_array_equals_the_rule_written_per_pad(
    n: int, seed: int, kind: str, noise: float
) -> None:
    # Noise, presses, releases, NaN gaps and 3000 samples (past the sums' periodic recompute).
    rng = random.Random(seed)
    params = TouchParams(k=3.0, threshold=0.5, window=12, warmup=4, kind=kind)
    samples = []
    for t in range(3000):
        press = (t // 150) % 3 == 2
        row = [rng.gauss(2.0 if press and i % 2 == 0 else 0.0, noise) for i in range(n)]
        if rng.random() < 0.02:
            row[rng.randrange(n)] = math.nan
        samples.append(row)
    array = TouchArray(n, params)
    got = [array.update(row).tolist() for row in samples]
    want = _reference(params, samples)
    mismatches = [t for t, (g, w) in enumerate(zip(got, want, strict=True)) if g != w]
    assert not mismatches, f"first mismatch at sample {mismatches[:1]}"
