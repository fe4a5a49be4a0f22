"""Moving median filter: equal to numpy.median over the same window, NaN-safe, fast."""

from __future__ import annotations

import time

import numpy as np
import pytest
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import from_mapping
from ltsc_ftsensor_sim.sensor.median_filter import (
    MedianFilterParams,
    MovingMedianFilter,
    window_for_rate,
)


@pytest.mark.parametrize("window", [1, 2, 3, 4, 7, 10, 64, 101, 700])
def test_equals_numpy_median_over_the_same_window_including_warm_up(window: int) -> None:
    rng = np.random.default_rng(window)
    stream = rng.normal(size=(3 * window + 50, 6))
    stream[::7, 2] = 0.25  # repeated values exercise removal of duplicates
    stream[::5, 4] = np.round(stream[::5, 4], 1)
    f = MovingMedianFilter(window, 6)
    for k, sample in enumerate(stream):
        out = f.push(sample)
        expected = np.median(stream[max(0, k + 1 - window) : k + 1], axis=0)
        np.testing.assert_array_equal(out, expected)
        assert len(f) == min(k + 1, window)


def test_single_channel_and_integer_samples() -> None:
    f = MovingMedianFilter(4, channels=1)
    outs = [f.push([v])[0] for v in (5, 1, 4, 2, 3)]
    assert outs == [5.0, 3.0, 4.0, 3.0, 2.5]


def test_non_finite_samples_are_rejected_and_counted() -> None:
    rng = np.random.default_rng(1)
    stream = rng.normal(size=(200, 6))
    bad = {13, 14, 77, 150}
    f = MovingMedianFilter(10)
    clean: list[np.ndarray] = []
    for k, sample in enumerate(stream):
        if k in bad:
            poisoned = sample.copy()
            poisoned[k % 6] = [np.nan, np.inf, -np.inf, np.nan][sorted(bad).index(k)]
            before = f.median()
            out = f.push(poisoned)
            assert f.last_sample_rejected
            np.testing.assert_array_equal(out, before)
            continue
        clean.append(sample)
        out = f.push(sample)
        assert not f.last_sample_rejected
        np.testing.assert_array_equal(out, np.median(np.array(clean[-10:]), axis=0))
        assert np.all(np.isfinite(out))
    assert f.rejected_count == len(bad)


def test_before_any_finite_sample_the_median_is_zero() -> None:
    f = MovingMedianFilter(5)
    np.testing.assert_array_equal(f.push(np.full(6, np.nan)), np.zeros(6))
    assert len(f) == 0 and f.rejected_count == 1


def test_reset_empties_the_window() -> None:
    f = MovingMedianFilter(3)
    for v in (1.0, 2.0, 3.0):
        f.push(np.full(6, v))
    f.push(np.full(6, np.nan))
    f.reset()
    assert len(f) == 0 and f.rejected_count == 0
    np.testing.assert_array_equal(f.push(np.full(6, 9.0)), np.full(6, 9.0))


def test_window_from_the_rate() -> None:
    assert window_for_rate(1000.0) == 100
    assert window_for_rate(7000.0) == 700
    assert window_for_rate(5.0) == 1  # at least one sample
    assert MovingMedianFilter.for_rate(1000.0).window == 100
    params = from_mapping(MedianFilterParams, {"window_duration": 0.05})
    assert params.window_samples(1000.0) == 50
    assert MovingMedianFilter.for_rate(2000.0, params).window == 100
    with pytest.raises(ParameterError, match="window_duration"):
        from_mapping(MedianFilterParams, {"window_duration": 0.0})
    with pytest.raises(ParameterError, match="rate_hz"):
        window_for_rate(float("nan"))


def test_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="window"):
        MovingMedianFilter(0)
    with pytest.raises(ParameterError, match="channels"):
        MovingMedianFilter(3, channels=0)
    with pytest.raises(ParameterError, match="expected 6 values"):
        MovingMedianFilter(3).push(np.zeros(5))


def test_faster_than_numpy_median_at_700_samples() -> None:
    """The 100 ms window at 7 kHz; bench/filter_cost.py measures it properly."""
    window = 700
    rng = np.random.default_rng(2)
    stream = rng.normal(size=(window + 600, 6))
    f = MovingMedianFilter(window)
    for sample in stream[:window]:
        f.push(sample)
    buffer = stream[:window].copy()

    def filter_batch() -> float:
        start = time.perf_counter()
        for sample in stream[window : window + 300]:
            f.push(sample)
        return time.perf_counter() - start

    def numpy_batch() -> float:
        start = time.perf_counter()
        for k, sample in enumerate(stream[window : window + 300]):
            buffer[k % window] = sample
            np.median(buffer, axis=0)
        return time.perf_counter() - start

    # best of interleaved rounds, so load on the machine hits both alike
    rounds = [(filter_batch(), numpy_batch()) for _ in range(3)]
    fast = min(r[0] for r in rounds)
    slow = min(r[1] for r in rounds)
    assert slow / fast > 3.0  # the 5x target is checked by the benchmark, on a quiet machine
