"""Guarded touch-offs of the table with the fingertips: the motion of ``bt-blind calibrate table``.

At each point of the scan area the arm moves over it tool down, tares the
wrist F/T at rest, and descends until the force rises (fast, then backed off
and again slowly), the way a person touches off a tool on a machine. Every
motion goes through the rig's safety envelope (:class:`~behaviours.legs.LegRunner`
plans each leg inside it and the safety layer refuses what breaks it); the
caller hands in a rig whose envelope lets the fingertips reach ``depth``
below the config's table (:func:`touchoff_limits`), and no deeper.

:func:`touch_points` (which points) and :func:`~hardware.calibration.fit_table`
(the plane) are pure; :func:`touch_off` and :func:`touch_table` drive the rig
one control cycle at a time (``rig.advance``), each bounded in rig time. A rig
fault propagates as it is: the rig has stopped the arm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from behaviours.legs import Leg, LegOutcome, LegRunner, zeroed_at_rest
from hardware.interfaces import Pose

__all__ = [
    "TouchOffParams",
    "TouchOffError",
    "touch_points",
    "fingertips_z",
    "touchoff_limits",
    "touch_off",
    "touch_table",
]


@dataclass(frozen=True)
class TouchOffParams:
    """How the fingertips touch the table off."""

    approach_height: float = 0.06
    """Height (m) over the config's table where each touch-off starts and ends: the config's
    table must be right to within this, less a centimetre."""
    depth: float = 0.03
    "How far (m) below the config's table the descents may search."
    fast_speed: float = 0.006
    """Speed (m/s) of the first descent down to ``near_height`` over the config's table.
    Through the emulator (the rig's drivers, a 20 ms cycle) a contact at this speed
    peaked at 22 N, at 10 mm/s 85 N, at 30 mm/s 157 N (a protective stop): the fingers
    are rigid, and a control cycle that stalls lets the arm press on."""
    near_height: float = 0.015
    "Below this height (m) over the config's table the first descent goes at ``seek_speed``."
    seek_speed: float = 0.002
    """Speed (m/s) of the first descent near the table, which finds it to within a few mm:
    a table within ``near_height`` of the config's is met this slowly."""
    slow_speed: float = 0.001
    "Speed (m/s) of the second descent, whose contact is the reading."
    back_off: float = 0.004
    "Rise (m) after the first contact, before the slow descent."
    force: float = 6.0
    "Least force rise (N) over the rest reading that counts as touching."
    sigmas: float = 6.0
    "The guard is also at least this many standard deviations of the force at rest."
    rest_samples: int = 15
    "Control cycles of F/T readings at rest before each descent."
    inset: float = 0.25
    "The points lie this fraction of the scan area in from its edges."


#: The touch-offs' control cycle (s of rig time): the trees' 50 Hz.
CYCLE = 0.02
#: The margin (m) a guarded line keeps above the envelope's floor for its stop.
STOP_MARGIN = 0.006


class TouchOffError(RuntimeError):
    """A touch-off that could not be made (no table within reach, a refused motion)."""


def touch_points(
    x_range: tuple[float, float], y_range: tuple[float, float], n: int, inset: float = 0.25
) -> list[tuple[float, float]]:
    """``n`` (3 to 5) points of the scan area: the corners of a rectangle ``inset`` in from
    its edges (three of them for 3), and its centre as the fifth."""
    if not 3 <= n <= 5:
        raise ValueError(f"the table needs 3 to 5 touch-off points (got {n})")
    (x0, x1), (y0, y1) = x_range, y_range
    dx, dy = (x1 - x0) * inset, (y1 - y0) * inset
    corners = [(x0 + dx, y0 + dy), (x1 - dx, y0 + dy), (x1 - dx, y1 - dy), (x0 + dx, y1 - dy)]
    points = corners + [((x0 + x1) / 2.0, (y0 + y1) / 2.0)]
    return [(round(x, 4), round(y, 4)) for x, y in points[:n]]


def fingertips_z(body: Any, q: np.ndarray) -> float:
    """The height (m) of the fingers' lowest point at joints ``q``, from the body model.

    The TCP is the middle of the jaws, not their ends: on the RG6 the fingertips
    reach 15 mm past it, and they are what touches the table.
    """
    low = body.lowest_z(q)[0]
    names = body.names()
    return float(min(low[i] for i, n in enumerate(names) if n.startswith("finger")))


def touchoff_limits(limits: Any, depth: float) -> Any:
    """The safety limits of the touch-offs: ``limits`` with the table lowered so far that
    the fingertips, keeping the tool's clearance and the margin a line keeps for its
    stop, can reach ``depth`` below where the config puts the table, and no further (the
    cell's floor, ``box_min``'s z, goes down as far)."""
    drop = depth + limits.tool_clearance + STOP_MARGIN
    x, y, z = limits.box_min
    return replace(limits, table_z=limits.table_z - drop, box_min=(x, y, z - drop))


def _run(rig: Any, legs: list[Leg], budget: float, what: str) -> tuple[LegRunner, LegOutcome]:
    """Run ``legs`` to their end, one control cycle at a time: the runner and how it ended."""
    runner = LegRunner(rig.arm, rig.clock, legs)
    deadline = rig.clock.now() + budget
    outcome = runner.poll()
    while outcome is LegOutcome.RUNNING:
        if rig.clock.now() > deadline:
            rig.arm.stop()
            raise TouchOffError(f"{what}: not done in {budget:g} s of rig time")
        rig.advance(CYCLE)
        outcome = runner.poll()
    if outcome is LegOutcome.ERROR:
        raise TouchOffError(f"{what}: {runner.error}")
    return runner, outcome


def touch_off(
    rig: Any, xy: tuple[float, float], orientation: Pose, params: TouchOffParams
) -> float:
    """Touch the table at ``xy``; the fingertips' height at contact (m, base frame)."""
    p = params
    table_z = rig.workspace.table_z
    top = orientation.with_position((xy[0], xy[1], table_z + p.approach_height))
    where = f"touch-off at ({xy[0]:.3f}, {xy[1]:.3f})"
    _run(rig, [Leg(top, label="over the touch-off point")], 30.0, where)
    # the lowest TCP whose fingers keep the (lowered) envelope's clearance, with the
    # margin the envelope keeps along a line for the distance a stop takes
    env = rig.arm.envelope
    floor = orientation.with_position((xy[0], xy[1], env.limits.table_z))
    lift = env.lift_to_clear(
        floor, np.asarray(rig.arm.joint_positions(), float), margin=STOP_MARGIN
    )
    if not np.isfinite(lift):
        raise TouchOffError(f"{where}: the arm cannot reach down there tool down")
    floor_z = env.limits.table_z + lift
    floor = orientation.with_position((xy[0], xy[1], floor_z))

    def descend(*stages: tuple[Pose, float]) -> tuple[float, float] | None:
        """Guarded descents through ``stages`` (target, speed): (TCP height, fingertips'
        height) where the force rose; None: no contact."""
        rest, legs = zeroed_at_rest(rig.ft, p.rest_samples, settle=0.3)
        touched: list[np.ndarray] = []

        def pressed() -> bool:
            if rest.any_exceeded(rig.ft.samples(), p.force, p.sigmas):
                touched.append(np.asarray(rig.arm.joint_positions(), dtype=float))
                return True
            return False

        budget, z = 20.0, float(rig.arm.tcp_pose().xyz[2])
        for target, speed in stages:
            legs.append(
                Leg(target, speed=speed, accel=0.5, guard=pressed, label="descend to the table")
            )
            budget += 3.0 * abs(z - float(target.xyz[2])) / speed
            z = float(target.xyz[2])
        runner, outcome = _run(rig, legs, budget, where)
        if outcome is not LegOutcome.GUARDED or not touched or runner.guard_pose is None:
            return None
        return float(runner.guard_pose.xyz[2]), fingertips_z(rig.arm.envelope.body, touched[0])

    here = np.asarray(rig.arm.joint_positions(), float)
    tips_below_tcp = float(rig.arm.tcp_pose().xyz[2]) - fingertips_z(env.body, here)
    near_z = max(floor_z, table_z + p.near_height + tips_below_tcp)  # the fingertips that high
    near = orientation.with_position((xy[0], xy[1], near_z))
    first = descend((near, p.fast_speed), (floor, p.seek_speed))
    if first is None:
        raise TouchOffError(
            f"{where}: no contact down to the fingertips at "
            f"{fingertips_z(env.body, np.asarray(rig.arm.joint_positions(), float)):.3f} m, "
            f"{p.depth * 1000:.0f} mm below the config's table: the table is lower than "
            "that (lower workspace.table_z, or give a larger --depth)"
        )
    lifted = orientation.with_position((xy[0], xy[1], first[0] + p.back_off))
    _run(rig, [Leg(lifted, speed=0.02, accel=0.5, label="back off")], 10.0, where)
    second = descend((floor, p.slow_speed))
    _run(rig, [Leg(top, speed=0.1, accel=0.5, label="up from the table")], 20.0, where)
    if second is None:
        raise TouchOffError(f"{where}: the slow descent found no contact where the fast one did")
    return second[1]


def touch_table(
    rig: Any,
    points: list[tuple[float, float]],
    params: TouchOffParams | None = None,
    *,
    report: Callable[[tuple[float, float, float]], Any] | None = None,
) -> list[tuple[float, float, float]]:
    """Touch off every point from the workspace's home pose; the (x, y, z) of each contact.

    The arm starts and ends at ``workspace.home_q``. ``report`` is called with
    each point as it is measured. A fault of the rig propagates as it is.
    """
    p = params or TouchOffParams()
    home = [Leg(None, joints=np.asarray(rig.workspace.home_q, dtype=float), label="home")]
    _run(rig, home, 60.0, "home")
    orientation = rig.arm.tcp_pose()
    out = []
    try:
        for xy in points:
            z = touch_off(rig, xy, orientation, p)
            out.append((float(xy[0]), float(xy[1]), z))
            if report is not None:
                report(out[-1])
    except TouchOffError:
        try:  # back home before reporting; a rig fault instead stops there
            _run(rig, home, 60.0, "home")
        except TouchOffError:
            pass
        raise
    _run(rig, home, 60.0, "home")
    return out
