"""Campaigns: each a list of configurations times repetitions, expanded to one spec per run.

A campaign expands to a list of :class:`RunSpec`, one per run. Runs are ordered
repetition-major (every configuration once, then every configuration again,
...), and a run's index is ``rep * n_configs + config``: so ``--limit N`` still
covers the configurations evenly, and raising ``--reps`` later only appends
runs, keeping every index, seed and result already stored.

The paper's campaigns are shipped as campaign files, ``campaigns/NAME.yaml``
(the format: :mod:`bt_blind.experiments.campaignfile`, docs/experiments.md);
the constants below are their layouts, which the report draws on (paper,
Section "Experiments"; numbers in FACTS.md):

* ``position-grid``: the can on a 16 x 16 grid, x -0.30..0.30, y 0.30..0.90, 4 cm step, 5 reps;
* ``shapes``: 5 objects at (0, 0.6), rotations 90, 45, 0, -45, -90 deg (the can once), 10 reps;
* ``clutter-2``: the 20 ordered pairs of distinct objects at (0.25, 0.75) and (-0.2, 0.55), 10 reps;
* ``clutter-3``: the 60 ordered triples at those two and (0, 0.6), 10 reps;
* ``baseline``: empty table and the can at (0, 0.6), the skin tree against the
  end-effector-only tree, 5 reps (rig times; longer time limit, see below).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from bt_blind.errors import UsageError
from bt_blind.experiments.seeds import run_seed

__all__ = [
    "Placement",
    "Config",
    "RunSpec",
    "Campaign",
    "OBJECTS",
    "ROTATIONS",
    "GRID_X",
    "GRID_Y",
    "CLUTTER_POSITIONS",
    "SKIN_TREE",
    "BASELINE_TREE",
    "RUN_TIME_LIMIT_S",
    "BASELINE_TIME_LIMIT_S",
]

#: The five objects, in the order the report lists them.
OBJECTS: tuple[str, ...] = ("can", "block", "windex", "mustard", "bleach")
#: The shape campaign's rotations about the vertical axis, in degrees.
ROTATIONS: tuple[float, ...] = (90.0, 45.0, 0.0, -45.0, -90.0)
#: The position grid: 16 x 16 positions 4 cm apart (metres, robot base frame).
GRID_X: tuple[float, ...] = tuple(round(-0.30 + 0.04 * i, 4) for i in range(16))
GRID_Y: tuple[float, ...] = tuple(round(0.30 + 0.04 * i, 4) for i in range(16))
#: The clutter positions: the first two for pairs, all three for triples.
CLUTTER_POSITIONS: tuple[tuple[float, float], ...] = ((0.25, 0.75), (-0.2, 0.55), (0.0, 0.6))
#: The default tree (the paper's pipeline) and the end-effector-only baseline.
SKIN_TREE = "clear_table"
BASELINE_TREE = "baseline_ee_only"
#: A run ends when its tree ends or after this much rig time (paper: 10 minutes).
RUN_TIME_LIMIT_S = 600.0
#: The baseline's end-effector-only scan of the whole table takes about 1200 s on the
#: real robot (FACTS.md), so the 10-minute limit would cut it short: the baseline
#: campaign allows 40 minutes of rig time so that its times can be compared.
BASELINE_TIME_LIMIT_S = 2400.0


@dataclass(frozen=True)
class Placement:
    """One object on the table: its type, position (m) and rotation about z (deg)."""

    type: str
    x: float
    y: float
    yaw_deg: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """As stored in results: ``{"type", "xy": [x, y], "yaw_deg"}``."""
        return {"type": self.type, "xy": [self.x, self.y], "yaw_deg": self.yaw_deg}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Placement:
        """The inverse of :meth:`to_json`."""
        return cls(str(d["type"]), float(d["xy"][0]), float(d["xy"][1]), float(d["yaw_deg"]))


@dataclass(frozen=True)
class Config:
    """One configuration of a campaign: a label, the objects, and the factors the report groups by.

    ``tree`` (when set) replaces the campaign's tree for this configuration,
    e.g. the baseline's end-effector-only tree. ``scene`` holds the settings
    of a scene file besides its objects (friction, noise, faults, detector,
    rates, placement_jitter); None means the simulator's defaults.
    """

    label: str
    objects: tuple[Placement, ...]
    factors: dict[str, Any] = field(default_factory=dict)
    tree: str | None = None
    scene: dict[str, Any] | None = None


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs, picklable and JSON-able, so any worker on any machine can run it."""

    campaign: str
    index: int
    config: int
    rep: int
    label: str
    tree: str
    objects: tuple[Placement, ...]
    seed: int
    max_time: float = RUN_TIME_LIMIT_S
    rig: str = "sim"
    rate_hz: float = 50.0
    factors: dict[str, Any] = field(default_factory=dict)
    overrides: dict[str, str] = field(default_factory=dict)
    #: Simulator faults injected into the scene (``hardware.sim`` scene ``faults:`` keys).
    faults: dict[str, Any] = field(default_factory=dict)
    #: A scene file's settings besides its objects (None: the simulator's defaults).
    scene: dict[str, Any] | None = None
    #: Where the worker writes the run's tick log (None: no log), and which logs it keeps:
    #: ``failed`` (runs that did not bin every object) or ``all``.
    log: str | None = None
    keep_log: str = "failed"

    @property
    def run_id(self) -> str:
        """The run's identity in a results file: campaign name and index."""
        return f"{self.campaign}-{self.index:05d}"

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (objects as placement dicts)."""
        d = asdict(self)
        d["objects"] = [p.to_json() for p in self.objects]
        d["run_id"] = self.run_id
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> RunSpec:
        """The inverse of :meth:`to_json` (``run_id`` is recomputed)."""
        d = dict(d)
        d.pop("run_id", None)
        d["objects"] = tuple(Placement.from_json(p) for p in d["objects"])
        return cls(**d)

    def identity(self) -> dict[str, Any]:
        """The fields that make two specs the same run (what a stored result must match)."""
        return {
            "run_id": self.run_id,
            "label": self.label,
            "tree": self.tree,
            "seed": self.seed,
            "rig": self.rig,
        }


@dataclass(frozen=True)
class Campaign:
    """A named campaign: its configurations, default repetitions, seed, time limit and tree.

    Campaigns come from campaign files (:mod:`bt_blind.experiments.campaignfile`);
    ``source`` is that file. ``overrides`` (tree params) and ``faults`` are
    the file's; the command line's ``--set`` and ``--fault`` go over them.
    """

    name: str
    description: str
    config_list: tuple[Config, ...]
    reps: int
    max_time: float = RUN_TIME_LIMIT_S
    tree: str = SKIN_TREE
    rig: str = "sim"
    seed: int = 0
    overrides: dict[str, str] = field(default_factory=dict)
    faults: dict[str, Any] = field(default_factory=dict)
    source: str | None = None

    def configs(self) -> list[Config]:
        """The configurations, in a fixed order."""
        return list(self.config_list)

    def runs(
        self,
        *,
        reps: int | None = None,
        tree: str | None = None,
        seed: int | None = None,
        limit: int | None = None,
        max_time: float | None = None,
        overrides: dict[str, str] | None = None,
        faults: dict[str, Any] | None = None,
    ) -> list[RunSpec]:
        """The run specs: ``reps`` repetitions (default the campaign's), repetition-major.

        ``tree`` replaces the campaign's tree (not a configuration's own tree,
        so the baseline keeps its end-effector-only runs); ``limit`` keeps the
        first N runs; ``max_time`` overrides the rig-time limit per run;
        ``seed`` the campaign's seed; ``overrides`` and ``faults`` go over the
        campaign's own.
        """
        seed = self.seed if seed is None else seed
        overrides = {**self.overrides, **(overrides or {})}
        faults = {**self.faults, **(faults or {})}
        reps = self.reps if reps is None else reps
        if reps < 1:
            raise UsageError(f"--reps must be at least 1 (got {reps})")
        if limit is not None and limit < 1:
            raise UsageError(f"--limit must be at least 1 (got {limit})")
        if seed < 0:
            raise UsageError(f"--seed must be >= 0 (got {seed})")
        configs = self.configs()
        specs: list[RunSpec] = []
        for rep in range(reps):
            for ci, cfg in enumerate(configs):
                index = rep * len(configs) + ci
                specs.append(
                    RunSpec(
                        campaign=self.name,
                        index=index,
                        config=ci,
                        rep=rep,
                        label=cfg.label,
                        tree=cfg.tree or tree or self.tree,
                        objects=cfg.objects,
                        seed=run_seed(seed, index),
                        max_time=self.max_time if max_time is None else max_time,
                        rig=self.rig,
                        factors=dict(cfg.factors),
                        overrides=dict(overrides),
                        faults=dict(faults),
                        scene=None if cfg.scene is None else dict(cfg.scene),
                    )
                )
                if limit is not None and len(specs) >= limit:
                    return specs
        return specs
