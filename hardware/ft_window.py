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

__all__ = ["GUARD_WINDOW_S", "boxcar_wrenches"]

#: The span (s) each guard reading averages: the period of the default 50 Hz tick.
GUARD_WINDOW_S = 0.02


def boxcar_wrenches(readings: Sequence[Sequence[float]], first: int, n: int) -> list[Wrench]:
    """The readings from index ``first`` on, each averaged with up to ``n - 1`` before it.

    ``readings`` are six numbers each (force, torque), oldest first, none from
    before the sensor's last zero. Plain floats: a handful per tick.
    """
    n = max(int(n), 1)
    out: list[Wrench] = []
    for j in range(max(first, 0), len(readings)):
        lo = max(0, j - n + 1)
        k = j + 1 - lo
        if k == 1:
            v = readings[j]
        else:
            v = [sum(axis) / k for axis in zip(*readings[lo : j + 1], strict=True)]
        out.append(Wrench((v[0], v[1], v[2]), (v[3], v[4], v[5])))
    return out
