"""Run every benchmark in sequence (``make bench``), print one summary, write latest.json.

Each benchmark runs in its own interpreter (so one's threads, imports and garbage do not
weigh on the next) and writes ``bench/results/<name>.json``; this script then gathers them
into ``bench/results/latest.json`` with the machine they ran on. Benchmarks are not tests:
a MISS is reported, not an error (the exit code is non-zero only if a benchmark broke).

Usage: ``bench/run_all.py [--quick] [--only step_cost,filter_cost,…]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from typing import Any

import benchlib
from benchlib import print_table

#: In this order: the in-process ones first, the graph ones (several processes) last.
BENCHMARKS = ("step_cost", "filter_cost", "offline_replay", "loop_timing", "latency", "netft_rdt")


def summary_markdown(machine: dict[str, Any], rows: list[list[str]]) -> str:
    """The summary as a Markdown table (for bench/README.md), with the machine."""
    lines = [
        f"Machine: {machine['cpu_model']}, {machine['cpu_count']} cores, "
        f"{machine['platform']}, Python {machine['python']}, numpy {machine['numpy']}, "
        f"pinocchio {machine['pinocchio']}, pin-pink {machine['pin_pink']}; "
        f"{machine['date_utc']}; load average at start {machine['load_average_1_5_15']}.",
        "",
        "| benchmark | target | measured | limit | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="every benchmark's short run")
    parser.add_argument("--only", help="comma-separated benchmarks (default: all)")
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.only.split(",")] if args.only else list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark {unknown[0]!r}; known: {', '.join(BENCHMARKS)}")

    machine = benchlib.machine_info()
    print(
        f"machine: {machine['cpu_model']}, {machine['cpu_count']} cores, "
        f"Python {machine['python']}, numpy {machine['numpy']}, "
        f"pinocchio {machine['pinocchio']}, load {machine['load_average_1_5_15']}"
    )
    results: dict[str, Any] = {}
    broken: list[str] = []
    durations: dict[str, float] = {}
    for name in names:
        print(f"\n===== {name} =====", flush=True)
        command = [sys.executable, str(benchlib.BENCH_DIR / f"{name}.py")]
        if args.quick:
            command.append("--quick")
        start, started_wall = time.monotonic(), time.time()
        code = subprocess.call(command, cwd=benchlib.ROOT)
        durations[name] = time.monotonic() - start
        path = benchlib.RESULTS_DIR / f"{name}.json"
        if code != 0 or not path.exists() or path.stat().st_mtime < started_wall - 1.0:
            broken.append(name)
            print(f"{name}: FAILED (exit code {code})")
            continue
        results[name] = json.loads(path.read_text())

    rows = []
    for name in names:
        if name in broken:
            rows.append([name, "(benchmark failed)", "", "", "BROKEN"])
            continue
        for target in results[name]["targets"]:
            rows.append(
                [
                    name,
                    target["name"],
                    f"{target['measured']:.4g} {target['unit']}",
                    target["target"],
                    target["verdict"],
                ]
            )
    print("\n===== summary =====")
    print(
        f"machine: {machine['cpu_model']}, {machine['cpu_count']} cores, "
        f"load at start {machine['load_average_1_5_15']}"
    )
    print_table(rows, ["benchmark", "target", "measured", "limit", "verdict"])
    latest = {
        "quick": args.quick,
        "machine": machine,
        "machine_at_end": benchlib.machine_info(),
        "durations_s": durations,
        "broken": broken,
        "summary": [
            {"benchmark": r[0], "target": r[1], "measured": r[2], "limit": r[3], "verdict": r[4]}
            for r in rows
        ],
        "results": results,
    }
    benchlib.RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    markdown = summary_markdown(machine, rows)
    (benchlib.RESULTS_DIR / "summary.md").write_text(markdown)
    out = benchlib.RESULTS_DIR / "latest.json"
    out.write_text(json.dumps(latest, indent=2) + "\n")
    print(f"wrote {out.relative_to(benchlib.ROOT)}")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
