"""Bring-up calibration as pure functions: skin noise, F/T noise and drift, the table plane.

``bt-blind calibrate skin|ft|table`` (``bt_blind/cli_calibrate.py``) records
the sensors and touches the table; what it then concludes is computed here,
free of I/O, so every rule has its own tests:

* :func:`pad_noise` and :func:`propose_detector`: each pad's mean and standard
  deviation at rest, and the touch detector's ``threshold`` at the detector's
  ``k`` that keeps false alarms under a target rate.
  :func:`false_alarms_per_hour` is that rate for Gaussian pad noise under the
  detector of :mod:`hardware.touch`: a pad fires when its sample rises over
  the mean of its last ``window`` samples by more than ``threshold`` and by
  more than ``k`` of their standard deviations. For Gaussian samples the
  window's mean and standard deviation are independent, and the new sample is
  independent of both, so the rate is one integral over the window's
  chi-square distributed variance.
* :func:`ft_noise` and :func:`propose_ft_guards`: per-axis noise (about a
  fitted line) and drift of the wrist wrench at rest, and the single-reading
  guards (lateral force, force magnitude) that noise alone crosses less than
  once an hour at the tree's tick rate.
* :func:`fit_table`: the table plane through three or more touch-off points,
  its height at the scan area's centre and its tilt.

:func:`write_config` puts calibrated values into a rig config with a
round-trip YAML library (``ruamel.yaml``), so the file's comments and layout
stay as they were.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hardware.ft_window import GUARD_WINDOW_S

__all__ = [
    "PadNoise",
    "pad_noise",
    "false_alarms_per_hour",
    "propose_detector",
    "FtNoise",
    "ft_noise",
    "propose_ft_guards",
    "TablePlane",
    "fit_table",
    "write_config",
    "FALSE_ALARMS_TARGET",
    "THRESHOLD_STEP",
]

#: False alarms per hour (all pads together, or one F/T guard) a proposal keeps below.
FALSE_ALARMS_TARGET = 1.0
#: Proposed skin thresholds are multiples of this (pressure units).
THRESHOLD_STEP = 0.05
#: F/T guards are proposed in steps of this (N).
GUARD_STEP = 0.5


# --------------------------------------------------------------------------- skin


@dataclass(frozen=True)
class PadNoise:
    """One pad at rest: the mean and standard deviation of its pressure samples."""

    name: str
    mean: float
    std: float
    samples: int


def pad_noise(names: Sequence[str], pressures: np.ndarray) -> list[PadNoise]:
    """Each pad's mean and standard deviation of ``pressures`` (frames x pads; NaN: no sample)."""
    p = np.asarray(pressures, dtype=float)
    if p.ndim != 2 or p.shape[1] != len(names):
        raise ValueError(f"expected frames x {len(names)} pressures, got shape {p.shape}")
    out = []
    for i, name in enumerate(names):
        col = p[:, i][np.isfinite(p[:, i])]
        if col.size < 2:
            raise ValueError(f"pad {name}: fewer than two samples at rest")
        out.append(PadNoise(name, float(col.mean()), float(col.std(ddof=1)), int(col.size)))
    return out


def _chi2_nodes(dof: int, nodes: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes and weights over a chi-square distribution of ``dof`` degrees."""
    spread = math.sqrt(2.0 * dof)
    u = np.linspace(max(1e-9, dof - 9.0 * spread), dof + 14.0 * spread, nodes)
    log_pdf = (
        (dof / 2.0 - 1.0) * np.log(u)
        - u / 2.0
        - (dof / 2.0) * math.log(2.0)
        - math.lgamma(dof / 2.0)
    )
    w = np.exp(log_pdf)
    w *= 1.0 / w.sum()  # normalise on the grid (the tails beyond it are below 1e-12)
    return u, w


def _upper_tail(z: np.ndarray) -> np.ndarray:
    """P(Z > z) of a standard normal, elementwise."""
    return 0.5 * np.vectorize(math.erfc)(z / math.sqrt(2.0))


def fire_probability(
    std: float, *, k: float, threshold: float, window: int, min_std: float = 0.01
) -> float:
    """The chance that one sample of Gaussian pad noise (``std``) fires the detector."""
    if std <= 0.0:
        return 0.0
    n = int(window)
    u, w = _chi2_nodes(n - 1)
    s = np.maximum(std * np.sqrt(u / n), min_std)  # the window's (population) standard deviation
    bar = np.maximum(threshold, k * s)
    return float((w * _upper_tail(bar / (std * math.sqrt(1.0 + 1.0 / n)))).sum())


def false_alarms_per_hour(
    stds: Sequence[float],
    *,
    k: float,
    threshold: float,
    window: int,
    rate_hz: float,
    min_std: float = 0.01,
) -> float:
    """Expected detector firings per hour on pads at rest with noise ``stds``, all pads together.

    Each sample above the bar counts, so a burst of firing samples counts more
    than once: the figure errs high.
    """
    per_sample = sum(
        fire_probability(s, k=k, threshold=threshold, window=window, min_std=min_std) for s in stds
    )
    return per_sample * rate_hz * 3600.0


def propose_detector(
    stds: Sequence[float],
    *,
    k: float,
    window: int,
    rate_hz: float,
    min_std: float = 0.01,
    target: float = FALSE_ALARMS_TARGET,
) -> tuple[float, float]:
    """The least ``threshold`` (a multiple of :data:`THRESHOLD_STEP`) at the detector's ``k``
    whose false alarms stay at or below ``target`` per hour; returns (threshold, rate)."""
    threshold = THRESHOLD_STEP
    for _ in range(10_000):
        rate = false_alarms_per_hour(
            stds, k=k, threshold=threshold, window=window, rate_hz=rate_hz, min_std=min_std
        )
        if rate <= target:
            return round(threshold, 6), rate
        threshold += THRESHOLD_STEP
    raise ValueError("no threshold below 500 keeps the false alarms under the target")


# --------------------------------------------------------------------------- F/T


@dataclass(frozen=True)
class FtNoise:
    """The wrist wrench at rest: per-axis noise about a fitted line, and that line's slope."""

    force_std: tuple[float, float, float]
    torque_std: tuple[float, float, float]
    drift_per_s: tuple[float, float, float]
    "Slope of each force axis over the recording (N/s)."
    samples: int
    seconds: float
    guard_force_std: tuple[float, float, float] | None = None
    "Per-axis noise of the guards' readings, the 20 ms means (None: taken as ``force_std``)."


def ft_noise(times: np.ndarray, wrenches: np.ndarray) -> FtNoise:
    """Noise and drift of ``wrenches`` (samples x 6: force N, torque N m) read at ``times`` (s)."""
    t = np.asarray(times, dtype=float)
    w = np.asarray(wrenches, dtype=float)
    if w.ndim != 2 or w.shape[1] != 6 or len(t) != len(w):
        raise ValueError(
            f"expected samples x 6 wrenches and as many times, got {w.shape}, {t.shape}"
        )
    if len(t) < 10 or t[-1] - t[0] <= 0.0:
        raise ValueError(f"too few F/T samples at rest ({len(t)}) to estimate their noise")
    a = np.column_stack([np.ones_like(t), t - t[0]])
    coef, *_ = np.linalg.lstsq(a, w, rcond=None)
    resid = w - a @ coef
    std = resid.std(axis=0, ddof=2)
    # the guards read each sample as the mean of the GUARD_WINDOW_S before it
    n = max(1, round(GUARD_WINDOW_S / float(np.median(np.diff(t)))))
    kernel = np.ones(n) / n
    means = np.column_stack([np.convolve(resid[:, k], kernel, mode="valid") for k in range(3)])
    guard = means.std(axis=0) if len(means) >= 2 else std[:3]
    return FtNoise(
        force_std=tuple(float(v) for v in std[:3]),
        torque_std=tuple(float(v) for v in std[3:]),
        drift_per_s=tuple(float(v) for v in coef[1, :3]),
        samples=len(t),
        seconds=float(t[-1] - t[0]),
        guard_force_std=tuple(float(v) for v in guard),
    )


def _lateral_tail(g: float, sigma: float) -> float:
    """P(sqrt(fx^2 + fy^2) > g) for two independent axes of noise ``sigma`` (Rayleigh)."""
    return math.exp(-(g * g) / (2.0 * sigma * sigma))


def _magnitude_tail(g: float, sigma: float) -> float:
    """P(|f| > g) for three independent axes of noise ``sigma`` (Maxwell)."""
    x = g / sigma
    return math.erfc(x / math.sqrt(2.0)) + math.sqrt(2.0 / math.pi) * x * math.exp(-x * x / 2.0)


def propose_ft_guards(
    noise: FtNoise, *, window_s: float = GUARD_WINDOW_S, target: float = FALSE_ALARMS_TARGET
) -> dict[str, float]:
    """Guards that noise alone crosses at most ``target`` times an hour.

    ``force_threshold`` is the lateral force (x, y) of a scan's contact and
    ``landing_threshold`` the force magnitude of a descent's, as the paper
    tree's params of those names read them. A guard reads every sample as the
    mean of the ``window_s`` before it (:mod:`hardware.ft_window`); each
    threshold is the least multiple of :data:`GUARD_STEP` N whose tail, at the
    noise of those means, meets the target per window (the windows taken as
    independent: neighbouring means share samples, so the true rate is lower).
    """
    per_window = target * window_s / 3600.0
    fx, fy, fz = noise.guard_force_std or noise.force_std
    lateral_sigma = math.sqrt((fx * fx + fy * fy) / 2.0)
    magnitude_sigma = math.sqrt((fx * fx + fy * fy + fz * fz) / 3.0)

    def least(tail: Any, sigma: float) -> float:
        g = GUARD_STEP
        while tail(g, sigma) > per_window:
            g += GUARD_STEP
        return round(g, 6)

    return {
        "force_threshold": least(_lateral_tail, max(lateral_sigma, 1e-6)),
        "landing_threshold": least(_magnitude_tail, max(magnitude_sigma, 1e-6)),
    }


# --------------------------------------------------------------------------- table


@dataclass(frozen=True)
class TablePlane:
    """The table plane ``z = table_z + gx (x - cx) + gy (y - cy)`` through the touch-offs."""

    table_z: float
    "Height at the scan area's centre (cx, cy), m."
    tilt_deg: float
    gradient: tuple[float, float]
    center: tuple[float, float]
    residual: float
    "Largest distance of a touch-off from the plane (m; 0 for three points)."


def fit_table(points: Sequence[Sequence[float]], center: tuple[float, float]) -> TablePlane:
    """The least-squares plane through three or more ``(x, y, z)`` touch-off points."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise ValueError("the table plane needs three or more (x, y, z) points")
    cx, cy = center
    a = np.column_stack([np.ones(len(p)), p[:, 0] - cx, p[:, 1] - cy])
    if np.linalg.matrix_rank(a) < 3:
        raise ValueError("the touch-off points lie on one line: they cannot fix a plane")
    coef, *_ = np.linalg.lstsq(a, p[:, 2], rcond=None)
    z0, gx, gy = (float(v) for v in coef)
    return TablePlane(
        table_z=z0,
        tilt_deg=math.degrees(math.atan(math.hypot(gx, gy))),
        gradient=(gx, gy),
        center=(float(cx), float(cy)),
        residual=float(np.abs(p[:, 2] - a @ coef).max()),
    )


# --------------------------------------------------------------------------- config


def write_config(path: str | Path, updates: Mapping[str, Mapping[str, Any]]) -> None:
    """Set ``updates`` (section -> key -> value) in the rig config at ``path``, keeping its
    comments, key order and layout (``ruamel.yaml`` round trip). A section that is
    missing is added at the end; inline mappings stay inline."""
    from ruamel.yaml import YAML
    from ruamel.yaml.comments import CommentedMap

    yaml = YAML()
    yaml.preserve_quotes = True
    yaml.width = 4096
    path = Path(path)
    doc = yaml.load(path.read_text())
    for section, values in updates.items():
        if section not in doc or doc[section] is None:
            doc[section] = CommentedMap()
        target = doc[section]
        for dotted, value in values.items():
            node = target
            *parents, key = dotted.split(".")
            for name in parents:
                if name not in node or node[name] is None:
                    node[name] = CommentedMap()
                node = node[name]
            node[key] = _plain(value)
    with path.open("w") as f:
        yaml.dump(doc, f)


def _plain(value: Any) -> Any:
    """A value as YAML writes it well: floats rounded, tuples as flow lists."""
    from ruamel.yaml.comments import CommentedSeq

    if isinstance(value, float):
        return round(value, 6)
    if isinstance(value, list | tuple):
        seq = CommentedSeq(_plain(v) for v in value)
        seq.fa.set_flow_style()
        return seq
    return value
