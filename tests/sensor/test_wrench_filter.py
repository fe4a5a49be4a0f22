"""The filter stage: the median against numpy.median over the window, non-finite rejection,
tare, stale input (no rclpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import from_mapping
from ltsc_ftsensor_sim.sensor.median_filter import MedianFilterParams
from ltsc_ftsensor_sim.sensor.wrench_filter import TareError, WrenchFilter, WrenchFilterParams

MS = 1_000_000  # ns


def _filter(rate_hz: float = 1000.0, stale: float = 0.05, window: float = 0.1) -> WrenchFilter:
    return WrenchFilter(
        WrenchFilterParams(input_rate_hz=rate_hz, stale_timeout=stale),
        MedianFilterParams(window_duration=window),
    )


def _feed(stage: WrenchFilter, samples: np.ndarray, *, t0_ns: int = 0, period_ns: int = MS) -> list:
    return [
        stage.push(s, now_ns=t0_ns + k * period_ns, stamp_ns=t0_ns + k * period_ns)
        for k, s in enumerate(samples)
    ]


@pytest.mark.parametrize(("rate_hz", "window"), [(1000.0, 100), (7000.0, 700), (250.0, 25)])
def test_the_window_is_window_duration_at_the_input_rate(rate_hz: float, window: int) -> None:
    assert _filter(rate_hz).window == window


def test_output_is_numpy_median_of_the_last_window_samples() -> None:
    rng = np.random.default_rng(11)
    samples = rng.normal(0.0, 1.0, (1500, 6)) + np.linspace(0, 5, 1500)[:, None]
    samples[::97] += 40.0  # spikes the median must ignore
    stage = _filter()
    outputs = _feed(stage, samples)
    for k in (0, 1, 2, 49, 98, 99, 100, 101, 777, 1499):
        window = samples[max(0, k - 99) : k + 1]
        np.testing.assert_allclose(outputs[k], np.median(window, axis=0), rtol=0, atol=1e-12)
    assert stage.counters().output == 1500 and stage.counters().window_fill == 100


def test_non_finite_samples_are_rejected_counted_and_leave_the_window_alone() -> None:
    stage = _filter()
    samples = np.arange(300 * 6, dtype=float).reshape(300, 6)
    outputs = []
    finite = []
    for k, sample in enumerate(samples):
        if k % 10 == 3:
            bad = sample.copy()
            bad[k % 6] = math.nan if k % 20 == 3 else -math.inf
            assert stage.push(bad, now_ns=k * MS, stamp_ns=k * MS) is None
            continue
        finite.append(sample)
        outputs.append(stage.push(sample, now_ns=k * MS, stamp_ns=k * MS))
        np.testing.assert_allclose(outputs[-1], np.median(finite[-100:], axis=0))
    assert stage.rejected == 30 and stage.received == 300 and stage.output == 270
    assert not stage.stale


def test_stale_input_produces_nothing_and_restarts_the_window() -> None:
    stage = _filter(stale=0.05)
    assert stage.stale and stage.check_stale(0)  # before the first sample: stale, no input
    assert stage.stale_for_ns(0) is None
    _feed(stage, np.full((200, 6), 10.0))
    last_ns = 199 * MS
    assert not stage.check_stale(last_ns + 50 * MS)  # exactly the timeout: still fresh
    assert stage.check_stale(last_ns + 51 * MS)
    assert stage.counters().window_fill == 0 and stage.stale_episodes == 1
    assert stage.stale_for_ns(last_ns + 60 * MS) == 60 * MS
    # Back: the median is of fresh samples only, never mixed with the 10 N from before.
    t = last_ns + 500 * MS
    out = [stage.push(np.full(6, -2.0), now_ns=t + k * MS, stamp_ns=t + k * MS) for k in range(3)]
    assert all(np.array_equal(o, np.full(6, -2.0)) for o in out)
    assert not stage.stale and stage.last_stamp_ns == t + 2 * MS


def test_a_gap_found_by_the_next_push_is_a_stale_episode_too() -> None:
    stage = _filter(stale=0.05)
    _feed(stage, np.full((150, 6), 3.0))
    out = stage.push(np.full(6, 1.0), now_ns=149 * MS + 80 * MS, stamp_ns=0)
    np.testing.assert_array_equal(out, np.full(6, 1.0))  # not the median with the old 3.0
    assert stage.stale_episodes == 1 and not stage.stale


def test_non_finite_samples_do_not_keep_the_input_fresh() -> None:
    stage = _filter(stale=0.05)
    _feed(stage, np.ones((120, 6)))
    for k in range(120, 300):
        stage.push(np.full(6, math.nan), now_ns=k * MS)
    assert stage.check_stale(299 * MS)


def test_tare_is_the_current_median_and_zeroes_the_output() -> None:
    rng = np.random.default_rng(3)
    offset = np.array([1.0, -2.0, 30.0, 0.1, -0.2, 0.05])
    samples = offset + rng.normal(0.0, 0.05, (400, 6))
    stage = _filter()
    _feed(stage, samples[:300])
    bias = stage.tare()
    np.testing.assert_allclose(bias, np.median(samples[200:300], axis=0), atol=1e-12)
    np.testing.assert_array_equal(stage.bias, bias)
    outputs = [stage.push(s, now_ns=(300 + k) * MS) for k, s in enumerate(samples[300:])]
    for k, out in enumerate(outputs):  # output = median of the raw window − bias
        window = samples[300 + k - 99 : 300 + k + 1]
        np.testing.assert_allclose(out, np.median(window, axis=0) - bias, atol=1e-12)
    assert np.abs(outputs[-1]).max() < 0.05  # about the noise of a median of 100 samples
    stage.clear_tare()
    window = np.vstack([samples[301:400], samples[-1:]])  # the last sample once more
    np.testing.assert_allclose(stage.push(samples[-1], now_ns=400 * MS), np.median(window, axis=0))
    assert stage.tares == 1


def test_tare_right_after_it_gives_exactly_zero_for_a_steady_input() -> None:
    stage = _filter()
    _feed(stage, np.tile([5.0, 0.0, -3.0, 0.0, 0.25, 0.0], (100, 1)))
    stage.tare()
    out = stage.push([5.0, 0.0, -3.0, 0.0, 0.25, 0.0], now_ns=100 * MS)
    np.testing.assert_array_equal(out, np.zeros(6))


def test_tare_is_refused_while_stale_or_warming_up() -> None:
    stage = _filter()
    with pytest.raises(TareError, match="stale"):
        stage.tare()
    _feed(stage, np.ones((40, 6)))
    with pytest.raises(TareError, match="40 of 100 samples"):
        stage.tare()
    stage.check_stale(10_000 * MS)
    with pytest.raises(TareError, match="stale"):
        stage.tare()
    np.testing.assert_array_equal(stage.bias, np.zeros(6))


def test_window_duration_at_another_rate() -> None:
    stage = _filter(rate_hz=1000.0)
    assert stage.window_duration_at(7000.0) == pytest.approx(100 / 7000)
    assert stage.window_duration_at(1000.0) == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"input_rate_hz": 0.0}, "input_rate_hz: must be > 0"),
        ({"input_rate_hz": -5.0}, "input_rate_hz"),
        ({"stale_timeout": 0.0}, "stale_timeout: must be > 0"),
        ({"stale_timeout": math.inf}, "stale_timeout: must be finite"),
        ({"timeout": 1.0}, "timeout: unknown parameter"),
    ],
)
def test_bad_parameters_are_refused_naming_them(values: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        from_mapping(WrenchFilterParams, values)
