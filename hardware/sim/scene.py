"""Scenes: which objects stand where, table friction, sensor noise, faults, seed.

A scene is data, so an experiment is a list of scenes. Scene files are YAML::

    seed: 7
    friction: 0.9                  # table (rubber mat) x object, Coulomb
    table_z: 0.005                 # the table 5 mm higher than the rig's config says
    objects:
      - {type: can, xy: [0.0, 0.6]}
      - {type: block, xy: [0.25, 0.75], yaw_deg: 45}
    noise: {skin: 0.15, ft: 0.4}   # standard deviations (N)
    faults: {pad_dropout: 0.05, dropout_s: 0.3}
    detector: {kind: sigma, k: 5, threshold: 1.0}
    profile: realistic             # or ideal: the defaults of noise, faults and fidelity
    fidelity: {ft_filter_s: 0.01, skin_latency_s: 0.02}   # hardware.sim.fidelity

Every mistake is reported as ``path:line:col: message`` (a
:class:`~hardware.errors.HardwareInputError`): YAML syntax, unknown keys (with
a did-you-mean), wrong types, unknown object types, objects off the table, on
the robot's base, inside the basket or overlapping each other. The CLI's
``--object TYPE:X,Y[,YAW_DEG]`` goes through :func:`parse_object_spec` and the
same placement checks, with ``--object`` as the location.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from hardware.errors import HardwareInputError, HardwareInputErrors
from hardware.sim.arena import BASKET, ROBOT_BASE_RADIUS, TABLE
from hardware.sim.fidelity import DEFAULT_PROFILE, FIDELITY_BOUNDS, PROFILES, profile_defaults
from hardware.sim.objects import OBJECT_TYPES
from hardware.touch import KINDS, TouchParams

__all__ = [
    "ObjectSpec",
    "Scene",
    "load_scene",
    "parse_scene",
    "parse_scene_node",
    "parse_faults_node",
    "parse_object_spec",
    "YamlDoc",
    "OBJECT_TYPES",
    "DEFAULT_NOISE",
    "DEFAULT_FAULTS",
    "DEFAULT_DETECTOR",
    "DEFAULT_RATES",
    "DEFAULT_JITTER",
]

#: Sensor noise standard deviations of the default profile: skin pad (N of normal force on
#: the reference pad area), F/T force (N per axis), torque (N m per axis).
DEFAULT_NOISE: dict[str, float] = dict(PROFILES[DEFAULT_PROFILE]["noise"])
#: Faults to inject (the default profile's dropout, the rest off). ``pad_dropout`` is the fraction of time a pad
#: reads nothing (bursts of mean length ``dropout_s``); ``dead_pads`` never read;
#: ``skin_noise`` / ``ft_noise`` add to the noise; ``ft_bias`` is the size (N) of the
#: random constant offset the F/T sensor shows until it is zeroed.
DEFAULT_FAULTS: dict[str, Any] = {
    "pad_dropout": 0.0,
    "dropout_s": 0.3,
    "dead_pads": [],
    "skin_noise": 0.0,
    "ft_noise": 0.0,
    "ft_bias": 2.0,
    **PROFILES[DEFAULT_PROFILE]["faults"],
}
#: The per-pad touch detector, :class:`hardware.touch.TouchParams` (the same detector
#: the real AIRSKIN driver runs). ``sigma``: the authors' detector, contact when a sample
#: exceeds the mean of the last ``window`` samples by ``k`` standard deviations and by at
#: least ``threshold`` (N); it ends when the rise falls below ``release_ratio * threshold``;
#: for the first ``warmup`` samples after a reset the baseline is ``rest``.
#: ``threshold``: contact when a sample exceeds ``rest`` by ``threshold``.
DEFAULT_DETECTOR: dict[str, Any] = {
    "kind": "sigma",
    "k": 5.0,
    "threshold": 1.0,
    "window": 30,
    "min_std": 0.01,
    "warmup": 10,
    "release_ratio": 0.5,
    "rest": 0.0,
}
#: Rates in Hz of rig time: physics substeps (150 Hz: a 50 Hz tick is exactly three),
#: skin samples (30 Hz, as the paper's controller), F/T samples (at most the physics rate).
DEFAULT_RATES: dict[str, float] = {"physics_hz": 150.0, "skin_hz": 30.0, "ft_hz": 150.0}
#: Seeded placement jitter: each object is spawned off its nominal pose by Gaussian
#: offsets of standard deviation ``xy`` (m, per axis) and ``yaw_deg`` (deg), cut at
#: 2.5 sigma, as a person placing objects by hand does; so repetitions under different
#: seeds differ (the same seed gives the same placement). Zeros place objects exactly.
DEFAULT_JITTER: dict[str, float] = {"xy": 0.003, "yaw_deg": 1.0}

_TOP_KEYS = (
    "name",
    "seed",
    "friction",
    "table_z",
    "objects",
    "noise",
    "faults",
    "detector",
    "rates",
    "placement_jitter",
    "profile",
    "fidelity",
)
_OBJECT_KEYS = ("type", "xy", "yaw_deg")
#: How far (m) a scene's table may stand above (or below) where the rig's config puts it.
TABLE_Z_RANGE = (-0.05, 0.05)

# Clearance kept between an object and the robot base / the table edge / another object.
_CLEAR = 0.01


@dataclass(frozen=True)
class ObjectSpec:
    """One object of a scene: its type name, base position (x, y) and rotation about z."""

    type: str
    xy: tuple[float, float]
    yaw_deg: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """As the scene-file mapping."""
        return {
            "type": self.type,
            "xy": [float(self.xy[0]), float(self.xy[1])],
            "yaw_deg": float(self.yaw_deg),
        }


@dataclass
class Scene:
    """Everything that varies between runs of the simulated rig.

    ``noise``, ``faults``, ``detector``, ``rates``, ``placement_jitter`` and
    ``fidelity`` are merged over the defaults (``noise``, ``faults`` and
    ``fidelity`` over those of ``profile``), so a scene names only what it changes.
    ``source`` is the file it came from (None when built in code or from
    ``--object``).
    """

    objects: list[ObjectSpec] = field(default_factory=list)
    friction: float = 0.9
    noise: dict[str, Any] = field(default_factory=dict)
    faults: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    detector: dict[str, Any] = field(default_factory=dict)
    rates: dict[str, Any] = field(default_factory=dict)
    name: str = "scene"
    source: str | None = None
    placement_jitter: dict[str, Any] = field(default_factory=dict)
    profile: str = DEFAULT_PROFILE
    fidelity: dict[str, Any] = field(default_factory=dict)
    table_z: float = 0.0
    "How much higher (m) the simulated table top stands than the rig's config assumes."

    def __post_init__(self) -> None:
        self.objects = list(self.objects)
        base = profile_defaults(self.profile)
        self.placement_jitter = {**DEFAULT_JITTER, **(self.placement_jitter or {})}
        self.noise = {**base["noise"], **(self.noise or {})}
        self.faults = {**DEFAULT_FAULTS, **base["faults"], **(self.faults or {})}
        self.fidelity = {**base["fidelity"], **(self.fidelity or {})}
        self.detector = {**DEFAULT_DETECTOR, **(self.detector or {})}
        self.rates = {**DEFAULT_RATES, **(self.rates or {})}

    @classmethod
    def default(cls) -> Scene:
        """The default scene: the can at (0, 0.6), as in the paper's shape experiment."""
        return cls(objects=[ObjectSpec("can", (0.0, 0.6), 0.0)], name="default")

    @classmethod
    def from_objects(
        cls, objects: list[ObjectSpec], where: str = "--object", **kwargs: Any
    ) -> Scene:
        """A scene of ``objects`` (checked like a file's, errors located at ``where``)."""
        scene = cls(objects=list(objects), **kwargs)
        for i, spec in enumerate(scene.objects):
            _check_placement(spec, scene.objects[:i], where, None, None)
        return scene

    def with_seed(self, seed: int) -> Scene:
        """The same scene under another seed."""
        return replace(self, seed=int(seed))

    def to_dict(self) -> dict[str, Any]:
        """As a scene-file mapping (for results, logs and reproduction)."""
        return {
            "name": self.name,
            "seed": int(self.seed),
            "friction": float(self.friction),
            "table_z": float(self.table_z),
            "objects": [o.to_dict() for o in self.objects],
            "noise": dict(self.noise),
            "faults": {
                k: (list(v) if isinstance(v, list | tuple) else v) for k, v in self.faults.items()
            },
            "detector": dict(self.detector),
            "rates": dict(self.rates),
            "placement_jitter": dict(self.placement_jitter),
            "profile": self.profile,
            "fidelity": dict(self.fidelity),
        }


# --------------------------------------------------------------------------- checks


def _suggest(word: str, choices: tuple[str, ...] | list[str]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _check_placement(
    spec: ObjectSpec,
    others: list[ObjectSpec],
    where: str | None,
    line: int | None,
    col: int | None,
) -> None:
    """Raise if ``spec`` is off the table, on the robot base, in the basket or on another object."""
    if spec.type not in OBJECT_TYPES:
        raise HardwareInputError(
            f"unknown object type {spec.type!r}{_suggest(spec.type, tuple(OBJECT_TYPES))}; "
            f"known types: {', '.join(OBJECT_TYPES)}",
            where,
            line,
            col,
        )
    x, y = float(spec.xy[0]), float(spec.xy[1])
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(spec.yaw_deg)):
        raise HardwareInputError(
            f"object position and yaw must be finite numbers (got {spec})", where, line, col
        )
    r = OBJECT_TYPES[spec.type].radius
    if not TABLE.contains(x, y, r + _CLEAR):
        raise HardwareInputError(
            f"{spec.type} at ({x:g}, {y:g}) is off the table: it must stand with its whole "
            f"base on the top, x in [{TABLE.x_range[0] + r + _CLEAR:.3f}, {TABLE.x_range[1] - r - _CLEAR:.3f}], "
            f"y in [{TABLE.y_range[0] + r + _CLEAR:.3f}, {TABLE.y_range[1] - r - _CLEAR:.3f}]",
            where,
            line,
            col,
        )
    if math.hypot(x, y) < ROBOT_BASE_RADIUS + r + _CLEAR:
        raise HardwareInputError(
            f"{spec.type} at ({x:g}, {y:g}) stands on the robot's base (keep it at least "
            f"{ROBOT_BASE_RADIUS + r + _CLEAR:.3f} m from the origin)",
            where,
            line,
            col,
        )
    if BASKET.contains(x, y, BASKET.floor_z):
        raise HardwareInputError(
            f"{spec.type} at ({x:g}, {y:g}) is inside the basket", where, line, col
        )
    for o in others:
        if o.type not in OBJECT_TYPES:
            continue
        d = math.hypot(x - o.xy[0], y - o.xy[1])
        need = r + OBJECT_TYPES[o.type].radius
        if d < need:
            raise HardwareInputError(
                f"{spec.type} at ({x:g}, {y:g}) overlaps the {o.type} at ({o.xy[0]:g}, {o.xy[1]:g}) "
                f"(centres {d:.3f} m apart, need at least {need:.3f})",
                where,
                line,
                col,
            )


# --------------------------------------------------------------------------- files


class YamlDoc:
    """A composed YAML document: values built by the safe loader, marks kept per node."""

    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.loader = yaml.SafeLoader(text)
        try:
            self.root = self.loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            msg = f"YAML syntax error: {exc.problem or exc.context}"
            raise HardwareInputError(
                msg, path, mark.line + 1 if mark else None, mark.column + 1 if mark else None
            ) from None
        except yaml.YAMLError as exc:
            raise HardwareInputError(f"YAML error: {exc}", path) from None

    def error(self, node: yaml.Node | None, message: str) -> HardwareInputError:
        """An error located at ``node``."""
        if node is None:
            return HardwareInputError(message, self.path, 1, 1)
        m = node.start_mark
        return HardwareInputError(message, self.path, m.line + 1, m.column + 1)

    def value(self, node: yaml.Node) -> Any:
        """The Python value of ``node`` (safe construction only)."""
        try:
            return self.loader.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            raise self.error(node, f"cannot read this value: {exc}") from None

    def number(
        self, node: yaml.Node, what: str, lo: float | None = None, hi: float | None = None
    ) -> float:
        """A finite number, within ``[lo, hi]`` when given; a located error otherwise."""
        return _number(self, node, what, lo, hi)

    @staticmethod
    def kind(node: yaml.Node) -> str:
        """What a node is, for error messages (``a mapping``, ``a list``, its text)."""
        return _kind(node)

    def mapping(
        self,
        node: yaml.Node,
        what: str,
        keys: tuple[str, ...],
        errors: list[HardwareInputError] | None = None,
    ) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        """Key -> (key node, value node) of a mapping node, rejecting unknown and repeated keys.

        With ``errors``, a bad key is kept there and left out, and the rest is read.
        """
        if not isinstance(node, yaml.MappingNode):
            raise self.error(node, f"{what} must be a mapping, got {_kind(node)}")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        for knode, vnode in node.value:
            key = self.value(knode)
            problem = None
            if not isinstance(key, str):
                problem = f"{what}: keys must be names, got {key!r}"
            elif keys and key not in keys:
                problem = f"unknown key {key!r} in {what}{_suggest(key, keys)}; expected one of: {', '.join(keys)}"
            elif key in out:
                problem = f"{what}: key {key!r} given twice"
            if problem is not None:
                if errors is None:
                    raise self.error(knode, problem)
                errors.append(self.error(knode, problem))
                continue
            out[key] = (knode, vnode)
        return out


def _kind(node: yaml.Node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    if node.tag.endswith(":null"):
        return "nothing"
    return f"{node.value!r}"


def _number(
    doc: YamlDoc, node: yaml.Node, what: str, lo: float | None = None, hi: float | None = None
) -> float:
    v = doc.value(node)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise doc.error(node, f"{what} must be a number, got {_kind(node)}")
    v = float(v)
    if lo is not None and v < lo:
        raise doc.error(node, f"{what} must be at least {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        raise doc.error(node, f"{what} must be at most {hi:g}, got {v:g}")
    return v


def _numbers(
    doc: YamlDoc,
    section: str,
    node: yaml.Node,
    defaults: dict[str, Any],
    bounds: dict[str, tuple[float, float]],
) -> dict[str, Any]:
    """A mapping of numeric settings whose keys are those of ``defaults`` (every mistake
    in it reported)."""
    out: dict[str, Any] = {}
    errors: list[HardwareInputError] = []
    for key, (_kn, vn) in doc.mapping(node, section, tuple(defaults), errors).items():
        lo, hi = bounds.get(key, (0.0, math.inf))
        try:
            out[key] = _number(doc, vn, f"{section}.{key}", lo, hi)
        except HardwareInputError as e:
            errors.append(e)
    if errors:
        raise HardwareInputErrors(errors)
    return out


def parse_scene(text: str, path: str = "<scene>") -> Scene:
    """A :class:`Scene` from YAML text; errors name ``path`` with line and column."""
    doc = YamlDoc(text, path)
    if doc.root is None:
        raise HardwareInputError(
            "the scene file is empty (expected a mapping with 'objects:')", path, 1, 1
        )
    return parse_scene_node(doc, doc.root, Path(path).stem)


def parse_scene_node(doc: YamlDoc, node: yaml.Node, name: str) -> Scene:
    """A :class:`Scene` from one mapping node of ``doc`` (a file's root or an inline scene).

    Another file format that embeds scenes (a campaign file) composes its text
    with :class:`YamlDoc` and hands each scene mapping here, so every mistake
    is located in that file. ``name`` is used when the mapping has no ``name``.
    Every mistake of the mapping is reported at once (:class:`HardwareInputErrors`).
    """
    errors: list[HardwareInputError] = []
    top = doc.mapping(node, "the scene", _TOP_KEYS, errors)
    kwargs: dict[str, Any] = {"source": doc.path, "name": name}
    for key, read in _TOP_READERS.items():
        if key in top:
            try:
                kwargs[key] = read(doc, top[key][1])
            except HardwareInputError as e:
                errors.append(e)
    objects: list[ObjectSpec] = []
    if "objects" in top:
        onode = top["objects"][1]
        if isinstance(onode, yaml.ScalarNode) and onode.tag.endswith(":null"):
            pass
        elif not isinstance(onode, yaml.SequenceNode):
            errors.append(
                doc.error(
                    onode, f"objects must be a list of {{type, xy, yaw_deg}}, got {_kind(onode)}"
                )
            )
        else:
            for item in onode.value:
                try:
                    objects.append(_object(doc, item, objects))
                except HardwareInputError as e:
                    errors.append(e)
    if errors:
        raise HardwareInputErrors(errors)
    kwargs["objects"] = objects
    return Scene(**kwargs)


def _name(doc: YamlDoc, node: yaml.Node) -> str:
    v = doc.value(node)
    if not isinstance(v, str) or not v:
        raise doc.error(node, f"name must be a string, got {_kind(node)}")
    return v


def _seed(doc: YamlDoc, node: yaml.Node) -> int:
    v = doc.value(node)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise doc.error(node, f"seed must be a non-negative integer, got {_kind(node)}")
    return int(v)


def _rates(doc: YamlDoc, node: yaml.Node) -> dict[str, Any]:
    rates = _numbers(doc, "rates", node, DEFAULT_RATES, {k: (1.0, 2000.0) for k in DEFAULT_RATES})
    merged = {**DEFAULT_RATES, **rates}
    for key in ("skin_hz", "ft_hz"):
        if merged[key] > merged["physics_hz"]:
            raise doc.error(
                node,
                f"rates.{key} ({merged[key]:g}) cannot exceed rates.physics_hz ({merged['physics_hz']:g})",
            )
    return rates


def _profile(doc: YamlDoc, node: yaml.Node) -> str:
    pv = doc.value(node)
    if not isinstance(pv, str) or pv not in PROFILES:
        raise doc.error(
            node,
            f"profile must be one of {', '.join(PROFILES)}, got {_kind(node)}"
            + (_suggest(pv, tuple(PROFILES)) if isinstance(pv, str) else ""),
        )
    return pv


def _misspelt(node: yaml.Node, key: str) -> bool:
    """Whether an object's mapping has an unknown key close to ``key`` (reported already,
    with ``key`` as its did-you-mean: a missing ``key`` would say the same twice)."""
    if not isinstance(node, yaml.MappingNode):
        return False
    unknown = [
        k.value
        for k, _v in node.value
        if isinstance(k, yaml.ScalarNode) and k.value not in _OBJECT_KEYS
    ]
    return bool(difflib.get_close_matches(key, unknown, n=1))


def _object(doc: YamlDoc, node: yaml.Node, others: list[ObjectSpec]) -> ObjectSpec:
    """One object of the list, every mistake in it reported; placed against ``others``."""
    errors: list[HardwareInputError] = []
    m = doc.mapping(node, "an object", _OBJECT_KEYS, errors)
    tname: str | None = None
    if "type" not in m:
        if not _misspelt(node, "type"):
            errors.append(
                doc.error(
                    node, "an object needs a 'type' (one of: " + ", ".join(OBJECT_TYPES) + ")"
                )
            )
    else:
        tnode = m["type"][1]
        v = doc.value(tnode)
        if not isinstance(v, str):
            errors.append(doc.error(tnode, f"type must be a name, got {_kind(tnode)}"))
        elif v not in OBJECT_TYPES:
            errors.append(
                doc.error(
                    tnode,
                    f"unknown object type {v!r}{_suggest(v, tuple(OBJECT_TYPES))}; known types: {', '.join(OBJECT_TYPES)}",
                )
            )
        else:
            tname = v
    xy: tuple[float, float] | None = None
    xnode = m["xy"][1] if "xy" in m else None
    if xnode is None:
        if not _misspelt(node, "xy"):
            errors.append(
                doc.error(node, "an object needs 'xy: [x, y]' (its base position on the table, m)")
            )
    elif not isinstance(xnode, yaml.SequenceNode) or len(xnode.value) != 2:
        errors.append(
            doc.error(xnode, f"xy must be a list of two numbers [x, y], got {_kind(xnode)}")
        )
    else:
        parts = []
        for i, n in enumerate(xnode.value):
            try:
                parts.append(_number(doc, n, f"xy[{i}]"))
            except HardwareInputError as e:
                errors.append(e)
        if len(parts) == 2:
            xy = (parts[0], parts[1])
    yaw = 0.0
    if "yaw_deg" in m:
        try:
            yaw = _number(doc, m["yaw_deg"][1], "yaw_deg", -360.0, 360.0)
        except HardwareInputError as e:
            errors.append(e)
    if errors:
        raise HardwareInputErrors(errors)
    assert tname is not None and xy is not None and xnode is not None
    spec = ObjectSpec(tname, xy, yaw)
    mark = xnode.start_mark
    _check_placement(spec, others, doc.path, mark.line + 1, mark.column + 1)
    return spec


def parse_faults_node(doc: YamlDoc, node: yaml.Node) -> dict[str, Any]:
    """A ``faults:`` mapping of ``doc`` checked as a scene file's is (campaign files share it)."""
    return _faults(doc, node)


def _faults(doc: YamlDoc, node: yaml.Node) -> dict[str, Any]:
    from hardware.sim.skin import PAD_NAMES

    out: dict[str, Any] = {}
    for key, (_kn, vn) in doc.mapping(node, "faults", tuple(DEFAULT_FAULTS)).items():
        if key == "dead_pads":
            if not isinstance(vn, yaml.SequenceNode):
                raise doc.error(
                    vn, f"faults.dead_pads must be a list of pad names, got {_kind(vn)}"
                )
            names = []
            for item in vn.value:
                name = doc.value(item)
                if name not in PAD_NAMES:
                    raise doc.error(
                        item,
                        f"unknown pad {name!r}{_suggest(str(name), PAD_NAMES)}; pads: {', '.join(PAD_NAMES)}",
                    )
                names.append(name)
            out[key] = names
        elif key == "pad_dropout":
            out[key] = _number(doc, vn, "faults.pad_dropout", 0.0, 0.95)
        elif key == "dropout_s":
            out[key] = _number(doc, vn, "faults.dropout_s", 1e-3, 60.0)
        else:
            out[key] = _number(doc, vn, f"faults.{key}", 0.0)
    return out


def _detector(doc: YamlDoc, node: yaml.Node) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, (_kn, vn) in doc.mapping(node, "detector", tuple(DEFAULT_DETECTOR)).items():
        if key == "kind":
            v = doc.value(vn)
            if v not in KINDS:
                raise doc.error(
                    vn, f"detector.kind must be 'sigma' or 'threshold', got {_kind(vn)}"
                )
            out[key] = v
        elif key in ("window", "warmup"):
            v = doc.value(vn)
            lo = 2 if key == "window" else 1
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= 1000:
                raise doc.error(
                    vn, f"detector.{key} must be an integer in [{lo}, 1000], got {_kind(vn)}"
                )
            out[key] = int(v)
        elif key == "release_ratio":
            out[key] = _number(doc, vn, "detector.release_ratio", 0.0, 1.0)
        elif key == "rest":
            out[key] = _number(doc, vn, "detector.rest")
        else:
            out[key] = _number(doc, vn, f"detector.{key}", 0.0)
    try:
        TouchParams(**{**DEFAULT_DETECTOR, **out})
    except ValueError as exc:
        raise doc.error(node, f"detector: {exc}") from None
    return out


#: How each top-level key of a scene is read (``objects`` apart: each object on its own).
_TOP_READERS: dict[str, Callable[[YamlDoc, yaml.Node], Any]] = {
    "name": _name,
    "seed": _seed,
    "friction": lambda doc, n: _number(doc, n, "friction", 0.0, 5.0),
    "table_z": lambda doc, n: _number(doc, n, "table_z", *TABLE_Z_RANGE),
    "noise": lambda doc, n: _numbers(doc, "noise", n, DEFAULT_NOISE, {}),
    "rates": _rates,
    "placement_jitter": lambda doc, n: _numbers(
        doc, "placement_jitter", n, DEFAULT_JITTER, {"xy": (0.0, 0.02), "yaw_deg": (0.0, 10.0)}
    ),
    "profile": _profile,
    "fidelity": lambda doc, n: _numbers(
        doc, "fidelity", n, PROFILES[DEFAULT_PROFILE]["fidelity"], FIDELITY_BOUNDS
    ),
    "faults": _faults,
    "detector": _detector,
}


def load_scene(path: str | Path) -> Scene:
    """Read a scene file; every mistake raises :class:`HardwareInputError` with path:line:col."""
    from hardware.textfile import read_text

    return parse_scene(read_text(path, "scene"), str(path))


# --------------------------------------------------------------------------- CLI shorthand


def parse_object_spec(text: str, others: list[ObjectSpec] | None = None) -> ObjectSpec:
    """``TYPE:X,Y[,YAW_DEG]`` (the CLI's ``--object``) as an :class:`ObjectSpec`.

    Placement is checked against the table, the base, the basket and ``others``;
    errors are :class:`HardwareInputError` located at ``--object``.
    """
    where = "--object"
    if not isinstance(text, str) or ":" not in text:
        raise HardwareInputError(
            f"expected TYPE:X,Y[,YAW_DEG] (e.g. can:0,0.6 or block:0.25,0.75,45), got {text!r}",
            where,
        )
    tname, _, rest = text.partition(":")
    tname = tname.strip()
    if tname not in OBJECT_TYPES:
        raise HardwareInputError(
            f"unknown object type {tname!r}{_suggest(tname, tuple(OBJECT_TYPES))}; known types: {', '.join(OBJECT_TYPES)}",
            where,
        )
    parts = [s.strip() for s in rest.split(",")]
    if len(parts) not in (2, 3) or any(not s for s in parts):
        raise HardwareInputError(
            f"expected TYPE:X,Y[,YAW_DEG] with two or three numbers after the colon, got {text!r}",
            where,
        )
    try:
        nums = [float(s) for s in parts]
    except ValueError:
        raise HardwareInputError(f"X, Y and YAW_DEG must be numbers, got {rest!r}", where) from None
    if not all(math.isfinite(v) for v in nums):
        raise HardwareInputError(f"X, Y and YAW_DEG must be finite, got {rest!r}", where)
    spec = ObjectSpec(tname, (nums[0], nums[1]), nums[2] if len(nums) == 3 else 0.0)
    _check_placement(spec, others or [], where, None, None)
    return spec
