"""Shape estimation from blind touches: rectangles and circles fitted to F/T probe contacts.

Pure numpy, no pybullet and no py_trees: the geometry behind the "plus"
strategy (docs/plus.md), tested on its own.

The paper's centre estimate intersects two contact rays, which says nothing
about an object's orientation or extent. Here every F/T probe is a record of a
straight guarded move of the closed finger pair (a square of half-size
``half_w`` across and ``half_d`` along the move): where it started, which way it
moved, where it stopped, whether it stopped on a contact and, optionally, the
measured contact normal (the F/T force direction). A probe that stopped says
"the object's boundary is at the probe's front face, inside its band"; a probe
that ran to its end says "nothing inside the band up to there". Both are
exact constraints on a convex object, and :func:`fit_shape` finds the
rectangle (centre, yaw, length, width) or circle (centre, radius) that
explains them best.

The known free space is :mod:`behaviours.free_space`, the grasps on a fitted
outline :mod:`behaviours.grasp_plan`, the probe lines :mod:`behaviours.probe_plan`.

Conventions as in :mod:`behaviours.geometry`: table-plane (x, y) in metres,
angles in radians counter-clockwise from +x.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

__all__ = [
    "ProbeRecord",
    "unit_direction",
    "perp",
    "Shape",
    "FitResult",
    "FittedOutline",
    "as_outline",
    "shape_from_json",
    "rect_polygon",
    "clip_band",
    "predict_stop",
    "fit_shape",
    "fit_circle",
    "fit_rectangle",
]

_MISS = math.inf


def unit_direction(v: Sequence[float] | np.ndarray) -> np.ndarray:
    """A table-plane direction as a unit (x, y) vector; a zero vector is refused."""
    a = np.asarray(v, dtype=float).reshape(-1)[:2]
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ValueError("a probe direction must not be zero")
    return a / n


def perp(d: np.ndarray) -> np.ndarray:
    """``d`` turned by 90 degrees counter-clockwise."""
    return np.array([-d[1], d[0]])


_u, _perp = unit_direction, perp


# --------------------------------------------------------------------------- records and shapes


@dataclass(frozen=True)
class ProbeRecord:
    """One guarded straight move of the probe in the table plane.

    ``origin`` is the TCP (x, y) where the guarded move started, ``direction``
    the move's direction, ``stop`` the TCP (x, y) where it ended; ``hit`` tells a
    contact stop from a move that reached its end with nothing felt.
    ``normal`` (optional) is the measured contact normal pointing out of the
    object (minus the F/T force direction), used as a weak cue.
    """

    origin: tuple[float, float]
    direction: tuple[float, float]
    stop: tuple[float, float]
    hit: bool
    normal: tuple[float, float] | None = None

    @cached_property
    def d(self) -> np.ndarray:
        """Unit direction (computed once: a fit asks for it thousands of times)."""
        return _u(self.direction)

    @cached_property
    def travel(self) -> float:
        """Distance moved along the direction before stopping (m)."""
        return float((np.asarray(self.stop, float) - np.asarray(self.origin, float)) @ self.d)


@dataclass(frozen=True)
class Shape:
    """A fitted object outline: a rectangle or a circle in the table plane.

    ``kind`` is ``"rect"`` or ``"circle"``. A rectangle has ``length`` along its
    principal axis (at ``yaw``) and ``width`` across it (``length >= width``);
    a circle has ``length == width ==`` its diameter and ``yaw`` 0.
    """

    kind: str
    center: tuple[float, float]
    yaw: float = 0.0
    length: float = 0.0
    width: float = 0.0

    @property
    def c(self) -> np.ndarray:
        """The centre as an array."""
        return np.asarray(self.center, dtype=float)

    @property
    def axis(self) -> np.ndarray:
        """Unit vector of the principal (long) axis."""
        return np.array([math.cos(self.yaw), math.sin(self.yaw)])

    @property
    def radius(self) -> float:
        """Half the diameter (circles) or half the diagonal (rectangles)."""
        if self.kind == "circle":
            return self.length / 2.0
        return 0.5 * math.hypot(self.length, self.width)

    def polygon(self, n_circle: int = 24) -> np.ndarray:
        """The outline as a counter-clockwise convex polygon (k, 2)."""
        if self.kind == "circle":
            t = np.linspace(0.0, 2 * math.pi, n_circle, endpoint=False)
            r = self.length / 2.0
            return self.c + r * np.column_stack([np.cos(t), np.sin(t)])
        return rect_polygon(self.c, self.yaw, self.length, self.width)

    def extent_along(self, direction: Sequence[float] | np.ndarray) -> float:
        """Half the shape's extent along a direction (its support half-width)."""
        d = _u(direction)
        if self.kind == "circle":
            return self.length / 2.0
        e1 = self.axis
        return 0.5 * (self.length * abs(float(d @ e1)) + self.width * abs(float(d @ _perp(e1))))

    def to_json(self) -> dict:
        """A JSON-ready dict (events, results)."""
        return {
            "kind": self.kind,
            "center": [float(v) for v in self.center],
            "yaw_deg": math.degrees(self.yaw),
            "length": float(self.length),
            "width": float(self.width),
        }


def rect_polygon(center: Sequence[float], yaw: float, length: float, width: float) -> np.ndarray:
    """The four corners (counter-clockwise) of a rectangle of ``length`` along ``yaw``."""
    c = np.asarray(center, dtype=float)[:2]
    e1 = np.array([math.cos(yaw), math.sin(yaw)])
    e2 = _perp(e1)
    hl, hw = length / 2.0, width / 2.0
    return np.array(
        [c - hl * e1 - hw * e2, c + hl * e1 - hw * e2, c + hl * e1 + hw * e2, c - hl * e1 + hw * e2]
    )


def _clip_halfplane(poly: np.ndarray, n: np.ndarray, k: float) -> np.ndarray:
    """Sutherland-Hodgman: the part of ``poly`` with ``x . n <= k``."""
    if len(poly) == 0:
        return poly
    out = []
    m = len(poly)
    vals = poly @ n - k
    for i in range(m):
        a, b = poly[i], poly[(i + 1) % m]
        va, vb = vals[i], vals[(i + 1) % m]
        if va <= 0:
            out.append(a)
        if (va < 0 < vb) or (vb < 0 < va):
            t = va / (va - vb)
            out.append(a + t * (b - a))
    return np.asarray(out, dtype=float).reshape(-1, 2)


def clip_band(poly: np.ndarray, origin: np.ndarray, d: np.ndarray, half_w: float) -> np.ndarray:
    """The part of a convex polygon inside the band ``|(x - origin) . perp(d)| <= half_w``."""
    n = _perp(d)
    k0 = float(origin @ n)
    p = _clip_halfplane(np.asarray(poly, float), n, k0 + half_w)
    return _clip_halfplane(p, -n, -(k0 - half_w))


def predict_stop(
    shape: Shape,
    origin: Sequence[float],
    direction: Sequence[float],
    half_w: float = 0.03,
    half_d: float = 0.03,
    extra_parts: Sequence[tuple[float, float]] = (),
) -> float:
    """How far the probe's TCP travels from ``origin`` along ``direction`` before it touches.

    The probe's front is ``half_d`` ahead of the TCP and the probe ``2 half_w``
    wide across the move. ``extra_parts`` are more (half_w, half_d) boxes of a
    compound probe (a gripper body above the fingers, say): the first to touch
    stops it. Returns ``inf`` when the shape is in no part's band. The value
    may be negative (the probe starts overlapping).
    """
    s = _predict_one(shape, origin, direction, half_w, half_d)
    for hw, hd in extra_parts:
        s = min(s, _predict_one(shape, origin, direction, hw, hd))
    return s


def _clip_floats(
    poly: list[tuple[float, float]], nx: float, ny: float, k: float
) -> list[tuple[float, float]]:
    """:func:`_clip_halfplane` on a polygon of float pairs (the fits' inner loop)."""
    out: list[tuple[float, float]] = []
    m = len(poly)
    vals = [x * nx + y * ny - k for x, y in poly]
    for i in range(m):
        j = (i + 1) % m
        (ax, ay), (bx, by), va, vb = poly[i], poly[j], vals[i], vals[j]
        if va <= 0:
            out.append((ax, ay))
        if (va < 0 < vb) or (vb < 0 < va):
            t = va / (va - vb)
            out.append((ax + t * (bx - ax), ay + t * (by - ay)))
    return out


def _predict_one(
    shape: Shape, origin: Sequence[float], direction: Sequence[float], half_w: float, half_d: float
) -> float:
    # Plain floats: a fit evaluates this tens of thousands of times on 4-corner polygons,
    # where numpy's per-call cost was most of the plus tree's planning time.
    ox, oy = float(origin[0]), float(origin[1])
    dx, dy = float(direction[0]), float(direction[1])
    norm = math.hypot(dx, dy)
    if norm < 1e-12:
        raise ValueError("a probe direction must not be zero")
    dx, dy = dx / norm, dy / norm
    nx, ny = -dy, dx  # perp(d)
    cx, cy = shape.center
    if shape.kind == "circle":
        r = shape.length / 2.0
        rx, ry = cx - ox, cy - oy
        along = rx * dx + ry * dy
        off = abs(rx * nx + ry * ny)
        if off <= half_w:
            return along - r - half_d
        gap = off - half_w
        if gap >= r:
            return _MISS
        return along - math.sqrt(r * r - gap * gap) - half_d
    ex, ey = math.cos(shape.yaw), math.sin(shape.yaw)
    hl, hw = shape.length / 2.0, shape.width / 2.0
    lx, ly, wx, wy = hl * ex, hl * ey, -hw * ey, hw * ex
    poly = [
        (cx - lx - wx, cy - ly - wy),
        (cx + lx - wx, cy + ly - wy),
        (cx + lx + wx, cy + ly + wy),
        (cx - lx + wx, cy - ly + wy),
    ]
    k0 = ox * nx + oy * ny
    clipped = _clip_floats(_clip_floats(poly, nx, ny, k0 + half_w), -nx, -ny, -(k0 - half_w))
    if not clipped:
        return _MISS
    return min((x - ox) * dx + (y - oy) * dy for x, y in clipped) - half_d


# --------------------------------------------------------------------------- fitting


@dataclass(frozen=True)
class FitResult:
    """A fit: the shape, its RMS residual (m), the probes used and the rival's RMS."""

    shape: Shape
    rms: float
    hits: int
    misses: int
    rival_rms: float | None = None
    residuals: tuple[float, ...] = field(default_factory=tuple)
    rival: Shape | None = None

    def to_json(self) -> dict:
        """A JSON-ready dict."""
        return {
            **self.shape.to_json(),
            "rms": self.rms,
            "hits": self.hits,
            "misses": self.misses,
            "rival_rms": self.rival_rms,
        }


@dataclass(frozen=True)
class FittedOutline:
    """What the F/T probes made of an object: the fitted shape, how well it fits, its rival.

    The blackboard value that a localization hands to the grasp and the run's
    memory (``shape`` ports); ``to_json`` is its form in events and logs.
    """

    shape: Shape
    rms: float
    hits: int
    misses: int
    rival_rms: float | None = None
    doubtful: bool = False
    alt: Shape | None = None

    def to_json(self) -> dict:
        """A JSON-ready dict: the shape's fields, the fit's, ``doubtful`` and the ``alt`` shape."""
        out = {
            **self.shape.to_json(),
            "rms": self.rms,
            "hits": self.hits,
            "misses": self.misses,
            "rival_rms": self.rival_rms,
            "doubtful": self.doubtful,
        }
        if self.alt is not None:
            out["alt"] = self.alt.to_json()
        return out


def shape_from_json(info: dict) -> Shape:
    """A :class:`Shape` from its JSON form (:meth:`Shape.to_json`)."""
    return Shape(
        str(info["kind"]),
        (float(info["center"][0]), float(info["center"][1])),
        math.radians(float(info["yaw_deg"])),
        float(info["length"]),
        float(info["width"]),
    )


def as_outline(value: object) -> FittedOutline:
    """A :class:`FittedOutline`, or one read from its JSON form (a tree may set a dict)."""
    if isinstance(value, FittedOutline):
        return value
    if isinstance(value, Shape):
        return FittedOutline(value, 0.0, 0, 0)
    if isinstance(value, dict):
        alt = value.get("alt")
        return FittedOutline(
            shape_from_json(value),
            float(value.get("rms", 0.0)),
            int(value.get("hits", 0)),
            int(value.get("misses", 0)),
            value.get("rival_rms"),
            bool(value.get("doubtful", False)),
            shape_from_json(alt) if isinstance(alt, dict) else None,
        )
    raise TypeError(f"not a fitted outline: {type(value).__name__}")


def _residuals(
    shape: Shape,
    probes: Sequence[ProbeRecord],
    half_w: float,
    half_d: float,
    normal_weight: float,
    extra: Sequence[tuple[float, float]] = (),
) -> np.ndarray:
    res = []
    for pr in probes:
        s = predict_stop(shape, pr.origin, pr.direction, half_w, half_d, extra)
        if pr.hit:
            if s == _MISS:
                # Not in the band: how far it misses, plus a constant so it is never preferred.
                off = abs(float((shape.c - np.asarray(pr.origin, float)) @ _perp(pr.d)))
                band = max([half_w, *(hw for hw, _ in extra)])
                res.append(0.03 + max(off - band - shape.radius, 0.0))
            else:
                res.append(s - pr.travel)
        else:
            # Ran to its end: the shape must not be in the way before that.
            res.append(min(s - pr.travel, 0.0) if s != _MISS else 0.0)
        if pr.hit and pr.normal is not None and normal_weight > 0:
            n = np.asarray(pr.normal, float)
            nn = float(np.linalg.norm(n))
            # Only a normal that differs from the move's reverse says something about the face.
            if nn > 1e-9 and float(n @ -pr.d) / nn < math.cos(math.radians(15.0)):
                n = n / nn
                if shape.kind == "circle":
                    res.append(0.0)
                else:
                    e1 = shape.axis
                    best = max(abs(float(n @ e1)), abs(float(n @ _perp(e1))))
                    res.append(normal_weight * math.acos(min(best, 1.0)))
    return np.asarray(res, dtype=float)


def _pack(kind: str, p: np.ndarray) -> Shape:
    if kind == "circle":
        r = max(float(p[2]), 1e-3)
        return Shape("circle", (float(p[0]), float(p[1])), 0.0, 2 * r, 2 * r)
    a, b = max(float(p[3]), 1e-3), max(float(p[4]), 1e-3)
    yaw = float(p[2])
    if b > a:
        a, b, yaw = b, a, yaw + math.pi / 2
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2  # principal axis in [-90, 90) deg
    return Shape("rect", (float(p[0]), float(p[1])), yaw, 2 * a, 2 * b)


def _gauss_newton(
    kind: str,
    p0: np.ndarray,
    probes: Sequence[ProbeRecord],
    half_w: float,
    half_d: float,
    normal_weight: float,
    iters: int = 8,
    extra: Sequence[tuple[float, float]] = (),
    fixed: Sequence[int] = (),
) -> tuple[np.ndarray, float]:
    p = p0.astype(float).copy()
    free = [j for j in range(len(p)) if j not in fixed]

    def cost(q: np.ndarray) -> np.ndarray:
        return _residuals(_pack(kind, q), probes, half_w, half_d, normal_weight, extra)

    r = cost(p)
    best = float(r @ r)
    eps = np.full_like(p, 1e-4)
    if kind == "rect":
        eps[2] = 1e-3
    lam = 1e-4
    for _ in range(iters):
        J = np.zeros((len(r), len(p)))
        for j in free:
            q = p.copy()
            q[j] += eps[j]
            J[:, j] = (cost(q) - r) / eps[j]
        A = J.T @ J + lam * np.eye(len(p))
        try:
            step = -np.linalg.solve(A, J.T @ r)
        except np.linalg.LinAlgError:
            break
        step[list(fixed)] = 0.0
        improved = False
        for scale in (1.0, 0.5, 0.25):
            q = p + scale * step
            if kind == "circle":
                q[2] = max(q[2], 0.005)
            else:
                q[3], q[4] = max(q[3], 0.005), max(q[4], 0.005)
            rq = cost(q)
            c = float(rq @ rq)
            if c < best - 1e-12:
                p, r, best, improved = q, rq, c, True
                break
        if not improved:
            lam *= 10
            if lam > 1.0:
                break
        elif float(np.max(np.abs(step))) < 1e-5:
            break
    return p, best


def _pattern_search(
    kind: str,
    p0: np.ndarray,
    probes: Sequence[ProbeRecord],
    half_w: float,
    half_d: float,
    normal_weight: float,
    extra: Sequence[tuple[float, float]] = (),
    fixed: Sequence[int] = (),
    step: float = 0.01,
    tol: float = 0.0005,
    max_evals: int = 400,
) -> tuple[np.ndarray, float]:
    """Derivative-free coordinate search: robust on the band model's piecewise cost."""
    p = p0.astype(float).copy()

    def cost(q: np.ndarray) -> float:
        r = _residuals(_pack(kind, q), probes, half_w, half_d, normal_weight, extra)
        return float(r @ r)

    best = cost(p)
    steps = np.full(len(p), step)
    if kind == "rect":
        steps[2] = 0.08  # rad
    free = [j for j in range(len(p)) if j not in fixed]
    evals = 0
    while float(np.max(steps[free])) > tol and evals < max_evals:
        improved = False
        for j in free:
            for sgn in (1.0, -1.0):
                q = p.copy()
                q[j] += sgn * steps[j]
                c = cost(q)
                evals += 1
                if c < best - 1e-14:
                    p, best, improved = q, c, True
                    break
        if not improved:
            steps *= 0.5
    return p, best


def _faces(probes: Sequence[ProbeRecord], half_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Directions and front-face positions of the probes that hit."""
    hits = [p for p in probes if p.hit]
    D = np.asarray([p.d for p in hits]).reshape(-1, 2)
    F = np.asarray([np.asarray(p.stop, float) + p.d * half_d for p in hits]).reshape(-1, 2)
    return D, F


def fit_circle(
    probes: Sequence[ProbeRecord],
    half_w: float = 0.03,
    half_d: float = 0.03,
    normal_weight: float = 0.0,
    extra_parts: Sequence[tuple[float, float]] = (),
) -> FitResult | None:
    """The circle that best explains the probes (at least 3 hits), or None."""
    D, F = _faces(probes, half_d)
    if len(D) < 3:
        return None
    # Support model: the face position f along d satisfies -(f . d) = -(c . d) + r.
    A = np.column_stack([-D, np.ones(len(D))])
    b = -np.einsum("ij,ij->i", F, D)
    p0, *_ = np.linalg.lstsq(A, b, rcond=None)
    p0[2] = max(p0[2], 0.01)
    p, cost = _gauss_newton("circle", p0, probes, half_w, half_d, normal_weight, extra=extra_parts)
    shape = _pack("circle", p)
    res = _residuals(shape, probes, half_w, half_d, normal_weight, extra_parts)
    return FitResult(
        shape,
        float(math.sqrt(cost / max(len(res), 1))),
        len(D),
        sum(1 for q in probes if not q.hit),
        residuals=tuple(float(v) for v in res),
    )


def fit_rectangle(
    probes: Sequence[ProbeRecord],
    half_w: float = 0.03,
    half_d: float = 0.03,
    normal_weight: float = 0.0,
    yaw_starts_deg: Iterable[float] = range(0, 90, 10),
    extra_parts: Sequence[tuple[float, float]] = (),
) -> FitResult | None:
    """The rectangle that best explains the probes (at least 4 hits), or None.

    For each yaw of a grid the support model (linear in centre and half-sizes)
    gives a start, refined at that yaw by a damped Gauss-Newton on the exact
    band model of :func:`predict_stop` (the band model's cost is piecewise, so
    a grid over yaw finds the right basin); the best three are then refined
    with the yaw free.
    """
    D, F = _faces(probes, half_d)
    if len(D) < 4:
        return None
    b = -np.einsum("ij,ij->i", F, D)
    starts: list[tuple[float, np.ndarray]] = []
    # A circle-like start (centre and mean radius from the support model) besides the
    # rectangle's own support-model start and its swap: the band model's cost has
    # local minima, and which start lands in the right one depends on the probes.
    A_c = np.column_stack([-D, np.ones(len(D))])
    c_sol, *_ = np.linalg.lstsq(A_c, b, rcond=None)
    r0 = float(np.clip(c_sol[2], 0.02, 0.07))
    for yd in yaw_starts_deg:
        yaw = math.radians(float(yd))
        e1 = np.array([math.cos(yaw), math.sin(yaw)])
        e2 = _perp(e1)
        A = np.column_stack([-D, np.abs(D @ e1), np.abs(D @ e2)])
        sol, *_ = np.linalg.lstsq(A, b, rcond=None)
        ls = np.array([sol[0], sol[1], yaw, sol[2], sol[3]])
        ls[3:] = np.clip(ls[3:], 0.015, 0.08)
        for p0 in (
            ls,
            np.array([ls[0], ls[1], yaw, ls[4], ls[3]]),
            np.array([c_sol[0], c_sol[1], yaw, r0, r0 * 0.7]),
            np.array([c_sol[0], c_sol[1], yaw, r0 * 0.7, r0]),
        ):
            p, cost = _pattern_search(
                "rect",
                p0,
                probes,
                half_w,
                half_d,
                normal_weight,
                extra_parts,
                fixed=(2,),
                tol=0.004,
                max_evals=120,
            )
            starts.append((cost, p))
    starts.sort(key=lambda t: t[0])
    best: tuple[float, np.ndarray] | None = None
    for _, p0 in starts[:3]:
        p, cost = _pattern_search("rect", p0, probes, half_w, half_d, normal_weight, extra_parts)
        p, cost = _gauss_newton(
            "rect", p, probes, half_w, half_d, normal_weight, 4, extra=extra_parts
        )
        if best is None or cost < best[0]:
            best = (cost, p)
    assert best is not None
    shape = _pack("rect", best[1])
    res = _residuals(shape, probes, half_w, half_d, normal_weight, extra_parts)
    return FitResult(
        shape,
        float(math.sqrt(best[0] / max(len(res), 1))),
        len(D),
        sum(1 for q in probes if not q.hit),
        residuals=tuple(float(v) for v in res),
    )


def fit_shape(
    probes: Sequence[ProbeRecord],
    half_w: float = 0.03,
    half_d: float = 0.03,
    *,
    prefer_circle_by: float = 0.001,
    normal_weight: float = 0.0,
    extra_parts: Sequence[tuple[float, float]] = (),
) -> FitResult | None:
    """The better of the circle and rectangle fits, or None with fewer than 3 hits.

    The circle wins only when its RMS residual is lower than the rectangle's
    by more than ``prefer_circle_by`` (m): a rectangle is the safer grasp model
    (a round object seen as a near-square is still grasped well, a square seen
    as a circle is not) -- except for a near-square rectangle that explains
    the probes no better than the circle (within 1.5 mm): probes 45 degrees
    apart cannot tell a circle from a square turned by 22.5 degrees, and the
    circle is the simpler model. The loser is kept as ``rival``.
    """
    circ = fit_circle(probes, half_w, half_d, normal_weight, extra_parts)
    rect = fit_rectangle(probes, half_w, half_d, normal_weight, extra_parts=extra_parts)
    if circ is None and rect is None:
        return None
    if rect is None:
        return circ
    if circ is None:
        return rect
    square = rect.shape.width >= 0.85 * rect.shape.length
    if circ.rms + prefer_circle_by < rect.rms or (square and circ.rms <= rect.rms + 0.0015):
        return replace(circ, rival_rms=rect.rms, rival=rect.shape)
    return replace(rect, rival_rms=circ.rms, rival=circ.shape)
