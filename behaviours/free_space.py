"""Table regions known to hold no object: the run memory's free space.

Pure numpy on table-plane (x, y) points in metres, tested on its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from behaviours.shape_fit import perp as _perp
from behaviours.shape_fit import unit_direction as _u

__all__ = ["FreeSpace", "polygon_contains"]


def polygon_contains(poly: np.ndarray, p: Sequence[float], tol: float = 1e-9) -> bool:
    """Whether a point lies in a convex polygon (either orientation)."""
    P = np.asarray(poly, dtype=float)
    q = np.asarray(p, dtype=float)[:2]
    sign = 0.0
    for i in range(len(P)):
        a, b = P[i], P[(i + 1) % len(P)]
        cr = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
        if abs(cr) <= tol:
            continue
        if sign == 0.0:
            sign = math.copysign(1.0, cr)
        elif math.copysign(1.0, cr) != sign:
            return False
    return True


class FreeSpace:
    """Table regions known to hold no object (a union of convex polygons), with a resolution.

    Carved by descents that found nothing (the pads' footprints at the bottom
    of the descent: nothing taller than the safety height there), by probes
    that ran through (their swept band) and by objects already binned (their
    fitted outline). :meth:`covers` answers whether a whole region is known
    free, sampling it every ``resolution`` metres.
    """

    def __init__(self, resolution: float = 0.02) -> None:
        self.polygons: list[np.ndarray] = []
        self.resolution = float(resolution)

    def blackboard_view(self) -> dict[str, Any]:
        """What the viewer and the tick log show of it (not its polygons, nor a memory
        address that differs from run to run): how many regions are carved, at what
        resolution."""
        return {"regions": len(self.polygons), "resolution": self.resolution}

    def carve(self, polygon: Sequence[Sequence[float]] | np.ndarray) -> None:
        """Mark a convex polygon as free."""
        P = np.asarray(polygon, dtype=float).reshape(-1, 2)
        if len(P) >= 3:
            self.polygons.append(P)

    def carve_band(
        self, start: Sequence[float], end: Sequence[float], half_w: float, half_d: float = 0.0
    ) -> None:
        """Mark the band a probe swept from ``start`` to ``end`` (TCP positions) as free."""
        s, e = np.asarray(start, float)[:2], np.asarray(end, float)[:2]
        if float(np.linalg.norm(e - s)) < 1e-9:
            return
        d = _u(e - s)
        n = _perp(d)
        a, b = s - d * half_d, e + d * half_d
        self.carve([a - n * half_w, b - n * half_w, b + n * half_w, a + n * half_w])

    def contains(self, p: Sequence[float]) -> bool:
        """Whether a point is known free."""
        return any(polygon_contains(P, p) for P in self.polygons)

    def covers(self, polygon: Sequence[Sequence[float]] | np.ndarray) -> bool:
        """Whether every sample of a convex polygon (grid at the resolution) is known free."""
        P = np.asarray(polygon, dtype=float).reshape(-1, 2)
        lo, hi = P.min(axis=0), P.max(axis=0)
        xs = np.arange(lo[0], hi[0] + 1e-9, self.resolution)
        ys = np.arange(lo[1], hi[1] + 1e-9, self.resolution)
        for x in np.r_[xs, hi[0]]:
            for y in np.r_[ys, hi[1]]:
                if polygon_contains(P, (x, y)) and not self.contains((x, y)):
                    return False
        return True

    def to_json(self) -> list[list[list[float]]]:
        """The polygons as nested lists."""
        return [P.round(4).tolist() for P in self.polygons]
