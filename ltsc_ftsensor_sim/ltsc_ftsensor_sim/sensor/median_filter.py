"""Moving median of the handle wrench over the last 100 ms (paper, Sec. 2.2).

The paper filters the user's force with a moving median over a 100 ms window; at a sensor
rate ``rate_hz`` that is ``window = round(0.1 s * rate_hz)`` samples (100 at 1 kHz, 700 at
the Net F/T's 7 kHz).

Implementation: per channel, a sorted array of the window's values plus a ring buffer of
the samples in arrival order. Each sample removes the oldest value and inserts the new one
in one shift of the values between the two positions: O(log w) comparisons and as many
moves as the channel's rank change (small for a smooth signal, at most w), compiled with
numba (``_push``): 2–3 µs per six-channel sample at w = 100 or 700, mostly the call
itself (the same scheme with Python lists, ``bisect`` and ``insort`` cost 5–6 µs).
The median of an even count is the mean of the two middle values, as ``numpy.median``;
during warm-up (fewer than ``window`` samples) it is the median of the samples so far.

Non-finite samples (NaN, inf in any channel) are rejected whole: they do not enter the
window, :meth:`MovingMedianFilter.push` returns the current median unchanged, and
``last_sample_rejected`` / ``rejected_count`` let the caller count and report them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from ltsc_control.core.compiled import compiled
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
        return int(self._state[0])

    def reset(self) -> None:
        """Empty the window and the rejection counter."""
        self._sorted = np.zeros((self._channels, self._window))  # per channel, ascending
        self._ring = np.zeros((self._window, self._channels))  # samples in arrival order
        self._state = np.zeros(2, dtype=np.int64)  # [samples in the window, oldest in ring]
        self._median = np.zeros(self._channels)
        self.rejected_count = 0
        self.last_sample_rejected = False

    def median(self) -> FloatArray:
        """Current median per channel (a copy); zeros before the first finite sample."""
        return self._median.copy()

    def push(self, sample: Sequence[float] | npt.NDArray[np.floating[Any]]) -> FloatArray:
        """Add one sample (``channels`` values) and return the median of the window.

        A sample with any non-finite value is rejected: the window is unchanged, the
        current median is returned, ``last_sample_rejected`` is set and ``rejected_count``
        incremented.
        """
        try:
            values = np.asarray(sample, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ParameterError(
                f"sample: expected {self._channels} numbers, got {sample!r}"
            ) from None
        if values.shape[0] != self._channels:
            raise ParameterError(f"sample: expected {self._channels} values, got {values.shape[0]}")
        if not _push(
            self._sorted, self._ring, self._state, np.ascontiguousarray(values), self._median
        ):
            self.rejected_count += 1
            self.last_sample_rejected = True
            return self._median.copy()
        self.last_sample_rejected = False
        return self._median.copy()


@compiled
def _push(
    columns: FloatArray,
    ring: FloatArray,
    state: npt.NDArray[np.int64],
    values: FloatArray,
    median: FloatArray,
) -> bool:
    """One sample into the window (see the module docstring); False if it is not finite.

    columns (channels, w): sorted values of each channel in its first ``state[0]`` entries;
    ring (w, channels): samples in arrival order; state: [count, oldest]; median: out.
    """
    channels = values.shape[0]
    window = ring.shape[0]
    for ch in range(channels):
        if not np.isfinite(values[ch]):
            return False
    count = state[0]
    full = count == window
    for ch in range(channels):
        column = columns[ch]
        value = values[ch]
        lo, hi = 0, count  # j = bisect_right(column[:count], value)
        while lo < hi:
            mid = (lo + hi) // 2
            if value < column[mid]:
                hi = mid
            else:
                lo = mid + 1
        j = lo
        if not full:  # warm-up: insert at j
            for i in range(count, j, -1):
                column[i] = column[i - 1]
            column[j] = value
            continue
        old = ring[state[1], ch]  # replace the oldest value (leftmost equal, as bisect_left)
        lo, hi = 0, count
        while lo < hi:
            mid = (lo + hi) // 2
            if column[mid] < old:
                lo = mid + 1
            else:
                hi = mid
        p = lo
        if j > p:  # value >= old: the values between move down by one
            for i in range(p, j - 1):
                column[i] = column[i + 1]
            column[j - 1] = value
        else:  # value < old: the values between move up by one
            for i in range(p, j, -1):
                column[i] = column[i - 1]
            column[j] = value
    if count < window:
        ring[count] = values
        count += 1
        state[0] = count
    else:
        ring[state[1]] = values
        state[1] = (state[1] + 1) % window
    middle = count // 2
    for ch in range(channels):
        if count % 2:
            median[ch] = columns[ch, middle]
        else:  # even count: mean of the two middle values, as numpy.median
            median[ch] = (columns[ch, middle - 1] + columns[ch, middle]) / 2.0
    return True
