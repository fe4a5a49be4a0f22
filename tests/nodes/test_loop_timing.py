"""Deadline clock and loop statistics of the controller's loop thread (no ROS)."""

from __future__ import annotations

import pytest
from ltsc_control.nodes.loop_timing import DeadlineClock, LoopStatistics


class FakeTime:
    def __init__(self) -> None:
        self.now = 0
        self.sleeps: list[float] = []
        self.extra = 0  # ns of oversleep added to the next sleep

    def clock(self) -> int:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += round(seconds * 1e9) + self.extra
        self.extra = 0


def test_deadlines_are_absolute_so_a_late_wake_up_does_not_shift_the_schedule() -> None:
    t = FakeTime()
    clock = DeadlineClock(1_000_000, clock=t.clock, sleep=t.sleep)
    wakes = [clock.wait()]
    t.extra = 300_000  # 0.3 ms late once
    wakes += [clock.wait() for _ in range(4)]
    assert wakes == [1_000_000, 2_300_000, 3_000_000, 4_000_000, 5_000_000]


def test_a_short_stall_is_caught_up_and_a_long_one_restarts_the_schedule() -> None:
    t = FakeTime()
    clock = DeadlineClock(1_000_000, max_lag=20, clock=t.clock, sleep=t.sleep)
    clock.wait()
    t.now += 5_000_000  # 5 periods lost: the next cycles run at once until on time
    assert [clock.wait() for _ in range(6)][-1] == 7_000_000
    t.now += 100_000_000  # 100 periods lost: skip them
    woke = clock.wait()
    assert clock.skipped >= 80
    assert clock.wait() == woke + 1_000_000


def test_statistics_over_the_window() -> None:
    stats = LoopStatistics(window=4, overrun_ns=1_500_000)
    for now in (0, 1_000_000, 2_000_000, 4_000_000, 5_000_000, 6_000_000):
        stats.tick(now)
    figures = stats.figures()
    # window holds the last 4 periods: 1, 2, 1, 1 ms
    assert figures.rate_hz == pytest.approx(4 / 0.005)
    assert figures.period_p50 == pytest.approx(0.001)
    assert figures.period_max == pytest.approx(0.002)
    assert (figures.overruns, figures.cycles) == (1, 6)
    with pytest.raises(ValueError):
        LoopStatistics(window=1, overrun_ns=1)


def test_a_refused_realtime_request_is_reported_not_raised() -> None:
    from ltsc_control.nodes.loop_timing import request_realtime

    assert request_realtime(0) is None  # off
    reason = request_realtime(1000)  # no such SCHED_FIFO priority (1..99): refused
    assert reason is not None and "1000" in reason
