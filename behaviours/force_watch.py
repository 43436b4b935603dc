"""Contact detection on a noisy wrist force: rest statistics and a CUSUM on the push.

Pure functions and small state machines, no rig: the probe behaviours feed
them one reading per tick. A threshold on single readings must sit far above
the noise, so with the UR10e's sensor it misses a light object that slides
away under the probe: that object resists with only its sliding friction
(about 4 N for the 0.5 kg can). A one-sided CUSUM on the force that opposes the
move accumulates such a small, steady push until it stands out of the noise,
and dates the contact back to where the push began.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from hardware.interfaces import Wrench

__all__ = [
    "RestNoise",
    "RestForce",
    "PooledNoise",
    "ScanTare",
    "PushCusum",
    "paced_speed",
    "rest_count",
]


@dataclass
class _AtRest:
    """Force readings at rest on ``AXES`` axes: their mean (the tare left after zeroing)
    and their spread, pooled over the axes.

    ``min_sigma`` floors the spread (a handful of samples can look quieter than
    the sensor is).
    """

    AXES: ClassVar[int] = 2
    min_sigma: float = 0.2
    samples: list[tuple[float, ...]] = field(default_factory=list)

    def mean(self) -> np.ndarray:
        """The mean force (N); zero before any sample."""
        if not self.samples:
            return np.zeros(self.AXES)
        return np.asarray(self.samples, dtype=float).mean(axis=0)

    def sigma(self) -> float:
        """The per-axis standard deviation pooled over the axes (N), at least ``min_sigma``."""
        if len(self.samples) < 2:
            return self.min_sigma
        a = np.asarray(self.samples, dtype=float)
        return max(math.sqrt(float(a.var(axis=0, ddof=1).mean())), self.min_sigma)


@dataclass
class RestNoise(_AtRest):
    """The lateral force at rest (x and y): the tare and noise of the probes' guards."""

    def add(self, fx: float, fy: float) -> None:
        """One reading of the lateral force (N, base frame)."""
        self.samples.append((float(fx), float(fy)))


@dataclass
class RestForce(_AtRest):
    """The whole wrist force at rest (three axes): its mean and per-axis spread.

    For a guard on the force's magnitude (a held object lowered onto another):
    the tare left after zeroing is the mean, the threshold a multiple of the spread.
    """

    AXES: ClassVar[int] = 3

    def add(self, force: tuple[float, ...]) -> None:
        """One reading of the force (N, base frame)."""
        self.samples.append((float(force[0]), float(force[1]), float(force[2])))

    def exceeded(self, force: tuple[float, ...], floor: float, sigmas: float) -> bool:
        """Whether ``force``, less the rest mean, is above ``floor`` and ``sigmas`` spreads."""
        return self.any_exceeded([Wrench((force[0], force[1], force[2]))], floor, sigmas)

    def any_exceeded(self, wrenches: Sequence[Wrench], floor: float, sigmas: float) -> bool:
        """Whether any of ``wrenches`` (a cycle's F/T samples) is :meth:`exceeded`."""
        mean, limit = self.mean(), max(floor, sigmas * self.sigma())
        return any(
            float(np.linalg.norm(np.asarray(w.force, dtype=float) - mean)) > limit for w in wrenches
        )


@dataclass
class PooledNoise:
    """The sensor's noise pooled over every rest measurement so far (each about its own mean).

    One measurement of a dozen readings misjudges the spread by a quarter; the
    sensor's noise does not change between probes, so the probes of a
    localization share their measurements.
    """

    min_sigma: float = 0.2
    squares: float = 0.0
    dof: int = 0

    def add(self, rest: RestNoise) -> None:
        """Pool one rest measurement (two readings at least)."""
        if len(rest.samples) < 2:
            return
        a = np.asarray(rest.samples, dtype=float)
        self.squares += float(((a - a.mean(axis=0)) ** 2).sum())
        self.dof += 2 * (len(a) - 1)

    def sigma(self) -> float:
        """The pooled per-axis standard deviation (N), at least ``min_sigma``."""
        if self.dof <= 0:
            return self.min_sigma
        return max(math.sqrt(self.squares / self.dof), self.min_sigma)

    def sigma_with(self, rest: RestNoise) -> float:
        """The pooled standard deviation as it would be with ``rest`` added (N)."""
        pooled = PooledNoise(self.min_sigma, self.squares, self.dof)
        pooled.add(rest)
        return pooled.sigma()


class ScanTare:
    """The tare of a guarded scan: the rest readings' mean, joined by the scan's own
    readings once they are ``lag`` readings old.

    A tare from a few dozen rest readings is off by ``sigma / sqrt(n)`` (0.4 N at
    3.6 N of noise), and that error adds to every reading of the push the CUSUM
    sums against its fixed drift: on a long line at high noise it alone can
    alarm. The scan's readings in free space measure the same offset, hundreds
    of them per line. The newest ``lag`` readings stay out, so a push that has
    begun is summed before its readings join the tare. That holds for pushes
    well above the drift: at 3.6 N of noise, 70 rest readings and ``lag`` 50, a
    push of 3.5 N or more begun at the scan's start alarms every time, as with
    the rest tare alone; one of 2.5 N, just above the 2 N drift, 88 % of the
    time against 99.8 % (400 trials each). A sliding can resists with about
    4 N. ``lag`` 0: the rest readings alone.
    """

    def __init__(self, rest: RestNoise, lag: int) -> None:
        self.lag = int(lag)
        self._n = len(rest.samples)
        self._sum = rest.mean() * self._n
        self._pending: deque[np.ndarray] = deque()

    @property
    def count(self) -> int:
        """How many readings the tare is the mean of (rest readings included)."""
        return self._n

    def tare(self) -> np.ndarray:
        """The tare now (N, x and y); zero before any reading."""
        return self._sum / self._n if self._n else np.zeros(2)

    def tared(self, fx: float, fy: float) -> np.ndarray:
        """The reading less the tare (as it was before this reading); the reading then
        waits ``lag`` readings to join the tare."""
        f = np.array((float(fx), float(fy)))
        out = f - self.tare()
        if self.lag > 0:
            self._pending.append(f)
            if len(self._pending) > self.lag:
                self._sum += self._pending.popleft()
                self._n += 1
        return out


@dataclass
class PushCusum:
    """A one-sided CUSUM of the push (force against the move) over ``drift``, and a spike test.

    ``update`` returns True on a contact: the sum exceeds ``limit``, or one
    reading's lateral magnitude exceeds ``spike``. ``run_start`` counts the
    readings since the sum last left zero (0 for a spike), so the caller can
    take the pose at which the push began.
    """

    drift: float
    limit: float
    spike: float
    total: float = 0.0
    run_start: int = 0

    def update(self, push: float, magnitude: float) -> bool:
        """Add one reading: ``push`` along the resisting direction, ``magnitude`` laterally (N)."""
        if magnitude > self.spike:
            self.run_start = 0
            return True
        before = self.total
        self.total = max(0.0, self.total + push - self.drift)
        if self.total <= 0.0:
            self.run_start = 0
        elif before <= 0.0:
            self.run_start = 1
        else:
            self.run_start += 1
        return self.total > self.limit


def paced_speed(speed: float, sigma: float, slow_noise: float, min_speed: float) -> float:
    """A guarded scan's speed for a sensor of noise ``sigma``: ``speed`` up to ``slow_noise``,
    slower in proportion above it, never below ``min_speed`` (nor above ``speed``).

    A CUSUM alarms after a push of about its level, a multiple of the noise; an
    object that slides away under the probe resists with a fixed friction, so the
    time to the alarm, and at a fixed speed the distance the object is pushed,
    grows with the noise. Slowing the scan in proportion keeps that distance what
    it is at ``slow_noise``. ``slow_noise`` 0: never slower.
    """
    if slow_noise <= 0 or sigma <= slow_noise:
        return speed
    return max(speed * slow_noise / sigma, min(min_speed, speed))


def rest_count(samples: int, sigma: float, slow_noise: float, max_samples: int) -> int:
    """How many rest readings a probe takes for a sensor of noise ``sigma``.

    The tare is the mean of the rest readings, off by ``sigma / sqrt(n)``, and that
    error adds to the push the CUSUM sums against its fixed drift. Up to
    ``slow_noise`` the probe takes ``samples``; above it, as many more as keep the
    tare's error what it is at ``slow_noise`` (``samples * (sigma / slow_noise)**2``),
    at most ``max_samples``. ``slow_noise`` 0: always ``samples``.
    """
    if slow_noise <= 0 or sigma <= slow_noise:
        return samples
    return max(samples, min(max_samples, math.ceil(samples * (sigma / slow_noise) ** 2)))
