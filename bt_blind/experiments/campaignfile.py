"""Campaign files: a campaign described in YAML, run by ``bt-blind experiment FILE.yaml``.

A campaign file names the tree (or trees) to run, the repetitions, seed, time
limit, tree params and simulator faults, and the configurations: scene files,
inline scene mappings, grids of one object over positions and rotations, and
the ordered permutations of objects over a list of positions. The paper's five
campaigns are shipped in this format (``campaigns/*.yaml``)::

    name: mine
    tree: clear_table            # or trees: [clear_table, {tree: clear_table_plus, label: plus}]
    reps: 1
    seed: 7
    max_time: 400
    params: {scan_speed: 0.06}   # tree params, as --set
    faults: {ft_noise: 0.5}      # scene faults for every run, as --fault
    scenes:                      # scene files (relative to this file) or inline scene mappings
      - objects: [{type: can, xy: [0.12, 0.68]}]
      - ../scenes/two_objects.yaml
    grid:                        # one configuration per point (a mapping or a list of them)
      object: can                # a type or a list of types
      x: [-0.1, 0.1, 0.2]        # [from, to, step], both ends included, or one number
      y: [0.6, 0.6, 0.1]
      yaw_deg: [0]               # a list of angles (or one)
    permutations:                # every ordered choice of distinct objects at the positions
      objects: [can, block, windex]
      positions: [[0.25, 0.75], [-0.2, 0.55]]
    sweep:                       # one factor at a time over a base scene (robustness curves)
      scene: {objects: [{type: can, xy: [0.0, 0.6]}]}   # inline or a file
      factors:                   # section.key of a numeric scene setting, or friction
        noise.ft: [0.4, 1.2, 3.6]
        fidelity.skin_latency_s: [0.0, 0.1]

Configurations are ordered scenes, then grids, then permutations; with several
trees each configuration runs under each tree in turn. Every mistake is a
:class:`~bt_blind.errors.UsageError` (exit 2) that reads ``file:line:col: message``.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import yaml

from bt_blind.errors import UsageError
from bt_blind.experiments.campaigns import (
    RUN_TIME_LIMIT_S,
    SKIN_TREE,
    Campaign,
    Config,
    Placement,
)
from bt_blind.rigs import located

__all__ = ["load_campaign_file", "parse_campaign", "grid_values"]

_TOP_KEYS = (
    "name",
    "description",
    "tree",
    "trees",
    "reps",
    "seed",
    "max_time",
    "params",
    "faults",
    "scenes",
    "grid",
    "permutations",
    "sweep",
)
_GRID_KEYS = ("object", "x", "y", "yaw_deg", "label")
_PERM_KEYS = ("objects", "positions")
_TREE_KEYS = ("tree", "label")
#: The scene settings a configuration keeps besides its objects (``Scene.to_dict`` keys),
#: where they differ from the simulator's defaults.
_SCENE_SETTINGS = (
    "friction",
    "noise",
    "faults",
    "detector",
    "rates",
    "placement_jitter",
    "profile",
    "fidelity",
)
_SWEEP_KEYS = ("scene", "factors")
#: The scene settings a sweep may vary: ``section.key`` of a numeric setting, or ``friction``.
_SWEEP_SECTIONS = ("noise", "faults", "fidelity")
#: A grid label's default: the object, its position and its rotation.
DEFAULT_GRID_LABEL = "{object} @ ({x:+.2f}, {y:.2f}) {yaw}"
#: At most this many points per grid axis (a typo in a step should not make a million runs).
MAX_AXIS_POINTS = 1000


def _fmt_deg(a: float) -> str:
    return f"{a:+g}°" if a else "0°"


def grid_values(start: float, stop: float, step: float) -> list[float]:
    """The values ``start, start + step, ...`` up to ``stop`` (included when on the step).

    Pure arithmetic on the index (no accumulated sums), rounded to the micrometre,
    so ``[-0.30, 0.30, 0.04]`` gives exactly the 16 grid coordinates.
    """
    n = math.floor((stop - start) / step + 1e-9) + 1
    return [round(start + i * step, 6) + 0.0 for i in range(n)]


class _Parser:
    """One campaign file: located YAML nodes to a :class:`Campaign`."""

    def __init__(self, text: str, path: str) -> None:
        from hardware.sim.scene import YamlDoc

        self.path = path
        self.base = Path(path).resolve().parent
        self.doc = self._located(YamlDoc, text, path)

    # ------------------------------------------------------------------ helpers

    def fail(self, node: yaml.Node | None, message: str) -> UsageError:
        """A UsageError reading ``file:line:col: message``."""
        return located(self.doc.error(node, message), UsageError)

    def _located(self, fn: Any, *args: Any) -> Any:
        """Run a scene-module reader, turning its HardwareInputError into a UsageError."""
        from hardware.errors import HardwareInputError

        try:
            return fn(*args)
        except HardwareInputError as e:
            raise located(e, UsageError) from None

    def mapping(self, node: yaml.Node, what: str, keys: tuple[str, ...]) -> dict[str, Any]:
        """Key -> (key node, value node), unknown and repeated keys refused."""
        return self._located(self.doc.mapping, node, what, keys)

    def number(self, node: yaml.Node, what: str, lo: float | None = None) -> float:
        """A finite number, at least ``lo`` when given."""
        return self._located(self.doc.number, node, what, lo)

    def integer(self, node: yaml.Node, what: str, lo: int) -> int:
        """An integer of at least ``lo`` (booleans refused)."""
        v = self.value(node)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise self.fail(node, f"{what} must be an integer >= {lo}, got {self.doc.kind(node)}")
        return int(v)

    def text(self, node: yaml.Node, what: str) -> str:
        """A non-empty string."""
        v = self.value(node)
        if not isinstance(v, str) or not v.strip():
            raise self.fail(node, f"{what} must be a non-empty string, got {self.doc.kind(node)}")
        return v

    def value(self, node: yaml.Node) -> Any:
        """The plain value of a node."""
        return self._located(self.doc.value, node)

    def items(self, node: yaml.Node) -> list[yaml.Node]:
        """A list node's items; a single mapping counts as a list of one."""
        if isinstance(node, yaml.SequenceNode):
            return list(node.value)
        return [node]

    # ------------------------------------------------------------------ parts

    def collect(self, fn: Any, *args: Any, default: Any = None) -> Any:
        """``fn(*args)``; its mistake, if any, is kept (``self.errors``) and ``default``
        returned, so one pass over the file reports the mistake of every part."""
        try:
            return fn(*args)
        except UsageError as e:
            self.errors.append(e)
            return default

    def parse(self) -> Campaign:
        """The campaign of the whole file; UsageError naming every part's mistake."""
        root = self.doc.root
        if root is None:
            raise UsageError(f"{self.path}:1:1: the campaign file is empty")
        top = self.mapping(root, "the campaign", _TOP_KEYS)
        self.errors: list[UsageError] = []
        name = Path(self.path).stem
        if "name" in top:
            name = self.collect(self.text, top["name"][1], "name", default=name)
        description = f"campaign file {self.path}"
        if "description" in top:
            description = self.collect(
                self.text, top["description"][1], "description", default=description
            )
        trees: list[tuple[str, str]] | None = None
        if "tree" in top and "trees" in top:
            self.errors.append(
                self.fail(top["trees"][0], "give either 'tree' or 'trees', not both")
            )
        else:
            trees = self.collect(self.trees, top)
        reps = self.collect(self.integer, top["reps"][1], "reps", 1) if "reps" in top else 1
        seed = self.collect(self.integer, top["seed"][1], "seed", 0) if "seed" in top else 0
        max_time = RUN_TIME_LIMIT_S
        if "max_time" in top:
            max_time = self.collect(self.number, top["max_time"][1], "max_time", 1e-9)
        faults = self.collect(self.faults, top["faults"][1], default={}) if "faults" in top else {}
        before = len(self.errors)
        configs: list[tuple[yaml.Node, Config]] = []
        if "scenes" in top:
            configs += self.collect(self.scenes, top["scenes"][1], default=[])
        for key, read in (("grid", self.grid), ("permutations", self.permutations)):
            if key in top:
                for g in self.collect(self.items, top[key][1], default=[]):
                    configs += self.collect(read, g, default=[])
        if "sweep" in top:
            configs += self.collect(self.sweep, top["sweep"][1], default=[])
        if not configs and len(self.errors) == before:
            self.errors.append(
                self.fail(
                    root,
                    "the campaign has no configurations: give 'scenes', 'grid', "
                    "'permutations' or 'sweep'",
                )
            )
        expanded: list[Config] = []
        overrides: dict[str, str] = {}
        if trees is not None:
            expanded = self.collect(self.under_trees, configs, trees, default=[])
            if "params" in top:
                overrides = self.collect(self.params, top["params"][1], trees, default={})
        if len(self.errors) == 1:
            raise self.errors[0]
        if self.errors:
            raise UsageError("\n".join(str(e) for e in self.errors))
        assert trees is not None
        return Campaign(
            name=name,
            description=description,
            config_list=tuple(expanded),
            reps=reps,
            max_time=max_time,
            tree=trees[0][1],
            seed=seed,
            overrides=overrides,
            faults=faults,
            source=self.path,
        )

    def trees(self, top: dict[str, Any]) -> list[tuple[str, str]]:
        """(label, tree) pairs: the tree as a bundled name or a path next to this file."""
        if "tree" in top:
            node = top["tree"][1]
            return [self.tree_ref(node, None)]
        if "trees" not in top:
            return [(SKIN_TREE, SKIN_TREE)]
        node = top["trees"][1]
        if not isinstance(node, yaml.SequenceNode) or not node.value:
            raise self.fail(node, "trees must be a non-empty list of tree names or {tree, label}")
        out: list[tuple[str, str]] = []
        for item in node.value:
            label = None
            tnode = item
            if isinstance(item, yaml.MappingNode):
                m = self.mapping(item, "a tree entry", _TREE_KEYS)
                if "tree" not in m:
                    raise self.fail(item, "a tree entry needs 'tree: NAME'")
                tnode = m["tree"][1]
                if "label" in m:
                    label = self.text(m["label"][1], "label")
            pair = self.tree_ref(tnode, label)
            if any(pair[0] == lbl for lbl, _ in out):
                raise self.fail(item, f"two trees are labelled '{pair[0]}'; give each a label")
            out.append(pair)
        return out

    def tree_ref(self, node: yaml.Node, label: str | None) -> tuple[str, str]:
        """A tree given by name or path: (label, what RunSpec.tree holds)."""
        from bt_blind.errors import TreeLoadErrors
        from bt_blind.loader import resolve_source

        text = self.text(node, "tree")
        near = self.base / text
        ref = str(near) if near.is_file() else text
        try:
            resolve_source(ref)
        except TreeLoadErrors as e:
            raise self.fail(node, str(e).splitlines()[0].split(": ", 1)[-1]) from None
        return (label or Path(text).stem, ref)

    def params(self, node: yaml.Node, trees: list[tuple[str, str]]) -> dict[str, str]:
        """Tree params as ``--set`` strings, each checked against every tree here."""
        from bt_blind.errors import TreeLoadErrors
        from bt_blind.loader import load_tree

        m = self.mapping(node, "params", ())
        out: dict[str, str] = {}
        for key, (_knode, vnode) in m.items():
            v = self.value(vnode)
            if isinstance(v, dict | list) or v is None:
                raise self.fail(vnode, f"params.{key} must be a number, string or boolean")
            out[key] = str(v).lower() if isinstance(v, bool) else str(v)
        for _label, tree in trees:
            for key, (knode, _vnode) in m.items():
                try:
                    load_tree(tree, overrides={key: out[key]})
                except TreeLoadErrors as e:
                    message = str(e).splitlines()[0].split(": ", 1)[-1]
                    raise self.fail(knode, f"params.{key}: {message}") from None
        return out

    def faults(self, node: yaml.Node) -> dict[str, Any]:
        """Scene faults, checked as a scene file's ``faults:`` are."""
        from hardware.sim.scene import parse_faults_node

        return self._located(parse_faults_node, self.doc, node)

    def scenes(self, node: yaml.Node) -> list[tuple[yaml.Node, Config]]:
        """One configuration per scene: a file next to this one, or an inline mapping."""
        from hardware.sim.scene import Scene

        if not isinstance(node, yaml.SequenceNode):
            raise self.fail(node, "scenes must be a list of scene files or scene mappings")
        out: list[tuple[yaml.Node, Config]] = []
        for i, item in enumerate(node.value, start=1):
            scene = self.collect(self.scene_at, item, f"scene {i}", "a scene entry")
            if scene is None:
                continue
            defaults = Scene().to_dict()
            settings = {
                k: v
                for k, v in scene.to_dict().items()
                if k in _SCENE_SETTINGS and v != defaults[k]
            }
            objects = tuple(Placement(o.type, o.xy[0], o.xy[1], o.yaw_deg) for o in scene.objects)
            cfg = Config(scene.name, objects, {"scene": scene.name}, scene=settings or None)
            out.append((item, cfg))
        return out

    def scene_at(self, node: yaml.Node, name: str, what: str) -> Any:
        """An inline scene mapping (named ``name``) or a scene file next to this file."""
        from hardware.sim.scene import load_scene, parse_scene_node

        if isinstance(node, yaml.MappingNode):
            return self._located(parse_scene_node, self.doc, node, name)
        rel = self.text(node, what)
        path = self.base / rel
        if not path.is_file():
            raise self.fail(node, f"scene file '{rel}' not found (looked in {self.base})")
        return self._located(load_scene, path)

    def sweep(self, node: yaml.Node) -> list[tuple[yaml.Node, Config]]:
        """One configuration per factor value, the base scene with that one setting changed."""
        m = self.mapping(node, "sweep", _SWEEP_KEYS)
        if "scene" not in m or "factors" not in m:
            raise self.fail(node, "a sweep needs 'scene' (inline or a file) and 'factors'")
        base = self.scene_at(m["scene"][1], "sweep", "sweep.scene")
        fnode = m["factors"][1]
        if not isinstance(fnode, yaml.MappingNode) or not fnode.value:
            raise self.fail(fnode, "sweep.factors must map setting names to lists of values")
        settings = base.to_dict()
        objects = tuple(Placement(o.type, o.xy[0], o.xy[1], o.yaw_deg) for o in base.objects)
        out = []
        for knode, vnode in fnode.value:
            key = self.text(knode, "a sweep factor")
            section, _, name = key.partition(".")
            if key != "friction" and (
                section not in _SWEEP_SECTIONS
                or name not in settings[section]
                or (section == "faults" and name == "dead_pads")
            ):
                numeric = [
                    f"{s}.{k}"
                    for s in _SWEEP_SECTIONS
                    for k in settings[s]
                    if not (s == "faults" and k == "dead_pads")
                ]
                raise self.fail(
                    knode,
                    f"unknown sweep factor '{key}'; factors: friction, {', '.join(numeric)}",
                )
            for item in self.items(vnode):
                v = self.number(item, key, 0.0)
                scene = dict(settings)
                if key == "friction":
                    scene["friction"] = v
                else:
                    scene[section] = {**settings[section], name: v}
                label = f"{key}={v:g}"
                keep = {k: scene[k] for k in _SCENE_SETTINGS}
                out.append((item, Config(label, objects, {"factor": key, "value": v}, scene=keep)))
        return out

    def axis(self, node: yaml.Node, what: str) -> list[float]:
        """A grid axis: one number or ``[from, to, step]``."""
        if not isinstance(node, yaml.SequenceNode):
            return [self.number(node, what)]
        if len(node.value) != 3:
            raise self.fail(node, f"{what} must be a number or [from, to, step]")
        start, stop, step = (self.number(n, what) for n in node.value)
        if step <= 0:
            raise self.fail(node.value[2], f"{what}: the step must be positive, got {step:g}")
        if stop < start:
            raise self.fail(node, f"{what}: 'to' ({stop:g}) is below 'from' ({start:g})")
        if (stop - start) / step + 1 > MAX_AXIS_POINTS:
            raise self.fail(node, f"{what}: more than {MAX_AXIS_POINTS} points (step {step:g})")
        return grid_values(start, stop, step)

    def object_types(self, node: yaml.Node, what: str) -> list[str]:
        """One object type or a list of them, each a known type."""
        from hardware.sim.objects import OBJECT_TYPES

        out = []
        for item in self.items(node):
            t = self.text(item, what)
            if t not in OBJECT_TYPES:
                import difflib

                close = difflib.get_close_matches(t, list(OBJECT_TYPES), n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise self.fail(
                    item,
                    f"unknown object type '{t}'{hint}; known types: {', '.join(OBJECT_TYPES)}",
                )
            out.append(t)
        return out

    def check_scene(self, node: yaml.Node, placements: tuple[Placement, ...], label: str) -> None:
        """The placement rules of scene files (table, base, basket, overlaps), located here."""
        from hardware.errors import HardwareInputError
        from hardware.sim.scene import ObjectSpec, Scene

        try:
            Scene.from_objects(
                [ObjectSpec(p.type, (p.x, p.y), p.yaw_deg) for p in placements], where=label
            )
        except HardwareInputError as e:
            raise self.fail(node, f"{label}: {e.message}") from None

    def grid(self, node: yaml.Node) -> list[tuple[yaml.Node, Config]]:
        """One configuration per (object, rotation, y, x), in that order."""
        m = self.mapping(node, "a grid", _GRID_KEYS)
        for key in ("object", "x", "y"):
            if key not in m:
                raise self.fail(node, f"a grid needs '{key}'")
        objects = self.object_types(m["object"][1], "grid.object")
        xs = self.axis(m["x"][1], "grid.x")
        ys = self.axis(m["y"][1], "grid.y")
        yaws = (
            [self.number(n, "grid.yaw_deg") for n in self.items(m["yaw_deg"][1])]
            if "yaw_deg" in m
            else [0.0]
        )
        template = self.text(m["label"][1], "grid.label") if "label" in m else DEFAULT_GRID_LABEL
        lnode = m["label"][1] if "label" in m else node
        out = []
        for obj in objects:
            for yaw in yaws:
                for y in ys:
                    for x in xs:
                        try:
                            label = template.format(
                                object=obj, x=x, y=y, yaw=_fmt_deg(yaw), yaw_deg=yaw
                            ).strip()
                        except (KeyError, IndexError, ValueError) as e:
                            raise self.fail(
                                lnode,
                                f"grid.label: cannot fill {template!r} ({e!r}); fields: "
                                "{object}, {x}, {y}, {yaw} (e.g. +45°), {yaw_deg}",
                            ) from None
                        placement = (Placement(obj, x, y, yaw),)
                        self.check_scene(node, placement, label)
                        factors = {"object": obj, "x": x, "y": y, "rotation": yaw}
                        out.append((node, Config(label, placement, factors)))
        return out

    def permutations(self, node: yaml.Node) -> list[tuple[yaml.Node, Config]]:
        """Every ordered choice of distinct objects, one per position."""
        m = self.mapping(node, "permutations", _PERM_KEYS)
        for key in _PERM_KEYS:
            if key not in m:
                raise self.fail(node, f"permutations needs '{key}'")
        objects = self.object_types(m["objects"][1], "permutations.objects")
        pnode = m["positions"][1]
        if not isinstance(pnode, yaml.SequenceNode) or not pnode.value:
            raise self.fail(pnode, "permutations.positions must be a list of [x, y]")
        positions = []
        for item in pnode.value:
            if not isinstance(item, yaml.SequenceNode) or len(item.value) != 2:
                raise self.fail(item, "a position must be [x, y] (metres)")
            positions.append(tuple(self.number(n, "a position") for n in item.value))
        if len(positions) > len(objects):
            raise self.fail(
                pnode, f"{len(positions)} positions but only {len(objects)} distinct objects"
            )
        out = []
        for combo in itertools.permutations(objects, len(positions)):
            placements = tuple(
                Placement(obj, x, y, 0.0) for obj, (x, y) in zip(combo, positions, strict=True)
            )
            label = " + ".join(combo)
            self.check_scene(node, placements, label)
            out.append((node, Config(label, placements, {"objects": list(combo)})))
        return out

    def under_trees(
        self, configs: list[tuple[yaml.Node, Config]], trees: list[tuple[str, str]]
    ) -> list[Config]:
        """Each configuration under each tree; labels unique."""
        from dataclasses import replace

        out: list[Config] = []
        seen: dict[str, yaml.Node] = {}
        for node, cfg in configs:
            if cfg.label in seen:
                raise self.fail(
                    node,
                    f"two configurations are labelled '{cfg.label}' (results are kept by "
                    "label): give the scenes distinct names",
                )
            seen[cfg.label] = node
            if len(trees) == 1:
                out.append(cfg)
                continue
            for i, (tlabel, tree) in enumerate(trees):
                out.append(
                    replace(
                        cfg,
                        label=f"{cfg.label}, {tlabel}",
                        factors={**cfg.factors, "method": tlabel},
                        tree=None if i == 0 else tree,
                    )
                )
        return out


def parse_campaign(text: str, path: str = "<campaign>") -> Campaign:
    """A :class:`Campaign` from campaign-file text; mistakes are located UsageErrors."""
    return _Parser(text, path).parse()


def load_campaign_file(path: str | Path) -> Campaign:
    """Read a campaign file (UsageError, exit 2, when missing, unreadable or wrong)."""
    from hardware.errors import HardwareInputError
    from hardware.textfile import read_text

    try:
        text = read_text(path, "campaign")
    except HardwareInputError as e:
        raise located(e, UsageError) from None
    return parse_campaign(text, str(path))
