"""Scene files and the --object shorthand: valid scenes load, every mistake is located."""

from __future__ import annotations

from pathlib import Path

import pytest

from hardware.errors import HardwareInputError, HardwareInputErrors
from hardware.sim import OBJECT_TYPES, ObjectSpec, Scene, load_scene, parse_object_spec, parse_scene

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("path", sorted((ROOT / "scenes").glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenes_load(path: Path) -> None:
    scene = load_scene(path)
    if path.name != "empty.yaml":
        assert scene.objects, "every shipped scene but the empty table places an object"
    assert scene.source == str(path)


def test_default_scene_is_the_can_at_0_06() -> None:
    scene = Scene.default()
    assert scene.objects == [ObjectSpec("can", (0.0, 0.6), 0.0)]
    assert load_scene(ROOT / "scenes" / "default.yaml").objects == scene.objects


def test_defaults_are_merged_and_overrides_kept() -> None:
    scene = parse_scene("objects: []\nnoise: {skin: 0.5}\ndetector: {kind: threshold}\n")
    assert scene.noise["skin"] == 0.5 and scene.noise["ft"] > 0
    assert scene.detector["kind"] == "threshold" and scene.detector["window"] == 30
    assert scene.rates["skin_hz"] == 30.0


def _error(text: str) -> HardwareInputError:
    with pytest.raises(HardwareInputError) as info:
        parse_scene(text, "s.yaml")
    return info.value


def test_unknown_object_type_with_suggestion_and_location() -> None:
    err = _error("objects:\n  - {type: blok, xy: [0, 0.6]}\n")
    assert (err.path, err.line, err.col) == ("s.yaml", 2, 12)
    assert "did you mean 'block'" in err.message
    assert str(err).startswith("s.yaml:2:12: unknown object type 'blok'")


def test_off_table_and_on_base_and_overlap() -> None:
    err = _error("objects:\n  - type: can\n    xy: [0.9, 0.6]\n")
    assert (err.line, err.col) == (3, 9) and "off the table" in err.message
    err = _error("objects:\n  - {type: can, xy: [0.0, 0.1]}\n")
    assert "robot's base" in err.message
    err = _error("objects:\n  - {type: can, xy: [0, 0.6]}\n  - {type: block, xy: [0.05, 0.62]}\n")
    assert err.line == 3 and "overlaps the can" in err.message


def test_unknown_keys_types_and_syntax() -> None:
    err = _error("seed: 1\nfrcition: 0.5\n")
    assert (err.line, err.col) == (2, 1) and "did you mean 'friction'" in err.message
    err = _error("objects:\n  - {type: can, xy: [0, 0.6], yaw: 3}\n")
    assert "unknown key 'yaw'" in err.message and "yaw_deg" in err.message
    err = _error("objects:\n  - {type: can, xy: [0.6]}\n")
    assert "two numbers" in err.message and err.line == 2
    err = _error("friction: high\n")
    assert "friction must be a number" in err.message and (err.line, err.col) == (1, 11)
    err = _error("objects: [\n")
    assert err.message.startswith("YAML syntax error") and err.line is not None
    err = _error("faults: {dead_pads: [wrist3]}\n")
    assert "unknown pad 'wrist3'" in err.message
    err = _error("detector: {kind: fancy}\n")
    assert "sigma" in err.message and err.col == 18


def test_every_mistake_of_a_scene_is_reported_at_once_in_the_files_order() -> None:
    text = (
        "seed: -1\n"
        "rates: {skin_hz: 9000, ft_hzz: 3}\n"
        "objects:\n"
        "  - {type: cann, xy: [0.1]}\n"  # two mistakes in one object
        "  - {type: can, xy: [0.0, 0.6], yaw: 3}\n"
        "  - {type: block, xy: [0.2, 0.6], yaw_deg: 400}\n"
        "frcition: 0.5\n"
    )
    err = _error(text)
    assert isinstance(err, HardwareInputErrors)
    places = [(e.line, e.col) for e in err.errors]
    assert places == sorted(places) and len(places) == 8
    said = [e.message for e in err.errors]
    for words in (
        "seed must be a non-negative integer",
        "rates.skin_hz must be at most 2000",
        "unknown key 'ft_hzz' in rates",
        "unknown object type 'cann' (did you mean 'can'?)",
        "xy must be a list of two numbers",
        "unknown key 'yaw' in an object",
        "yaw_deg must be at most 360",
        "unknown key 'frcition' in the scene (did you mean 'friction'?)",
    ):
        assert sum(words in m for m in said) == 1, (words, said)
    # the first mistake locates the whole; each line of str() is one located mistake
    assert (err.line, err.col) == (1, 7)
    assert str(err).splitlines() == [HardwareInputError.__str__(e) for e in err.errors]
    assert all(line.startswith("s.yaml:") for line in str(err).splitlines())


def test_a_misspelt_key_is_said_once_and_each_coordinate_on_its_own() -> None:
    err = _error("objects:\n  - {typ: can, xy: [a, b]}\n")
    assert [m.message.split(" (")[0].split(";")[0] for m in err.errors] == [
        "unknown key 'typ' in an object",
        "xy[0] must be a number, got 'a'",
        "xy[1] must be a number, got 'b'",
    ]  # no "an object needs a 'type'" besides the did-you-mean
    err = _error("objects:\n  - {yaw_deg: 3}\n")
    assert [e.message.split(" (")[0] for e in err.errors] == [
        "an object needs a 'type'",
        "an object needs 'xy: [x, y]'",
    ]


def test_missing_file() -> None:
    with pytest.raises(HardwareInputError) as info:
        load_scene("/nonexistent/scene.yaml")
    assert "not found" in str(info.value)


def test_parse_object_spec() -> None:
    assert parse_object_spec("can:0,0.6") == ObjectSpec("can", (0.0, 0.6), 0.0)
    assert parse_object_spec(" block:0.25,0.75,45") == ObjectSpec("block", (0.25, 0.75), 45.0)
    for bad, words in [
        ("can", "TYPE:X,Y"),
        ("cann:0,0.6", "did you mean 'can'"),
        ("can:0", "two or three numbers"),
        ("can:a,b", "must be numbers"),
        ("can:2,0.6", "off the table"),
    ]:
        with pytest.raises(HardwareInputError) as info:
            parse_object_spec(bad)
        assert info.value.path == "--object" and words in info.value.message, bad
    with pytest.raises(HardwareInputError):
        Scene.from_objects([ObjectSpec("can", (0, 0.6)), ObjectSpec("can", (0.02, 0.6))])


def test_object_models_within_paper_masses() -> None:
    assert set(OBJECT_TYPES) == {"can", "block", "windex", "mustard", "bleach"}
    for otype in OBJECT_TYPES.values():
        assert 0.45 <= otype.mass <= 1.0
        assert otype.height > 0.10, "every object is taller than the 10 cm safety height"
    block = OBJECT_TYPES["block"]
    assert block.height == pytest.approx(0.20) and block.radius == pytest.approx(0.0425 * 2**0.5)


def test_placement_jitter_defaults_and_errors() -> None:
    assert Scene().placement_jitter == {"xy": 0.003, "yaw_deg": 1.0}
    scene = parse_scene("objects: []\nplacement_jitter: {xy: 0.0}\n")
    assert scene.placement_jitter == {"xy": 0.0, "yaw_deg": 1.0}
    assert scene.to_dict()["placement_jitter"] == {"xy": 0.0, "yaw_deg": 1.0}
    e = _error("objects: []\nplacement_jitter: {xy: 0.5}\n")
    assert (e.line, e.col) == (2, 24) and "placement_jitter.xy must be at most" in e.message
    e = _error("objects: []\nplacement_jitter: {yaw: 1}\n")
    assert e.line == 2 and "unknown key 'yaw'" in e.message


def test_object_outlines_seen_from_above():
    """The ground-truth outline (tick log truth lines, plots) is the shadow of the object's parts."""
    import math

    from hardware.sim.objects import OBJECT_TYPES, object_outline

    can = OBJECT_TYPES["can"]
    com = (0.1, 0.6, can.com[2])
    ring = object_outline(can, com, (0.0, 0.0, 0.0, 1.0))
    radii = [math.hypot(x - 0.1, y - 0.6) for x, y in ring]
    assert len(ring) == 24 and all(abs(r - 0.051) < 1e-9 for r in radii)
    block = OBJECT_TYPES["block"]
    s = math.sin(math.radians(22.5))
    turned = object_outline(block, (0.0, 0.6, 0.1), (0.0, 0.0, s, math.cos(math.radians(22.5))))
    assert len(turned) == 4  # a box turned 45 deg about z: a square with corners on the axes
    assert max(abs(x) for x, _ in turned) == pytest.approx(0.0425 * math.sqrt(2))
    # Tipped over onto its side (90 deg about x): the shadow is the block's length.
    t = math.sin(math.radians(45.0))
    lying = object_outline(block, (0.0, 0.6, 0.0425), (t, 0.0, 0.0, t))
    ys = [y for _, y in lying]
    assert max(ys) - min(ys) == pytest.approx(0.20)


@pytest.mark.parametrize("kind", ["scene", "rig config", "campaign"])
def test_a_file_that_is_not_utf8_is_located_at_its_first_bad_byte(tmp_path, kind):
    """One text reader for every file format: the byte that is not UTF-8, by line and column."""
    from bt_blind.errors import UsageError
    from bt_blind.experiments.campaignfile import load_campaign_file
    from hardware.errors import HardwareInputError
    from hardware.rig_config import load_rig_config

    path = tmp_path / "latin1.yaml"
    path.write_bytes(b"name: x\nobjects: []  # caf\xe9\n")
    load = {"scene": load_scene, "rig config": load_rig_config, "campaign": load_campaign_file}
    with pytest.raises((HardwareInputError, UsageError)) as e:
        load[kind](path)
    assert str(e.value) == f"{path}:2:19: not UTF-8 text"
