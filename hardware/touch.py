"""The skin's touch detector: a pad touches when its pressure rises clearly above its own baseline.

One implementation, vectorised over pads with numpy and free of I/O, used by
both the simulated skin (:mod:`hardware.sim.skin`) and the real AIRSKIN driver
(:mod:`hardware.airskin.driver`), so both flag contacts by the same rule. It
follows the detector of the paper's authors: a pad fires when its reading
exceeds the mean of its last ``window`` (30) samples by ``k`` standard
deviations. Two additions keep it usable on clean signals and long presses:

* an absolute ``threshold``: the rise over the baseline must also exceed it,
  so a perfectly flat signal (standard deviation 0, as in a noise-free
  simulation) does not fire on a rounding error; ``min_std`` floors the
  standard deviation for the same reason;
* latching with hysteresis: while a pad is in contact its samples are kept
  out of the baseline (otherwise a sustained press would become the new
  normal within a second and the contact would vanish), and the contact ends
  only when the rise falls below ``release_ratio * threshold``.

Until ``warmup`` samples are in the window the baseline is the rest pressure
``rest`` (0 for AIRSKIN's differential pressures), so a pad pressed at start-up
is still seen. ``kind="threshold"`` drops the statistics: the rise over
``rest`` alone is compared with ``threshold`` (same hysteresis). A sample that
is not finite (NaN: a pad missing from a frame) leaves the pad as it was.

Example::

    bank = TouchBank(["upper_arm_1", "forearm_2"], TouchParams(k=4.0, threshold=0.5))
    contacts = bank.update({"upper_arm_1": 0.02, "forearm_2": 1.3})   # -> ["forearm_2"]
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["TouchParams", "TouchArray", "TouchDetector", "TouchBank", "KINDS"]

#: The detector kinds: ``sigma`` (mean + k std of the window) and ``threshold``.
KINDS = ("sigma", "threshold")


@dataclass(frozen=True)
class TouchParams:
    """Settings of the per-pad detector (the rig config's ``skin.detector``, the scene's ``detector``)."""

    k: float = 4.0
    "Standard deviations above the baseline mean that count as a touch."
    threshold: float = 0.5
    "Least rise over the baseline (pressure units) that counts as a touch."
    window: int = 30
    "Samples in the baseline (30 = one second at AIRSKIN's 30 Hz)."
    min_std: float = 0.01
    "Floor of the baseline's standard deviation."
    warmup: int = 5
    "Samples needed before the window's own mean is trusted; before, the baseline is ``rest``."
    release_ratio: float = 0.5
    "A contact ends when the rise drops below ``release_ratio * threshold``."
    rest: float = 0.0
    "The pressure at rest, the baseline before the window has warmed up."
    kind: str = "sigma"
    "``sigma`` (the authors' statistics) or ``threshold`` (the rise over ``rest`` alone)."

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(
                f"touch detector kind must be one of {', '.join(KINDS)} (got {self.kind!r})"
            )
        if self.window < 2:
            raise ValueError(
                f"touch detector window must be at least 2 samples (got {self.window})"
            )
        if not 1 <= self.warmup <= self.window:
            raise ValueError(
                f"touch detector warmup must be between 1 and the window {self.window} (got {self.warmup})"
            )
        if self.k < 0 or self.threshold < 0 or self.min_std < 0:
            raise ValueError("touch detector k, threshold and min_std must not be negative")
        if not 0.0 <= self.release_ratio <= 1.0:
            raise ValueError(
                f"touch detector release_ratio must be in [0, 1] (got {self.release_ratio})"
            )

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The settings' names, in declaration order (the keys a config file may give)."""
        return tuple(f.name for f in fields(cls))

    def as_dict(self) -> dict[str, float | int | str]:
        """The settings as a plain mapping (for scene files and run records)."""
        return {name: getattr(self, name) for name in self.field_names()}


class TouchArray:
    """The detector of ``n`` pads at once: feed one sample per pad with :meth:`update`.

    :attr:`contact` (bool array) is every pad's state after the last sample and
    :attr:`last_rise` the rise over its baseline. The window is a ring buffer
    per pad with running sums of the samples and their squares (recomputed
    from the buffer every 1000 samples, so rounding cannot drift), so a sample
    costs a handful of numpy operations on ``n`` numbers: the simulated skin
    runs it 3000 times per wall second at 100x real time.
    """

    def __init__(self, n: int, params: TouchParams | None = None) -> None:
        if n < 1:
            raise ValueError("a touch detector needs at least one pad")
        self.params = params or TouchParams()
        self.size = int(n)
        self._buf = np.zeros((self.params.window, self.size))
        self._cols = np.arange(self.size)
        self.reset()

    def reset(self) -> None:
        """Forget every baseline and contact (after a contact was handled)."""
        self._buf[:] = 0.0
        self._sum = np.zeros(self.size)
        self._sumsq = np.zeros(self.size)
        self._count = np.zeros(self.size, dtype=int)
        self._pos = np.zeros(self.size, dtype=int)
        self._warm = False  # every pad past its warm-up
        self._full = False  # every pad's window full
        self._updates = 0
        self.contact = np.zeros(self.size, dtype=bool)
        self.last_rise = np.zeros(self.size)

    @property
    def samples(self) -> np.ndarray:
        """How many samples each pad's baseline window holds now (at most ``window``)."""
        return self._count.copy()

    def baseline(self) -> tuple[np.ndarray, np.ndarray]:
        """Every pad's baseline mean and (floored) standard deviation now."""
        p = self.params
        if p.kind == "threshold":
            return np.full(self.size, p.rest), np.full(self.size, p.min_std)
        n = np.maximum(self._count, 1)
        mean = self._sum / n
        std = np.sqrt(np.maximum(self._sumsq / n - mean * mean, 0.0))
        np.maximum(std, p.min_std, out=std)
        if not self._warm:
            cold = self._count < p.warmup
            mean[cold] = p.rest
            std[cold] = p.min_std
        return mean, std

    def update(self, x: np.ndarray | Iterable[float]) -> np.ndarray:
        """Take one sample per pad (NaN: no sample for that pad); return the contact states."""
        p = self.params
        x = np.asarray(x, dtype=float).reshape(self.size)
        mean, std = self.baseline()
        rise = x - mean
        all_ok = math.isfinite(x.sum())
        if not all_ok:
            ok = np.isfinite(x)
            rise = np.where(ok, rise, self.last_rise)
        self.last_rise = rise
        fire = rise > p.threshold
        if p.kind != "threshold":
            fire &= rise > std * p.k
        if self.contact.any():
            fire = np.where(self.contact, rise >= p.release_ratio * p.threshold, fire)
        if not all_ok:
            fire = np.where(ok, fire, self.contact)
        self.contact = fire
        if p.kind == "threshold":
            return fire
        learn = ~fire
        if not all_ok:
            learn &= ok
        cols = self._cols if learn.all() else self._cols[learn]
        if cols.size:
            pos = self._pos[cols]
            new = x[cols]
            old = self._buf[pos, cols]  # zero while the window is not yet full
            self._buf[pos, cols] = new
            self._sum[cols] += new - old
            self._sumsq[cols] += new * new - old * old
            self._pos[cols] = (pos + 1) % p.window
            if not self._full:
                self._count[cols] = np.minimum(self._count[cols] + 1, p.window)
                least = int(self._count.min())
                self._warm = least >= p.warmup
                self._full = least >= p.window
        self._updates += 1
        if self._updates % 1000 == 0:
            self._sum = self._buf.sum(axis=0)
            self._sumsq = (self._buf * self._buf).sum(axis=0)
        return fire


class TouchDetector:
    """One pad's detector (a :class:`TouchArray` of one): :meth:`update`, then :attr:`contact`."""

    def __init__(self, params: TouchParams | None = None) -> None:
        self._array = TouchArray(1, params)
        self.params = self._array.params

    @property
    def contact(self) -> bool:
        """Whether the pad is in contact after the last sample."""
        return bool(self._array.contact[0])

    @contact.setter
    def contact(self, value: bool) -> None:
        """Set the latch by hand (clears a contact without forgetting the baseline)."""
        self._array.contact[0] = bool(value)

    @property
    def last_rise(self) -> float:
        """The last sample's rise over the baseline."""
        return float(self._array.last_rise[0])

    @property
    def samples(self) -> int:
        """How many samples the baseline window holds now."""
        return int(self._array.samples[0])

    def baseline(self) -> tuple[float, float]:
        """The baseline's mean and (floored) standard deviation now."""
        mean, std = self._array.baseline()
        return float(mean[0]), float(std[0])

    def update(self, pressure: float) -> bool:
        """Take one sample; return whether the pad is in contact after it."""
        return bool(self._array.update([pressure])[0])

    def reset(self) -> None:
        """Forget the baseline and any contact."""
        self._array.reset()


class TouchBank:
    """Named pads over one :class:`TouchArray` (the real driver's view: frames keyed by pad)."""

    def __init__(self, names: Iterable[str], params: TouchParams | None = None) -> None:
        self.names = list(names)
        self._index = {name: i for i, name in enumerate(self.names)}
        self.array = TouchArray(len(self.names), params)
        self.params = self.array.params

    def update(self, pressures: Mapping[str, float]) -> list[str]:
        """Feed one sample per pad (pads missing from ``pressures`` keep their state); return the pads in contact."""
        x = np.full(len(self.names), np.nan)
        for name, value in pressures.items():
            i = self._index.get(name)
            if i is not None:
                x[i] = value
        self.array.update(x)
        return self.contacts()

    def contact(self, name: str) -> bool:
        """Whether pad ``name`` is in contact now."""
        return bool(self.array.contact[self._index[name]])

    def contacts(self) -> list[str]:
        """Names of the pads in contact now, in pad order."""
        return [name for name, c in zip(self.names, self.array.contact, strict=True) if c]

    def reset(self) -> None:
        """Restart every pad's baseline."""
        self.array.reset()
