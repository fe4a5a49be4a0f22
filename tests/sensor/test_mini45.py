"""Mini45 sensor model: range and saturation, resolution, noise and drift statistics, seeds."""

from __future__ import annotations

import numpy as np
import pytest
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.params import from_mapping
from ltsc_ftsensor_sim.sensor.mini45 import CALIBRATIONS, Mini45Model, Mini45Params

QUIET = {"force_noise_std": [0, 0, 0], "torque_noise_std": [0, 0, 0]}
NO_DRIFT = {"force_drift_10min": 0.0, "torque_drift_10min": 0.0}


def model(seed: int = 0, **values: object) -> Mini45Model:
    return Mini45Model(from_mapping(Mini45Params, values), seed=seed)


def test_defaults_are_the_published_figures() -> None:
    p = Mini45Params()
    assert p.calibration == "SI-145-5" and p.rate_hz == 1000.0
    np.testing.assert_array_equal(p.noise_std, [0.02, 0.02, 0.05, 0.0005, 0.0005, 0.0005])
    assert 0.1 <= p.force_drift_10min <= 0.36
    cal = CALIBRATIONS["SI-145-5"]
    assert (cal.force_xy_range, cal.force_z_range, cal.torque_range) == (145.0, 290.0, 5.0)
    assert (cal.force_resolution, cal.torque_resolution) == (1 / 16, 1 / 752)
    assert CALIBRATIONS["SI-580-20"].ranges.tolist() == [580, 580, 1160, 20, 20, 20]


def test_parameter_validation() -> None:
    with pytest.raises(ParameterError, match="calibration"):
        from_mapping(Mini45Params, {"calibration": "SI-1000-1"})
    with pytest.raises(ParameterError, match="rate_hz"):
        from_mapping(Mini45Params, {"rate_hz": 8000.0})
    with pytest.raises(ParameterError, match="force_noise_std"):
        from_mapping(Mini45Params, {"force_noise_std": [0.1, 0.1]})
    with pytest.raises(ParameterError, match="seed"):
        Mini45Params(seed=1.5)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="seed"):
        Mini45Model(seed=-1)


@pytest.mark.parametrize("calibration", sorted(CALIBRATIONS))
def test_clipping_to_the_range_sets_the_saturation_flag(calibration: str) -> None:
    sensor = model(calibration=calibration, **QUIET, **NO_DRIFT)
    ranges = CALIBRATIONS[calibration].ranges
    inside, saturated = sensor.measure(0.9 * ranges * [1, -1, 1, -1, 1, -1], 0.0)
    assert not saturated
    assert np.all(np.abs(inside - 0.9 * ranges * [1, -1, 1, -1, 1, -1]) <= ranges / 2000)
    for channel in range(6):
        applied = np.zeros(6)
        applied[channel] = -1.5 * ranges[channel]
        out, saturated = sensor.measure(applied, 0.001 * (channel + 1))
        assert saturated
        assert out[channel] == -ranges[channel]
        assert np.all(out[np.arange(6) != channel] == 0.0)


@pytest.mark.parametrize("calibration", sorted(CALIBRATIONS))
def test_samples_are_quantised_to_the_resolution(calibration: str) -> None:
    sensor = model(calibration=calibration, **NO_DRIFT)
    resolution = CALIBRATIONS[calibration].resolutions
    rng = np.random.default_rng(0)
    for k in range(200):
        out, _ = sensor.measure(rng.uniform(-3, 3, 6), 0.001 * k)
        steps = out / resolution
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    exact = model(calibration=calibration, **QUIET, **NO_DRIFT)
    out, _ = exact.measure([1.03, 0, 0, 0.0102, 0, 0], 0.0)
    assert out[0] == pytest.approx(round(1.03 / resolution[0]) * resolution[0])
    assert out[3] == pytest.approx(round(0.0102 / resolution[3]) * resolution[3])
    raw = model(calibration=calibration, quantize=False, **QUIET, **NO_DRIFT)
    assert raw.measure([1.03, 0, 0, 0, 0, 0], 0.0)[0][0] == 1.03


def run(sensor: Mini45Model, samples: int, applied: np.ndarray | None = None) -> np.ndarray:
    wrench = np.zeros(6) if applied is None else applied
    return np.array([sensor.measure(wrench, k / 1000.0)[0] for k in range(samples)])


def test_same_seed_same_samples_other_seed_other_samples() -> None:
    applied = np.array([3.0, -1.0, 10.0, 0.1, 0.0, -0.05])
    a = run(model(seed=7), 500, applied)
    b = run(model(seed=7), 500, applied)
    c = run(model(seed=8), 500, applied)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    sensor = model(seed=7)
    first = run(sensor, 100, applied)
    sensor.reset()
    np.testing.assert_array_equal(run(sensor, 100, applied), first)
    params_seed = Mini45Model(Mini45Params(seed=7))
    np.testing.assert_array_equal(run(params_seed, 500, applied), a)


def test_noise_statistics() -> None:
    sensor = model(seed=3, quantize=False, **NO_DRIFT)
    samples = run(sensor, 20_000, np.array([5.0, 0, 0, 0, 0, 0]))
    expected = np.array([0.02, 0.02, 0.05, 0.0005, 0.0005, 0.0005])
    np.testing.assert_allclose(samples.std(axis=0), expected, rtol=0.03)  # 20 000 samples
    assert np.all(np.abs(samples.mean(axis=0) - [5.0, 0, 0, 0, 0, 0]) < 4 * expected / 141)
    correlation = np.corrcoef(samples[:-1, 0], samples[1:, 0])[0, 1]
    assert abs(correlation) < 0.03  # white


def test_zero_drift_after_ten_minutes_matches_its_parameter() -> None:
    """Many independent sensors, tared at 0, read after 600 s (in one step or in many)."""
    quiet = dict(quantize=False, **QUIET)
    at_600_one_step = []
    at_600_many_steps = []
    for seed in range(600):
        sensor = model(seed=seed, **quiet)
        sensor.measure(np.zeros(6), 0.0)
        at_600_one_step.append(sensor.measure(np.zeros(6), 600.0)[0])
        stepped = model(seed=10_000 + seed, **quiet)
        for k in range(61):
            out, _ = stepped.measure(np.zeros(6), 10.0 * k)
        at_600_many_steps.append(out)
    for values in (np.array(at_600_one_step), np.array(at_600_many_steps)):
        std = values.std(axis=0)
        np.testing.assert_allclose(std[:3], 0.2, rtol=0.12)  # 600 draws: ~3 % std error
        np.testing.assert_allclose(std[3:], 0.004, rtol=0.12)
        np.testing.assert_allclose(values.mean(axis=0)[:3], 0.0, atol=0.05)


def test_drift_is_slow_compared_to_the_noise() -> None:
    sensor = model(seed=5, quantize=False, **QUIET)
    samples = run(sensor, 1000)  # one second
    assert np.abs(samples[:, :3]).max() < 0.05  # N: ~0.2 N only after 10 min


def test_tare_zeroes_the_current_drift() -> None:
    sensor = model(seed=2, quantize=False, **QUIET)
    sensor.measure(np.zeros(6), 0.0)
    drifted, _ = sensor.measure(np.zeros(6), 900.0)
    assert np.abs(drifted[:3]).max() > 0.01
    np.testing.assert_array_equal(sensor.bias, drifted)
    sensor.tare()
    np.testing.assert_array_equal(sensor.measure(np.zeros(6), 900.0)[0], np.zeros(6))


def test_bad_inputs_raise() -> None:
    sensor = model()
    with pytest.raises(NonFiniteInputError):
        sensor.measure([np.nan, 0, 0, 0, 0, 0], 0.0)
    with pytest.raises(ParameterError, match="6 values"):
        sensor.measure(np.zeros(3), 0.0)
    sensor.measure(np.zeros(6), 1.0)
    with pytest.raises(ParameterError, match="backwards"):
        sensor.measure(np.zeros(6), 0.5)
    with pytest.raises(NonFiniteInputError):
        sensor.measure(np.zeros(6), float("inf"))


@pytest.mark.parametrize("calibration", sorted(CALIBRATIONS))
@pytest.mark.parametrize("figures", ["published", "larger"])
def test_the_measured_sigma_of_the_quantised_output_is_the_configured_one(
    calibration: str, figures: str
) -> None:
    """σ over many samples at constant loads spread over one resolution step (drift off)."""
    values: dict[str, object] = {"calibration": calibration, **NO_DRIFT}
    if figures == "larger":
        values.update(force_noise_std=[0.1, 0.07, 0.2], torque_noise_std=[0.004, 0.002, 0.001])
    sensor = model(seed=11, **values)
    configured = sensor.params.noise_std
    resolution = CALIBRATIONS[calibration].resolutions
    # where the load falls on the grid, finely: at SI-580-20 (Δ = 0.25 N, σ_g = 0.0028 N)
    # only loads within ~0.01 N of half a step show any spread
    offsets = (np.arange(400) + 0.5) / 400
    variances = []
    for j, offset in enumerate(offsets):
        load = (np.array([3.0, -2.0, 7.0, 0.1, -0.2, 0.05]) // resolution + offset) * resolution
        times = (j * 200 + np.arange(200)) / 1000.0
        samples, saturated = sensor.measure_block(np.tile(load, (200, 1)), times)
        assert not saturated.any()
        variances.append(samples.var(axis=0))
    measured = np.sqrt(np.mean(variances, axis=0))  # 80 000 samples a channel
    np.testing.assert_allclose(measured, configured, rtol=0.03)
    unquantised = model(seed=11, quantize=False, **values)
    np.testing.assert_array_equal(unquantised.generator_noise_std(), configured)
    assert np.all(sensor.generator_noise_std() < configured)  # the rounding adds the rest


def test_without_the_correction_the_rounding_would_inflate_sigma() -> None:
    """The finding: σ = 0.02 N added before rounding to 1/16 N measures ~0.027 N on average
    (0.031 N half-way between two steps); the model now adds σ_g ≈ 0.0113 N instead."""
    from ltsc_ftsensor_sim.sensor.mini45 import generator_noise_std, quantised_variance

    assert np.sqrt(quantised_variance(0.02, 1 / 16)) == pytest.approx(0.0269, abs=5e-4)
    assert generator_noise_std(0.02, 1 / 16) == pytest.approx(0.01134, abs=1e-4)
    assert np.sqrt(quantised_variance(generator_noise_std(0.02, 1 / 16), 1 / 16)) == (
        pytest.approx(0.02, rel=1e-9)
    )
    assert generator_noise_std(0.0, 1 / 16) == 0.0
    # a brute-force average over offsets agrees with the series
    rng = np.random.default_rng(1)
    step = 1 / 16
    offsets = (np.arange(100) + 0.5) / 100 * step
    noise = 0.013 * rng.standard_normal((100, 4000))
    brute = np.mean(np.var(np.round((offsets[:, None] + noise) / step) * step, axis=1))
    assert np.sqrt(brute) == pytest.approx(np.sqrt(quantised_variance(0.013, step)), rel=0.01)


def test_a_block_of_samples_is_the_same_as_one_call_per_sample() -> None:
    rng = np.random.default_rng(5)
    applied = rng.normal(0.0, 20.0, (300, 6)) * [1, 1, 1, 0.05, 0.05, 0.05]
    applied[17] = [200.0, 0, 0, 0, 0, 0]  # saturates
    times = np.cumsum(rng.choice([0.0, 0.001, 0.0013, 0.5], size=300))  # repeats and jumps
    one_by_one = model(seed=9)
    expected = [one_by_one.measure(w, float(t)) for w, t in zip(applied, times, strict=True)]
    blocks = model(seed=9)
    got, flags = [], []
    for chunk in np.array_split(np.arange(300), [1, 10, 11, 150, 299]):
        samples, saturated = blocks.measure_block(applied[chunk], times[chunk])
        got.append(samples)
        flags.append(saturated)
    np.testing.assert_array_equal(np.concatenate(got), np.array([e[0] for e in expected]))
    np.testing.assert_array_equal(np.concatenate(flags), [e[1] for e in expected])
    assert np.concatenate(flags)[17]
    np.testing.assert_array_equal(blocks.bias, one_by_one.bias)
    with pytest.raises(ParameterError, match="backwards"):
        blocks.measure_block(np.zeros((2, 6)), [times[-1] + 1.0, times[-1]])
    with pytest.raises(ParameterError, match="shapes"):
        blocks.measure_block(np.zeros((2, 5)), [0.0, 1.0])
    with pytest.raises(NonFiniteInputError):
        blocks.measure_block(np.full((1, 6), np.nan), [1e6])
