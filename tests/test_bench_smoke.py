"""Smoke test of the benchmarks: the quick runs work and write well-formed JSON.

Not a performance test: the figures are only checked to be there and finite, never
against the targets (those are for ``make bench`` on a quiet machine).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"


def _run(script: str, results: Path) -> dict[str, Any]:
    completed = subprocess.run(
        [sys.executable, str(BENCH / script), "--quick", "--results-dir", str(results)],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=ROOT,
    )
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert "PASS" in completed.stdout or "MISS" in completed.stdout, completed.stdout
    data: dict[str, Any] = json.loads((results / script.replace(".py", ".json")).read_text())
    assert data["quick"] is True
    for key in ("cpu_model", "cpu_count", "python", "numpy", "pinocchio", "date_utc"):
        assert key in data["machine"], key
    assert data["targets"], "no target verdicts"
    for target in data["targets"]:
        assert target["verdict"] in ("PASS", "MISS")
        assert math.isfinite(target["measured"]), target
    return data


def _finite_stats(stats: dict[str, Any]) -> None:
    for key in ("median", "p99", "max"):
        assert math.isfinite(stats[key]) and stats[key] > 0.0, (key, stats)


def test_step_cost_quick(tmp_path: Path) -> None:
    data = _run("step_cost.py", tmp_path)
    cases = data["figures"]["cases"]
    for name in ("naive", "null_space", "pink_daqp"):
        _finite_stats(cases[name])
    for count in data["figures"]["record_counts"]:
        _finite_stats(cases[f"learned_{count}"])
        _finite_stats(cases[f"closest_{count}"])
        _finite_stats(cases[f"closest_linear_{count}"])
    sizes = data["figures"]["index"]["sizes"]
    assert any(entry["indexed"] for entry in sizes.values()), "the quick run has no k-d tree"
    assert all(entry["same_index_as_linear_50_poses"] for entry in sizes.values())
    for ratio in data["figures"]["ratio_to_pink"].values():
        assert math.isfinite(ratio) and ratio > 0.0


def test_filter_cost_quick(tmp_path: Path) -> None:
    data = _run("filter_cost.py", tmp_path)
    cases = data["figures"]["cases"]
    for name in (
        "median_filter_w100",
        "median_filter_w700",
        "naive_np_median_w100",
        "naive_np_median_w700",
        "mini45_measure",
    ):
        _finite_stats(cases[name])
    for value in data["figures"]["speedup_over_naive"].values():
        assert math.isfinite(value) and value > 0.0
    for value in data["figures"]["max_abs_difference_to_naive"].values():
        assert value < 1e-9, "the filter and numpy.median disagree"
