"""The AIRSKIN driver: pads from the rig config, pressures from a transport, contacts from the detector.

:class:`AirskinSkin` implements :class:`~hardware.interfaces.Skin` on top of
any :class:`SkinTransport` (the UDP receiver of :mod:`hardware.airskin.udp` is
the one shipped). The rig calls :meth:`AirskinSkin.poll` once per control
cycle: every frame that arrived since the last cycle goes through the touch
detector of :mod:`hardware.touch` (the authors' mean-plus-k-sigma rule over
the last 30 samples, with a threshold and hysteresis; the simulated skin runs
the very same :class:`~hardware.touch.TouchArray`), so no 30 Hz sample is
skipped when the tree ticks slower or faster.
:meth:`AirskinSkin.health` says why the skin cannot be trusted (no data, data
too old, the controller's fault flag); the real rig stops the arm on it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from hardware.airskin.geometry import link_frames, pad_footprint
from hardware.airskin.udp import FLAG_FAULT, SkinFrame
from hardware.interfaces import Clock, Footprint, PadGeometry, PadReading
from hardware.touch import TouchBank, TouchParams

__all__ = ["SkinTransport", "AirskinSkin"]


class SkinTransport(Protocol):
    """Where pad pressures come from: a background receiver with a queue."""

    def start(self) -> None:
        """Open the connection or socket and start receiving."""
        ...

    def drain(self) -> list[SkinFrame]:
        """Frames received since the last call, oldest first."""
        ...

    def age(self) -> float | None:
        """Seconds since the last good frame (None before the first)."""
        ...

    def stats(self) -> dict:
        """Counters (received, dropped, malformed, ...)."""
        ...

    def close(self) -> None:
        """Stop receiving and release the socket."""
        ...


class AirskinSkin:
    """The real skin: :class:`~hardware.interfaces.Skin` over a transport and per-pad touch detectors.

    ``joints`` returns the arm's joint angles (for footprints); ``frames`` maps
    joint angles to link poses (default: the UR10e DH chain).
    """

    def __init__(
        self,
        pads: Sequence[PadGeometry],
        transport: SkinTransport,
        clock: Clock,
        joints: Callable[[], np.ndarray],
        *,
        detector: TouchParams | None = None,
        stale_timeout: float = 0.5,
        frames: Callable[[np.ndarray], dict[str, np.ndarray]] = link_frames,
    ) -> None:
        if not pads:
            raise ValueError("the skin needs at least one pad")
        self._pads = list(pads)
        self._by_name = {p.name: p for p in self._pads}
        self.transport = transport
        self.clock = clock
        self.joints = joints
        self.frames = frames
        self.stale_timeout = stale_timeout
        self.bank = TouchBank([p.name for p in self._pads], detector)
        self._pressure = {p.name: 0.0 for p in self._pads}
        self._stamp = {p.name: 0.0 for p in self._pads}
        self._flags = 0
        self.samples = 0

    def start(self) -> None:
        """Start the transport."""
        self.transport.start()

    def poll(self) -> int:
        """Feed every frame received since the last poll to the detectors; returns how many."""
        frames = self.transport.drain()
        now = self.clock.now()
        names = [p.name for p in self._pads]
        for f in frames:
            values = dict(zip(names, f.pressures, strict=False))
            self.bank.update(values)
            for name, v in values.items():
                self._pressure[name] = float(v)
                self._stamp[name] = now
            self._flags = f.flags
        self.samples += len(frames)
        return len(frames)

    def health(self) -> str | None:
        """Why the skin is not trustworthy now, or None when it is fine."""
        age = self.transport.age()
        if age is None:
            return "no skin data received yet (is the AIRSKIN controller sending to this address?)"
        if age > self.stale_timeout:
            return f"skin data is {age:.2f} s old (limit {self.stale_timeout:.2f} s): the skin stream stopped"
        if self._flags & FLAG_FAULT:
            return "the AIRSKIN controller reports a fault (flag bit 0 set)"
        return None

    # ------------------------------------------------------------------ Skin protocol

    def pads(self) -> list[PadGeometry]:
        """Every pad's geometry, in the config's order."""
        return list(self._pads)

    def readings(self) -> list[PadReading]:
        """The latest pressure and contact flag of every pad."""
        return [
            PadReading(
                name=p.name,
                pressure=self._pressure[p.name],
                contact=self.bank.contact(p.name),
                stamp=self._stamp[p.name],
            )
            for p in self._pads
        ]

    def contacts(self) -> list[str]:
        """Pads whose detector fires now."""
        return self.bank.contacts()

    def footprint(self, pad: str) -> Footprint:
        """The pad's table footprint at the arm's current joint angles."""
        geom = self._by_name.get(pad)
        if geom is None:
            raise KeyError(f"no skin pad named '{pad}' (pads: {', '.join(self._by_name)})")
        T = self.frames(np.asarray(self.joints(), dtype=float))[geom.link]
        return pad_footprint(geom, T)

    def reset_detector(self) -> None:
        """Restart every pad's baseline."""
        self.bank.reset()

    def close(self) -> None:
        """Close the transport."""
        self.transport.close()
