"""A small kinematic fake rig for unit tests of the pipeline behaviours (no physics).

The arm moves its TCP along straight lines at the commanded speed; objects are
upright cylinders; the wrist F/T reports a spring force when the probe (the
TCP, a disc of radius ``probe_r``) penetrates a cylinder below its top; one
skin pad's footprint is a rectangle behind the TCP that touches any cylinder
it overlaps and reaches down to; the gripper closes on a cylinder between its
jaws. Enough to drive every behaviour through its success and failure paths.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import py_trees

from bt_blind.events import EventLog
from hardware.clock import SimClock
from hardware.interfaces import (
    Footprint,
    GraspState,
    MotionState,
    PadGeometry,
    PadReading,
    Pose,
    Workspace,
    Wrench,
    rotation_matrix,
)


@dataclass
class Cyl:
    """An upright cylinder on the table."""

    x: float
    y: float
    r: float = 0.05
    h: float = 0.14
    held: bool = False


SHOULDER_Z = 0.18
ARM_R = 1.0


def stretched_tcp(q: np.ndarray) -> Pose:
    """The fake arm's TCP for joint angles: a stretched arm of length ARM_R about the shoulder.

    Pan is ``q[0] + pi/2`` (0 points along +y), tilt is ``-q[1]``; configurations with
    the shoulder raised steeply (``q[1] < -1.0``) are "home": tool down at (0, 0.45, 0.5).
    """
    if q[1] < -1.0:
        return Pose((0.0, 0.45, 0.5), (1.0, 0.0, 0.0, 0.0))
    pan, tilt = q[0] + math.pi / 2, -q[1]
    r = ARM_R * math.cos(tilt)
    return Pose((-r * math.sin(pan), r * math.cos(pan), SHOULDER_Z + ARM_R * math.sin(tilt)))


class FakeArm:
    """Straight-line TCP motion at the commanded speed; joint moves interpolate the angles.

    Linear moves keep the last joint angles (the fake has no IK); joint moves place the
    TCP with :func:`stretched_tcp`. Stop is immediate.
    """

    def __init__(self, rig: FakeRig, pose: Pose) -> None:
        self.rig = rig
        self.pose = pose
        self.q = np.array([-math.pi / 2, -0.5, 0.1, -2.74, -math.pi / 2, math.pi])
        self.target: Pose | None = None
        self.q_target: np.ndarray | None = None
        self.speed = 0.0
        self.cmd = 0
        self.error: str | None = None
        self.reach = 1.25
        self.refuse_all = False

    def tcp_pose(self) -> Pose:
        return self.pose

    def joint_positions(self) -> np.ndarray:
        return self.q.copy()

    def reachable(self, target: Pose) -> bool:
        return (not self.refuse_all) and float(np.linalg.norm(target.xyz[:2])) <= self.reach

    def move_linear(self, target: Pose, speed: float, accel: float) -> int:
        self.cmd += 1
        self.q_target = None
        self.error = None if self.reachable(target) else "unreachable"
        self.target = target if self.error is None else None
        self.speed = speed
        return self.cmd

    def move_joints(self, q: np.ndarray, speed: float, accel: float) -> int:
        self.cmd += 1
        self.target = None
        self.q_target = np.asarray(q, dtype=float).copy()
        self.speed = speed
        self.error = "refused" if self.refuse_all else None
        if self.error:
            self.q_target = None
        return self.cmd

    def stop(self, decel: float = 2.0) -> None:
        self.target = None
        self.q_target = None

    def motion(self) -> MotionState:
        moving = self.target is not None or self.q_target is not None
        return MotionState(moving, 0.0 if moving else 1.0, self.error, self.cmd)

    def step(self, dt: float) -> None:
        if self.q_target is not None:
            d = self.q_target - self.q
            n = float(np.max(np.abs(d)))
            step = self.speed * dt
            if n <= step:
                self.q = self.q_target
                self.q_target = None
            else:
                self.q = self.q + d / n * step
            self.pose = stretched_tcp(self.q)
            return
        if self.target is None:
            return
        d = self.target.xyz - self.pose.xyz
        n = float(np.linalg.norm(d))
        step = self.speed * dt
        if n <= step:
            self.pose = self.target
            self.target = None
        else:
            self.pose = Pose(tuple(self.pose.xyz + d / n * step), self.target.quat)


class FakeFT:
    """Spring contact of the probe disc with the cylinders, in the base frame."""

    def __init__(self, rig: FakeRig) -> None:
        self.rig = rig
        self.bias = np.zeros(3)
        self.zeros = 0
        self.k = 2000.0

    def raw(self) -> np.ndarray:
        f = np.zeros(3)
        p = self.rig.arm.pose.xyz
        for c in self.rig.objects:
            if c.held or p[2] >= c.h:
                continue
            d = p[:2] - np.array([c.x, c.y])
            n = float(np.linalg.norm(d))
            pen = c.r + self.rig.probe_r - n
            if pen <= 0:
                continue
            if n < c.r:  # on top of it
                f[2] += self.k * (c.h - p[2])
            else:
                f[:2] += self.k * pen * d / max(n, 1e-9)
        return f

    def wrench(self) -> Wrench:
        return Wrench(tuple(self.raw() - self.bias))

    def samples(self) -> list[Wrench]:
        return [self.wrench()]

    def zero(self) -> None:
        self.zeros += 1
        self.bias = self.raw()


class FakeSkin:
    """One pad whose footprint trails the TCP along -y."""

    def __init__(self, rig: FakeRig) -> None:
        self.rig = rig
        self.resets = 0
        self.offset = (-0.45, -0.15)
        self.half_width = 0.06
        self.drop = 0.02

    def pads(self) -> list[PadGeometry]:
        return [PadGeometry("forearm_1", "forearm", (0, 0, 0), (0, 0, 0, 1), (0.3, 0.12))]

    def footprint(self, pad: str) -> Footprint:
        p = self.rig.arm.pose.xyz
        r = float(np.hypot(p[0], p[1]))
        u = p[:2] / max(r, 1e-9)  # along the arm, outwards
        n = np.array([-u[1], u[0]])
        a, b = r + self.offset[0], r + self.offset[1]
        corners = [
            u * a + n * self.half_width,
            u * b + n * self.half_width,
            u * b - n * self.half_width,
            u * a - n * self.half_width,
        ]
        return Footprint(
            pad, tuple((float(c[0]), float(c[1])) for c in corners), float(p[2] - self.drop)
        )

    def contacts(self) -> list[str]:
        fp = self.footprint("forearm_1")
        p = self.rig.arm.pose.xyz
        r = float(np.hypot(p[0], p[1]))
        u = p[:2] / max(r, 1e-9)
        n = np.array([-u[1], u[0]])
        for c in self.rig.objects:
            if c.held:
                continue
            rel = np.array([c.x, c.y])
            along, across = float(rel @ u) - r, float(rel @ n)
            inside = self.offset[0] - c.r <= along <= self.offset[1] + c.r
            if inside and abs(across) <= self.half_width + c.r and c.h >= fp.min_z:
                return ["forearm_1"]
        return []

    def readings(self) -> list[PadReading]:
        return [
            PadReading("forearm_1", 1.0 if self.contacts() else 0.0, bool(self.contacts()), 0.0)
        ]

    def reset_detector(self) -> None:
        self.resets += 1


class FakeGripper:
    """Jaws move at 0.2 m/s; they stop on a cylinder between the fingers."""

    max_width = 0.15
    max_force = 120.0
    effective_width = 0.10
    tcp_offset = 0.2

    def __init__(self, rig: FakeRig) -> None:
        self.rig = rig
        self.width = 0.15
        self.target = 0.15
        self.held: Cyl | None = None
        self.drop_after: float | None = None

    def move(self, width: float, force: float) -> None:
        self.target = float(np.clip(width, 0.0, self.max_width))
        if self.target > self.width and self.held is not None:
            self.held.held = False
            self.held = None

    def stop(self) -> None:
        self.target = self.width

    def _between(self) -> Cyl | None:
        pose = self.rig.arm.pose
        R = rotation_matrix(pose.q)
        for c in self.rig.objects:
            rel = R.T @ (np.array([c.x, c.y, pose.xyz[2]]) - pose.xyz)
            if -0.10 <= rel[2] <= 0.0 and abs(rel[1]) < self.width / 2 and 2 * c.r < self.width:
                if abs(pose.xyz[2] - c.h / 2) < c.h / 2:
                    return c
        return None

    def step(self, dt: float) -> None:
        if self.held is not None:
            p = self.rig.arm.pose.xyz
            R = rotation_matrix(self.rig.arm.pose.q)
            c = p + R[:, 2] * -0.04
            self.held.x, self.held.y = float(c[0]), float(c[1])
            if self.drop_after is not None and self.rig.clock.now() >= self.drop_after:
                self.held.held = False
                self.held = None
        if abs(self.target - self.width) < 1e-9:
            return
        step = 0.2 * dt
        if self.target < self.width:
            c = self.held or self._between()
            stop_at = 2 * c.r if c is not None else 0.0
            new = max(self.width - step, self.target, stop_at)
            if c is not None and new <= stop_at + 1e-9:
                self.held = c
                c.held = True
                self.target = new
            self.width = new
        else:
            self.width = min(self.width + step, self.target)

    def state(self) -> GraspState:
        return GraspState(self.width, abs(self.target - self.width) > 1e-9, self.held is not None)


@dataclass
class FakeRig:
    """The fake rig: clock, arm, skin, F/T, gripper and a list of cylinders."""

    objects: list[Cyl] = field(default_factory=list)
    probe_r: float = 0.03
    start: Pose = field(default_factory=lambda: Pose((0.0, 0.6, 0.45), (0.0, 0.0, 0.0, 1.0)))

    def __post_init__(self) -> None:
        self.name = "fake"
        self.clock = SimClock()
        self.workspace = Workspace()
        self.arm = FakeArm(self, self.start)
        self.ft = FakeFT(self)
        self.skin = FakeSkin(self)
        self.gripper = FakeGripper(self)
        self.binned = 0

    def advance(self, dt: float) -> None:
        self.clock.advance(dt)
        self.arm.step(dt)
        self.gripper.step(dt)

    def safe_stop(self) -> None:
        self.arm.stop()

    def close(self) -> None:
        pass

    def info(self) -> dict:
        return {"rig": "fake", "objects_total": len(self.objects), "objects_in_bin": None}


def run_behaviour(
    behaviour: py_trees.behaviour.Behaviour,
    rig: FakeRig,
    *,
    dt: float = 0.02,
    max_time: float = 200.0,
) -> tuple[py_trees.common.Status, EventLog]:
    """Tick ``behaviour`` on ``rig`` until it ends (or ``max_time`` rig seconds)."""
    events = EventLog()
    tree = py_trees.trees.BehaviourTree(root=behaviour)
    tree.setup(rig=rig, events=events)
    status = py_trees.common.Status.RUNNING
    while rig.clock.now() < max_time:
        rig.advance(dt)
        tree.tick()
        status = tree.root.status
        if status in (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE):
            break
    return status, events


def steps_of(name: str, **params) -> py_trees.behaviour.Behaviour:
    """A behaviour made of steps (``TryGraspLattice``) as a tree writes it: its steps tree,
    the ports on their default keys (``/center``, ``/grasp_attempts``, ...)."""
    from bt_blind.loader import load_tree_text

    text = json.dumps({"tree": "t", "root": {"behaviour": name, "params": params}})
    return load_tree_text(text).root


def bb(key: str):
    """A blackboard value (or None)."""
    try:
        return py_trees.blackboard.Blackboard.get(key)
    except KeyError:
        return None


def bb_set(key: str, value) -> None:
    """Set a blackboard value directly."""
    py_trees.blackboard.Blackboard.set(key, value)


_ = math
