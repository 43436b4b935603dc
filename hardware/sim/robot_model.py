"""The simulated UR10e's body: one pybullet multibody built from primitives.

The arm's link frames are the UR10e's standard DH frames (``hardware.kinematics``):
pybullet link ``k`` (0..5) is DH frame ``k`` rotated by joint ``k + 1``, so joint
angles are the DH angles and pybullet's link poses agree with
:func:`hardware.kinematics.fk_all`. Links are capsules, cylinders and boxes with
the real robot's sizes and offsets (upper arm 17.6 cm and forearm 3.9 cm along the
joint axes, as the UR10e's shoulder and elbow offsets) and UR's published
masses; the skin pads (``hardware.sim.skin``) are thin boxes in the same compound
shapes. Link 6 is the gripper body, fixed at the flange; links 7 and 8 are the two
prismatic fingers (``hardware.sim.gripper``). Its motion control is
:class:`hardware.sim.robot.SimArm`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware import kinematics as kin
from hardware.body import LINK_SHAPES, LINKS, Shape, ShapeKind
from hardware.sim import gripper as G
from hardware.sim.skin import PADS, pad_matrix

__all__ = [
    "ARM_LINKS",
    "TOOL_LINK",
    "FINGER_JOINTS",
    "JOINT_TORQUES",
    "TOOL",
    "TOOL_INV",
    "RobotModel",
    "build_robot",
]

ARM_LINKS = LINKS
TOOL_LINK = 6
FINGER_JOINTS = (7, 8)
JOINT_TORQUES = (330.0, 330.0, 150.0, 56.0, 56.0, 56.0)
#: Flange to TCP (between the fingertips).
TOOL = np.eye(4)
TOOL[2, 3] = G.TCP_OFFSET
TOOL_INV = np.eye(4)
TOOL_INV[2, 3] = -G.TCP_OFFSET

BASE_RADIUS = 0.095
BASE_HEIGHT = 0.09

_RY90 = (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))  # z -> x
_RX90 = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))  # z -> -y


def _axis_quat(axis: str) -> tuple[float, float, float, float]:
    return {"z": (0.0, 0.0, 0.0, 1.0), "x": _RY90, "y": _RX90}[axis]


A2, A3, D1, D4, D5, D6 = kin.A2, kin.A3, kin.D1, kin.D4, kin.D5, kin.D6

#: Centre of mass per arm link in its frame (approximate, mid-link / housing centre).
LINK_COM = {
    "shoulder": (0.0, -0.02, 0.15),
    "upper_arm": (A2 / 2.0, 0.0, 0.176),
    "forearm": (A3 / 2.0, 0.0, 0.039),
    "wrist1": (0.0, 0.0, 0.105),
    "wrist2": (0.0, 0.0, 0.06),
    "wrist3": (0.0, 0.0, 0.04),
}

_LINK_INERTIA = {
    # (m, length along axis, radius, axis): slender rods / short cylinders
    "shoulder": (0.0, 0.2, 0.075, "z"),
    "upper_arm": (0.0, abs(A2), 0.065, "x"),
    "forearm": (0.0, abs(A3), 0.055, "x"),
    "wrist1": (0.0, 0.2, 0.06, "z"),
    "wrist2": (0.0, 0.2, 0.06, "z"),
    "wrist3": (0.0, 0.15, 0.045, "z"),
}


def _cyl_inertia(m: float, length: float, r: float, axis: str) -> list[float]:
    axial = 0.5 * m * r * r
    perp = m * (3 * r * r + length * length) / 12.0
    i = {"x": 0, "y": 1, "z": 2}[axis]
    out = [perp, perp, perp]
    out[i] = axial
    return out


@dataclass
class RobotModel:
    """The ids pybullet gave the robot: body, arm joints, tool link, finger joints, pad links."""

    body: int
    arm_joints: tuple[int, ...]
    tool_link: int
    finger_joints: tuple[int, int]
    link_index: dict[str, int]


def _shape_arrays(p, shapes: list[Shape]) -> dict:
    kinds, radii, half, lengths, pos, orn = [], [], [], [], [], []
    for s in shapes:
        if s.kind is ShapeKind.BOX:
            kinds.append(p.GEOM_BOX)
            half.append(list(s.dims))
            radii.append(0.0)
            lengths.append(0.0)
        else:
            kinds.append(p.GEOM_CYLINDER if s.kind is ShapeKind.CYLINDER else p.GEOM_CAPSULE)
            half.append([0.0, 0.0, 0.0])
            radii.append(s.dims[0])
            lengths.append(s.dims[1])
        pos.append(list(s.pos))
        orn.append(
            list(_axis_quat(s.axis)) if s.kind is not ShapeKind.BOX else [0.0, 0.0, 0.0, 1.0]
        )
    return {
        "kinds": kinds,
        "radii": radii,
        "half": half,
        "lengths": lengths,
        "pos": pos,
        "orn": orn,
    }


def _compound(
    p,
    client: int,
    shapes: list[Shape],
    extra_boxes: list[tuple],
    visual: bool,
    rgba_pad=(0.95, 0.95, 0.95, 1.0),
    rgba=(0.6, 0.62, 0.66, 1.0),
) -> tuple[int, int]:
    """A compound collision (and optional visual) shape of primitives plus oriented boxes."""
    a = _shape_arrays(p, shapes)
    colors = [list(rgba)] * len(a["kinds"])
    for half, pos, quat in extra_boxes:
        a["kinds"].append(p.GEOM_BOX)
        a["half"].append(list(half))
        a["radii"].append(0.0)
        a["lengths"].append(0.0)
        a["pos"].append(list(pos))
        a["orn"].append(list(quat))
        colors.append(list(rgba_pad))
    col = p.createCollisionShapeArray(
        a["kinds"],
        radii=a["radii"],
        halfExtents=a["half"],
        lengths=a["lengths"],
        collisionFramePositions=a["pos"],
        collisionFrameOrientations=a["orn"],
        physicsClientId=client,
    )
    vis = -1
    if visual:
        vis = p.createVisualShapeArray(
            a["kinds"],
            radii=a["radii"],
            halfExtents=a["half"],
            lengths=a["lengths"],
            visualFramePositions=a["pos"],
            visualFrameOrientations=a["orn"],
            rgbaColors=colors,
            physicsClientId=client,
        )
    return col, vis


def build_robot(p, client: int, q0: np.ndarray, *, visual: bool = False) -> RobotModel:
    """Create the UR10e + skin + gripper multibody at configuration ``q0``."""
    pads_by_link: dict[str, list] = {}
    for pad in PADS:
        T = pad_matrix(pad)
        half = (pad.size[0] / 2.0, pad.size[1] / 2.0, pad.thickness / 2.0)
        pads_by_link.setdefault(pad.link, []).append((half, tuple(T[:3, 3]), pad.quat))

    masses, cols, viss, poss, orns, com, par, jtypes, axes = [], [], [], [], [], [], [], [], []
    joint_frames = [
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
        ((0.0, 0.0, D1), _RX90),
        ((A2, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
        ((A3, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
        ((0.0, 0.0, D4), _RX90),
        ((0.0, 0.0, D5), (-math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))),
    ]
    for k, name in enumerate(ARM_LINKS):
        col, vis = _compound(p, client, list(LINK_SHAPES[name]), pads_by_link.get(name, []), visual)
        masses.append(float(kin.LINK_MASSES[k]))
        cols.append(col)
        viss.append(vis)
        poss.append(joint_frames[k][0])
        orns.append(joint_frames[k][1])
        com.append(LINK_COM[name])
        par.append(k)  # parent: base (0) for link 0, link k-1 (index k) otherwise
        jtypes.append(p.JOINT_REVOLUTE)
        axes.append((0.0, 0.0, 1.0))
    # gripper body, fixed at the flange
    body_shape = [Shape(ShapeKind.BOX, G.BODY_HALF, (0.0, 0.0, G.BODY_Z))]
    col, vis = _compound(p, client, body_shape, [], visual, rgba=(0.2, 0.2, 0.22, 1.0))
    masses.append(G.BODY_MASS)
    cols.append(col)
    viss.append(vis)
    poss.append((0.0, 0.0, D6))
    orns.append((0.0, 0.0, 0.0, 1.0))
    com.append((0.0, 0.0, G.BODY_Z))
    par.append(6)
    jtypes.append(p.JOINT_FIXED)
    axes.append((0.0, 0.0, 1.0))
    # two fingers, prismatic along +y and -y of the tool frame
    for sign in (1.0, -1.0):
        fh, bh = G.FINGER_HALF, G.BRIDGE_HALF
        boxes = [
            (fh, (0.0, sign * fh[1], G.FINGER_Z), (0.0, 0.0, 0.0, 1.0)),
            (bh, (0.0, sign * G.BRIDGE_Y, G.BRIDGE_Z), (0.0, 0.0, 0.0, 1.0)),
        ]
        col, vis = _compound(p, client, [], boxes, visual, rgba_pad=(0.15, 0.15, 0.15, 1.0))
        masses.append(G.FINGER_MASS)
        cols.append(col)
        viss.append(vis)
        poss.append((0.0, 0.0, 0.0))
        orns.append((0.0, 0.0, 0.0, 1.0))
        com.append((0.0, sign * fh[1], G.FINGER_Z))
        par.append(7)  # the gripper body is link 6 -> parent index 7
        jtypes.append(p.JOINT_PRISMATIC)
        axes.append((0.0, sign, 0.0))

    base_col = p.createCollisionShape(
        p.GEOM_CYLINDER,
        radius=BASE_RADIUS,
        height=BASE_HEIGHT,
        collisionFramePosition=[0.0, 0.0, BASE_HEIGHT / 2.0],
        physicsClientId=client,
    )
    base_vis = -1
    if visual:
        base_vis = p.createVisualShape(
            p.GEOM_CYLINDER,
            radius=BASE_RADIUS,
            length=BASE_HEIGHT,
            rgbaColor=[0.35, 0.37, 0.4, 1],
            visualFramePosition=[0.0, 0.0, BASE_HEIGHT / 2.0],
            physicsClientId=client,
        )
    body = p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=base_col,
        baseVisualShapeIndex=base_vis,
        basePosition=[0.0, 0.0, 0.0],
        linkMasses=masses,
        linkCollisionShapeIndices=cols,
        linkVisualShapeIndices=viss,
        linkPositions=poss,
        linkOrientations=orns,
        linkInertialFramePositions=com,
        linkInertialFrameOrientations=[(0.0, 0.0, 0.0, 1.0)] * len(masses),
        linkParentIndices=par,
        linkJointTypes=jtypes,
        linkJointAxis=axes,
        physicsClientId=client,
    )
    for k, name in enumerate(ARM_LINKS):
        m, length, r, axis = _LINK_INERTIA[name]
        p.changeDynamics(
            body,
            k,
            localInertiaDiagonal=_cyl_inertia(float(kin.LINK_MASSES[k]), length, r, axis),
            jointDamping=0.0,
            linearDamping=0.0,
            angularDamping=0.0,
            lateralFriction=0.6,
            physicsClientId=client,
        )
    p.changeDynamics(body, TOOL_LINK, lateralFriction=0.6, physicsClientId=client)
    for j in FINGER_JOINTS:
        p.changeDynamics(
            body,
            j,
            lateralFriction=1.2,
            spinningFriction=0.01,
            jointLowerLimit=0.0,
            jointUpperLimit=G.MAX_WIDTH / 2.0,
            physicsClientId=client,
        )
    # pybullet's velocity cap is one value per multibody: the fastest joint's maximum. The
    # slower joints' maxima are enforced by the trajectories, the fingers' by their motors.
    p.changeDynamics(
        body, -1, maxJointVelocity=float(max(kin.MAX_JOINT_SPEED)), physicsClientId=client
    )
    for k in range(6):
        p.resetJointState(body, k, float(q0[k]), 0.0, physicsClientId=client)
    for j in FINGER_JOINTS:
        p.resetJointState(body, j, G.MAX_WIDTH / 2.0, 0.0, physicsClientId=client)
    link_index = {name: k for k, name in enumerate(ARM_LINKS)}
    link_index["tool"] = TOOL_LINK
    link_index["finger_a"], link_index["finger_b"] = FINGER_JOINTS
    return RobotModel(body, tuple(range(6)), TOOL_LINK, FINGER_JOINTS, link_index)
