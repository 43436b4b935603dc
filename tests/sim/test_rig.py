"""The rig as a whole: protocol conformance, reproducibility, resets without leaks, the basket
count, and physical consequences (a late stop pushes the object, a blocked arm protective-stops)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from sim_helpers import pose_from, run_motion, wait

from hardware.interfaces import Arm, ForceTorque, Gripper, Pose, Rig, Skin
from hardware.sim import STRETCHED_DOWN_Q, STRETCHED_UP_Q, ObjectSpec, Scene, SimRig


def _script(rig: SimRig) -> dict:
    """A fixed sequence of commands; returns everything observable at its end."""
    rig.arm.move_joints(np.array(STRETCHED_UP_Q), 1.0, 2.0)
    run_motion(rig)
    rig.arm.move_joints(np.array(STRETCHED_DOWN_Q), 0.4, 1.0)
    run_motion(rig)  # no guard: the arm presses on (and pushes) the can
    rig.gripper.move(0.05, 30.0)
    wait(rig, 0.5)
    return {
        "q": rig.arm.joint_positions().tolist(),
        "objects": [o["position"] + o["quat"] for o in rig.object_poses()],
        "skin": [(r.pressure, r.contact) for r in rig.skin.readings()],
        "ft": rig.ft.wrench(),
        "t": rig.clock.now(),
        "motion": rig.arm.motion(),
    }


def test_implements_the_protocols() -> None:
    with SimRig() as rig:
        assert isinstance(rig, Rig) and rig.name == "sim"
        assert isinstance(rig.arm, Arm) and isinstance(rig.skin, Skin)
        assert isinstance(rig.ft, ForceTorque) and isinstance(rig.gripper, Gripper)
        info = rig.info()
        assert info["rig"] == "sim" and info["objects_total"] == 1 and info["objects_in_bin"] == 0
        assert info["seed"] == 0 and info["scene"] == "default"
        ws = rig.workspace
        assert ws.table_z == 0.0 and ws.safety_clearance == 0.10
        assert (
            ws.x_range[0] <= -0.30
            and ws.x_range[1] >= 0.30
            and ws.y_range[0] <= 0.30
            and ws.y_range[1] >= 0.90
        )
        assert rig.arm.reachable(
            Pose((ws.basket_xy[0], ws.basket_xy[1], ws.basket_drop_z), (1.0, 0.0, 0.0, 0.0))
        )
        rig.safe_stop()
        rig.safe_stop()  # idempotent
    rig.safe_stop()  # after close: still never raises


def test_same_scene_and_seed_same_run_fresh_or_reset() -> None:
    scene = Scene(objects=[ObjectSpec("can", (-0.04, 0.85))], seed=11)
    with SimRig(scene) as a:
        first = _script(a)
        a.reset(Scene(objects=[ObjectSpec("block", (0.2, 0.5))], seed=3))
        _script(a)
        a.reset(scene)
        again = _script(a)
    with SimRig(scene) as b:
        fresh = _script(b)
    assert first == fresh == again
    assert any(c for _, c in first["skin"]), "the pressed can was felt"
    with SimRig(scene.with_seed(12)) as c:
        other = _script(c)
    assert other["skin"] != first["skin"], "another seed, other noise"


def test_resets_do_not_leak_bodies() -> None:
    with SimRig() as rig:
        n0 = p.getNumBodies(physicsClientId=rig._client)
        for i in range(20):
            rig.reset(
                Scene(
                    objects=[ObjectSpec("can", (0.0, 0.6)), ObjectSpec("block", (0.25, 0.75))],
                    seed=i,
                )
            )
            rig.advance(0.02)
        assert p.getNumBodies(physicsClientId=rig._client) == n0 + 1
        assert rig.clock.now() == pytest.approx(0.02)


def test_objects_in_bin_is_counted_from_the_physics() -> None:
    with SimRig(
        Scene(objects=[ObjectSpec("can", (0.0, 0.6)), ObjectSpec("mustard", (0.3, 0.8))])
    ) as rig:
        assert rig.info()["objects_in_bin"] == 0
        can = rig.object_poses()[0]["body"]
        bx, by = rig.workspace.basket_xy
        p.resetBasePositionAndOrientation(
            can, [bx, by, 0.3], [0, 0, 0, 1], physicsClientId=rig._client
        )
        wait(rig, 1.5)
        info = rig.info()
        assert info["objects_in_bin"] == 1 and info["objects_total"] == 2
        assert rig.object_poses()[0]["position"][2] < 0.1, "it fell onto the basket's floor"


def test_a_scan_that_does_not_stop_pushes_the_object_away() -> None:
    down = np.diag([1.0, -1.0, -1.0])  # tool pointing at the table
    # the physics of an unguarded push: the safety layer's slow zone would refuse it
    with SimRig(Scene(objects=[ObjectSpec("can", (0.0, 0.70))]), limits=None) as rig:
        for xyz in [(0.0, 0.92, 0.30), (0.0, 0.92, 0.09)]:
            rig.arm.move_linear(pose_from(down, xyz), 0.3, 1.0)
            run_motion(rig)
            assert rig.arm.motion().error is None
        rig.ft.zero()
        rig.arm.move_linear(pose_from(down, (0.0, 0.45, 0.09)), 0.1, 0.5)
        peak = 0.0
        while rig.arm.motion().moving:
            rig.advance(0.02)
            peak = max(peak, rig.ft.wrench().lateral_force)
        obj = rig.object_poses()[0]
        moved = np.hypot(obj["position"][0], obj["position"][1] - 0.70)
        assert peak > 5.0, "the F/T sensor felt the can"
        assert obj["tilt_deg"] > 30.0 or moved > 0.05, "the arm pushed the can away or over"


def test_a_blocked_arm_protective_stops() -> None:
    with SimRig(Scene(objects=[]), limits=None) as rig:  # the arm's own protective stop
        rig.set_joint_positions(STRETCHED_UP_Q)
        # a wall of static box under the forearm: the arm cannot descend through it
        col = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[0.3, 0.3, 0.05], physicsClientId=rig._client
        )
        p.createMultiBody(0, col, -1, [0.0, 0.8, 0.25], physicsClientId=rig._client)
        rig.arm.move_joints(np.array(STRETCHED_DOWN_Q), 0.5, 2.0)
        run_motion(rig, 5.0)
        st = rig.arm.motion()
        assert not st.moving and st.error and "protective stop" in st.error
        q = rig.arm.joint_positions()
        wait(rig, 0.5)
        assert np.allclose(rig.arm.joint_positions(), q, atol=0.02), "it holds where it stopped"


def test_closed_rig_refuses_to_advance() -> None:
    rig = SimRig()
    rig.close()
    rig.close()
    with pytest.raises(Exception, match="closed"):
        rig.advance(0.02)


def test_placement_jitter_is_seeded_small_and_switchable() -> None:
    objs = [ObjectSpec("block", (0.1, 0.6), 30.0), ObjectSpec("can", (-0.2, 0.5))]
    with SimRig(Scene(objects=objs, seed=5)) as rig:
        first = list(rig.placements)
        rig.reset(Scene(objects=objs, seed=5))
        assert rig.placements == first, "same seed, same placement"
        rig.reset(Scene(objects=objs, seed=6))
        other = list(rig.placements)
        rig.reset(Scene(objects=objs, seed=5, placement_jitter={"xy": 0.0, "yaw_deg": 0.0}))
        exact = list(rig.placements)
    assert other != first, "another seed, another placement"
    for (x, y, yaw), spec in zip(first, objs, strict=True):
        # default 3 mm / 1 deg standard deviations, cut at 2.5 sigma
        assert 0 < np.hypot(x - spec.xy[0], y - spec.xy[1]) <= 0.0075 * np.sqrt(2)
        assert abs(yaw - spec.yaw_deg) <= 2.5
    assert exact == [(o.xy[0], o.xy[1], o.yaw_deg) for o in objs]


def test_a_teleported_arm_has_fresh_link_frames():
    """The per-substep link cache is cleared when the arm is set to new joint angles."""
    from hardware.sim import Scene, SimRig, stretched_q

    with SimRig(Scene.default(), limits=None) as rig:
        rig.advance(0.02)
        before = rig.skin.footprint("forearm_bottom").corners
        rig.set_joint_positions(stretched_q(0.8, 0.0))
        after = rig.skin.footprint("forearm_bottom").corners
        assert before != after
