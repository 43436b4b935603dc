"""The experiment CLI's --fault option (added for the plus campaigns): parsing and scenes."""

from __future__ import annotations

import pytest

from bt_blind.cli_experiment import _parse_faults
from bt_blind.errors import UsageError
from bt_blind.experiments.runone import scene_for
from bt_blind.experiments.shipped import get_campaign
from hardware.sim.scene import DEFAULT_FAULTS


def test_parse_faults_numbers_and_lists() -> None:
    f = _parse_faults(["pad_dropout=0.05", "ft_noise=0.8", "dead_pads=wrist1, forearm_bottom"])
    assert f == {"pad_dropout": 0.05, "ft_noise": 0.8, "dead_pads": ["wrist1", "forearm_bottom"]}


@pytest.mark.parametrize(
    "item, msg",
    [
        ("bogus=1", "unknown fault 'bogus'"),
        ("ft_noise=x", "expected a number"),
        ("ft_noise", "K=V"),
    ],
)
def test_parse_faults_errors(item: str, msg: str) -> None:
    with pytest.raises(UsageError, match=msg):
        _parse_faults([item])


def test_faults_reach_the_scene_and_stay_out_of_plain_runs() -> None:
    camp = get_campaign("shapes")
    spec = camp.runs(limit=1, faults={"pad_dropout": 0.05, "ft_noise": 0.8})[0]
    scene = scene_for(spec)
    assert scene.faults["pad_dropout"] == 0.05 and scene.faults["ft_noise"] == 0.8
    assert scene.faults["ft_bias"] == 2.0  # the others keep their defaults
    plain = scene_for(camp.runs(limit=1)[0])
    assert plain.faults["pad_dropout"] == DEFAULT_FAULTS["pad_dropout"]  # the profile's
