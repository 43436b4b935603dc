"""The wrist force/torque sensor: the wrench the environment puts on the tool, from the physics.

The reading is the sum of the contact forces on the tool bodies (gripper body
and fingers) and their torques about the flange origin, in the base frame, as
the UR controller reports it (docs/sim.md, "Fidelity"):

* the inertial force ``-m a`` of ``fidelity.ft_tool_mass`` while the flange
  accelerates (the controller compensates the payload's weight, not its inertia);
* through a first-order low-pass of time constant ``fidelity.ft_filter_s``;
* plus a constant bias (random, of size ``faults.ft_bias``), a random-walk drift
  (``fidelity.ft_drift`` N/sqrt(s)) and Gaussian noise whose standard deviation
  *after* the filter is ``noise.ft`` N (``noise.ft_torque`` N m) plus ``faults.ft_noise``.

:meth:`SimForceTorque.zero` takes the present reading as the offset, like UR's
``zeroFtSensor``: noise and all, unless ``fidelity.ft_zero_exact``. The tool's
own weight never shows; a held object's weight does (it reaches the tool
through the fingers).

Samples come at ``rates.ft_hz`` (at most the physics rate; each sample is the
mean of the substeps since the previous one). :meth:`SimForceTorque.samples`
gives every sample of the rig's last advance (the tick's cycle), each a 20 ms mean,
as the real rig's sampler gives every RTDE sample of its cycle (see
:mod:`hardware.ft_window`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from hardware.ft_window import GUARD_WINDOW_S, boxcar_mean
from hardware.interfaces import Wrench

__all__ = ["SimForceTorque"]

_BLOCK = 2048
#: The guard's history is trimmed to its newest _KEEP samples once it holds _TRIM
#: (a long advance keeps its last).
_TRIM, _KEEP = 512, 128


class SimForceTorque:
    """The simulated wrist F/T sensor (implements :class:`hardware.interfaces.ForceTorque`).

    ``tool_links`` are the robot's link indices downstream of the sensor;
    ``flange_pose()`` returns the flange frame (4x4) of the last substep.
    """

    def __init__(
        self,
        tool_links: set[int],
        flange_pose: Callable[[], np.ndarray],
        rng: np.random.Generator,
        noise: dict,
        faults: dict,
        fidelity: dict | None = None,
        period: float = 1.0 / 150.0,
        moving: Callable[[], bool] | None = None,
        flange_frame: Callable[[], tuple[float, ...]] | None = None,
    ) -> None:
        fid = dict(fidelity or {})
        self._tool = set(tool_links)
        self._flange = flange_pose
        #: The flange's origin and z axis as six floats (the rig reads them without a matrix).
        self._frame = flange_frame or self._frame_of_pose
        self._h = float(period)
        #: The guard's boxcar, in samples.
        self._box = max(1, round(GUARD_WINDOW_S / self._h))
        tau = float(fid.get("ft_filter_s", 0.0))
        #: The filter's gain per sample (1: no filter).
        self._alpha = 1.0 if tau <= 0 else 1.0 - math.exp(-self._h / tau)
        self._drift = float(fid.get("ft_drift", 0.0))
        self._zero_exact = bool(fid.get("ft_zero_exact", 1.0))
        self._mass = float(fid.get("ft_tool_mass", 0.0))
        self._moving = moving or (lambda: False)
        self._noise_f = float(noise.get("ft", 0.4)) + float(faults.get("ft_noise", 0.0))
        self._noise_t = float(noise.get("ft_torque", 0.02)) + 0.05 * float(
            faults.get("ft_noise", 0.0)
        )
        self._bias_size = float(faults.get("ft_bias", 0.0))
        self.reset_state(rng)

    def reset_state(self, rng: np.random.Generator) -> None:
        """A fresh sensor: new bias drawn from ``rng``, offset cleared."""
        self._rng = rng
        d = rng.normal(size=3)
        d /= max(float(np.linalg.norm(d)), 1e-9)
        self._bias: list[float] = np.concatenate(
            [d * self._bias_size, rng.normal(size=3) * 0.05 * self._bias_size]
        ).tolist()
        self._offset = [0.0] * 6
        self._acc = [0.0] * 6
        self._acc_any = False
        self._last_true: list[float] | None = None
        self._index = -1  # samples taken so far - 1
        self._noise_scale = np.array([self._noise_f] * 3 + [self._noise_t] * 3)
        self._blocks: list[list[list[float]] | None] = []
        self._cached: tuple[int, Wrench] | None = None
        #: The guard's reading of every sample since the last zero (a boxcar mean), oldest
        #: first; where the current cycle's begin; the last readings the boxcar averages.
        self._hist: list[Wrench] = []
        self._mark = 0
        self._recent: list[list[float]] = []
        self._sig = [0.0] * 6  # the filtered wrench of contacts and inertia
        self._sig_live = False
        self._noise_state = np.zeros(6)  # the filter's state for the noise
        self._walk = np.zeros(6)  # the drift so far
        self._pos: list[tuple[float, float, float]] = []  # the flange's last positions

    def _frame_of_pose(self) -> tuple[float, ...]:
        T = self._flange()
        return (
            float(T[0, 3]), float(T[1, 3]), float(T[2, 3]),
            float(T[0, 2]), float(T[1, 2]), float(T[2, 2]),
        )  # fmt: skip

    def contact_wrench(self, contacts: tuple) -> list[float] | None:
        """Force and torque (about the flange) of one substep's contacts on the tool, base frame.

        None when no contact touches the tool.
        """
        # Plain float arithmetic: a handful of 3-vectors per substep, where numpy's
        # per-call overhead cost more than the sums (the same operations, in order).
        w: list[float] | None = None
        ox = oy = oz = 0.0
        for c in contacts:
            if c[3] not in self._tool:
                continue
            if w is None:
                ox, oy, oz = self._frame()[:3]
                w = [0.0] * 6
            fn, n, f1, l1, f2, l2 = c[9], c[7], c[10], c[11], c[12], c[13]
            fx = fn * n[0] + f1 * l1[0] + f2 * l2[0]
            fy = fn * n[1] + f1 * l1[1] + f2 * l2[1]
            fz = fn * n[2] + f1 * l1[2] + f2 * l2[2]
            rx, ry, rz = c[5][0] - ox, c[5][1] - oy, c[5][2] - oz
            w[0] += fx
            w[1] += fy
            w[2] += fz
            w[3] += ry * fz - rz * fy
            w[4] += rz * fx - rx * fz
            w[5] += rx * fy - ry * fx
        return w

    def accumulate(self, contacts: tuple) -> None:
        """Add one substep's tool contacts (called only for substeps with contacts, and once
        with ``()`` when they end)."""
        w = self.contact_wrench(contacts) if contacts else None
        if w is None:
            self._last_true = None
            return
        acc = self._acc
        for k in range(6):
            acc[k] += w[k]
        self._acc_any = True
        self._last_true = w

    def sample(self, substeps: int = 1) -> None:
        """Close a sample period of ``substeps`` substeps (the reading is made lazily by :meth:`wrench`).

        Six numbers per substep: plain floats, element by element as numpy would add
        them, so the readings are the same to the bit and an order of magnitude cheaper.
        """
        x: list[float] | None = None
        if self._acc_any:
            n = max(substeps, 1)
            x = [v / n for v in self._acc]
            self._acc = [0.0] * 6
            self._acc_any = False
        self._index += 1
        if self._mass > 0:
            fi = self._inertial()
            if fi is not None:
                x = fi if x is None else [a + b for a, b in zip(x, fi)]  # noqa: B905 - 6 long
        sig = self._sig
        if self._alpha >= 1.0:
            self._sig = x if x is not None else [0.0] * 6
            self._sig_live = x is not None
        elif self._sig_live or x is not None:
            a = self._alpha
            if x is None:
                sig = [s + a * (0.0 - s) for s in sig]
            else:
                sig = [s + a * (v - s) for s, v in zip(sig, x)]  # noqa: B905 - 6 long
            self._sig = sig
            self._sig_live = x is not None or max(abs(s) for s in sig) > 1e-9
        # the guard's reading, made at once: the offset it uses changes only at a zero,
        # which drops the readings before it (the same numbers as made when asked);
        # (signal + bias - offset) + noise, in that order
        z = self._noise(self._index)
        v = [s + b - o + n for s, b, o, n in zip(self._sig, self._bias, self._offset, z)]  # noqa: B905
        recent = self._recent
        recent.append(v)
        if len(recent) > self._box:
            del recent[0]
        m = boxcar_mean(recent)
        hist = self._hist
        hist.append(Wrench((m[0], m[1], m[2]), (m[3], m[4], m[5])))
        if len(hist) > _TRIM:
            del hist[: len(hist) - _KEEP]
            self._mark = max(self._mark - (_TRIM + 1 - _KEEP), 0)

    def _inertial(self) -> list[float] | None:
        """The wrench ``-m a`` of the tool's mass (about 8 cm out along the flange's z axis);
        None while the flange is at rest."""
        pos = self._pos
        if not pos and not self._moving():
            return None
        px, py, pz, zx, zy, zz = self._frame()
        pos.append((px, py, pz))
        if len(pos) > 3:
            del pos[0]
        if len(pos) < 3:
            return None
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = pos
        hh = self._h * self._h
        ax = (x2 - 2.0 * x1 + x0) / hh
        ay = (y2 - 2.0 * y1 + y0) / hh
        az = (z2 - 2.0 * z1 + z0) / hh
        if abs(x2 - x1) < 1e-7 and abs(y2 - y1) < 1e-7 and abs(z2 - z1) < 1e-7:
            if not self._moving():
                pos.clear()  # at rest again
        m = -self._mass
        fx, fy, fz = m * ax, m * ay, m * az
        zx, zy, zz = zx * 0.08, zy * 0.08, zz * 0.08
        return [fx, fy, fz, zy * fz - zz * fy, zz * fx - zx * fz, zx * fy - zy * fx]

    def _noise(self, index: int) -> list[float]:
        """The noise and drift of sample ``index``: drawn in blocks, in order, so they never
        depend on when (or whether) the reading was asked for."""
        b = index // _BLOCK
        while len(self._blocks) <= b:
            self._blocks.append(self._draw_block())
            if len(self._blocks) > 2:
                self._blocks[len(self._blocks) - 3] = None  # type: ignore[call-overload]
        return self._blocks[b][index % _BLOCK]  # type: ignore[index]

    def _draw_block(self) -> list[list[float]]:
        """The next ``_BLOCK`` samples of filtered noise plus drift."""
        w = self._rng.normal(size=(_BLOCK, 6))
        a = self._alpha
        if a < 1.0:
            # AR(1) low-pass, scaled so that its output has unit standard deviation.
            w *= math.sqrt((2.0 - a) / a) * a
            y = np.empty_like(w)
            state, keep = self._noise_state, 1.0 - a
            for i in range(_BLOCK):
                state = keep * state + w[i]
                y[i] = state
            self._noise_state = state
            w = y
        out = w * self._noise_scale
        if self._drift > 0:
            steps = self._rng.normal(size=(_BLOCK, 6)) * (self._drift * math.sqrt(self._h))
            steps[:, 3:] *= 0.05
            walk = self._walk + np.cumsum(steps, axis=0)
            self._walk = walk[-1].copy()
            out += walk
        return out.tolist()

    def true_wrench(self) -> Wrench:
        """Noise- and bias-free contact wrench of the last substep (tests and diagnostics only)."""
        w = self._last_true or [0.0] * 6
        return Wrench((w[0], w[1], w[2]), (w[3], w[4], w[5]))

    # ------------------------------------------------------------------ ForceTorque protocol

    def wrench(self) -> Wrench:
        """The latest sample, in the base frame, bias removed since the last zero()."""
        i = self._index
        if self._cached is not None and self._cached[0] == i:
            return self._cached[1]
        # (signal + bias - offset) + noise, element by element as numpy would add them
        v = [s + b - o for s, b, o in zip(self._sig, self._bias, self._offset)]  # noqa: B905
        if i >= 0:
            v = [a + n for a, n in zip(v, self._noise(i))]  # noqa: B905 - 6 long
        w = Wrench((v[0], v[1], v[2]), (v[3], v[4], v[5]))
        self._cached = (i, w)
        return w

    def begin_cycle(self) -> None:
        """A new control cycle begins (the rig's advance): :meth:`samples` starts afresh."""
        self._mark = len(self._hist)

    def samples(self) -> list[Wrench]:
        """Every sample since the cycle began, oldest first, each the mean over
        :data:`~hardware.ft_window.GUARD_WINDOW_S` (the latest alone if none came)."""
        hist = self._hist
        if not hist:
            return [self.wrench()]
        return hist[min(self._mark, len(hist) - 1) :]

    def zero(self) -> None:
        """Take the present reading as the offset, as zeroFtSensor: bias and load, and (unless
        ``ft_zero_exact``) the present sample's noise and the drift so far."""
        offset = [s + b for s, b in zip(self._sig, self._bias)]  # noqa: B905 - 6 long
        if not self._zero_exact and self._index >= 0:
            offset = [a + n for a, n in zip(offset, self._noise(self._index))]  # noqa: B905
        self._offset = offset
        self._cached = None
        self._hist, self._mark, self._recent = [], 0, []  # the old readings carry the old bias
