"""The Net F/T path at 7 kHz: loss and latency from the RDT datagram to ``handle/wrench_raw``.

The loopback RDT simulator (``ltsc_ftsensor_sim.netft.rdt_simulator``, a thread of this
process) streams records at 7 kHz with each record's ``rdt_sequence`` in its Tz counts, and
logs the time just before each ``sendto`` (CLOCK_REALTIME). ``netft_rdt_node`` runs in its
own process (fresh ROS domain, discovery on this host); this process subscribes
``handle/wrench_raw`` (best effort, deep history, a raw subscription drained by its own
thread: ``benchgraph.PolledTopic``) and takes the DDS reception time of each message
(rmw ``received_timestamp``, so this process's scheduling does not count). Latency =
reception − send of the same record; loss = records sent in the window that never arrived
(UDP into the node, or DDS out of it; the node's own count of UDP losses is reported
apart). CPU: the node's process (and its threads) over the window, from /proc.

Cases, interleaved in rounds (a fresh node process each time, the same simulator):

- ``every_record``: ``publish_decimation`` 1, every record published (7 kHz out);
- ``decimated_1khz``: ``publish_decimation`` 7 (1 kHz out, what the controller takes);
- ``with_filter``: every record published and ``wrench_filter_node`` on it
  (``input_rate_hz`` 7000: 700-sample median, ``output_decimation`` 7): CPU of both.

Targets (ours, for the issue's "loss and latency at 7 kHz"): loss ≤ 0.1 % and latency
p99 ≤ 2 ms with every record published; the node ≤ 50 % of a core.

Usage: ``bench/netft_rdt.py [--quick] [--seconds S] [--rounds R] [--rate HZ]``.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import benchgraph
import benchlib
import numpy as np
from benchgraph import CpuMeter, PolledTopic, RosSession, ThreadCpuMeter
from benchlib import Report, Target, print_targets, summary_us

NAMESPACE = "/ltsc_bench_netft"
COUNTS_PER_TORQUE = 1_000_000.0  # Tz = rdt_sequence / 1e6 N·m: exact in a double
WARMUP = 2.0  # s after the first message before the window opens
DRAIN = 0.5  # s after the window for the last records in flight
START_TIMEOUT = 60.0
SUMMARY = re.compile(r"(\d+) records from .*?, (\d+) published, (\d+) lost")

CASES: dict[str, dict[str, Any]] = {
    "every_record": {"publish_decimation": 1, "filter": False},
    "decimated_1khz": {"publish_decimation": 7, "filter": False},
    "with_filter": {"publish_decimation": 1, "filter": True},
}


class Arrivals:
    """Every handle/wrench_raw message: its record's sequence (from Tz) and DDS reception."""

    def __init__(self, node: Any, topic: str, capacity: int) -> None:
        from geometry_msgs.msg import WrenchStamped
        from ltsc_control.conversions import wrench_from_cdr
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        self._decode = wrench_from_cdr
        self.sequence = np.zeros(capacity, dtype=np.int64)
        self.received = np.zeros(capacity, dtype=np.int64)
        self.count = 0
        self.overflow = 0
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=20000, reliability=ReliabilityPolicy.BEST_EFFORT
        )
        self.topic = PolledTopic(node, WrenchStamped, topic, self._on, poll_s=0.0005, qos=qos)

    def _on(self, data: bytes, info: Mapping[str, Any]) -> None:
        i = self.count
        if i >= self.sequence.size:
            self.overflow += 1
            return
        self.sequence[i] = round(self._decode(data)[5] * COUNTS_PER_TORQUE)
        self.received[i] = int(info["received_timestamp"])
        self.count = i + 1

    def close(self) -> None:
        self.topic.close()


class Counter:
    """Counts the messages of a topic (best effort), for the filter's output rate."""

    def __init__(self, node: Any, topic: str) -> None:
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.count = 0
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT
        )
        self.topic = PolledTopic(node, WrenchStamped, topic, self._on, poll_s=0.001, qos=qos)

    def _on(self, _data: bytes, _info: Mapping[str, Any]) -> None:
        self.count += 1

    def close(self) -> None:
        self.topic.close()


def _ms(stats: dict[str, float]) -> dict[str, float]:
    return {k: (v / 1e3 if k != "n" else v) for k, v in stats.items()}


def run_case(
    name: str,
    case: dict[str, Any],
    *,
    session: RosSession,
    simulator: Any,
    seconds: float,
    rate_hz: float,
    log_dir: Path,
) -> dict[str, Any]:
    """One node process (and a filter), one measurement window."""
    host, port = simulator.address
    bin_dir = benchgraph.VENV_BIN
    node_argv = [
        str(bin_dir / "netft_rdt_node"),
        "--ros-args",
        "-r",
        f"__ns:={NAMESPACE}",
        "-p",
        f"address:={host}",
        "-p",
        f"port:={port}",
        "-p",
        f"counts_per_torque:={COUNTS_PER_TORQUE}",
        "-p",
        f"publish_decimation:={case['publish_decimation']}",
    ]
    capacity = int(rate_hz * (seconds + WARMUP + DRAIN + 30.0))
    arrivals = Arrivals(session.poll_node, f"{NAMESPACE}/handle/wrench_raw", capacity)
    filtered = Counter(session.poll_node, f"{NAMESPACE}/handle/wrench") if case["filter"] else None
    env = benchgraph.child_environment()
    node = benchgraph.start(f"netft_rdt_node_{name}", node_argv, log_dir, env)
    children = {"netft_rdt_node": node}
    if case["filter"]:
        filter_argv = [
            str(bin_dir / "wrench_filter_node"),
            "--ros-args",
            "-r",
            f"__ns:={NAMESPACE}",
            "-p",
            f"input_rate_hz:={rate_hz}",
            "-p",
            "output_decimation:=7",
        ]
        children["wrench_filter_node"] = benchgraph.start(
            f"wrench_filter_node_{name}", filter_argv, log_dir, env
        )
    try:
        benchgraph.wait_for(
            lambda: arrivals.count > 0 or not node.alive(), START_TIMEOUT, "handle/wrench_raw"
        )
        if not node.alive():
            raise RuntimeError(f"netft_rdt_node exited:\n{node.log_tail()}")
        if filtered is not None:
            benchgraph.wait_for(lambda: filtered.count > 0, START_TIMEOUT, "handle/wrench")
        time.sleep(WARMUP)  # the window opens after a warm-up of the stream (not a wait)
        cpu = CpuMeter({key: child.pid for key, child in children.items()})
        threads = ThreadCpuMeter(node.pid)
        first_count, first_filtered = arrivals.count, filtered.count if filtered else 0
        start_ns = time.time_ns()
        cpu.begin()
        threads.begin()
        time.sleep(seconds)
        cpu_percent = cpu.end()
        thread_percent = threads.end()
        end_ns = time.time_ns()
        filtered_rate = (filtered.count - first_filtered) / seconds if filtered else None
        time.sleep(DRAIN)  # records sent in the window may still be on their way
        received_in_run = arrivals.count - first_count
    finally:
        for child in children.values():
            benchgraph.stop(child)
        arrivals.close()
        if filtered is not None:
            filtered.close()
    n = arrivals.count
    sequences, received = arrivals.sequence[:n], arrivals.received[:n]
    sent_times = simulator.send_times_ns  # by record index = rdt_sequence − 1 of this stream
    index = sequences - 1
    valid = (index >= 0) & (index < sent_times.size)
    sent_of = np.where(valid, sent_times[np.clip(index, 0, sent_times.size - 1)], 0)
    in_window = valid & (sent_of >= start_ns) & (sent_of < end_ns)
    latency_ns = (received - sent_of)[in_window]
    sent_mask = (sent_times >= start_ns) & (sent_times < end_ns)
    sent_in_window = int(np.count_nonzero(sent_mask))
    decimation = case["publish_decimation"]
    got_sequences = np.unique(sequences[in_window])
    got = int(got_sequences.size)
    # The node publishes every n-th record: the phase is the one the received records share.
    phase = int(np.bincount(got_sequences % decimation).argmax()) if got else 0
    sent_sequences = np.flatnonzero(sent_mask) + 1  # rdt_sequence = index + 1
    expected = int(np.count_nonzero(sent_sequences % decimation == phase))
    loss = 1.0 - got / expected if expected else float("nan")
    summary = SUMMARY.search(node.log_path.read_text(errors="replace"))
    node_threads = sorted(
        ((v["comm"], v["cpu_percent"]) for v in thread_percent.values()), key=lambda x: -x[1]
    )
    return {
        "publish_decimation": decimation,
        "window_s": seconds,
        "records_sent_in_window": sent_in_window,
        "send_rate_hz": sent_in_window / seconds,
        "expected_messages": expected,
        "received_messages": got,
        "received_in_run": received_in_run,
        "loss_percent": 100.0 * loss,
        "udp_lost_records_node": int(summary.group(3)) if summary else None,
        "node_records": int(summary.group(1)) if summary else None,
        "node_published": int(summary.group(2)) if summary else None,
        "latency_ms": _ms(summary_us(latency_ns)),
        "cpu_percent": cpu_percent,
        "node_threads_cpu_percent": node_threads[:6],
        "filtered_rate_hz": filtered_rate,
        "subscriber_overflow": arrivals.overflow,
    }


def combine(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The rounds of one case: loss over all, latency figures per round, CPU mean."""
    sent = sum(r["expected_messages"] for r in runs)
    got = sum(r["received_messages"] for r in runs)
    cpu_keys = runs[0]["cpu_percent"].keys()
    return {
        "rounds": runs,
        "loss_percent": 100.0 * (1.0 - got / sent) if sent else float("nan"),
        "latency_p50_ms": float(np.median([r["latency_ms"]["median"] for r in runs])),
        "latency_p99_ms": float(np.max([r["latency_ms"]["p99"] for r in runs])),
        "latency_p99_ms_per_round": [r["latency_ms"]["p99"] for r in runs],
        "send_rate_hz": float(np.mean([r["send_rate_hz"] for r in runs])),
        "cpu_percent": {k: float(np.mean([r["cpu_percent"][k] for r in runs])) for k in cpu_keys},
        "udp_lost_records_node": sum(r["udp_lost_records_node"] or 0 for r in runs),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run (3 s, 1 round)")
    parser.add_argument("--seconds", type=float, help="window per case and round (10; quick 3)")
    parser.add_argument("--rounds", type=int, help="rounds, cases interleaved (2; quick 1)")
    parser.add_argument("--rate", type=float, default=7000.0, help="records/s (7000)")
    parser.add_argument("--domain-id", type=int, help="ROS domain (default: a random one)")
    parser.add_argument("--results-dir", help="where to write netft_rdt.json")
    args = parser.parse_args(argv)
    seconds = args.seconds or (3.0 if args.quick else 10.0)
    rounds = args.rounds or (1 if args.quick else 2)
    domain = benchgraph.choose_domain_id(args.domain_id)
    sys.setswitchinterval(0.0001)  # the simulator thread shares this process with the reader
    print(f"ROS_DOMAIN_ID={domain}; {args.rate:g} records/s, {rounds} round(s) of {seconds:g} s")

    from ltsc_ftsensor_sim.netft.rdt import CountsScale
    from ltsc_ftsensor_sim.netft.rdt_simulator import RdtSensorSimulator

    log_capacity = int(args.rate * (seconds + WARMUP + DRAIN + 30.0))
    done: dict[str, list[dict[str, Any]]] = {name: [] for name in CASES}
    with tempfile.TemporaryDirectory(prefix="ltsc_netft_") as tmp:
        simulator = RdtSensorSimulator(
            rate_hz=args.rate,
            scale=CountsScale(1e6, COUNTS_PER_TORQUE),
            wrench=(1.0, 2.0, 3.0, 0.0, 0.0, 0.0),
            sequence_channel=5,
            send_log=log_capacity,
        ).start()
        session = RosSession("bench_netft", events_executor=True)
        try:
            for round_index in range(rounds):
                for name, case in CASES.items():
                    result = run_case(
                        name,
                        case,
                        session=session,
                        simulator=simulator,
                        seconds=seconds,
                        rate_hz=args.rate,
                        log_dir=Path(tmp) / f"{name}_{round_index}",
                    )
                    done[name].append(result)
                    lat = result["latency_ms"]
                    print(
                        f"round {round_index + 1} {name}: sent {result['send_rate_hz']:.0f}/s, "
                        f"loss {result['loss_percent']:.3f} % (node counted "
                        f"{result['udp_lost_records_node']} UDP losses), latency p50 "
                        f"{lat['median']:.3f} p99 {lat['p99']:.3f} max {lat['max']:.3f} ms; "
                        "CPU "
                        + ", ".join(f"{k} {v:.1f} %" for k, v in result["cpu_percent"].items())
                        + (
                            f"; handle/wrench {result['filtered_rate_hz']:.0f} Hz"
                            if result["filtered_rate_hz"] is not None
                            else ""
                        ),
                        flush=True,
                    )
        finally:
            session.close()
            simulator.close()

    results = {name: combine(runs) for name, runs in done.items()}
    rows = [
        [
            name,
            f"{r['send_rate_hz']:.0f}",
            f"{r['loss_percent']:.3f}",
            f"{r['latency_p50_ms']:.3f}",
            f"{r['latency_p99_ms']:.3f}",
            ", ".join(f"{k} {v:.1f}" for k, v in r["cpu_percent"].items()),
        ]
        for name, r in results.items()
    ]
    print()
    benchlib.print_table(
        rows, ["case", "sent /s", "loss %", "p50 ms", "p99 ms (worst round)", "CPU % of a core"]
    )
    every = results["every_record"]
    report = Report("netft_rdt", args.quick)
    report.figures = {
        "rate_hz": args.rate,
        "window_s": seconds,
        "rounds": rounds,
        "measured": "RDT datagram sendto in the simulator (CLOCK_REALTIME just before) → DDS "
        "reception of handle/wrench_raw in the bench process (rmw received_timestamp); the "
        "node in its own process",
        **results,
    }
    report.targets = [
        Target(
            "loss at 7 kHz, every record published",
            every["loss_percent"],
            0.1,
            "%",
            note=f"node counted {every['udp_lost_records_node']} UDP losses; decimated to 1 kHz "
            f"{results['decimated_1khz']['loss_percent']:.3f} %",
        ),
        Target(
            "latency p99, datagram → handle/wrench_raw",
            every["latency_p99_ms"],
            2.0,
            "ms",
            note=f"p50 {every['latency_p50_ms']:.3f} ms; decimated p99 "
            f"{results['decimated_1khz']['latency_p99_ms']:.3f} ms",
        ),
        Target(
            "netft_rdt_node CPU at 7 kHz, every record published",
            every["cpu_percent"]["netft_rdt_node"],
            50.0,
            "% of a core",
            note=f"decimated {results['decimated_1khz']['cpu_percent']['netft_rdt_node']:.1f} %; "
            "wrench_filter_node on 7 kHz "
            f"{results['with_filter']['cpu_percent']['wrench_filter_node']:.1f} %",
        ),
    ]
    print_targets(report.targets)
    report.write(benchlib.results_dir_from(args.results_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
