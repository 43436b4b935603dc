"""The AIRSKIN-like skin: 10 pads on the arm, pressure from contact forces, touch detectors.

Layout (the authors' earlier simulator, FACTS.md): upper arm 4 pads (one near
the shoulder, two long pads mid-link, one near the elbow), forearm 4 (the same
pattern), one on wrist 1, one on wrist 2. Each pad is a thin flat box that is
part of its link's collision shape; its sensitive face is the pad frame's +z.
Pads are named after the side they face in the *stretched posture* of the
rough scan (arm stretched forward over the table, see docs/sim.md): ``bottom``
pads and the joint pads face the table, ``top`` pads face up.

Each pad reads the summed normal force (N) of the contacts on it, averaged
over the sample period, plus Gaussian noise: AIRSKIN measures the pressure
change of an air chamber, which grows with the contact force; one pad is one
sensor. Samples come at ``rates.skin_hz`` (30 Hz, as the paper's controller)
of rig time, whatever the tick rate. Faults from the scene: dropout bursts
(temporary false negatives), dead pads, extra noise.

The touch detector is the real driver's, :class:`hardware.touch.TouchArray`
over the ten pads (the authors' mean of the last ``window`` samples plus ``k``
standard deviations, at least ``threshold``, with hysteresis), configured by
the scene's ``detector``; the baseline window is frozen while a pad is in
contact, so a contact stays reported until the pressure drops or
:meth:`SimSkin.reset_detector`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np

from hardware.footprint import box_corners_local, project_boxes
from hardware.interfaces import Footprint, PadGeometry, PadReading
from hardware.touch import TouchArray, TouchParams
from hardware.transforms import matrix_to_quat, pose_matrix

__all__ = ["PADS", "PAD_NAMES", "PAD_LINKS", "SimSkin", "pad_matrix"]

# Tube centre lines in the link frames (along the joint axis, like the real UR10e's
# shoulder/elbow offsets) and the radius at which the pads' inner faces sit.
UPPER_ARM_Z = 0.176
FOREARM_Z = 0.039
UPPER_ARM_PAD_R = 0.075
FOREARM_PAD_R = 0.065
WRIST_R = 0.06
PAD_T = 0.02
A2 = -0.6127
A3 = -0.57155

#: Link names as the pads (and PadGeometry.link) use them.
PAD_LINKS = ("upper_arm", "forearm", "wrist1", "wrist2")


def _quat_from_axes(
    x: tuple[float, float, float], z: tuple[float, float, float]
) -> tuple[float, ...]:
    """Quaternion (x, y, z, w) of the frame with axes x, y = z cross x, z (link frame)."""
    xa, za = np.asarray(x, float), np.asarray(z, float)
    ya = np.cross(za, xa)
    return tuple(float(v) for v in matrix_to_quat(np.column_stack([xa, ya, za])))


def _tube_pad(
    name: str, link: str, u: float, length: float, width: float, z: float, r: float, up: bool
) -> PadGeometry:
    """A pad on a link tube (the link runs along -x of its frame), facing -y (bottom) or +y (top)."""
    n = (0.0, 1.0, 0.0) if up else (0.0, -1.0, 0.0)
    off = (-u, n[1] * (r + PAD_T / 2.0), z)
    return PadGeometry(name, link, off, _quat_from_axes((1.0, 0.0, 0.0), n), (length, width), PAD_T)


#: The ten pads, in a fixed order (the index of a pad in readings()).
PADS: tuple[PadGeometry, ...] = (
    _tube_pad(
        "upper_arm_shoulder", "upper_arm", 0.085, 0.13, 0.15, UPPER_ARM_Z, UPPER_ARM_PAD_R, False
    ),
    _tube_pad(
        "upper_arm_bottom", "upper_arm", 0.365, 0.40, 0.15, UPPER_ARM_Z, UPPER_ARM_PAD_R, False
    ),
    _tube_pad("upper_arm_top", "upper_arm", 0.365, 0.40, 0.15, UPPER_ARM_Z, UPPER_ARM_PAD_R, True),
    _tube_pad(
        "upper_arm_elbow", "upper_arm", 0.630, 0.12, 0.15, UPPER_ARM_Z, UPPER_ARM_PAD_R, False
    ),
    _tube_pad("forearm_elbow", "forearm", -0.005, 0.12, 0.12, FOREARM_Z, FOREARM_PAD_R, False),
    _tube_pad("forearm_bottom", "forearm", 0.220, 0.32, 0.12, FOREARM_Z, FOREARM_PAD_R, False),
    _tube_pad("forearm_top", "forearm", 0.220, 0.32, 0.12, FOREARM_Z, FOREARM_PAD_R, True),
    _tube_pad("forearm_wrist", "forearm", 0.445, 0.12, 0.12, FOREARM_Z, FOREARM_PAD_R, False),
    # wrist 1: on the housing (axis z of its frame), on the side facing the table when stretched
    PadGeometry(
        "wrist1",
        "wrist1",
        (0.0, WRIST_R + PAD_T / 2.0, 0.11),
        _quat_from_axes((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
        (0.12, 0.12),
        PAD_T,
    ),
    # wrist 2: on the end cap of its housing (axis z of its frame, up when stretched)
    PadGeometry(
        "wrist2",
        "wrist2",
        (0.0, 0.0, 0.17 + PAD_T / 2.0),
        (0.0, 0.0, 0.0, 1.0),
        (0.12, 0.12),
        PAD_T,
    ),
)

#: Pad names in order.
PAD_NAMES: tuple[str, ...] = tuple(p.name for p in PADS)


def pad_matrix(pad: PadGeometry) -> np.ndarray:
    """The pad centre frame in its link frame, as a 4x4 matrix."""
    return pose_matrix(pad.offset, pad.quat)


class SimSkin:
    """The skin of the simulated rig (implements :class:`hardware.interfaces.Skin`).

    The rig feeds it the robot's contact points every physics substep
    (:meth:`accumulate`) and asks for a sample at the skin rate (:meth:`sample`).
    ``link_pose(link_index)`` returns a link's world frame as a 4x4 matrix and
    ``link_inverse`` its inverse (the rig caches both per substep).
    """

    def __init__(
        self,
        pad_links: dict[str, int],
        link_pose: Callable[[int], np.ndarray],
        rng: np.random.Generator,
        noise: float,
        detector: dict,
        faults: dict,
        clock: Callable[[], float],
        link_inverse: Callable[[int], np.ndarray] | None = None,
        fidelity: dict | None = None,
    ) -> None:
        self._link_pose = link_pose
        self._link_inverse = link_inverse or (lambda link: np.linalg.inv(link_pose(link)))
        self._footprints: list[Footprint] | None = None
        self._box_half = np.array([(p.size[0] / 2, p.size[1] / 2, p.thickness / 2) for p in PADS])
        self._now = clock
        self._rng = rng
        self._pads = PADS
        self._index = {p.name: i for i, p in enumerate(PADS)}
        self._pad_link = np.array([pad_links[p.link] for p in PADS])
        # for the footprints, asked every tick of a descent: plain ints, each link once,
        # and the pads' corners in their own frames
        self._pad_link_ints = [int(k) for k in self._pad_link]
        self._footprint_links = sorted(set(self._pad_link_ints))
        self._box_corners = box_corners_local(self._box_half)
        self._T_local = [pad_matrix(p) for p in PADS]
        self._T_local_inv = [np.linalg.inv(T) for T in self._T_local]
        # contact attribution box (pad frame): the pad, a little larger, deeper on the inside
        self._half = [
            np.array([p.size[0] / 2 + 0.01, p.size[1] / 2 + 0.01, p.thickness / 2 + 0.01])
            for p in PADS
        ]
        self._by_link: dict[int, list[int]] = {}
        for i, li in enumerate(self._pad_link):
            self._by_link.setdefault(int(li), []).append(i)
        self._noise = float(noise) + float(faults.get("skin_noise", 0.0))
        self._dropout = float(faults.get("pad_dropout", 0.0))
        self._dropout_s = float(faults.get("dropout_s", 0.3))
        self._dead = np.array([p.name in set(faults.get("dead_pads", [])) for p in PADS])
        #: The touch detector's settings (the scene's ``detector``).
        self.detector_params = TouchParams(**detector)
        self._detector = TouchArray(len(PADS), self.detector_params)
        n = len(PADS)
        self._acc = np.zeros(n)
        self._force_now = np.zeros(n)
        self._any_now = False
        self._dropped = np.zeros(n, dtype=bool)
        self._pressure = np.zeros(n)
        self._contact = np.zeros(n, dtype=bool)
        self._stamp = 0.0
        fid = dict(fidelity or {})
        #: Seconds from the end of a sample to its reading (fidelity.skin_latency_s).
        self.latency = float(fid.get("skin_latency_s", 0.0))
        ref = float(fid.get("skin_area_ref", 0.0))
        #: Each pad's pressure per newton of contact force (fidelity.skin_area_ref / its area).
        self.gain = np.array([ref / (p.size[0] * p.size[1]) if ref > 0 else 1.0 for p in PADS])
        # samples taken but not yet delivered: (stamp, pressure, contact)
        self._queue: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self._period = 1.0 / 30.0
        self._readings: list[PadReading] | None = None
        #: Samples taken since the rig (re)started.
        self.sample_count = 0

    # ------------------------------------------------------------------ rig side

    def set_period(self, period: float) -> None:
        """The sample period in rig seconds (the rig sets it from ``rates.skin_hz``)."""
        self._period = float(period)

    def accumulate(self, contacts: tuple) -> None:
        """Add one substep's contact forces (pybullet contact points with the robot as A).

        The rig calls it only for substeps with contacts, and once with ``()`` when
        the contacts end; :meth:`sample` is told how many substeps its period had.
        """
        if not contacts:
            if self._any_now:
                self._force_now = np.zeros(len(PADS))
                self._any_now = False
            return
        f = np.zeros(len(PADS))
        for c in contacts:
            link = c[3]
            pads = self._by_link.get(link)
            if pads is None:
                continue
            T = self._link_inverse(link)
            pl = T[:3, :3] @ np.asarray(c[5]) + T[:3, 3]
            best, best_d = -1, math.inf
            for i in pads:
                Ti = self._T_local_inv[i]
                pp = Ti[:3, :3] @ pl + Ti[:3, 3]
                excess = np.maximum(np.abs(pp) - self._half[i], 0.0)
                d = float(excess.max())
                if d < best_d:
                    best, best_d = i, d
            if best >= 0 and best_d <= 0.0:
                f[best] += c[9]
        self._force_now = f
        self._any_now = True
        self._acc += f

    def sample(self, stamp: float, substeps: int) -> None:
        """Close a sample period of ``substeps`` substeps: mean force + noise, faults, detectors."""
        n = len(PADS)
        mean = self._acc * (self.gain / max(substeps, 1))
        self._acc[:] = 0.0
        p = mean + self._rng.normal(0.0, self._noise, n) if self._noise > 0 else mean.copy()
        if self._dropout > 0:
            dt = self._period
            start = (
                self._rng.random(n) < self._dropout / (self._dropout_s * (1.0 - self._dropout)) * dt
            )
            end = self._rng.random(n) < dt / self._dropout_s
            self._dropped = np.where(self._dropped, ~end, start)
        dead = self._dead | self._dropped
        if dead.any():
            p = np.where(dead, self._rng.normal(0.0, self._noise, n) if self._noise > 0 else 0.0, p)
        contact = self._detector.update(p).copy()
        self.sample_count += 1
        if self.latency <= 0:
            self._pressure, self._contact, self._stamp = p, contact, stamp
            self._readings = None
            return
        self._queue.append((stamp, p, contact))

    def _deliver(self) -> None:
        """Make the samples whose latency has passed the latest reading."""
        q = self._queue
        if not q:
            return
        due = self._now() - self.latency + 1e-9
        item = None
        while q and q[0][0] <= due:
            item = q.popleft()
        if item is not None:
            self._stamp, self._pressure, self._contact = item
            self._readings = None

    def true_forces(self) -> dict[str, float]:
        """Noise-free pad forces of the last substep (tests and diagnostics only)."""
        return {p.name: float(f) for p, f in zip(PADS, self._force_now, strict=True)}

    # ------------------------------------------------------------------ Skin protocol

    def pads(self) -> list[PadGeometry]:
        """Every pad's geometry (link, offset and orientation in the link frame, size)."""
        return list(self._pads)

    def readings(self) -> list[PadReading]:
        """The latest sample of every pad (delivered ``latency`` s after it was taken)."""
        self._deliver()
        if self._readings is None:
            self._readings = [
                PadReading(p.name, float(self._pressure[i]), bool(self._contact[i]), self._stamp)
                for i, p in enumerate(self._pads)
            ]
        return list(self._readings)

    def contacts(self) -> list[str]:
        """Names of the pads whose touch detector fired on the latest delivered sample."""
        self._deliver()
        return [p.name for i, p in enumerate(self._pads) if self._contact[i]]

    def footprint(self, pad: str) -> Footprint:
        """The pad's rectangle projected on the table at the current arm pose, and its lowest z."""
        i = self._index.get(pad)
        if i is None:
            raise KeyError(f"unknown pad {pad!r}; pads: {', '.join(PAD_NAMES)}")
        if self._footprints is None:
            self._footprints = self._all_footprints()
        return self._footprints[i]

    def _all_footprints(self) -> list[Footprint]:
        """Every pad's footprint at the current pose, in one pass (link poses read once each)."""
        links = {k: self._link_pose(k) for k in self._footprint_links}
        T = np.stack(
            [links[k] @ L for k, L in zip(self._pad_link_ints, self._T_local, strict=True)]
        )
        rect, low, high = project_boxes(T, self._box_half, self._box_corners)
        return [
            Footprint(pad=p.name, corners=tuple(map(tuple, r)), min_z=lo, max_z=hi)
            for p, r, lo, hi in zip(
                self._pads, rect.tolist(), low.tolist(), high.tolist(), strict=True
            )
        ]

    def moved(self) -> None:
        """The arm moved (the rig steps physics): footprints are computed afresh when asked."""
        self._footprints = None

    def reset_detector(self) -> None:
        """Restart every pad's baseline (after a contact was handled)."""
        self._detector.reset()
        self._contact = np.zeros(len(PADS), dtype=bool)
        for _stamp, _p, contact in self._queue:
            contact[:] = False
        self._readings = None
