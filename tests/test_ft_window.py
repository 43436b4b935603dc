"""The guards' view of the wrist sensor: every reading of the cycle, each a 20 ms mean."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.ft_window import GUARD_WINDOW_S, boxcar_wrenches
from hardware.ur import URForceTorque
from hardware.ur.standin import StandInRobot


def _r(fx: float) -> list[float]:
    return [fx, 0.0, 0.0, 0.0, 0.0, 0.0]


def test_each_reading_is_the_mean_of_the_window_before_it() -> None:
    rs = [_r(0.0), _r(3.0), _r(30.0), _r(0.0), _r(0.0)]
    got = [w.force[0] for w in boxcar_wrenches(rs, 1, 3)]
    assert got == pytest.approx([1.5, 11.0, 11.0, 10.0])
    # the window is shorter where the readings begin (after a zero)
    assert [w.force[0] for w in boxcar_wrenches(rs, 0, 3)][:2] == pytest.approx([0.0, 1.5])
    assert [w.force[0] for w in boxcar_wrenches(rs, 2, 1)] == [30.0, 0.0, 0.0]


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


def test_the_ur_sensor_keeps_every_rtde_sample_of_the_cycle() -> None:
    """A one-sample spike between two cycles: the tick's latest reading is quiet, the
    guard's view of the cycle shows the spike's 20 ms mean."""
    clock = _Clock()
    robot = StandInRobot(time_fn=clock.now)
    ft = URForceTorque(robot.receive, robot.control, frequency=500.0)
    box = round(GUARD_WINDOW_S * 500.0)
    ft.zero()
    ft.begin_cycle()
    ft.begin_cycle()
    kept = 0
    for k in range(25):  # 50 ms at 500 Hz, a 40 N spike at the 12th sample
        clock.t = (k + 1) / 500.0
        robot.external_force[0] = 40.0 if k == 12 else 0.0
        kept += ft.sample_once()
    assert kept == 25 - URForceTorque.ZERO_SETTLE_PERIODS  # those just after the zero dropped
    assert not ft.sample_once()  # the same timestamp is kept once
    assert ft.wrench().force_magnitude == 0.0
    first = ft.samples()
    assert max(w.force[0] for w in first) == pytest.approx(40.0 / box)
    assert len(first) == kept
    assert len(ft.samples()) == len(first)  # a second guard of the cycle sees the same
    # the next cycle gets only what no call handed out yet: each sample reaches one cycle
    clock.t = 26 / 500.0
    ft.sample_once()
    ft.begin_cycle()
    assert len(ft.samples()) == 1
    ft.begin_cycle()  # nothing new: the latest reading's mean, no spike in it
    assert max(w.force[0] for w in ft.samples()) == 0.0


def test_a_zero_drops_the_samples_from_before_it() -> None:
    clock = _Clock()
    robot = StandInRobot(time_fn=clock.now)
    ft = URForceTorque(robot.receive, robot.control)
    robot.external_force[:] = [9.0, 0, 0, 0, 0, 0]
    for _ in range(5):
        clock.t += 0.002
        ft.sample_once()
    ft.zero()  # the controller's zeroFtSensor: the stream reads 0 from now on
    assert [w.force for w in ft.samples()] == [(0.0, 0.0, 0.0)]
    clock.t += 0.002
    assert not ft.sample_once()  # within the 3 RTDE periods after the zero: dropped
    clock.t += 0.006
    assert ft.sample_once()
    assert [w.force for w in ft.samples()] == [(0.0, 0.0, 0.0)]


def test_the_sampler_thread_collects_and_stops() -> None:
    robot = StandInRobot()  # the wall clock: the stream's stamps advance by themselves
    ft = URForceTorque(robot.receive, robot.control)
    ft.start_sampling()
    try:
        for _ in range(2000):  # waits on an event, bounded generously; no timing asserted
            if len(ft._hist) >= 3:
                break
            ft._stop.wait(0.005)
        assert len(ft._hist) >= 3
    finally:
        ft.close()
    assert not ft._thread.is_alive()


def test_without_a_sampler_the_guard_sees_the_latest_reading() -> None:
    robot = StandInRobot()
    ft = URForceTorque(robot.receive, robot.control)
    robot.external_force[:] = [0.0, 2.0, 0.0, 0.0, 0.0, 0.0]
    assert [w.force for w in ft.samples()] == [(0.0, 2.0, 0.0)]
    assert np.isclose(ft.samples()[-1].lateral_force, 2.0)
