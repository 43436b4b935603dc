"""The arena: the table the robot stands on and the basket beside it.

Layout (base frame = world frame, metres): the robot base at the origin on the
table top (z = 0); the table runs along +y in front of the robot and covers the
paper's workspace (the 60 x 60 cm position grid x in [-0.30, 0.30], y in
[0.30, 0.90], and the clutter positions). The basket stands beside the table on
the robot's right (+x), its floor level with the table top, its walls low so
that the arm can drop objects in from above.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TABLE", "BASKET", "ROBOT_BASE_RADIUS", "Table", "Basket", "build_arena"]


@dataclass(frozen=True)
class Table:
    """A slab whose top face is at ``z``; ``x_range`` and ``y_range`` are the top's extent."""

    x_range: tuple[float, float] = (-0.50, 0.50)
    y_range: tuple[float, float] = (-0.30, 1.10)
    z: float = 0.0
    thickness: float = 0.05

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether (x, y) lies on the top at least ``margin`` from every edge."""
        return (
            self.x_range[0] + margin <= x <= self.x_range[1] - margin
            and self.y_range[0] + margin <= y <= self.y_range[1] - margin
        )


@dataclass(frozen=True)
class Basket:
    """An open box: inner size ``inner`` (x, y), walls ``wall_height`` high and ``wall`` thick."""

    center: tuple[float, float] = (0.69, 0.30)
    inner: tuple[float, float] = (0.28, 0.30)
    wall_height: float = 0.10
    wall: float = 0.01
    floor_z: float = 0.0

    def contains(self, x: float, y: float, z: float) -> bool:
        """Whether a point (an object's base) lies inside the basket's volume."""
        hx, hy = self.inner[0] / 2.0, self.inner[1] / 2.0
        return (
            abs(x - self.center[0]) <= hx
            and abs(y - self.center[1]) <= hy
            and self.floor_z - 0.02 <= z <= self.floor_z + self.wall_height + 0.25
        )


#: The table of the default arena.
TABLE = Table()
#: The basket of the default arena.
BASKET = Basket()
#: Radius of the robot's base housing on the table (no object may stand closer).
ROBOT_BASE_RADIUS = 0.095


def build_arena(
    client: int, friction: float, *, visual: bool = False, table_z: float = 0.0
) -> dict[str, int]:
    """Create the static table and basket bodies; returns their body ids by name.

    ``table_z`` raises the table's top that far above :data:`TABLE` (a table
    that is not where the rig's config says); the basket stays where it is.
    """
    import pybullet as p

    t = TABLE
    hx = (t.x_range[1] - t.x_range[0]) / 2.0
    hy = (t.y_range[1] - t.y_range[0]) / 2.0
    cx = (t.x_range[1] + t.x_range[0]) / 2.0
    cy = (t.y_range[1] + t.y_range[0]) / 2.0
    half = [hx, hy, t.thickness / 2.0]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = -1
    if visual:
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=[0.25, 0.25, 0.27, 1], physicsClientId=client
        )
    table = p.createMultiBody(
        0.0,
        col,
        vis,
        basePosition=[cx, cy, t.z + table_z - t.thickness / 2.0],
        physicsClientId=client,
    )
    p.changeDynamics(table, -1, lateralFriction=friction, restitution=0.0, physicsClientId=client)

    b = BASKET
    ix, iy = b.inner[0] / 2.0, b.inner[1] / 2.0
    w, h = b.wall / 2.0, b.wall_height / 2.0
    kinds = [p.GEOM_BOX] * 5
    halves = [
        [ix + 2 * w, iy + 2 * w, w],  # floor
        [w, iy + 2 * w, h],
        [w, iy + 2 * w, h],
        [ix, w, h],
        [ix, w, h],
    ]
    pos = [
        [0.0, 0.0, -w],
        [ix + w, 0.0, h],
        [-ix - w, 0.0, h],
        [0.0, iy + w, h],
        [0.0, -iy - w, h],
    ]
    bcol = p.createCollisionShapeArray(
        kinds, halfExtents=halves, collisionFramePositions=pos, physicsClientId=client
    )
    bvis = -1
    if visual:
        bvis = p.createVisualShapeArray(
            kinds,
            halfExtents=halves,
            visualFramePositions=pos,
            rgbaColors=[[0.55, 0.40, 0.25, 1]] * 5,
            physicsClientId=client,
        )
    basket = p.createMultiBody(
        0.0,
        bcol,
        bvis,
        basePosition=[b.center[0], b.center[1], b.floor_z],
        physicsClientId=client,
    )
    p.changeDynamics(basket, -1, lateralFriction=0.8, physicsClientId=client)
    return {"table": table, "basket": basket}
