"""Fitting a leg inside the arm's safety envelope: a pure planner, apart from running legs.

:func:`fit_leg` takes one leg, the envelope and where the arm is, and returns the leg as
it may run: speeds and accelerations above the envelope's caps lowered to them, a linear
target the body cannot reach with its clearances raised until it can, a guarded search
ended where the envelope ends the line, and a line that enters the slow zone split where
it crosses the zone (or slowed whole inside it). Every change comes with a note for the
user; nothing is changed silently, and the safety layer still refuses what is left.
:class:`~behaviours.legs.LegRunner` applies the fit as each leg starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from hardware.interfaces import Pose, quat_slerp

if TYPE_CHECKING:
    from behaviours.legs import Leg

__all__ = ["LegFit", "FitNote", "ZONE_MARGIN", "fit_leg", "raised_clear", "raised_message"]

#: How far above the envelope's slow zone a line that crosses it is split (m): a little
#: above the zone, since the arm stops within millimetres of a target.
ZONE_MARGIN = 0.005


@dataclass(frozen=True)
class FitNote:
    """One change the fit made to a leg, said to the user (a behaviour's ``envelope`` event)."""

    message: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class LegFit:
    """A leg fitted inside the envelope: ``leg`` runs now; ``then``, where the slow zone
    split the line, runs right after it; ``notes`` say what was changed."""

    leg: Leg
    then: Leg | None = None
    notes: tuple[FitNote, ...] = ()


def along(a: Pose, b: Pose, s: float) -> Pose:
    """The pose a fraction ``s`` of the way along the straight line from ``a`` to ``b``."""
    return Pose(
        tuple(float(v) for v in a.xyz + s * (b.xyz - a.xyz)),
        tuple(float(v) for v in quat_slerp(a.q, b.q, s)),
    )


def raised_clear(envelope: Any, pose: Pose, q_near: np.ndarray | None = None) -> tuple[Pose, float]:
    """``pose`` raised as far as ``envelope`` needs for the body to keep its clearances, and by how much.

    ``q_near``: where the arm comes from in a straight line (None: a pose planned
    ahead, in whichever configuration needs the least lift). Unchanged (lift 0)
    when it is clear already, or when no raise of under 0.5 m helps.
    """
    lift = envelope.lift_to_clear(pose, q_near)
    if not 0.0 < lift < 0.5:
        return pose, 0.0
    return pose.with_position(pose.xyz + [0.0, 0.0, lift]), lift


def raised_message(raised: Pose, lift: float) -> str:
    """What a raise by :func:`raised_clear` says: how far, to where, and why."""
    return (
        f"raised {1000 * lift:.0f} mm to z = {raised.xyz[2]:.3f} m: lower, the arm would break "
        "its clearance above the table"
    )


def _lowered(leg: Leg, speed: float, accel: float, unit: str, kind: str) -> list[FitNote]:
    parts = []
    if speed < leg.speed - 1e-9:
        parts.append(f"{kind}speed {leg.speed:.3g} -> {speed:.3g} {unit}")
    if accel < leg.accel - 1e-9:
        parts.append(f"{kind}acceleration {leg.accel:.3g} -> {accel:.3g} {unit}^2")
    if not parts:
        return []
    message = f"{leg.label}: {', '.join(parts)} (the envelope's caps)"
    return [FitNote(message, {"label": leg.label})]


def fit_leg(envelope: Any, leg: Leg, q_now: np.ndarray, here: Pose | None = None) -> LegFit:
    """``leg`` planned inside ``envelope`` from joints ``q_now`` (TCP pose ``here``, needed
    for a linear leg): see the module's docstring for what may change.

    A leg with no motion, or no envelope, is returned as it is.
    """
    if envelope is None or (leg.pose is None and leg.joints is None):
        return LegFit(leg)
    lim = envelope.limits
    if leg.joints is not None:
        speed = min(leg.speed, lim.max_joint_speed)
        accel = min(leg.accel, lim.max_joint_accel)
        speed = min(speed, envelope.tcp_speed_cap(q_now, np.asarray(leg.joints, float), speed))
        notes = _lowered(leg, speed, accel, "rad/s", "joint ")
        return LegFit(replace(leg, speed=speed, accel=accel), None, tuple(notes))
    if here is None:
        raise ValueError(f"{leg.label}: a linear leg is fitted from the TCP pose it starts at")
    speed = min(leg.speed, lim.max_linear_speed)
    accel = min(leg.accel, lim.max_linear_accel)
    notes = _lowered(leg, speed, accel, "m/s", "")
    assert leg.pose is not None
    pose, lift = raised_clear(envelope, leg.pose, q_now)
    if lift > 0.001:
        notes.append(
            FitNote(
                f"{leg.label}: {raised_message(pose, lift)}", {"label": leg.label, "lift": lift}
            )
        )
    if leg.guard is not None:
        # A guarded leg searches up to its target: where the envelope ends the line
        # first (the tool nearing the base, say), the search ends there.
        reach = envelope.line_reach(q_now, pose)
        if reach < 1.0:
            pose = along(here, pose, reach)
            notes.append(
                FitNote(
                    f"{leg.label}: ends after {100 * reach:.0f} % of the line, at "
                    f"{np.round(pose.xyz, 3).tolist()}: further, the arm would leave the envelope",
                    {"label": leg.label, "reach": reach},
                )
            )
    fitted = replace(leg, pose=pose, speed=speed, accel=accel)
    first, then, zone = _slow_zone(lim, fitted, here)
    return LegFit(first, then, tuple(notes + zone))


def _slow_zone(lim: Any, leg: Leg, here: Pose) -> tuple[Leg, Leg | None, list[FitNote]]:
    """A line into the slow zone at its speed cap there: split at its edge, or slowed whole."""
    assert leg.pose is not None
    z0, z1, zs = float(here.xyz[2]), float(leg.pose.xyz[2]), lim.slow_zone_z
    if min(z0, z1) >= zs - 1e-9 or leg.speed <= lim.slow_speed + 1e-12:
        return leg, None, []
    slow = replace(leg, speed=lim.slow_speed)
    edge = zs + ZONE_MARGIN
    if max(z0, z1) <= edge:
        message = (
            f"{leg.label}: {leg.speed:.3g} -> {lim.slow_speed:.3g} m/s in the slow zone "
            f"(below z = {zs:.3f} m)"
        )
        return slow, None, [FitNote(message, {"label": leg.label})]
    cross = along(here, leg.pose, (edge - z0) / (z1 - z0))
    message = f"{leg.label}: {lim.slow_speed:.3g} m/s below z = {zs:.3f} m (the slow zone)"
    note = FitNote(message, {"label": leg.label})
    if z1 < z0:  # down: fast to the zone, slow inside it
        return replace(leg, pose=cross), slow, [note]
    return replace(slow, pose=cross), leg, [note]  # up: slow out of the zone, then fast
