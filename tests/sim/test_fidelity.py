"""The realistic sensor and actuation model (hardware.sim.fidelity) and the ideal profile."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware.errors import HardwareInputError
from hardware.onrobot.grip_logic import GRIP_TOLERANCE, grip_detected
from hardware.sim.fidelity import PROFILES
from hardware.sim.ft import SimForceTorque
from hardware.sim.scene import Scene, parse_scene

H = 1.0 / 150.0
TOOL = 7


def _sensor(fidelity: dict, noise: float = 0.0, seed: int = 0, **kw) -> SimForceTorque:
    return SimForceTorque(
        {TOOL},
        kw.pop("flange", lambda: np.eye(4)),
        np.random.default_rng(seed),
        {"ft": noise, "ft_torque": 0.0},
        {"ft_bias": 0.0},
        {**PROFILES["ideal"]["fidelity"], **fidelity},
        period=H,
        **kw,
    )


def _push(fx: float) -> tuple:
    """A pybullet contact point on the tool: normal force ``fx`` along +x at the flange."""
    return (0, 0, 1, TOOL, -1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.0, fx,
            0.0, (0.0, 1.0, 0.0), 0.0, (0.0, 0.0, 1.0))  # fmt: skip


def test_the_default_profile_is_realistic_and_ideal_keeps_the_old_settings() -> None:
    real, ideal = Scene(), Scene(profile="ideal")
    assert real.profile == "realistic" and real.noise["ft"] == 1.2
    assert real.fidelity["ft_filter_s"] > 0 and real.fidelity["skin_latency_s"] > 0
    assert ideal.noise["ft"] == 0.4 and ideal.faults["pad_dropout"] == 0.0
    assert ideal.fidelity["ft_zero_exact"] == 1.0 and ideal.fidelity["finger_friction"] == 1.2
    # what a scene names overrides its profile's defaults
    assert Scene(profile="ideal", noise={"ft": 2.0}).noise["ft"] == 2.0


def test_scene_files_take_profile_and_fidelity_with_located_errors() -> None:
    s = parse_scene("profile: ideal\nfidelity: {skin_latency_s: 0.1}\nobjects: []\n", "s.yaml")
    assert s.profile == "ideal" and s.fidelity["skin_latency_s"] == 0.1
    with pytest.raises(HardwareInputError, match=r"s.yaml:1:10: profile must be one of"):
        parse_scene("profile: idael\n", "s.yaml")
    with pytest.raises(HardwareInputError, match="s.yaml:1:12: unknown key 'ft_lag' in fidelity"):
        parse_scene("fidelity: {ft_lag: 1}\n", "s.yaml")


def test_the_controller_filter_lags_a_step_of_force() -> None:
    ft = _sensor({"ft_filter_s": 0.01})
    readings = []
    for _ in range(10):
        ft.accumulate((_push(10.0),))
        ft.sample(1)
        readings.append(ft.wrench().force[0])
    alpha = 1.0 - math.exp(-H / 0.01)
    assert readings[0] == pytest.approx(10.0 * alpha)
    assert readings[-1] == pytest.approx(10.0 * (1.0 - (1.0 - alpha) ** 10))
    assert all(a < b for a, b in zip(readings, readings[1:], strict=False))


def test_filtered_noise_keeps_its_standard_deviation() -> None:
    ft = _sensor({"ft_filter_s": 0.01}, noise=1.2)
    xs = []
    for _ in range(6000):
        ft.sample(1)
        xs.append(ft.wrench().force)
    a = np.asarray(xs)
    assert a.std(axis=0) == pytest.approx([1.2] * 3, rel=0.1)
    lag1 = np.corrcoef(a[1:, 0], a[:-1, 0])[0, 1]
    assert 0.3 < lag1 < 0.7  # neighbours correlated by the filter (1 - alpha = 0.51)


def test_zero_takes_the_present_noisy_sample_unless_exact() -> None:
    exact = _sensor({"ft_zero_exact": 1.0}, noise=1.0)
    noisy = _sensor({"ft_zero_exact": 0.0}, noise=1.0)
    for ft in (noisy, exact):
        for _ in range(5):
            ft.sample(1)
        before = np.array(ft.wrench().force)
        ft.zero()
        after = np.array(ft.wrench().force)
        if ft is noisy:
            assert np.allclose(after, 0.0), "the offset is this very sample"
        else:
            assert np.allclose(after, before), "the exact zero removes no noise"


def test_the_guards_see_every_sample_of_the_cycle_as_a_20_ms_mean() -> None:
    """A one-substep push between ticks: the tick's latest reading misses it, the cycle's
    samples show it (as the mean of the three samples of 20 ms), whatever the cycle's phase."""
    for phase in range(3):
        ft = _sensor({})
        ft.zero()
        peaks = []
        for tick in range(4):
            ft.begin_cycle()
            for k in range(3):
                n = 3 * tick + k
                if n == 4 + phase:
                    ft.accumulate((_push(30.0),))
                else:
                    ft.accumulate(())
                ft.sample(1)
            peaks.append(max(w.force[0] for w in ft.samples()))
        assert max(peaks) == pytest.approx(10.0)
    # the tick's latest reading alone would see it only when the push is its last substep
    ft = _sensor({})
    ft.zero()
    latest = []
    for n in range(9):
        ft.accumulate((_push(30.0),) if n == 4 else ())
        ft.sample(1)
        if n % 3 == 2:
            latest.append(ft.wrench().force[0])
    assert latest == [0.0, 0.0, 0.0]


def test_a_zero_starts_the_guards_history_afresh() -> None:
    ft = _sensor({})
    ft.begin_cycle()
    for _ in range(3):
        ft.accumulate((_push(12.0),))
        ft.sample(1)
    assert min(w.force[0] for w in ft.samples()) == pytest.approx(12.0)
    ft.zero()
    assert [w.force[0] for w in ft.samples()] == [0.0]


def test_drift_grows_as_a_random_walk() -> None:
    ends = []
    for seed in range(40):
        ft = _sensor({"ft_drift": 0.1}, seed=seed)
        for _ in range(int(25.0 / H)):
            ft.sample(1)
        ends.append(ft.wrench().force[0])
    assert np.std(ends) == pytest.approx(0.1 * math.sqrt(25.0), rel=0.3)


def test_the_tool_inertia_reads_minus_m_a() -> None:
    t = [0.0]
    flange = np.eye(4)

    def pose() -> np.ndarray:
        flange[0, 3] = 0.5 * 2.0 * t[0] ** 2  # 2 m/s^2 along x
        return flange

    ft = _sensor({"ft_tool_mass": 1.25}, flange=pose, moving=lambda: True)
    for k in range(10):
        t[0] = k * H
        ft.sample(1)
    assert ft.wrench().force[0] == pytest.approx(-1.25 * 2.0, rel=1e-6)


def test_the_rg6_reports_a_grip_only_when_stopped_short_of_its_target() -> None:
    assert grip_detected(0.085, 0.0, moving=False)
    assert not grip_detected(0.085, 0.0, moving=True)
    assert not grip_detected(GRIP_TOLERANCE / 2, 0.0, moving=False), "closed on nothing"
    assert not grip_detected(0.15, 0.15, moving=False), "open, at its target"


def test_skin_latency_delays_the_contact_by_its_value() -> None:
    from hardware.sim import STRETCHED_UP_Q, SimRig
    from tests.sim.test_skin import _press, wait

    seen = {}
    for lat in (0.0, 0.1):
        rig = SimRig(Scene(objects=[], fidelity={"skin_latency_s": lat}), limits=None)
        try:
            rig.set_joint_positions(STRETCHED_UP_Q)
            wait(rig, 0.5)
            _press(rig, "wrist1", 15.0)
            t0 = rig.clock.now()
            while not rig.skin.contacts() and rig.clock.now() - t0 < 1.0:
                rig.advance(0.002)
            seen[lat] = rig.clock.now() - t0
        finally:
            rig.close()
    assert seen[0.1] - seen[0.0] == pytest.approx(0.1, abs=0.035)  # one skin period


def test_a_stop_acts_after_the_stop_latency() -> None:
    from hardware.interfaces import Pose
    from hardware.sim import SimRig

    travelled = {}
    for lat in (0.0, 0.1):
        rig = SimRig(Scene(objects=[], fidelity={"stop_latency_s": lat}), limits=None)
        try:
            here = rig.arm.tcp_pose()
            rig.arm.move_linear(here.with_position(here.xyz + [0.3, 0.0, 0.0]), 0.1, 2.0)
            rig.advance(1.0)
            x0 = rig.arm.tcp_pose().xyz[0]
            rig.arm.stop(2.0)
            rig.advance(1.0)
            travelled[lat] = rig.arm.tcp_pose().xyz[0] - x0
            assert isinstance(here, Pose)
        finally:
            rig.close()
    assert travelled[0.1] - travelled[0.0] == pytest.approx(0.1 * 0.1, abs=2e-3)


def test_a_stone_filled_bottle_rights_itself_where_a_uniform_one_falls_over() -> None:
    """The bleach bottle tilted 20 deg onto its long bottom edge and let go.

    With the stones at the bottom its centre of mass is 5 cm up and stays inside the
    edge up to 26 deg of tilt; a uniform bottle's (11 cm) only up to 13 deg.
    """
    from hardware.sim import SimRig
    from hardware.sim.objects import OBJECT_TYPES
    from hardware.sim.scene import ObjectSpec

    bleach = OBJECT_TYPES["bleach"]
    assert bleach.com_filled(1.0)[2] == pytest.approx(0.0506, abs=1e-3)
    assert bleach.com_filled(0.0) == bleach.com
    half_depth = bleach.parts[0].dims[1]
    theta = math.radians(20.0)
    tilts = {}
    for fill in (1.0, 0.0):
        scene = Scene(
            objects=[ObjectSpec("bleach", (0.0, 0.6), 0.0)],
            fidelity={"stone_fill": fill},
            placement_jitter={"xy": 0.0, "yaw_deg": 0.0},
        )
        rig = SimRig(scene)
        try:
            (pose,) = rig.object_poses()
            h = pose["position"][2]  # the centre of mass above the table: the model's
            assert h == pytest.approx(bleach.com_filled(fill)[2], abs=2e-3)
            y = 0.6 + half_depth - half_depth * math.cos(theta) + h * math.sin(theta)
            z = half_depth * math.sin(theta) + h * math.cos(theta)
            q = (-math.sin(theta / 2), 0.0, 0.0, math.cos(theta / 2))  # top towards +y
            rig._p.resetBasePositionAndOrientation(
                pose["body"], (0.0, y, z), q, physicsClientId=rig._client
            )
            rig.advance(2.0)
            tilts[fill] = rig.object_poses()[0]["tilt_deg"]
        finally:
            rig.close()
    assert tilts[1.0] < 3.0, tilts  # rocked back upright
    assert tilts[0.0] > 60.0, tilts  # fell over


@pytest.mark.parametrize(
    ("kind", "height", "force", "tips"),
    [
        ("bleach", 0.20, 3.0, True),  # hit high: tips at 1 N, would slide only at 7 N
        ("block", 0.03, 7.0, False),  # hit low: slides at 6.4 N, would tip only at 10 N
    ],
)
def test_a_bottle_hit_high_falls_and_a_block_hit_low_slides(kind, height, force, tips) -> None:
    """A steady push along +y on the object's face: where it tips and where it slides.

    Tipping comes first when the push is higher than half the depth over the
    friction coefficient (mat x object 0.9): the bleach bottle's 5 cm depth at
    20 cm, not the block's 8.5 cm at 3 cm. (Pushed faster, to 0.5 m/s, the block
    tips over as the mat's friction stops it, as a tall block on rubber does.)
    """
    from hardware.sim import SimRig
    from hardware.sim.scene import ObjectSpec

    scene = Scene(
        objects=[ObjectSpec(kind, (0.0, 0.5), 0.0)],
        placement_jitter={"xy": 0.0, "yaw_deg": 0.0},
    )
    rig = SimRig(scene)
    try:
        (pose,) = rig.object_poses()
        p, c, body = rig._p, rig._client, pose["body"]
        steps = int(0.3 / rig._h)
        for _ in range(steps):
            pos, _q = p.getBasePositionAndOrientation(body, physicsClientId=c)
            p.applyExternalForce(
                body, -1, (0.0, force, 0.0), (pos[0], pos[1] - 0.02, height), p.WORLD_FRAME,
                physicsClientId=c,
            )  # fmt: skip
            p.stepSimulation(physicsClientId=c)
        for _ in range(3 * steps):  # then let it come to rest
            p.stepSimulation(physicsClientId=c)
        (after,) = rig.object_poses()
    finally:
        rig.close()
    moved = after["position"][1] - pose["position"][1]
    if tips:
        assert after["tilt_deg"] > 60.0, after
    else:
        assert after["tilt_deg"] < 5.0 and 0.02 < moved < 0.5, (after, moved)
