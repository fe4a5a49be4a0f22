"""The handle's input filter as one stage: raw wrench samples in, filtered wrench out.

Used by ``wrench_filter_node`` (any WrenchStamped stream: the simulator's
``handle/wrench_raw``, ``netft_rdt_node``'s, ros-netft's ``/netft/wrench``) and by the
handle simulator for its own ``handle/wrench``: one home for the filtering.

Per sample (:meth:`WrenchFilter.push`, with the sample's stamp and its arrival time on a
clock of the caller's, the same that :meth:`WrenchFilter.check_stale` is given: the node
uses the DDS reception time, so that samples queued while its thread was late still count
as fresh; the simulator its sample clock):

1. **Non-finite rejection**: a sample with NaN or infinity in any channel is dropped whole
   and counted (``rejected``); it produces no output and does not count as fresh input.
2. **Stale input**: no finite sample for ``stale_timeout`` → stale. A stale input is *not*
   a zero force: the stage produces nothing (so a node publishes nothing) and reports it
   (:attr:`WrenchFilter.stale`, :meth:`WrenchFilter.check_stale` for the time between
   samples). The median window is emptied on entering stale, so when samples come back
   the output is the median of fresh samples only (as at start: the median of the samples
   so far until the window is full), never one mixed with forces from before the gap.
3. **Moving median** over ``window_duration`` (100 ms, the paper's filter):
   ``window = round(window_duration · input_rate_hz)`` samples
   (:class:`~ltsc_ftsensor_sim.sensor.median_filter.MovingMedianFilter`).
4. **Tare** (bias): output = median − bias. :meth:`WrenchFilter.tare` sets the bias to the
   *current median of the full window* — the same 100 ms of samples the output is made of,
   so right after a tare the output is exactly zero, and one spike in the window does not
   shift the zero (a mean would). The noise of that zero is the median's: about
   1.25 σ/√window (6 mN for σ = 0.05 N over 100 samples), well below the sensor's drift.
   A tare is refused (:class:`TareError`) while the input is stale or the window is not
   yet full. :meth:`WrenchFilter.clear_tare` sets the bias back to zero.

The output's stamp is the stamp of the newest sample in the window (the one just pushed):
the median of a step lags it by half a window (50 ms), which the stamp does not hide.
Units pass through (N, N·m). Not thread-safe: one caller, or a lock around it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from ltsc_control.core.errors import LtscError
from ltsc_control.core.params import param, validate_fields

from ltsc_ftsensor_sim.sensor.median_filter import (
    MedianFilterParams,
    MovingMedianFilter,
    window_for_rate,
)

FloatArray = npt.NDArray[np.float64]


class TareError(LtscError):
    """A tare cannot be taken now (stale input, window not full); the message says why."""


@dataclass(frozen=True)
class WrenchFilterParams:
    """The stage's numbers besides the median window (``MedianFilterParams``)."""

    input_rate_hz: float = param(
        1000.0,
        unit="Hz",
        description="sample rate of the raw wrench stream; the median window is "
        "round(window_duration · input_rate_hz) samples (100 at 1 kHz, 700 at the Net F/T's "
        "7 kHz)",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=100000.0,
    )
    stale_timeout: float = param(
        0.05,
        unit="s",
        description="no finite raw sample for this long: the input is stale (nothing is "
        "published, the stale state is reported, the median window starts again)",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=60.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class FilterCounters:
    """What the stage has seen since it was built (for diagnostics)."""

    received: int  # samples pushed
    rejected: int  # of which non-finite, dropped
    output: int  # filtered samples produced
    stale: bool
    stale_episodes: int  # times the input went stale
    window_fill: int  # samples in the median window now
    tares: int


class WrenchFilter:
    """Non-finite rejection, stale detection, moving median and tare (module docstring)."""

    def __init__(
        self,
        params: WrenchFilterParams | None = None,
        median: MedianFilterParams | None = None,
        *,
        channels: int = 6,
    ) -> None:
        self.params = params or WrenchFilterParams()
        self.median_params = median or MedianFilterParams()
        window = window_for_rate(self.params.input_rate_hz, self.median_params.window_duration)
        self._median = MovingMedianFilter(window, channels)
        self._stale_ns = round(self.params.stale_timeout * 1e9)
        self._bias = np.zeros(channels)
        self._last_input_ns: int | None = None  # caller's clock at the last finite sample
        self.last_stamp_ns: int | None = None  # stamp of the last finite sample
        self.stale = True  # until the first finite sample
        self.received = 0
        self.rejected = 0
        self.output = 0
        self.stale_episodes = 0
        self.tares = 0

    @property
    def window(self) -> int:
        """Median window in samples."""
        return self._median.window

    @property
    def bias(self) -> FloatArray:
        """The bias subtracted from the median (a copy; zeros before a tare)."""
        return self._bias.copy()

    def push(
        self,
        sample: Sequence[float] | npt.NDArray[np.floating[Any]],
        *,
        now_ns: int,
        stamp_ns: int | None = None,
    ) -> FloatArray | None:
        """One raw sample in; the filtered, tared wrench out, or None if it was rejected.

        now_ns: the sample's arrival time (ns, the clock ``check_stale`` gets); stamp_ns:
        its own stamp (kept as :attr:`last_stamp_ns`, the output's stamp).
        """
        self.received += 1
        values = np.asarray(sample, dtype=np.float64)
        if not np.isfinite(values).all():
            self.rejected += 1
            return None
        last = self._last_input_ns
        if last is not None and now_ns - last > self._stale_ns and not self.stale:
            self._enter_stale()  # a gap nobody checked: the old window is stale too
        self.stale = False
        self._last_input_ns = now_ns
        self.last_stamp_ns = stamp_ns
        filtered = self._median.push(values)
        filtered -= self._bias
        self.output += 1
        return filtered

    def check_stale(self, now_ns: int) -> bool:
        """Whether the input is stale at ``now_ns`` (call it between samples, e.g. from a
        timer); entering stale empties the window. Returns :attr:`stale`."""
        if not self.stale:
            last = self._last_input_ns
            if last is None or now_ns - last > self._stale_ns:
                self._enter_stale()
        return self.stale

    def _enter_stale(self) -> None:
        self.stale = True
        self.stale_episodes += 1
        self._median.reset()

    def stale_for_ns(self, now_ns: int) -> int | None:
        """Time since the last finite sample (ns), None before the first one."""
        return None if self._last_input_ns is None else now_ns - self._last_input_ns

    def tare(self) -> FloatArray:
        """Bias ← the current median of the full window; returns the new bias.

        Raises TareError while the input is stale or the window is not full yet.
        """
        if self.stale:
            raise TareError("no fresh input (stale): nothing to tare against")
        filled = len(self._median)
        if filled < self.window:
            raise TareError(
                f"the median window has {filled} of {self.window} samples since the input "
                "(re)started: try again when it is full"
            )
        self._bias = self._median.median()
        self.tares += 1
        return self._bias.copy()

    def clear_tare(self) -> None:
        """Bias ← 0."""
        self._bias = np.zeros_like(self._bias)

    def counters(self) -> FilterCounters:
        """A snapshot of the counters."""
        return FilterCounters(
            received=self.received,
            rejected=self.rejected,
            output=self.output,
            stale=self.stale,
            stale_episodes=self.stale_episodes,
            window_fill=len(self._median),
            tares=self.tares,
        )

    def window_duration_at(self, rate_hz: float) -> float:
        """The time (s) the window spans if samples really arrive at ``rate_hz``: differs
        from ``window_duration`` when ``input_rate_hz`` does not match the stream."""
        return self.window / rate_hz if rate_hz > 0 else float("inf")
