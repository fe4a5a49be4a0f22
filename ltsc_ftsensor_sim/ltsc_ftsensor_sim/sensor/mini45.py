"""Model of the ATI Mini45 force/torque sensor under the handle: range, resolution, noise, drift.

Published data (``shared/method.md``): calibrations SI-145-5 / SI-290-10 / SI-580-20 with
ranges Fx,Fy / Fz / Tx,Ty,Tz of 145 / 290 N / 5 N·m, 290 / 580 N / 10 N·m and
580 / 1160 N / 20 N·m; SI-145-5 resolves about 1/16 N and 1/752 N·m (the other
calibrations are taken proportionally coarser). Users report noise of sigma ~ 0.02 N (Fx,
Fy), 0.05 N (Fz), 0.5 mN·m (torques) and a zero drift of 0.1–0.36 N over ten minutes (not
an official figure). The Net F/T streams up to 7 kHz.

One sample: ``applied + bias(t) + noise``, saturated (clipped to the range, flagged) and
quantised to the resolution.

The noise figures are what the sensor's *output* shows: ``force_noise_std`` and
``torque_noise_std`` are the standard deviations measured in the (quantised) samples, as
users measure them. Rounding to the resolution Δ adds spread of its own (for SI-145-5 Fx,
Δ = 1/16 N against σ = 0.02 N, a model adding σ before rounding measured 0.021–0.031 N), so
with ``quantize`` on the Gaussian added before rounding has the smaller σ_g for which the
quantised output's variance, averaged over where the load falls on the resolution grid,
is σ²: ``E_u[Var(Q(u + n))] = σ_g² + Δ²/12 − Σ_k Δ²/(2π²k²) exp(−4π²k²σ_g²/Δ²)``
(:func:`quantised_variance`; the sum is the variance of the rounding's mean bias, the
Fourier series of the sawtooth), solved once per channel (:func:`generator_noise_std`).
Defaults: σ_g = 0.0113 N (Fx, Fy), 0.0466 N (Fz), 0.332 mN·m (torques). At one fixed load
the σ still depends on where it falls on the grid (a quantised sensor cannot do otherwise:
half-way between two steps the output flips between them, σ = Δ/2): for Fx 0.005 N on a
grid point, 0.017 N a quarter step off, 0.031 N half-way (Fz, whose σ is near Δ, 0.050 N
everywhere). The zero drift moves the load across the grid: at zero load over ten minutes
the sample-to-sample σ (std of successive differences / √2) measured 0.020 N (Fx, Fy),
0.050 N (Fz), 0.5 mN·m.

The bias is an Ornstein–Uhlenbeck process started at zero (a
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
from ltsc_control.core.compiled import compiled
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.params import param, validate_fields
from scipy.optimize import brentq

FloatArray = npt.NDArray[np.float64]

DRIFT_REFERENCE_TIME = 600.0  # s: drift figures are "over ten minutes"
_BIAS_SERIES_TERMS = 4000  # terms of the rounding-bias series (error < 1e-4 Δ² at σ_g = 0)


def quantised_variance(generator_std: float, resolution: float) -> float:
    """Variance of ``round((u + n)/Δ)·Δ`` over the noise n ~ N(0, σ_g²), averaged over the
    load's offset u uniform on the grid (units²); σ_g = ``generator_std``, Δ = ``resolution``.
    """
    k = np.arange(1, _BIAS_SERIES_TERMS + 1, dtype=np.float64)
    d2 = resolution * resolution
    bias_variance = np.sum(
        d2 / (2.0 * math.pi**2 * k * k) * np.exp(-4.0 * math.pi**2 * k * k * generator_std**2 / d2)
    )
    return float(generator_std**2 + d2 / 12.0 - bias_variance)


def generator_noise_std(measured_std: float, resolution: float) -> float:
    """σ_g of the Gaussian added before rounding to ``resolution`` such that the quantised
    output's standard deviation is ``measured_std`` (see :func:`quantised_variance`)."""
    if measured_std <= 0.0:
        return 0.0
    target = measured_std * measured_std

    def excess(sigma: float) -> float:
        return quantised_variance(sigma, resolution) - target

    return float(brentq(excess, 0.0, measured_std + resolution, xtol=1e-12 * resolution))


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
        description="white noise standard deviation per sample of Fx, Fy, Fz as measured "
        "in the output (with quantize: after rounding, averaged over the load's place on "
        "the resolution grid)",
        minimum=0.0,
        length=3,
    )
    torque_noise_std: tuple[float, ...] = param(
        (0.0005, 0.0005, 0.0005),
        unit="N·m",
        description="white noise standard deviation per sample of Tx, Ty, Tz as measured "
        "in the output (as force_noise_std)",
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
        """Per-channel noise standard deviation (6,) measured in the output, N and N·m."""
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
        self._noise_std = self.generator_noise_std()
        tau = self.params.drift_time_constant
        # OU stationary std such that std(bias(600 s)) = drift_10min when bias(0) = 0
        growth = math.sqrt(1.0 - math.exp(-2.0 * DRIFT_REFERENCE_TIME / tau))
        drift = [self.params.force_drift_10min] * 3 + [self.params.torque_drift_10min] * 3
        self._stationary_std = np.array(drift) / growth
        self.reset()

    def generator_noise_std(self) -> FloatArray:
        """σ_g (6,) of the Gaussian added before rounding, N and N·m: the configured
        (measured) σ without ``quantize``, else :func:`generator_noise_std` per channel."""
        measured = self.params.noise_std
        if not self.params.quantize:
            return measured
        return np.array(
            [
                generator_noise_std(float(s), float(d))
                for s, d in zip(measured, self._resolutions, strict=True)
            ]
        )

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
        dt = 0.0
        if self._t is not None:
            dt = t - self._t
            if dt < 0.0:
                raise ParameterError(f"t: time went backwards ({t} s < {self._t} s); reset() first")
        samples, saturated = self._samples(applied.reshape(1, 6), np.array([dt]))
        self._t = t
        return samples[0], bool(saturated[0])

    def measure_block(
        self, applied_wrenches: npt.ArrayLike, times: npt.ArrayLike
    ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        """:meth:`measure` for k samples at once: the same samples, bit for bit, as k calls.

        applied_wrenches: (k, 6) ``[f N, tau N·m]``; times: (k,) s, non-decreasing (and not
        before the previous sample). Returns the measured wrenches (k, 6) and the per-sample
        saturation flags (k,). For an offline loop: one random draw and one compiled pass for
        the block.
        """
        applied = np.asarray(applied_wrenches, dtype=np.float64)
        stamps = np.asarray(times, dtype=np.float64)
        if applied.ndim != 2 or applied.shape[1] != 6 or stamps.shape != (applied.shape[0],):
            raise ParameterError(
                f"applied_wrenches, times: expected shapes (k, 6) and (k,), got "
                f"{applied.shape} and {stamps.shape}"
            )
        if not (np.isfinite(applied).all() and np.isfinite(stamps).all()):
            raise NonFiniteInputError("applied_wrenches, times: must be finite")
        k = stamps.size
        if k == 0:
            return np.zeros((0, 6)), np.zeros(0, dtype=bool)
        steps = np.empty(k)
        steps[0] = 0.0 if self._t is None else stamps[0] - self._t
        steps[1:] = stamps[1:] - stamps[:-1]
        if (steps < 0.0).any():
            first = int(np.argmax(steps < 0.0))
            raise ParameterError(
                f"times: time went backwards at sample {first} ({stamps[first]} s); reset() first"
            )
        samples, saturated = self._samples(applied, steps)
        self._t = float(stamps[-1])
        return samples, saturated

    def _samples(
        self, applied: FloatArray, steps: FloatArray
    ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        """k samples; steps (k,): time since the previous sample (0: no drift step).

        Draws, per sample, 6 normals for the drift (only when time advanced) then 6 for the
        noise, from one call to the generator (the same stream as one call per sample).
        """
        k = steps.size
        drifts = steps > 0.0
        if drifts.all():  # the usual case
            draws = self._rng.standard_normal((k, 12))
            drift_z, noise_z = draws[:, :6], draws[:, 6:]
        else:
            counts = np.where(drifts, 12, 6)
            flat = self._rng.standard_normal(int(counts.sum()))
            ends = np.cumsum(counts)
            noise_z = flat[(ends - 6)[:, None] + np.arange(6)]  # the last 6 of each sample
            drift_z = np.zeros((k, 6))
            drift_z[drifts] = flat[(ends - 12)[drifts][:, None] + np.arange(6)]
        samples = np.empty((k, 6))
        saturated = np.empty(k, dtype=np.bool_)
        _measure(
            applied,
            steps,
            drift_z,
            noise_z,
            self._bias,
            self._offset,
            self._stationary_std,
            self.params.drift_time_constant,
            self._noise_std,
            self._ranges,
            self._resolutions,
            self.params.quantize,
            samples,
            saturated,
        )
        return samples, saturated


@compiled
def _measure(
    applied: FloatArray,
    steps: FloatArray,
    drift_normals: FloatArray,
    noise_normals: FloatArray,
    bias: FloatArray,
    offset: FloatArray,
    stationary_std: FloatArray,
    time_constant: float,
    noise_std: FloatArray,
    ranges: FloatArray,
    resolutions: FloatArray,
    quantize: bool,
    out: FloatArray,
    saturated: npt.NDArray[np.bool_],
) -> None:
    """k samples, in order (one compiled kernel for measure and measure_block, so both give
    the same bits). Per sample i: the Ornstein–Uhlenbeck zero drift steps exactly,
    bias ← a bias + σ_stat √(1 − a²) z with a = exp(−dt_i / τ) (no step when dt_i = 0), updated
    in place; then applied + (bias − offset) + σ_g n, clipped to ±range (``saturated[i]`` if
    any channel was beyond it) and, with ``quantize``, rounded to the resolution."""
    k, channels = applied.shape
    for i in range(k):
        dt = steps[i]
        if dt > 0.0:
            a = math.exp(-dt / time_constant)
            spread = math.sqrt(1.0 - a * a)
            for ch in range(channels):
                bias[ch] = a * bias[ch] + stationary_std[ch] * spread * drift_normals[i, ch]
        beyond = False
        for ch in range(channels):
            value = applied[i, ch] + (bias[ch] - offset[ch]) + noise_std[ch] * noise_normals[i, ch]
            if value > ranges[ch]:
                value, beyond = ranges[ch], True
            elif value < -ranges[ch]:
                value, beyond = -ranges[ch], True
            if quantize:
                value = np.rint(value / resolutions[ch]) * resolutions[ch]
            out[i, ch] = value
        saturated[i] = beyond
