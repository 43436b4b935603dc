"""YCB-like objects built from primitive shapes: dimensions, masses and how to spawn them.

The paper used five YCB objects (Calli et al. 2015), hollow ones filled with
stones so that they weigh 450 g to 1000 g. Meshes are not needed: a box or a
cylinder (or a few of them) with the YCB dimensions keeps the simulation fast
and the contacts clean. Every object's frame has its origin at the centre of
its base, on the table, z up; ``yaw_deg = 0`` puts the object's long horizontal
side along x (facing the robot, which looks along +y).

The bottles' mass is mostly the stones at their bottom, so their centre of
mass is low (:meth:`ObjectType.com_filled`): the stones (the paper's mass less
the empty bottle's) fill the body to the height their bulk volume takes
(gravel, 1600 kg/m^3). The scene's ``fidelity: stone_fill`` blends between
that (1, the default) and uniform density (0, the ``ideal`` profile).

The can is the one deliberate choice: the paper's "red object" is a can, and
the YCB tomato-soup can (d 6.8 x 10.2 cm) is only 2 mm taller than the 10 cm
safety height of the rough scan, so whether it is felt at all would be a
matter of millimetres. We use a can of the 002 master-chef size (d 10.2 x
14.0 cm, 4 cm above the safety height), coloured red, filled to 500 g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "Part",
    "ObjectType",
    "OBJECT_TYPES",
    "GRAVEL_BULK_DENSITY",
    "spawn_object",
    "object_outline",
]

#: Bulk density of gravel (kg/m^3): loose dry gravel is 1500-1700 (docs/sim.md, "Fidelity").
GRAVEL_BULK_DENSITY = 1600.0


@dataclass(frozen=True)
class Part:
    """One primitive of an object: ``box`` (half extents x, y, z) or ``cylinder`` (radius, height).

    ``offset`` is the part's centre in the object frame (origin at the base centre).
    """

    kind: str
    dims: tuple[float, ...]
    offset: tuple[float, float, float]


@dataclass(frozen=True)
class ObjectType:
    """An object model: its parts, mass, colour and the facts the scene checks need."""

    name: str
    ycb: str
    description: str
    mass: float
    parts: tuple[Part, ...]
    rgba: tuple[float, float, float, float]
    friction: float = 1.0
    #: A hollow object filled with stones: the empty bottle's mass (kg); None: solid.
    shell_mass: float | None = None

    @property
    def height(self) -> float:
        """Top of the highest part above the base."""
        top = 0.0
        for p in self.parts:
            hz = p.dims[2] if p.kind == "box" else p.dims[1] / 2.0
            top = max(top, p.offset[2] + hz)
        return top

    @property
    def radius(self) -> float:
        """Radius of the smallest vertical cylinder about the origin containing the object."""
        r = 0.0
        for p in self.parts:
            ox, oy = p.offset[0], p.offset[1]
            if p.kind == "box":
                ext = math.hypot(abs(ox) + p.dims[0], abs(oy) + p.dims[1])
            else:
                ext = math.hypot(ox, oy) + p.dims[0]
            r = max(r, ext)
        return r

    @property
    def com(self) -> tuple[float, float, float]:
        """Centre of mass in the object frame (volume-weighted over the parts, uniform density)."""
        vols, cz = [], []
        for p in self.parts:
            if p.kind == "box":
                v = 8.0 * p.dims[0] * p.dims[1] * p.dims[2]
            else:
                v = math.pi * p.dims[0] ** 2 * p.dims[1]
            vols.append(v)
            cz.append(p.offset)
        tot = sum(vols)
        return tuple(sum(v * c[i] for v, c in zip(vols, cz, strict=True)) / tot for i in range(3))

    @property
    def fill_height(self) -> float | None:
        """Height (m) the stones fill the body (the first part, a box on the table) to."""
        if self.shell_mass is None:
            return None
        body = self.parts[0]
        area = 4.0 * body.dims[0] * body.dims[1]
        return min((self.mass - self.shell_mass) / (GRAVEL_BULK_DENSITY * area), 2 * body.dims[2])

    def com_filled(self, stone_fill: float = 1.0) -> tuple[float, float, float]:
        """Centre of mass with the stones at the bottom, blended with uniform by ``stone_fill``.

        The stones (mass less the shell) sit at half the fill height; the shell
        keeps the uniform centre. ``stone_fill`` 0 gives :attr:`com` (uniform).
        """
        x, y, z = self.com
        h = self.fill_height
        if h is None or stone_fill <= 0.0:
            return (x, y, z)
        assert self.shell_mass is not None
        stones = self.mass - self.shell_mass
        filled = (stones * h / 2.0 + self.shell_mass * z) / self.mass
        return (x, y, z + stone_fill * (filled - z))


def _box(hx: float, hy: float, hz: float, z: float, x: float = 0.0, y: float = 0.0) -> Part:
    return Part("box", (hx, hy, hz), (x, y, z))


def _cyl(r: float, h: float, z: float, x: float = 0.0, y: float = 0.0) -> Part:
    return Part("cylinder", (r, h), (x, y, z))


#: The object models by scene name.
OBJECT_TYPES: dict[str, ObjectType] = {
    "can": ObjectType(
        name="can",
        ycb="002 (size of the master chef can; red like the paper's can)",
        description="cylinder d 10.2 x 14.0 cm, 500 g",
        mass=0.50,
        parts=(_cyl(0.051, 0.140, 0.070),),
        rgba=(0.85, 0.12, 0.10, 1.0),
    ),
    "block": ObjectType(
        name="block",
        ycb="036 wood block",
        description="box 8.5 x 8.5 x 20 cm, 730 g",
        mass=0.73,
        parts=(_box(0.0425, 0.0425, 0.100, 0.100),),
        rgba=(0.80, 0.62, 0.38, 1.0),
    ),
    "windex": ObjectType(
        name="windex",
        ycb="022 Windex bottle",
        description="bottle 10.5 x 8 x 27 cm (body, neck, trigger head), filled to 1000 g",
        mass=1.00,
        parts=(
            _box(0.0525, 0.040, 0.100, 0.100),
            _box(0.020, 0.020, 0.015, 0.215),
            _box(0.025, 0.045, 0.025, 0.245, y=-0.010),
        ),
        rgba=(0.20, 0.45, 0.90, 1.0),
        shell_mass=0.12,
    ),
    "mustard": ObjectType(
        name="mustard",
        ycb="006 mustard bottle",
        description="bottle 9.3 x 5.3 x 19 cm (flat body and cap), filled to 600 g",
        mass=0.60,
        parts=(
            _box(0.0465, 0.0265, 0.080, 0.080),
            _cyl(0.016, 0.030, 0.175),
        ),
        rgba=(0.95, 0.80, 0.10, 1.0),
        shell_mass=0.05,
    ),
    "bleach": ObjectType(
        name="bleach",
        ycb="021 bleach cleanser",
        description="bottle 10.2 x 5 x 25 cm (flat body and neck), filled to 800 g",
        mass=0.80,
        parts=(
            _box(0.051, 0.025, 0.105, 0.105),
            _cyl(0.016, 0.040, 0.230),
        ),
        rgba=(0.92, 0.92, 0.95, 1.0),
        shell_mass=0.08,
    ),
}


def _hull(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    upper: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def object_outline(
    otype: ObjectType,
    com_position: tuple[float, float, float],
    quat: tuple[float, float, float, float],
    segments: int = 24,
    com: tuple[float, float, float] | None = None,
) -> list[tuple[float, float]]:
    """The object's outline seen from above: the convex hull of its parts' projections.

    ``com_position`` and ``quat`` are the body's pose as PyBullet gives it (its
    frame at the centre of mass). Cylinders are sampled at ``segments`` points
    around each end; a tipped object's outline is its shadow on the table.
    """
    x, y, z, w = quat
    rot = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
    )
    com = otype.com if com is None else com
    points: list[tuple[float, float]] = []
    for part in otype.parts:
        cx, cy, cz = (part.offset[i] - com[i] for i in range(3))
        if part.kind == "box":
            hx, hy, hz = part.dims
            local = [
                (cx + sx * hx, cy + sy * hy, cz + sz * hz)
                for sx in (-1, 1)
                for sy in (-1, 1)
                for sz in (-1, 1)
            ]
        else:
            r, h = part.dims
            local = [
                (cx + r * math.cos(a), cy + r * math.sin(a), cz + sz * h / 2.0)
                for a in (2 * math.pi * k / segments for k in range(segments))
                for sz in (-1, 1)
            ]
        for lx, ly, lz in local:
            points.append(
                (
                    com_position[0] + rot[0][0] * lx + rot[0][1] * ly + rot[0][2] * lz,
                    com_position[1] + rot[1][0] * lx + rot[1][1] * ly + rot[1][2] * lz,
                )
            )
    return _hull(points)


def spawn_object(
    client: int,
    otype: ObjectType,
    xy: tuple[float, float],
    yaw_deg: float,
    *,
    table_z: float = 0.0,
    visual: bool = False,
    com: tuple[float, float, float] | None = None,
) -> int:
    """Create ``otype`` standing on the table at ``xy`` turned by ``yaw_deg``; returns the body id.

    The body's inertial frame is the object's centre of mass (``com``, in the
    object frame; default the uniform one); friction, damping
    and sleeping are set so that resting objects cost almost nothing to
    simulate and wake up when the arm touches them.
    """
    import pybullet as p

    com = otype.com if com is None else com
    kinds, half, radii, lengths, pos = [], [], [], [], []
    for part in otype.parts:
        rel = [part.offset[i] - com[i] for i in range(3)]
        pos.append(rel)
        if part.kind == "box":
            kinds.append(p.GEOM_BOX)
            half.append(list(part.dims))
            radii.append(0.0)
            lengths.append(0.0)
        else:
            kinds.append(p.GEOM_CYLINDER)
            half.append([0.0, 0.0, 0.0])
            radii.append(part.dims[0])
            lengths.append(part.dims[1])
    col = p.createCollisionShapeArray(
        kinds,
        radii=radii,
        halfExtents=half,
        lengths=lengths,
        collisionFramePositions=pos,
        physicsClientId=client,
    )
    vis = -1
    if visual:
        vis = p.createVisualShapeArray(
            kinds,
            radii=radii,
            halfExtents=half,
            lengths=lengths,
            visualFramePositions=pos,
            rgbaColors=[list(otype.rgba)] * len(kinds),
            physicsClientId=client,
        )
    yaw = math.radians(yaw_deg)
    quat = (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))
    c, s = math.cos(yaw), math.sin(yaw)
    world_com = (
        xy[0] + c * com[0] - s * com[1],
        xy[1] + s * com[0] + c * com[1],
        table_z + com[2] + 1e-4,
    )
    body = p.createMultiBody(
        baseMass=otype.mass,
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=world_com,
        baseOrientation=quat,
        physicsClientId=client,
    )
    p.changeDynamics(
        body,
        -1,
        lateralFriction=otype.friction,
        spinningFriction=0.002,
        rollingFriction=0.0005,
        restitution=0.0,
        linearDamping=0.04,
        angularDamping=0.04,
        activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
        physicsClientId=client,
    )
    return body
