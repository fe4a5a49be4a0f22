"""Timing of a fixed-rate loop in a Python thread: absolute deadlines and period statistics.

No rclpy here (testable alone). :class:`DeadlineClock` sleeps to absolute deadlines on
``time.perf_counter_ns`` (monotonic), so the average rate is exact and a late wake-up does
not shift later cycles; :class:`LoopStatistics` keeps the last window of periods for the
status message (achieved rate, p50 / p99 / max period, overruns since start).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import numpy as np

from ltsc_control.conversions import LoopFigures


class LoopStatistics:
    """Periods of the last ``window`` cycles and the count of overruns since start.

    period_ns: nominal period; overrun_ns: a period longer than this is an overrun.
    """

    def __init__(self, window: int, overrun_ns: int) -> None:
        if window < 2:
            raise ValueError(f"window: need at least 2 periods, got {window}")
        self._periods = np.zeros(window, dtype=np.int64)
        self._stamps = np.zeros(window, dtype=np.int64)
        self._next = 0
        self._filled = 0
        self._last_ns: int | None = None
        self.overrun_ns = int(overrun_ns)
        self.overruns = 0
        self.cycles = 0

    def tick(self, now_ns: int) -> int:
        """Record the start of a cycle at ``now_ns``; returns the period (0 for the first)."""
        self.cycles += 1
        last, self._last_ns = self._last_ns, now_ns
        if last is None:
            return 0
        period = now_ns - last
        i = self._next
        self._periods[i] = period
        self._stamps[i] = now_ns
        self._next = (i + 1) % self._periods.size
        self._filled = min(self._filled + 1, self._periods.size)
        if period > self.overrun_ns:
            self.overruns += 1
        return period

    def figures(self) -> LoopFigures:
        """Achieved rate and period percentiles over the window (periods in s)."""
        n = self._filled
        if n == 0:
            return LoopFigures(cycles=self.cycles, overruns=self.overruns)
        periods = self._periods[:n] if n < self._periods.size else self._periods
        total = float(periods.sum())
        p50, p99 = np.percentile(periods, (50.0, 99.0))
        return LoopFigures(
            rate_hz=n / (total * 1e-9) if total > 0 else 0.0,
            period_p50=float(p50) * 1e-9,
            period_p99=float(p99) * 1e-9,
            period_max=float(periods.max()) * 1e-9,
            overruns=self.overruns,
            cycles=self.cycles,
        )


class DeadlineClock:
    """Sleeps to absolute deadlines ``t0 + k · period`` on the monotonic clock.

    A cycle that starts late keeps the schedule (the next deadline is not moved), so short
    hiccups are caught up and the long-run rate is exact; if the loop falls more than
    ``max_lag`` periods behind (e.g. the machine was suspended) the schedule restarts from
    now and the skipped cycles are counted in :attr:`skipped`.
    """

    def __init__(
        self,
        period_ns: int,
        *,
        max_lag: int = 20,
        clock: Callable[[], int] = time.perf_counter_ns,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if period_ns <= 0:
            raise ValueError(f"period_ns: must be > 0, got {period_ns}")
        self._clock = clock
        self._sleep = sleep
        self.period_ns = int(period_ns)
        self.max_lag = max_lag
        self.skipped = 0
        self._deadline = clock() + self.period_ns

    def wait(self) -> int:
        """Sleep until the next deadline; return the wake-up time (ns) and advance."""
        remaining = self._deadline - self._clock()
        if remaining > 0:
            self._sleep(remaining * 1e-9)
        now = self._clock()
        self._deadline += self.period_ns
        behind = now - self._deadline
        if behind > self.max_lag * self.period_ns:
            self.skipped += behind // self.period_ns
            self._deadline = now + self.period_ns
        return now

    def set_period(self, period_ns: int) -> None:
        """Change the period from the next deadline on."""
        if period_ns <= 0:
            raise ValueError(f"period_ns: must be > 0, got {period_ns}")
        self.period_ns = int(period_ns)


def request_realtime(priority: int, thread_id: int = 0) -> str | None:
    """Ask for SCHED_FIFO at ``priority`` for one thread (0: the calling one); the reason if
    refused, None if granted or ``priority`` <= 0.

    Linux applies ``sched_setscheduler(tid, ...)`` to that thread only.
    """
    if priority <= 0:
        return None
    if not hasattr(os, "sched_setscheduler"):
        return "SCHED_FIFO is not available on this platform"
    try:
        os.sched_setscheduler(thread_id, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError) as exc:  # EPERM without CAP_SYS_NICE / rtprio limit
        return f"SCHED_FIFO priority {priority} refused ({exc})"
    return None
