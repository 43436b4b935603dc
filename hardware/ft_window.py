"""What a force guard sees of the wrist sensor: every reading, each as a 20 ms mean.

The sensor runs faster than the tree ticks (the UR10e's at 500 Hz, the
simulated one at the physics rate) and a contact's force can stand above a
guard's threshold for a few milliseconds only: an object met at speed gives a
short impact, then slides away at its friction force, below the threshold. A
guard that read the tick's latest reading saw that impact or not depending on
where the tick fell (in the simulation the paper's tree localized the can at
50 Hz and missed it at 45 and 60). So a guard looks at every reading of the
control cycle, and each reading is the mean of the readings of the
:data:`GUARD_WINDOW_S` before it (a boxcar): the guard then does not depend on
the tick's rate or phase, and its noise is that of a 20 ms mean, no more than
the noise of one tick's reading, so a threshold set for a guard read once per
tick at 50 Hz keeps its false alarms.
"""

from __future__ import annotations

from collections.abc import Sequence

from hardware.interfaces import Wrench

__all__ = ["GUARD_WINDOW_S", "boxcar_mean", "boxcar_wrenches"]

#: The span (s) each guard reading averages: the period of the default 50 Hz tick.
GUARD_WINDOW_S = 0.02


def boxcar_mean(readings: Sequence[Sequence[float]]) -> Sequence[float]:
    """The mean of ``readings`` (six numbers each, at least one), axis by axis.

    Each axis is added from 0.0, left to right (what ``sum()`` does up to Python 3.11;
    later versions compensate), so the real rig's guards and the simulated sensor get the
    same numbers on every Python. The usual lengths are spelled out: the simulated
    sensor asks once per physics substep.
    """
    k = len(readings)
    if k == 1:
        return readings[0]
    if k == 2:
        r0, r1 = readings
        return [(0.0 + x + y) / 2 for x, y in zip(r0, r1, strict=True)]
    if k == 3:
        r0, r1, r2 = readings
        return [(0.0 + x + y + z) / 3 for x, y, z in zip(r0, r1, r2, strict=True)]
    out = []
    for axis in zip(*readings, strict=True):
        total = 0.0
        for x in axis:
            total += x
        out.append(total / k)
    return out


def boxcar_wrenches(readings: Sequence[Sequence[float]], first: int, n: int) -> list[Wrench]:
    """The readings from index ``first`` on, each averaged with up to ``n - 1`` before it.

    ``readings`` are six numbers each (force, torque), oldest first, none from
    before the sensor's last zero. Plain floats: a handful per tick.
    """
    n = max(int(n), 1)
    out: list[Wrench] = []
    for j in range(max(first, 0), len(readings)):
        v = boxcar_mean(readings[max(0, j - n + 1) : j + 1])
        out.append(Wrench((v[0], v[1], v[2]), (v[3], v[4], v[5])))
    return out
