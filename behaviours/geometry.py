"""Pure table-plane geometry of the paper's pipeline: rectangles, scan lines, rays, grasp lattice.

Everything here is plain numpy on 2-D points of the table plane (x lateral,
y away from the robot base, metres), with no pybullet and no py_trees, so it
is unit-tested on its own and reused by the behaviours:

* :class:`Rect` -- the pad footprint's bounding rectangle (the paper's area
  ``P``), inflated by a margin and clipped to the workspace;
* :func:`get_start_end` / :func:`inside_area` / :func:`scan_lines` -- Alg. 1's
  ``GetStartEnd`` and ``InsideArea``: scan lines from the rear-left corner
  towards the robot base, spaced by the gripper's effective width;
* :func:`get_orth_start_end` -- Alg. 1's ``GetOrthStartEnd``: the corrective
  scan orthogonal to the first one, towards the first contact ``p1``;
* :func:`ray_intersection` -- the centre estimate ``c = r1 ∩ r2``;
* :func:`grasp_lattice` / :func:`lattice_pose` -- the initial grasp and its
  fixed lattice of alternatives (behind, sideways, rotation);
* :func:`sweep_positions` / :func:`no_gap_step` -- the rough scan's lateral
  positions and a step that leaves no gap an object could hide in.

"Left" and "right" are as seen from the robot looking along +y: right is +x.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Rect",
    "ScanLine",
    "LatticeEntry",
    "as_xy",
    "unit",
    "get_start_end",
    "inside_area",
    "scan_lines",
    "get_orth_start_end",
    "ray_intersection",
    "grasp_lattice",
    "lattice_pose",
    "sweep_positions",
    "no_gap_step",
    "covered_width",
    "yaw_of",
    "quat_from_matrix",
    "tool_quat",
    "probe_down_quat",
    "lateral_grasp_quat",
]


def as_xy(p: Sequence[float] | np.ndarray) -> np.ndarray:
    """The first two coordinates of a point as a float array of shape (2,)."""
    a = np.asarray(p, dtype=float).reshape(-1)
    if a.size < 2:
        raise ValueError(f"expected a point with at least 2 coordinates (got {a.size})")
    return a[:2].copy()


def unit(v: Sequence[float] | np.ndarray) -> np.ndarray:
    """``v`` scaled to length 1; raises ValueError for a (near-)zero vector."""
    a = as_xy(v)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ValueError("cannot normalise a zero-length direction")
    return a / n


def yaw_of(v: Sequence[float] | np.ndarray) -> float:
    """The angle (rad) of a table-plane direction from +x, counter-clockwise."""
    a = as_xy(v)
    return float(math.atan2(a[1], a[0]))


# --------------------------------------------------------------------------- rectangles


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle on the table: ``[xmin, xmax] x [ymin, ymax]`` (m).

    The rough scan's result: the contacting pad's footprint is an upper bound
    of where the object is; the precise localization scans inside it.
    """

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def __post_init__(self) -> None:
        if not (self.xmin <= self.xmax and self.ymin <= self.ymax):
            raise ValueError(
                f"rectangle bounds out of order (x {self.xmin}..{self.xmax}, "
                f"y {self.ymin}..{self.ymax})"
            )

    @classmethod
    def from_corners(cls, corners: Iterable[Sequence[float]]) -> Rect:
        """The bounding rectangle of points (a footprint's corners, possibly rotated)."""
        pts = np.asarray([as_xy(c) for c in corners], dtype=float)
        if pts.size == 0:
            raise ValueError("a rectangle needs at least one corner")
        return cls(
            float(pts[:, 0].min()),
            float(pts[:, 0].max()),
            float(pts[:, 1].min()),
            float(pts[:, 1].max()),
        )

    @property
    def width(self) -> float:
        """Extent along x (lateral)."""
        return self.xmax - self.xmin

    @property
    def depth(self) -> float:
        """Extent along y (away from the base)."""
        return self.ymax - self.ymin

    @property
    def center(self) -> np.ndarray:
        """The rectangle's centre (x, y)."""
        return np.array([(self.xmin + self.xmax) / 2.0, (self.ymin + self.ymax) / 2.0])

    def corners(self) -> tuple[tuple[float, float], ...]:
        """The four corners counter-clockwise from (xmin, ymin)."""
        return (
            (self.xmin, self.ymin),
            (self.xmax, self.ymin),
            (self.xmax, self.ymax),
            (self.xmin, self.ymax),
        )

    def inflate(self, margin: float) -> Rect:
        """Grown by ``margin`` on every side (the paper's "slightly inflated" footprint).

        A negative margin shrinks it, never past its centre.
        """
        cx, cy = (float(v) for v in self.center)
        hw = max(self.width / 2.0 + margin, 0.0)
        hd = max(self.depth / 2.0 + margin, 0.0)
        return Rect(cx - hw, cx + hw, cy - hd, cy + hd)

    def clip(self, x_range: Sequence[float], y_range: Sequence[float]) -> Rect | None:
        """The part inside the workspace ranges, or None when they do not overlap."""
        xmin, xmax = max(self.xmin, x_range[0]), min(self.xmax, x_range[1])
        ymin, ymax = max(self.ymin, y_range[0]), min(self.ymax, y_range[1])
        if xmin > xmax or ymin > ymax:
            return None
        return Rect(xmin, xmax, ymin, ymax)

    def contains(self, p: Sequence[float] | np.ndarray, tol: float = 1e-9) -> bool:
        """Whether the point lies inside (borders included, up to ``tol``)."""
        if type(p) is tuple and len(p) >= 2:  # a footprint corner: no array needed
            x, y = float(p[0]), float(p[1])
        else:
            x, y = as_xy(p)
        return self.xmin - tol <= x <= self.xmax + tol and self.ymin - tol <= y <= self.ymax + tol


# --------------------------------------------------------------------------- Alg. 1 scan lines


@dataclass(frozen=True)
class ScanLine:
    """One Cartesian-linear scan: from ``start`` (S) to ``end`` (G) in the table plane."""

    start: tuple[float, float]
    end: tuple[float, float]
    index: int = 0

    @property
    def s(self) -> np.ndarray:
        """The start point S as an array."""
        return np.asarray(self.start, dtype=float)

    @property
    def g(self) -> np.ndarray:
        """The end point G as an array."""
        return np.asarray(self.end, dtype=float)

    @property
    def direction(self) -> np.ndarray:
        """Unit direction from S to G (the paper's v when contact occurs on it)."""
        return unit(self.g - self.s)

    @property
    def length(self) -> float:
        """Distance from S to G."""
        return float(np.linalg.norm(self.g - self.s))


def _first_x(rect: Rect, w: float) -> float:
    # The first line's probe has its left side on the rectangle's left edge;
    # a rectangle narrower than the probe gets one line through its centre.
    return rect.xmin + w / 2.0 if rect.width > w else float(rect.center[0])


def get_start_end(
    rect: Rect,
    w: float,
    previous: ScanLine | None = None,
    *,
    start_margin: float = 0.0,
    end_margin: float = 0.0,
) -> ScanLine:
    """Alg. 1's ``GetStartEnd``: the first scan line, or the one after ``previous``.

    Lines run from the rear of the rectangle (``ymax + start_margin``, away from
    the base) towards the robot base (``ymin - end_margin``); the first one is at
    the left (``xmin``) side with the probe of width ``w`` just inside the
    rectangle, each next one ``w`` further right, so the probes' strips tile the
    rectangle without gaps.
    """
    if w <= 0:
        raise ValueError(f"scan line spacing must be positive (got {w})")
    if previous is None:
        x, index = _first_x(rect, w), 0
    else:
        x, index = float(previous.start[0]) + w, previous.index + 1
    return ScanLine((x, rect.ymax + start_margin), (x, rect.ymin - end_margin), index)


def inside_area(rect: Rect, line: ScanLine, w: float) -> bool:
    """Alg. 1's ``InsideArea``: whether the line's probe strip still overlaps the rectangle.

    The strip is ``[x - w/2, x + w/2]``; once its left side is past ``xmax`` the
    rightmost scan has been done.
    """
    x = float(line.start[0])
    if line.index == 0:
        return True
    return x - w / 2.0 < rect.xmax - 1e-9


def scan_lines(
    rect: Rect, w: float, *, start_margin: float = 0.0, end_margin: float = 0.0
) -> list[ScanLine]:
    """Every scan line of Alg. 1 for ``rect`` and spacing ``w``, left to right."""
    lines: list[ScanLine] = []
    line = get_start_end(rect, w, start_margin=start_margin, end_margin=end_margin)
    while inside_area(rect, line, w):
        lines.append(line)
        line = get_start_end(rect, w, line, start_margin=start_margin, end_margin=end_margin)
    return lines


def get_orth_start_end(
    rect: Rect,
    w: float,
    line: ScanLine,
    p1: Sequence[float] | np.ndarray,
    *,
    depth: float = 0.04,
    side_clearance: float | None = None,
    end_margin: float = 0.0,
    probe_half_depth: float = 0.0,
) -> ScanLine:
    """Alg. 1's ``GetOrthStartEnd``: the corrective scan orthogonal to ``line`` towards ``p1``.

    ``p1`` is the probe (TCP) position at the first contact. The object lies in
    front of it along the line's direction ``v1``; the orthogonal scan runs at
    ``depth`` beyond the probe's front face (``probe_half_depth`` ahead of the
    TCP) so that it crosses the object, starting ``side_clearance`` (default
    ``w``, i.e. on the previous, free scan line) to the left of ``p1`` and
    moving in ``v2 = v1`` rotated by +90 degrees (towards +x for a line that
    runs towards the base) until past the rectangle's far side.
    """
    v1 = line.direction
    v2 = np.array([-v1[1], v1[0]])  # v1 rotated +90 deg: (0,-1) -> (1, 0)
    p = as_xy(p1)
    clearance = w if side_clearance is None else side_clearance
    through = p + v1 * (probe_half_depth + depth)
    start = through - v2 * clearance
    # Run until the probe has left the rectangle on the far side along v2.
    corners = np.asarray(rect.corners())
    reach = float(np.max((corners - start) @ v2)) + w / 2.0 + end_margin
    reach = max(reach, clearance + w)
    end = start + v2 * reach
    return ScanLine((float(start[0]), float(start[1])), (float(end[0]), float(end[1])), line.index)


# --------------------------------------------------------------------------- centre estimate


def ray_intersection(
    p1: Sequence[float] | np.ndarray,
    v1: Sequence[float] | np.ndarray,
    p2: Sequence[float] | np.ndarray,
    v2: Sequence[float] | np.ndarray,
    *,
    min_angle_deg: float = 10.0,
) -> np.ndarray | None:
    """The intersection of the lines ``p1 + s v1`` and ``p2 + t v2`` (the paper's ``c``).

    Returns None when the rays are (near-)parallel: the angle between them is
    below ``min_angle_deg``, so the intersection is ill-conditioned or absent.
    """
    a, b = as_xy(p1), as_xy(p2)
    d1, d2 = unit(v1), unit(v2)
    cross = float(d1[0] * d2[1] - d1[1] * d2[0])  # sin of the angle between them
    if abs(cross) < math.sin(math.radians(min_angle_deg)):
        return None
    diff = b - a
    s = float(diff[0] * d2[1] - diff[1] * d2[0]) / cross
    return a + s * d1


# --------------------------------------------------------------------------- grasp lattice


@dataclass(frozen=True)
class LatticeEntry:
    """One grasp pose relative to the initial one, from the gripper's point of view.

    ``behind``: metres back from the centre towards the gripper (the gripper
    stops short of the initial pose); ``side``:
    metres to the gripper's left (+) or right (-); ``yaw``: rotation (rad) of
    the approach direction about the centre, counter-clockwise.
    """

    behind: float = 0.0
    side: float = 0.0
    yaw: float = 0.0


def _span(lo: float, hi: float, n: int) -> list[float]:
    if n <= 1:
        return [0.0 if lo <= 0.0 <= hi else (lo + hi) / 2.0]
    return [float(v) for v in np.linspace(lo, hi, n)]


def grasp_lattice(
    behind: Sequence[float] = (0.0, 0.04, 3),
    side: Sequence[float] = (-0.045, 0.045, 5),
    yaw_deg: Sequence[float] = (-30.0, 30.0, 3),
    *,
    max_poses: int | None = None,
) -> list[LatticeEntry]:
    """The initial grasp followed by the paper's fixed lattice of alternatives.

    Each argument is ``(low, high, count)``: evenly spaced values, so the
    paper's lattice (0-40 mm behind, -45-45 mm sideways, -30-30 degrees) is the
    default. The first entry is always the initial grasp (0, 0, 0); the others
    follow in order of growing normalised offset (small corrections first), with
    ties broken deterministically. ``max_poses`` caps the list's length.
    """
    b_lo, b_hi, b_n = behind
    s_lo, s_hi, s_n = side
    y_lo, y_hi, y_n = yaw_deg
    bs, ss, ys = (
        _span(b_lo, b_hi, int(b_n)),
        _span(s_lo, s_hi, int(s_n)),
        _span(y_lo, y_hi, int(y_n)),
    )
    scale = (
        max(abs(b_lo), abs(b_hi), 1e-9),
        max(abs(s_lo), abs(s_hi), 1e-9),
        max(abs(y_lo), abs(y_hi), 1e-9),
    )
    entries = {(round(b, 9), round(s, 9), round(y, 9)) for b, s, y in itertools.product(bs, ss, ys)}
    entries.discard((0.0, 0.0, 0.0))

    def cost(e: tuple[float, float, float]) -> tuple[float, float, float, float]:
        n = (abs(e[0]) / scale[0]) ** 2 + (abs(e[1]) / scale[1]) ** 2 + (abs(e[2]) / scale[2]) ** 2
        return (round(n, 9), abs(e[2]), abs(e[1]), e[0] + e[1] + e[2])

    ordered = [LatticeEntry(0.0, 0.0, 0.0)] + [
        LatticeEntry(b, s, math.radians(y)) for b, s, y in sorted(entries, key=cost)
    ]
    if max_poses is not None:
        ordered = ordered[: max(int(max_poses), 1)]
    return ordered


def lattice_pose(
    center: Sequence[float] | np.ndarray,
    approach: Sequence[float] | np.ndarray,
    entry: LatticeEntry,
) -> tuple[np.ndarray, np.ndarray]:
    """The gripper's target (x, y) and approach direction for one lattice entry.

    The approach direction (the paper's ``v2`` for the initial grasp) is
    rotated about the centre by ``entry.yaw``; the target is moved back along
    it by ``entry.behind`` and sideways (to the gripper's left) by ``entry.side``.
    """
    c = as_xy(center)
    d = unit(approach)
    cy, sy = math.cos(entry.yaw), math.sin(entry.yaw)
    d = np.array([cy * d[0] - sy * d[1], sy * d[0] + cy * d[1]])
    left = np.array([-d[1], d[0]])
    return c - d * entry.behind + left * entry.side, d


# --------------------------------------------------------------------------- rough scan


def sweep_positions(
    lo: float, hi: float, step: float, *, direction: str = "right_to_left"
) -> list[float]:
    """Lateral positions of the rough scan from one end of ``[lo, hi]`` to the other.

    ``right_to_left`` (the paper's choice) starts at ``hi`` (+x is right) and
    ends exactly at ``lo``; ``left_to_right`` the reverse. The last step is
    shortened so the end position is always visited.
    """
    if step <= 0:
        raise ValueError(f"sweep step must be positive (got {step})")
    if hi < lo:
        raise ValueError(f"sweep range out of order ({lo} > {hi})")
    if direction not in ("right_to_left", "left_to_right"):
        raise ValueError(
            f"sweep direction must be 'right_to_left' or 'left_to_right' (got {direction!r})"
        )
    n = max(int(math.ceil((hi - lo) / step - 1e-9)), 0)
    xs = [hi - i * step for i in range(n)] + [lo]
    if n == 0:
        xs = [hi] if hi == lo else [hi, lo]
    if direction == "left_to_right":
        xs = [lo + hi - x for x in xs]
    return [float(x) for x in xs]


def covered_width(rects: Iterable[Rect], y_range: Sequence[float], samples: int = 50) -> float:
    """The narrowest lateral extent the rectangles cover over ``y_range``.

    For each sampled y, the widest single rectangle that spans it counts (a
    conservative union); a y no rectangle spans gives 0. This is the strip one
    descent of the arm senses with its pads.
    """
    rs = list(rects)
    widths = []
    for y in np.linspace(y_range[0], y_range[1], max(samples, 2)):
        w = [r.width for r in rs if r.ymin - 1e-9 <= y <= r.ymax + 1e-9]
        widths.append(max(w) if w else 0.0)
    return float(min(widths)) if widths else 0.0


def no_gap_step(strip_width: float, object_size: float, *, safety: float = 0.9) -> float:
    """The largest lateral step for which no object of ``object_size`` fits between strips.

    Descents ``step`` apart each sense a strip ``strip_width`` wide; the gap
    between strips is ``step - strip_width``, and an object narrower than that
    could be missed, so ``step < strip_width + object_size``; ``safety`` (<= 1)
    keeps a margin.
    """
    if object_size <= 0:
        raise ValueError(f"object size must be positive (got {object_size})")
    return max(safety * (max(strip_width, 0.0) + object_size), 0.01)


# --------------------------------------------------------------------------- tool orientation


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a 3x3 rotation matrix (Shepperd's method).

    Not :func:`hardware.transforms.matrix_to_quat`: on a tie between diagonal terms this
    one takes the later axis, which gives the same rotation with other last bits, and
    the simulated runs (chaotic, as contact physics is) follow those bits. Moving the tool
    planning over to the shared function is a change of results to measure on campaigns.
    """
    m = np.asarray(R, dtype=float)
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    qa = np.asarray(q, dtype=float)
    qa /= np.linalg.norm(qa)
    return qa if qa[3] >= 0 else -qa


def tool_quat(approach: Sequence[float], jaw_axis: Sequence[float]) -> np.ndarray:
    """The TCP orientation whose z axis is ``approach`` and whose y axis is ``jaw_axis``.

    UR convention: the tool's z axis points out of the flange (the approach);
    the gripper's jaws open along the tool's y axis. ``jaw_axis`` is made
    orthogonal to ``approach`` first; both are 3-D vectors in the base frame.
    """
    z = np.asarray(approach, dtype=float)
    z = z / np.linalg.norm(z)
    y = np.asarray(jaw_axis, dtype=float)
    y = y - z * float(np.dot(y, z))
    ny = float(np.linalg.norm(y))
    if ny < 1e-9:
        raise ValueError("the jaw axis must not be parallel to the approach")
    y = y / ny
    x = np.cross(y, z)
    return quat_from_matrix(np.column_stack([x, y, z]))


def probe_down_quat(scan_dir: Sequence[float], jaws_across: bool = False) -> np.ndarray:
    """Tool pointing down (probe for F/T scans); jaws along the 2-D ``scan_dir`` by default.

    With the jaws along the scan direction the side facing the object is one
    finger's face (the gripper's ``effective_width``, RG6-like: 6 cm); with
    ``jaws_across`` it is the gripper's wide side instead.
    """
    d = unit(scan_dir)
    across = np.array([-d[1], d[0], 0.0])
    along = np.array([d[0], d[1], 0.0])
    return tool_quat((0.0, 0.0, -1.0), across if jaws_across else along)


def lateral_grasp_quat(approach_dir: Sequence[float]) -> np.ndarray:
    """Tool horizontal along the 2-D ``approach_dir`` with the jaws parallel to the table.

    The paper's lateral grasp: fingers close in the table plane, across the
    approach direction.
    """
    d = unit(approach_dir)
    return tool_quat((d[0], d[1], 0.0), (-d[1], d[0], 0.0))
