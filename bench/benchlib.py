"""Shared helpers of the benchmark scripts: statistics, targets, machine info, JSON output.

Not a test module: the scripts print figures and say PASS or MISS against each target of
issue 6, but they never fail on performance (exit 0 unless the benchmark itself broke).
"""

from __future__ import annotations

import datetime as _dt
import itertools
import json
import math
import os
import platform
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

BENCH_DIR = Path(__file__).resolve().parent
ROOT = BENCH_DIR.parent
RESULTS_DIR = BENCH_DIR / "results"

# The packages are installed editable in the venv; from a bare checkout add the sources too.
for _package in ("ltsc_control", "ltsc_ftsensor_sim", "ltsc_gui_bridge"):
    _path = str(ROOT / _package)
    if _path not in sys.path:
        sys.path.append(_path)


# ----------------------------------------------------------------------------- statistics


def summary_us(samples_ns: npt.ArrayLike) -> dict[str, float]:
    """Median, percentiles, mean, max (µs) and count of durations given in ns."""
    a = np.asarray(samples_ns, dtype=np.float64) / 1e3
    if a.size == 0:
        nan = float("nan")
        return {
            "n": 0,
            "median": nan,
            "p90": nan,
            "p99": nan,
            "p999": nan,
            "mean": nan,
            "min": nan,
            "max": nan,
        }
    p50, p90, p99, p999 = np.percentile(a, [50.0, 90.0, 99.0, 99.9])
    return {
        "n": int(a.size),
        "median": float(p50),
        "p90": float(p90),
        "p99": float(p99),
        "p999": float(p999),
        "mean": float(a.mean()),
        "min": float(a.min()),
        "max": float(a.max()),
    }


def histogram(values: npt.ArrayLike, edges: Sequence[float]) -> dict[str, int]:
    """Counts per bin ``[edges[i], edges[i+1])`` keyed ``"lo-hi"``, plus ``">=last"``."""
    a = np.asarray(values, dtype=np.float64)
    counts: dict[str, int] = {}
    for lo, hi in itertools.pairwise(edges):
        counts[f"{lo:g}-{hi:g}"] = int(np.count_nonzero((a >= lo) & (a < hi)))
    counts[f">={edges[-1]:g}"] = int(np.count_nonzero(a >= edges[-1]))
    counts[f"<{edges[0]:g}"] = int(np.count_nonzero(a < edges[0]))
    return counts


# ----------------------------------------------------------------------------- targets


@dataclass(frozen=True)
class Target:
    """One target of issue 6 and its verdict: ``measured <op> limit``."""

    name: str
    measured: float
    limit: float
    unit: str
    op: str = "<="  # "<=" or ">="
    note: str = ""

    @property
    def passed(self) -> bool:
        if not (math.isfinite(self.measured) and math.isfinite(self.limit)):
            return False
        return self.measured <= self.limit if self.op == "<=" else self.measured >= self.limit

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "MISS"

    def line(self) -> str:
        text = (
            f"  {self.verdict}  {self.name}: {self.measured:.4g} {self.unit} "
            f"(target {self.op} {self.limit:.4g} {self.unit})"
        )
        return f"{text}  [{self.note}]" if self.note else text

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "measured": self.measured,
            "target": f"{self.op} {self.limit:g} {self.unit}".strip(),
            "limit": self.limit,
            "op": self.op,
            "unit": self.unit,
            "verdict": self.verdict,
            "note": self.note,
        }


def print_targets(targets: Iterable[Target]) -> None:
    print("targets:")
    for target in targets:
        print(target.line())


# ----------------------------------------------------------------------------- machine


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(module: str) -> str:
    try:
        mod = __import__(module)
    except Exception:  # any import failure just means "not available"
        return "not installed"
    return str(getattr(mod, "__version__", "unknown"))


def _distribution_version(name: str) -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine_info() -> dict[str, Any]:
    """CPU model, cores, load, OS, interpreter and library versions, date (UTC)."""
    try:
        load = list(os.getloadavg())
    except OSError:
        load = []
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count() or 0
    return {
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "cpu_model": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpus_usable": affinity,
        "load_average_1_5_15": load,
        "platform": platform.platform(),
        "kernel": platform.release(),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "numpy": _version("numpy"),
        "pinocchio": _version("pinocchio"),
        "pin_pink": _distribution_version("pin-pink"),
        "qpsolvers": _distribution_version("qpsolvers"),
        "daqp": _distribution_version("daqp"),
        "rclpy": _distribution_version("ros-jazzy-rclpy"),
        "rmw": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp (default)"),
    }


# ----------------------------------------------------------------------------- output


@dataclass
class Report:
    """What one benchmark script writes to ``bench/results/<name>.json``."""

    name: str
    quick: bool
    figures: dict[str, Any] = field(default_factory=dict)
    targets: list[Target] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "benchmark": self.name,
            "quick": self.quick,
            "machine": machine_info(),
            "figures": self.figures,
            "targets": [t.to_dict() for t in self.targets],
            "notes": self.notes,
        }

    def write(self, directory: Path | None = None) -> Path:
        out_dir = RESULTS_DIR if directory is None else directory
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"{self.name}.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=2, default=_jsonable) + "\n")
        tmp.replace(path)
        print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
        return path


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def results_dir_from(argv_value: str | None) -> Path:
    """The results folder: ``--results-dir`` if given, else ``bench/results``."""
    return Path(argv_value).resolve() if argv_value else RESULTS_DIR


def print_table(rows: Sequence[Sequence[Any]], header: Sequence[str]) -> None:
    """A plain aligned text table."""
    cells = [[str(h) for h in header]] + [[_cell(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    for k, row in enumerate(cells):
        line = [
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ]
        print("  ".join(line))
        if k == 0:
            print("  ".join("-" * w for w in widths))


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else "nan"
    return str(value)
