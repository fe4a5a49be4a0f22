"""Model of the ATI Mini45 force/torque sensor under the handle: range, resolution, noise, drift.

Published data (``shared/method.md``): calibrations SI-145-5 / SI-290-10 / SI-580-20 with
ranges Fx,Fy / Fz / Tx,Ty,Tz of 145 / 290 N / 5 N·m, 290 / 580 N / 10 N·m and
580 / 1160 N / 20 N·m; SI-145-5 resolves about 1/16 N and 1/752 N·m (the other
calibrations are taken proportionally coarser). Users report noise of sigma ~ 0.02 N (Fx,
Fy), 0.05 N (Fz), 0.5 mN·m (torques) and a zero drift of 0.1–0.36 N over ten minutes (not
an official figure). The Net F/T streams up to 7 kHz.

One sample: ``applied + bias(t) + noise``, saturated (clipped to the range, flagged) and
quantised to the resolution. The bias is an Ornstein–Uhlenbeck process started at zero (a
tare at t = 0), whose standard deviation after 600 s is ``force_drift_10min`` /
``torque_drift_10min``; it is advanced exactly for any time step, so irregular sample times
are fine. Wrenches are ``[f (3) N, tau (3) N·m]`` in the sensor (handle) frame. A model
with the same parameters and seed, fed the same inputs, gives the same outputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.params import param, validate_fields

FloatArray = npt.NDArray[np.float64]

DRIFT_REFERENCE_TIME = 600.0  # s: drift figures are "over ten minutes"


@dataclass(frozen=True)
class Calibration:
    """Range (N, N·m, symmetric +-) and resolution (N, N·m) of one Mini45 calibration."""

    force_xy_range: float
    force_z_range: float
    torque_range: float
    force_resolution: float
    torque_resolution: float

    @property
    def ranges(self) -> FloatArray:
        """Per-channel range (6,): Fx, Fy, Fz in N; Tx, Ty, Tz in N·m."""
        f, fz, t = self.force_xy_range, self.force_z_range, self.torque_range
        return np.array([f, f, fz, t, t, t])

    @property
    def resolutions(self) -> FloatArray:
        """Per-channel resolution (6,): N for forces, N·m for torques."""
        return np.array([self.force_resolution] * 3 + [self.torque_resolution] * 3)


CALIBRATIONS: dict[str, Calibration] = {
    "SI-145-5": Calibration(145.0, 290.0, 5.0, 1.0 / 16.0, 1.0 / 752.0),
    "SI-290-10": Calibration(290.0, 580.0, 10.0, 1.0 / 8.0, 1.0 / 376.0),  # 2x SI-145-5
    "SI-580-20": Calibration(580.0, 1160.0, 20.0, 1.0 / 4.0, 1.0 / 188.0),  # 4x SI-145-5
}


@dataclass(frozen=True)
class Mini45Params:
    """Sensor model parameters (datasheet and user-reported figures, see module docstring)."""

    calibration: str = param(
        "SI-145-5",
        unit="",
        description="ATI Mini45 calibration: sets the range and resolution",
        choices=sorted(CALIBRATIONS),
    )
    rate_hz: float = param(
        1000.0,
        unit="Hz",
        description="sample rate of the sensor stream (Net F/T: up to 7 kHz)",
        minimum=1.0,
        maximum=7000.0,
    )
    force_noise_std: tuple[float, ...] = param(
        (0.02, 0.02, 0.05),
        unit="N",
        description="white noise standard deviation per sample of Fx, Fy, Fz",
        minimum=0.0,
        length=3,
    )
    torque_noise_std: tuple[float, ...] = param(
        (0.0005, 0.0005, 0.0005),
        unit="N·m",
        description="white noise standard deviation per sample of Tx, Ty, Tz",
        minimum=0.0,
        length=3,
    )
    force_drift_10min: float = param(
        0.2,
        unit="N",
        description="standard deviation of the force zero drift 10 min after a tare "
        "(users report 0.1–0.36 N)",
        minimum=0.0,
    )
    torque_drift_10min: float = param(
        0.004,
        unit="N·m",
        description="standard deviation of the torque zero drift 10 min after a tare "
        "(force drift scaled by the torque/force resolution ratio; not published)",
        minimum=0.0,
    )
    drift_time_constant: float = param(
        3600.0,
        unit="s",
        description="correlation time of the Ornstein–Uhlenbeck zero drift",
        minimum=1.0,
    )
    quantize: bool = param(
        True,
        unit="",
        description="round each sample to the calibration's resolution",
    )
    seed: int = param(
        0,
        unit="",
        description="seed of the noise and drift generator (same seed, same samples)",
        minimum=0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if not isinstance(self.seed, int):
            raise ParameterError(f"seed: expected an integer, got {self.seed!r}")

    @property
    def calibration_data(self) -> Calibration:
        """Range and resolution of :attr:`calibration`."""
        return CALIBRATIONS[self.calibration]

    @property
    def noise_std(self) -> FloatArray:
        """Per-channel noise standard deviation (6,), N and N·m."""
        return np.array([*self.force_noise_std, *self.torque_noise_std], dtype=np.float64)


class Mini45Model:
    """A seeded Mini45: :meth:`measure` turns the applied wrench into a sensor sample.

    seed: overrides ``params.seed`` when given. Not thread-safe.
    """

    def __init__(self, params: Mini45Params | None = None, seed: int | None = None) -> None:
        self.params = params if params is not None else Mini45Params()
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ParameterError(f"seed: must be an integer >= 0, got {seed!r}")
        self.seed = self.params.seed if seed is None else seed
        calibration = self.params.calibration_data
        self._ranges = calibration.ranges
        self._resolutions = calibration.resolutions
        self._noise_std = self.params.noise_std
        tau = self.params.drift_time_constant
        # OU stationary std such that std(bias(600 s)) = drift_10min when bias(0) = 0
        growth = math.sqrt(1.0 - math.exp(-2.0 * DRIFT_REFERENCE_TIME / tau))
        drift = [self.params.force_drift_10min] * 3 + [self.params.torque_drift_10min] * 3
        self._stationary_std = np.array(drift) / growth
        self.reset()

    def reset(self) -> None:
        """Restart the noise and drift generator from the seed, with zero bias (a tare)."""
        self._rng = np.random.default_rng(self.seed)
        self._bias = np.zeros(6)
        self._offset = np.zeros(6)
        self._t: float | None = None

    @property
    def bias(self) -> FloatArray:
        """Current zero error (6,) in N and N·m (drift minus the last tare)."""
        return self._bias - self._offset

    @property
    def ranges(self) -> FloatArray:
        """Per-channel measuring range (6,), N and N·m (symmetric)."""
        return self._ranges.copy()

    @property
    def resolutions(self) -> FloatArray:
        """Per-channel resolution (6,), N and N·m."""
        return self._resolutions.copy()

    def tare(self) -> None:
        """Zero the sensor at the current drift (the bias becomes zero, then drifts again)."""
        self._offset = self._bias.copy()

    def measure(self, applied_wrench: npt.ArrayLike, t: float) -> tuple[FloatArray, bool]:
        """One sample at time ``t`` (s, non-decreasing) of the wrench applied to the handle.

        applied_wrench: (6,) ``[f N, tau N·m]``, sensor frame. Returns the measured wrench
        (6,) and ``saturated``: True when any channel was beyond the range (clipped).
        """
        applied = np.asarray(applied_wrench, dtype=np.float64)
        if applied.shape != (6,):
            raise ParameterError(f"applied_wrench: expected 6 values, got shape {applied.shape}")
        if not np.isfinite(applied).all():
            raise NonFiniteInputError(f"applied_wrench: must be finite, got {applied.tolist()}")
        if not math.isfinite(t):
            raise NonFiniteInputError(f"t: must be finite, got {t!r}")
        if self._t is not None:
            dt = t - self._t
            if dt < 0.0:
                raise ParameterError(f"t: time went backwards ({t} s < {self._t} s); reset() first")
            if dt > 0.0:
                a = math.exp(-dt / self.params.drift_time_constant)  # exact OU step
                noise = self._rng.standard_normal(6)
                self._bias = a * self._bias + self._stationary_std * math.sqrt(1.0 - a * a) * noise
        self._t = t
        sample = applied + (self._bias - self._offset)
        sample += self._noise_std * self._rng.standard_normal(6)
        saturated = bool(np.any(np.abs(sample) > self._ranges))
        np.clip(sample, -self._ranges, self._ranges, out=sample)
        if self.params.quantize:
            sample = np.round(sample / self._resolutions) * self._resolutions
        return sample, saturated
