"""The wrist force/torque sensor: the wrench the environment puts on the tool, from the physics.

The reading is the sum of the contact forces on the tool bodies (gripper body
and fingers) and their torques about the flange origin, in the base frame,
plus a constant bias (random, of size ``faults.ft_bias``, as a real sensor
drifts) and Gaussian noise (``noise.ft`` N, ``noise.ft_torque`` N m, plus
``faults.ft_noise``). :meth:`SimForceTorque.zero` removes the bias and the
load at that moment, like UR's ``zeroFtSensor``. The UR controller compensates
the configured payload's gravity, so the tool's own weight never shows; a
held object's weight does (it reaches the tool through the fingers).

Samples come at ``rates.ft_hz`` (at most the physics rate; each sample is the
mean of the substeps since the previous one).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hardware.interfaces import Wrench

__all__ = ["SimForceTorque"]

_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)
_BLOCK = 2048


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
    ) -> None:
        self._tool = set(tool_links)
        self._flange = flange_pose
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
        self._bias = np.concatenate(
            [d * self._bias_size, rng.normal(size=3) * 0.05 * self._bias_size]
        )
        self._offset = np.zeros(6)
        self._acc = np.zeros(6)
        self._acc_any = False
        self._last_true = _ZERO6
        self._mean = _ZERO6
        self._index = -1  # samples taken so far - 1
        self._noise_scale = np.array([self._noise_f] * 3 + [self._noise_t] * 3)
        self._blocks: list[np.ndarray] = []
        self._cached: tuple[int, Wrench] | None = None

    def contact_wrench(self, contacts: tuple) -> np.ndarray | None:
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
                ox, oy, oz = (float(v) for v in self._flange()[:3, 3])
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
        return None if w is None else np.array(w)

    def accumulate(self, contacts: tuple) -> None:
        """Add one substep's tool contacts (called only for substeps with contacts, and once
        with ``()`` when they end)."""
        w = self.contact_wrench(contacts) if contacts else None
        if w is None:
            self._last_true = _ZERO6
            return
        self._acc += w
        self._acc_any = True
        self._last_true = w

    def sample(self, substeps: int = 1) -> None:
        """Close a sample period of ``substeps`` substeps (the reading is made lazily by :meth:`wrench`)."""
        if self._acc_any:
            self._mean = self._acc / max(substeps, 1)
            self._acc = np.zeros(6)
            self._acc_any = False
        else:
            self._mean = _ZERO6
        self._index += 1

    def _noise(self, index: int) -> np.ndarray:
        """The noise of sample ``index``: drawn in blocks, in order, so it never depends on
        when (or whether) the reading was asked for."""
        b = index // _BLOCK
        while len(self._blocks) <= b:
            self._blocks.append(self._rng.normal(size=(_BLOCK, 6)) * self._noise_scale)
            if len(self._blocks) > 2:
                self._blocks[len(self._blocks) - 3] = None  # type: ignore[call-overload]
        return self._blocks[b][index % _BLOCK]

    def true_wrench(self) -> Wrench:
        """Noise- and bias-free contact wrench of the last substep (tests and diagnostics only)."""
        w = self._last_true
        return Wrench(tuple(float(x) for x in w[:3]), tuple(float(x) for x in w[3:]))

    # ------------------------------------------------------------------ ForceTorque protocol

    def wrench(self) -> Wrench:
        """The latest sample, in the base frame, bias removed since the last zero()."""
        i = self._index
        if self._cached is not None and self._cached[0] == i:
            return self._cached[1]
        v = self._mean + self._bias - self._offset
        if i >= 0:
            v = v + self._noise(i)
        vl = v.tolist()
        w = Wrench((vl[0], vl[1], vl[2]), (vl[3], vl[4], vl[5]))
        self._cached = (i, w)
        return w

    def zero(self) -> None:
        """Take the present noise-free reading (bias and load) as the offset, as zeroFtSensor."""
        self._offset = self._mean + self._bias
        self._cached = None
