"""Seeded, band-limited Gaussian noise streams for the simulated hand (tremor, unsteadiness).

A stream is white Gaussian noise through a second-order Butterworth filter (band-pass for the
tremor, low-pass for the slow noises), scaled to a given RMS, produced in chunks so that any
number of samples can be taken at any time at a cost of a slice. The same seed gives the same
samples however they are taken.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from ltsc_control.core.errors import ParameterError
from scipy import signal

FloatArray = npt.NDArray[np.float64]

_CHUNK = 1000  # samples generated at a time
_SETTLE = 4000  # samples run through the filter before the first one is used (no start-up)


class NoiseStream:
    """``channels`` independent streams of filtered Gaussian noise with RMS ``rms`` each.

    band: (low, high) Hz for a band-pass, or (0, cutoff) Hz for a low-pass; sample_rate: Hz.
    rms 0 gives zeros (and draws nothing).
    """

    def __init__(
        self,
        rng: np.random.Generator,
        *,
        channels: int,
        sample_rate: float,
        rms: float,
        band: tuple[float, float],
    ) -> None:
        low, high = band
        nyquist = sample_rate / 2.0
        if not (0.0 <= low < high < nyquist):
            raise ParameterError(
                f"noise band: need 0 <= low < high < {nyquist:g} Hz, got ({low:g}, {high:g})"
            )
        if rms < 0.0:
            raise ParameterError(f"noise rms: must be >= 0, got {rms!r}")
        self._rng = rng
        self._channels = channels
        self._rms = float(rms)
        if low > 0.0:
            self._sos = signal.butter(
                2, [low, high], btype="bandpass", fs=sample_rate, output="sos"
            )
        else:
            self._sos = signal.butter(2, high, btype="lowpass", fs=sample_rate, output="sos")
        impulse = np.zeros(20 * int(sample_rate))
        impulse[0] = 1.0
        gain = float(np.sqrt(np.sum(signal.sosfilt(self._sos, impulse) ** 2)))
        self._scale = self._rms / gain  # unit white noise in -> rms out
        self._state = np.zeros((self._sos.shape[0], 2, channels))
        self._buffer = np.zeros((0, channels))
        self._position = 0
        if self._rms > 0.0:
            self._generate(_SETTLE)
            self._buffer = np.zeros((0, channels))

    def _generate(self, n: int) -> FloatArray:
        white = self._rng.standard_normal((n, self._channels))
        out, self._state = signal.sosfilt(self._sos, white, axis=0, zi=self._state)
        return np.asarray(out * self._scale, dtype=np.float64)

    def take(self, n: int) -> FloatArray:
        """The next ``n`` samples (n, channels)."""
        if self._rms == 0.0:
            return np.zeros((n, self._channels))
        while self._buffer.shape[0] - self._position < n:
            rest = self._buffer[self._position :]
            self._buffer = np.concatenate([rest, self._generate(max(_CHUNK, n))])
            self._position = 0
        out = self._buffer[self._position : self._position + n]
        self._position += n
        return out
