"""Moving median of the handle wrench over the last 100 ms (paper, Sec. 2.2).

The paper filters the user's force with a moving median over a 100 ms window; at a sensor
rate ``rate_hz`` that is ``window = round(0.1 s * rate_hz)`` samples (100 at 1 kHz, 700 at
the Net F/T's 7 kHz).

Implementation: per channel, a sorted Python list of the window's values plus a ring
buffer of the samples in arrival order. Each sample removes the oldest value
(``bisect`` + ``del``) and inserts the new one (``insort``): O(log w) comparisons and one
``memmove`` of at most w pointers. The memmove is O(w) in principle, but at w <= 7000 it
moves at most 56 kB at memory speed, far below the interpreter cost of a pure-Python
O(log w) structure (skiplist, two heaps with lazy deletion), which measured slower here;
``sortedcontainers.SortedList`` uses the same list + bisect scheme for lists this short.
The median of an even count is the mean of the two middle values, as ``numpy.median``;
during warm-up (fewer than ``window`` samples) it is the median of the samples so far.

Non-finite samples (NaN, inf in any channel) are rejected whole: they do not enter the
window, :meth:`MovingMedianFilter.push` returns the current median unchanged, and
``last_sample_rejected`` / ``rejected_count`` let the caller count and report them.
"""

from __future__ import annotations

import math
from bisect import bisect_left, insort
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import param, validate_fields

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class MedianFilterParams:
    """The paper's input filter."""

    window_duration: float = param(
        0.1,
        unit="s",
        description="moving median window over the handle wrench (100 ms in the paper)",
        equation="Sec. 2.2 (moving median filter)",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=10.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    def window_samples(self, rate_hz: float) -> int:
        """Window length in samples at ``rate_hz`` (Hz): round(window_duration * rate), >= 1."""
        return window_for_rate(rate_hz, self.window_duration)


def window_for_rate(rate_hz: float, window_duration: float = 0.1) -> int:
    """Samples in a ``window_duration`` (s) window at ``rate_hz`` (Hz), at least 1."""
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ParameterError(f"rate_hz: must be a finite number > 0 Hz, got {rate_hz!r}")
    if not (math.isfinite(window_duration) and window_duration > 0.0):
        raise ParameterError(f"window_duration: must be > 0 s, got {window_duration!r}")
    return max(1, round(window_duration * rate_hz))


class MovingMedianFilter:
    """Per-channel moving median over the last ``window`` finite samples.

    window: number of samples (>= 1); channels: values per sample (6 for a wrench
    ``[f (3) N, tau (3) N·m]``). Units pass through unchanged. Not thread-safe.
    """

    def __init__(self, window: int, channels: int = 6) -> None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise ParameterError(f"window: must be an integer >= 1 (samples), got {window!r}")
        if isinstance(channels, bool) or not isinstance(channels, int) or channels < 1:
            raise ParameterError(f"channels: must be an integer >= 1, got {channels!r}")
        self._window = window
        self._channels = channels
        self.rejected_count = 0
        self.last_sample_rejected = False
        self.reset()

    @classmethod
    def for_rate(
        cls, rate_hz: float, params: MedianFilterParams | None = None, channels: int = 6
    ) -> MovingMedianFilter:
        """A filter whose window spans ``params.window_duration`` (0.1 s) at ``rate_hz``."""
        duration = (params or MedianFilterParams()).window_duration
        return cls(window_for_rate(rate_hz, duration), channels)

    @property
    def window(self) -> int:
        """Window length in samples."""
        return self._window

    @property
    def channels(self) -> int:
        """Values per sample."""
        return self._channels

    def __len__(self) -> int:
        """Number of samples in the window now (< window during warm-up)."""
        return len(self._sorted[0])

    def reset(self) -> None:
        """Empty the window and the rejection counter."""
        self._sorted: list[list[float]] = [[] for _ in range(self._channels)]
        self._ring: list[list[float]] = []
        self._oldest = 0  # index in _ring of the oldest sample once the window is full
        self._median: list[float] = [0.0] * self._channels
        self.rejected_count = 0
        self.last_sample_rejected = False

    def median(self) -> FloatArray:
        """Current median per channel (a copy); zeros before the first finite sample."""
        return np.array(self._median, dtype=np.float64)

    def push(self, sample: Sequence[float] | npt.NDArray[np.floating[Any]]) -> FloatArray:
        """Add one sample (``channels`` values) and return the median of the window.

        A sample with any non-finite value is rejected: the window is unchanged, the
        current median is returned, ``last_sample_rejected`` is set and ``rejected_count``
        incremented.
        """
        if isinstance(sample, np.ndarray):
            values: list[float] = sample.astype(np.float64, copy=False).ravel().tolist()
        else:
            values = [float(v) for v in sample]
        if len(values) != self._channels:
            raise ParameterError(f"sample: expected {self._channels} values, got {len(values)}")
        for v in values:
            if not math.isfinite(v):
                self.rejected_count += 1
                self.last_sample_rejected = True
                return np.array(self._median, dtype=np.float64)
        self.last_sample_rejected = False
        columns = self._sorted
        if len(self._ring) < self._window:
            self._ring.append(values)
        else:
            old = self._ring[self._oldest]
            for column, value in zip(columns, old, strict=True):
                del column[bisect_left(column, value)]
            self._ring[self._oldest] = values
            self._oldest = (self._oldest + 1) % self._window
        for column, value in zip(columns, values, strict=True):
            insort(column, value)
        n = len(columns[0])
        middle = n // 2
        if n % 2:
            medians = [column[middle] for column in columns]
        else:  # even count: mean of the two middle values, as numpy.median
            medians = [(column[middle - 1] + column[middle]) / 2.0 for column in columns]
        self._median = medians
        return np.array(medians, dtype=np.float64)
