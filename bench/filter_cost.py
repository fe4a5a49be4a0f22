"""Filter and sensor-model cost per sample.

The project's ``MovingMedianFilter`` (100 ms moving median of the six wrench channels) at
1 kHz input (w = 100) and at the Net F/T's 7 kHz (w = 700), side by side with the naive
window a first implementation would use: a ring buffer of the last w samples and
``numpy.median`` over it at every sample. Both see the same signal (a handle push with
Mini45-like noise) and must give the same medians (checked). Also the ``Mini45Model``
cost per sample (noise, drift, resolution, saturation).

Cases are interleaved in rounds, so load on the machine hits them alike.

Target (issue 6): ≥ 5× faster than the naive window at w = 700.

Usage: ``bench/filter_cost.py [--quick]``.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import benchlib
import numpy as np
import numpy.typing as npt
from benchlib import Report, Target, print_table, print_targets, summary_us
from ltsc_ftsensor_sim.sensor.median_filter import MovingMedianFilter
from ltsc_ftsensor_sim.sensor.mini45 import Mini45Model, Mini45Params

FloatArray = npt.NDArray[np.float64]

WINDOW_SECONDS = 0.1  # the paper's 100 ms median window
RATES_HZ = (1000, 7000)


class NaiveWindowMedian:
    """Ring buffer of the last ``window`` samples and ``numpy.median`` over it per sample."""

    def __init__(self, window: int, channels: int = 6) -> None:
        self._buffer = np.zeros((window, channels))
        self._window = window
        self._count = 0

    def push(self, sample: FloatArray) -> FloatArray:
        self._buffer[self._count % self._window] = sample
        self._count += 1
        filled = min(self._count, self._window)
        result: FloatArray = np.median(self._buffer[:filled], axis=0)
        return result


def handle_signal(samples: int, rate_hz: float, seed: int) -> FloatArray:
    """A push on the handle (smooth ramps, a few N and 0.1 N·m) plus sensor-like noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(samples) / rate_hz
    push = np.stack(
        [
            6.0 * np.sin(2 * np.pi * 0.3 * t),
            -4.0 * np.sin(2 * np.pi * 0.2 * t + 1.0),
            2.0 * np.sin(2 * np.pi * 0.5 * t),
            0.10 * np.sin(2 * np.pi * 0.25 * t),
            -0.05 * np.sin(2 * np.pi * 0.4 * t),
            0.08 * np.sin(2 * np.pi * 0.15 * t),
        ],
        axis=1,
    )
    noise = rng.normal(0.0, [0.02, 0.02, 0.05, 5e-4, 5e-4, 5e-4], size=push.shape)
    signal: FloatArray = push + noise
    return signal


@dataclass
class Case:
    name: str
    rate_hz: int
    window: int
    make: Callable[[], Callable[[FloatArray], object]]
    samples: list[int] = field(default_factory=list)


def run_rounds(
    cases: list[Case], signals: dict[int, FloatArray], *, rounds: int, batch: int
) -> None:
    """Each round: a fresh filter per case is pre-filled (untimed) with one window of
    samples, then ``batch`` pushes are timed one by one; samples accumulate per case."""
    perf = time.perf_counter_ns
    for r in range(rounds):
        for case in cases:
            signal = signals[case.rate_hz]
            push = case.make()
            offset = (r * batch) % (len(signal) - batch - case.window)
            for sample in signal[offset : offset + case.window]:  # steady state: window full
                push(sample)
            gc.collect()
            out = case.samples
            for sample in signal[offset + case.window : offset + case.window + batch]:
                start = perf()
                push(sample)
                out.append(perf() - start)


def check_equal(window: int, signal: FloatArray) -> float:
    """Largest |difference| between the project's filter and the naive window."""
    fast, naive = MovingMedianFilter(window, 6), NaiveWindowMedian(window, 6)
    worst = 0.0
    for sample in signal[: 3 * window]:
        worst = max(worst, float(np.max(np.abs(fast.push(sample) - naive.push(sample)))))
    return worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run (a few seconds)")
    parser.add_argument("--results-dir", help="where to write filter_cost.json")
    args = parser.parse_args(argv)
    rounds, batch = (3, 200) if args.quick else (20, 2000)

    signals = {
        rate: handle_signal(rounds * batch + 2 * 700 + 10, rate, seed=rate) for rate in RATES_HZ
    }
    cases: list[Case] = []
    for rate in RATES_HZ:
        window = round(WINDOW_SECONDS * rate)
        cases.append(
            Case(
                f"median_filter_w{window}",
                rate,
                window,
                lambda w=window: MovingMedianFilter(w, 6).push,
            )
        )
        cases.append(
            Case(
                f"naive_np_median_w{window}",
                rate,
                window,
                lambda w=window: NaiveWindowMedian(w, 6).push,
            )
        )
    sensor_params = Mini45Params()

    def make_sensor() -> Callable[[FloatArray], object]:
        model = Mini45Model(sensor_params, seed=1)
        clock = [0.0]

        def measure(sample: FloatArray) -> object:
            clock[0] += 0.001
            return model.measure(sample, clock[0])

        return measure

    cases.append(Case("mini45_measure", 1000, 1, make_sensor))

    differences = {
        f"w{round(WINDOW_SECONDS * rate)}": check_equal(round(WINDOW_SECONDS * rate), signals[rate])
        for rate in RATES_HZ
    }
    print(f"max |project − numpy.median| over 3 windows: {differences}")

    print(f"{len(cases)} cases × {rounds} rounds × {batch} samples, interleaved")
    run_rounds(cases, signals, rounds=rounds, batch=batch)
    stats = {case.name: summary_us(case.samples) for case in cases}

    rows = []
    for case in cases:
        s = stats[case.name]
        cpu = s["median"] * 1e-6 * case.rate_hz * 100.0
        rows.append([case.name, case.rate_hz, s["median"], s["p99"], s["max"], cpu])
    print_table(rows, ["case", "rate Hz", "median µs", "p99 µs", "max µs", "% of a core"])

    speedups = {}
    for rate in RATES_HZ:
        window = round(WINDOW_SECONDS * rate)
        speedups[f"w{window}"] = (
            stats[f"naive_np_median_w{window}"]["median"]
            / stats[f"median_filter_w{window}"]["median"]
        )
    print(
        "speed-up over the naive window (median): "
        + ", ".join(f"{k}: {v:.1f}×" for k, v in speedups.items())
    )

    report = Report("filter_cost", args.quick)
    report.figures = {
        "unit": "µs per sample",
        "rounds": rounds,
        "batch": batch,
        "window_seconds": WINDOW_SECONDS,
        "cases": stats,
        "speedup_over_naive": speedups,
        "max_abs_difference_to_naive": differences,
        "cpu_percent_of_one_core": {
            case.name: stats[case.name]["median"] * 1e-6 * case.rate_hz * 100.0 for case in cases
        },
    }
    report.targets.append(
        Target(
            "median filter speed-up over numpy.median window, w = 700",
            speedups["w700"],
            5.0,
            "×",
            op=">=",
        )
    )
    print_targets(report.targets)
    report.write(benchlib.results_dir_from(args.results_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
