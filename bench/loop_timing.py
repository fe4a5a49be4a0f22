"""Loop timing: the running controller node inside the full graph, against a baseline.

Phases, one after the other in the same run (fresh ROS domain, discovery on this host):

1. baseline, first half: ``baseline_publisher.py --mode thread`` (an rclpy process doing
   nothing but one JointState publish per millisecond from a dedicated thread sleeping to
   absolute deadlines: the controller's threading approach without its work);
2. the full graph, ``ltsc launch`` (ftsensor_sim, controller, state, gui_bridge; GUI on a
   free port) with the scripted operator of ``paper_demo.yaml`` as the handle input (naive
   push, null space, record, learned: every law runs), ``--duration`` seconds after a
   warm-up of 2000 controller cycles;
3. baseline, second half (so the baseline brackets the graph run in time);
4. decomposition: the same loop as ``--mode echo`` with the handle simulator streaming
   handle/wrench into it at 1 kHz (received by an EventsExecutor in the main thread, as
   the controller did before it took its input itself); and ``--mode echo_poll``, where
   the loop takes the wrench itself (no executor wakes up for it), as the controller node
   does now: its plumbing without its control work;
5. reference: the same publisher with an rclpy timer at 1 ms (SingleThreadedExecutor).

Measured in this process for every phase, from ``joint_states`` (a reliable raw
subscription drained by a polling thread, no executor): the period between consecutive
``header.stamp`` values (set by the publishing loop: this is what the README quotes for
p99.9, max and the histogram) and between the DDS reception times (adds the transport;
the rmw's ``received_timestamp``, so this process's own scheduling does not count); the
publisher's sequence numbers show any sample not received. For the controller, also
its own figures from ``status`` (ltsc_msgs/ControllerStatus: loop_rate_hz, period_p50/p99/
max_ms over its statistics window, overruns since start, cycles) and the CPU of every node
from /proc/<pid>/stat.

Targets (issue 6): rate within 0.1 % of 1 kHz; period p99 ≤ 1.2 × the baseline's p99; no
period over 3 ms.

Usage: ``bench/loop_timing.py [--quick] [--duration S]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import benchgraph
import benchlib
import numpy as np
from benchgraph import Child, CpuMeter, RosSession, StampRecorder
from benchlib import Report, Target, print_table, print_targets
from ltsc_control.cli.launch import graph
from ltsc_control.resources import resource_path

NAMESPACE = "ltsc_bench"
START_TIMEOUT = 90.0  # s: first start of four interpreters on a busy 2-core machine
WARM_UP_CYCLES = 2000
#: The controller node's defaults (controller.yaml): SCHED_FIFO 10 for the loop thread,
#: GIL switch interval 0.2 ms, catch-up after up to 20 late periods.
BASELINE_LIKE_CONTROLLER = (
    "--fifo-priority",
    "10",
    "--switch-interval",
    "0.0002",
    "--max-lag",
    "20",
)


def _params_file(directory: Path) -> Path:
    """Extra parameters for the graph: the GUI on a free port (other runs may hold 8080)."""
    path = directory / "bench_params.yaml"
    path.write_text("/**/gui_bridge:\n  ros__parameters:\n    gui_port: 0\n")
    return path


class StatusLog:
    """Every ControllerStatus received while enabled (a few fields, with arrival time)."""

    def __init__(self, node: Any, topic: str) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from ltsc_msgs.msg import ControllerStatus

        self.rows: list[dict[str, float]] = []
        self.enabled = False
        self.received_any = False
        self.cycles = 0
        qos = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.subscription = node.create_subscription(ControllerStatus, topic, self._on, qos)

    def _on(self, msg: Any) -> None:
        self.received_any = True
        self.cycles = int(msg.cycles)
        if not self.enabled:
            return
        self.rows.append(
            {
                "t": time.time(),
                "stamp": msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                "cycles": float(msg.cycles),
                "loop_rate_hz": msg.loop_rate_hz,
                "period_p50_ms": msg.period_p50_ms,
                "period_p99_ms": msg.period_p99_ms,
                "period_max_ms": msg.period_max_ms,
                "overruns": float(msg.overruns),
                "mode": float(msg.mode),
                "input_stale": float(msg.input_stale),
            }
        )

    def summary(self) -> dict[str, Any]:
        if len(self.rows) < 2:
            return {"n": len(self.rows)}
        first, last = self.rows[0], self.rows[-1]
        span = last["stamp"] - first["stamp"]
        cycles = last["cycles"] - first["cycles"]
        return {
            "n": len(self.rows),
            "span_s": span,
            "cycles": cycles,
            "rate_from_cycles_hz": cycles / span if span > 0 else float("nan"),
            "loop_rate_hz_last": last["loop_rate_hz"],
            "loop_rate_hz_min": min(r["loop_rate_hz"] for r in self.rows),
            "period_p50_ms_median": float(np.median([r["period_p50_ms"] for r in self.rows])),
            "period_p99_ms_median": float(np.median([r["period_p99_ms"] for r in self.rows])),
            "period_p99_ms_max": max(r["period_p99_ms"] for r in self.rows),
            "period_max_ms_max": max(r["period_max_ms"] for r in self.rows),
            "overruns_during_run": last["overruns"] - first["overruns"],
            "overruns_since_start": last["overruns"],
            "input_stale_fraction": float(np.mean([r["input_stale"] for r in self.rows])),
        }


def measure(
    recorder: StampRecorder, seconds: float, cpu: CpuMeter, children: list[Child]
) -> tuple[dict[str, Any], dict[str, float]]:
    """Record ``seconds`` of joint_states (the recorder must already receive)."""
    recorder.reset()
    recorder.enabled = True
    cpu.begin()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for child in children:
            if not child.alive():
                raise RuntimeError(
                    f"{child.name} exited with {child.process.returncode}:\n{child.log_tail()}"
                )
        time.sleep(min(0.25, max(0.0, end - time.monotonic())))
    recorder.enabled = False
    load = cpu.end()
    arrays = recorder.arrays()
    figures = {
        "header_stamp": benchgraph.period_figures(arrays["stamp"]),
        "arrival": benchgraph.period_figures(arrays["received"]),
        "messages": int(arrays["stamp"].size),
        "missed_by_recorder": recorder.missed(),
        "overflow": recorder.overflow,
        "dds_latency_ms": {
            "p50": float(np.percentile((arrays["received"] - arrays["source"]) / 1e6, 50))
            if arrays["stamp"].size
            else float("nan"),
            "p99": float(np.percentile((arrays["received"] - arrays["source"]) / 1e6, 99))
            if arrays["stamp"].size
            else float("nan"),
        },
    }
    return figures, load


def run_baseline(
    session: RosSession, mode: str, seconds: float, log_dir: Path, tag: str
) -> dict[str, Any]:
    """One baseline phase. ``echo``: with the handle simulator (``ltsc launch --only
    ftsensor_sim``) streaming handle/wrench at 1 kHz into it, recorded on joint_command."""
    from sensor_msgs.msg import JointState

    stats_path = log_dir / f"baseline_{tag}.json"
    namespace = f"/{NAMESPACE}_{tag}"
    topic = "joint_command" if mode.startswith("echo") else "joint_states"
    recorder = StampRecorder(
        session.poll_node,
        JointState,
        f"{namespace}/{topic}",
        int(seconds * 1100) + 1000,
    )
    child = benchgraph.start(
        f"baseline_{tag}",
        [
            sys.executable,
            str(benchlib.BENCH_DIR / "baseline_publisher.py"),
            "--mode",
            mode,
            *BASELINE_LIKE_CONTROLLER,
            "--stats-out",
            str(stats_path),
            "--ros-args",
            "-r",
            f"__ns:={namespace}",
        ],
        log_dir,
        benchgraph.child_environment(),
    )
    sensor: Child | None = None
    try:
        if not recorder.first.wait(START_TIMEOUT):
            raise RuntimeError(f"baseline {tag}: no {topic}:\n{child.log_tail()}")
        if mode.startswith("echo"):
            sensor = start_sensor(session, namespace, log_dir)
        children = [child] if sensor is None else [child, sensor]
        figures, load = measure(recorder, seconds, CpuMeter({"baseline": child.pid}), children)
    finally:
        benchgraph.stop(child)
        if sensor is not None:
            benchgraph.stop(sensor)
        recorder.close()
    own: dict[str, Any] = {}
    if stats_path.exists():
        data = json.loads(stats_path.read_text())
        own_periods = np.asarray(data["periods_ms"])
        own = {"scheduling": data["scheduling"]}
        if own_periods.size:
            own.update(
                rate_hz=1e3 * own_periods.size / float(own_periods.sum()),
                period_p50_ms=float(np.median(own_periods)),
                period_p99_ms=float(np.percentile(own_periods, 99)),
                period_max_ms=float(own_periods.max()),
            )
    figures["cpu_percent"] = load["baseline"]
    figures["own_loop"] = own
    return figures


def start_sensor(session: RosSession, namespace: str, log_dir: Path) -> Child:
    """``ltsc launch --only ftsensor_sim`` in ``namespace``; returns once the echo baseline
    there publishes a joint_command moved by it (sensor noise is never exactly zero)."""
    from sensor_msgs.msg import JointState

    moved = threading.Event()

    def on_command(data: bytes, _info: Any) -> None:
        if np.any(benchgraph.joint_state_velocity(data) != 0.0):
            moved.set()

    watch = benchgraph.PolledTopic(
        session.poll_node, JointState, f"{namespace}/joint_command", on_command
    )
    ltsc = benchgraph.VENV_BIN / "ltsc"
    argv = [
        str(ltsc) if ltsc.exists() else "ltsc",
        "launch",
        "--only",
        "ftsensor_sim",
        "--namespace",
        namespace.strip("/"),
    ]
    sensor = benchgraph.start(
        f"sensor_{namespace.strip('/')}", argv, log_dir, benchgraph.child_environment()
    )
    try:
        if not moved.wait(START_TIMEOUT):
            raise RuntimeError(f"echo baseline never moved by the sensor:\n{sensor.log_tail()}")
    finally:
        watch.close()
    return sensor


def graph_pids(launcher: Child) -> dict[str, int]:
    """Node name → pid of the children of ``ltsc launch`` (their cmdline names the node)."""
    executables = {
        "ftsensor_sim_node": "ftsensor_sim",
        "controller_node": "controller",
        "state_node": "state",
        "gui_bridge_node": "gui_bridge",
    }
    pids: dict[str, int] = {}
    for pid in benchgraph.children_pids(launcher.pid):
        args = benchgraph.cmdline(pid)
        for executable, name in executables.items():
            if executable in args or any(a.endswith("/" + executable) for a in args):
                pids[name] = pid
    return pids


def run_graph(
    session: RosSession, seconds: float, log_dir: Path, spy_seconds: float
) -> dict[str, Any]:
    from sensor_msgs.msg import JointState

    recorder = StampRecorder(
        session.poll_node,
        JointState,
        f"/{NAMESPACE}/joint_states",
        int(seconds * 1100) + 1000,
    )
    status = StatusLog(session.node, f"/{NAMESPACE}/status")
    ltsc = benchgraph.VENV_BIN / "ltsc"
    argv = [
        str(ltsc) if ltsc.exists() else "ltsc",
        "launch",
        "--namespace",
        NAMESPACE,
        "--params",
        str(_params_file(log_dir)),
        "--input-source",
        "profile",
        "--profile",
        str(resource_path("ltsc_ftsensor_sim", "config/profiles/paper_demo.yaml")),
    ]
    launcher = benchgraph.start("ltsc_launch", argv, log_dir, benchgraph.child_environment())
    try:
        if not recorder.first.wait(START_TIMEOUT):
            raise RuntimeError(f"graph: no joint_states:\n{launcher.log_tail()}")
        # Warm-up: two statistics windows (2 × 1 s) after start, so the controller's own
        # figures no longer cover its start-up.
        benchgraph.wait_for(
            lambda: status.cycles >= WARM_UP_CYCLES, START_TIMEOUT, "2000 controller cycles"
        )
        pids = graph_pids(launcher)
        missing = [n.name for n in graph() if n.name not in pids]
        pids["bench (this process)"] = os.getpid()
        status.enabled = True
        threads = benchgraph.ThreadCpuMeter(pids.get("controller", 0))
        threads.begin()
        figures, load = measure(recorder, seconds, CpuMeter(pids), [launcher])
        status.enabled = False
        controller_threads = threads.end()
        # After the measured window (py-spy's sampling costs CPU): where the controller's
        # threads spend their time.
        spy: dict[str, Any] = {}
        if spy_seconds > 0 and "controller" in pids:
            spy = benchgraph.py_spy_profile(pids["controller"], spy_seconds, log_dir)
    finally:
        code = benchgraph.stop(launcher, timeout=20.0)
        recorder.close()
        session.node.destroy_subscription(status.subscription)
    figures["status"] = status.summary()
    figures["py_spy_controller"] = spy
    names = {}  # tid → Python thread name, from py-spy's "thread (tid): name" keys
    for key in spy.get("threads", {}):
        tid, _, name = key.removeprefix("thread (").partition("): ")
        names[tid] = name
    figures["controller_threads_cpu_percent"] = {
        f"{tid} {names.get(str(tid), info['comm'])}": round(info["cpu_percent"], 2)
        for tid, info in sorted(controller_threads.items(), key=lambda kv: -kv[1]["cpu_percent"])
        if info["cpu_percent"] > 0.05
    }
    figures["cpu_percent"] = load
    figures["nodes_not_found"] = missing
    figures["launcher_exit_code"] = code
    return figures


def merge_baselines(a: dict[str, Any], b: dict[str, Any]) -> dict[str, float]:
    """Conservative baseline figures from the two halves (period p99: the larger)."""
    ha, hb = a["header_stamp"], b["header_stamp"]
    return {
        "rate_hz": (ha["rate_hz"] + hb["rate_hz"]) / 2.0,
        "period_p50_ms": max(ha["period_p50_ms"], hb["period_p50_ms"]),
        "period_p99_ms": max(ha["period_p99_ms"], hb["period_p99_ms"]),
        "period_p999_ms": max(ha["period_p999_ms"], hb["period_p999_ms"]),
        "period_max_ms": max(ha["period_max_ms"], hb["period_max_ms"]),
        "overruns_gt_1_5ms": ha["overruns_gt_1_5ms"] + hb["overruns_gt_1_5ms"],
        "periods_gt_3ms": ha["periods_gt_3ms"] + hb["periods_gt_3ms"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run (5 s phases)")
    parser.add_argument("--duration", type=float, help="graph phase, s (default 60, quick 5)")
    parser.add_argument("--domain-id", type=int, help="ROS domain (default: a random one)")
    parser.add_argument(
        "--py-spy",
        type=float,
        metavar="S",
        help="py-spy the controller for S s after the measured window (default 10, quick 0)",
    )
    parser.add_argument("--results-dir", help="where to write loop_timing.json")
    args = parser.parse_args(argv)
    seconds = args.duration or (5.0 if args.quick else 60.0)
    spy_seconds = args.py_spy if args.py_spy is not None else (0.0 if args.quick else 10.0)
    domain = benchgraph.choose_domain_id(args.domain_id)
    print(f"ROS_DOMAIN_ID={domain}, graph phase {seconds:g} s, baseline 2 × {seconds / 2:g} s")

    report = Report("loop_timing", args.quick)
    with tempfile.TemporaryDirectory(prefix="ltsc_loop_timing_") as tmp:
        log_dir = Path(tmp)
        session = RosSession("bench_loop_timing", events_executor=True)
        try:
            base_a = run_baseline(session, "thread", seconds / 2, log_dir, "thread_a")
            print("baseline (thread), first half done")
            try:
                graph = run_graph(session, seconds, log_dir, spy_seconds)
            except (RuntimeError, TimeoutError) as exc:
                graph = {"error": str(exc)}
                print(f"graph phase failed: {exc}")
            print("graph done")
            base_b = run_baseline(session, "thread", seconds / 2, log_dir, "thread_b")
            echo = run_baseline(session, "echo", seconds / 2, log_dir, "echo")
            echo_poll = run_baseline(session, "echo_poll", seconds / 2, log_dir, "echo_poll")
            timer = run_baseline(session, "timer", seconds / 3, log_dir, "timer")
        finally:
            session.close()

    baseline = merge_baselines(base_a, base_b)
    rows = []
    for name, fig in (
        ("baseline thread (1st half)", base_a),
        ("controller in full graph", graph),
        ("baseline thread (2nd half)", base_b),
        ("echo + 1 kHz handle input", echo),
        ("echo_poll + 1 kHz input", echo_poll),
        ("baseline rclpy timer 1 ms", timer),
    ):
        h = fig.get("header_stamp", {})
        cpu = fig.get("cpu_percent")
        cpu_text = cpu.get("controller", float("nan")) if isinstance(cpu, dict) else cpu
        rows.append(
            [
                name,
                h.get("rate_hz", float("nan")),
                h.get("period_p50_ms", float("nan")),
                h.get("period_p99_ms", float("nan")),
                h.get("period_p999_ms", float("nan")),
                h.get("period_max_ms", float("nan")),
                h.get("overruns_gt_1_5ms", -1),
                h.get("periods_gt_3ms", -1),
                cpu_text,
            ]
        )
    print("periods from joint_states header stamps (ms):")
    print_table(
        rows, ["publisher", "rate Hz", "p50", "p99", "p99.9", "max", ">1.5 ms", ">3 ms", "CPU %"]
    )
    if "cpu_percent" in graph:
        print(
            "CPU per node (% of one core): "
            + ", ".join(f"{k}: {v:.1f}" for k, v in graph["cpu_percent"].items())
        )
    if "status" in graph:
        print(f"controller's own status: {graph['status']}")
    if "controller_threads_cpu_percent" in graph:
        print(
            "controller threads, CPU % of one core (/proc): "
            + ", ".join(f"{k}: {v:.1f}" for k, v in graph["controller_threads_cpu_percent"].items())
        )
    for thread, info in graph.get("py_spy_controller", {}).get("threads", {}).items():
        top = list(info["inclusive_percent"].items())[:16]
        print(
            f"py-spy --gil controller {thread}: holds the GIL "
            f"{info['gil_held_percent_of_wall']:.1f} % of wall; inclusive: "
            + ", ".join(f"{k} {v:.1f}" for k, v in top)
        )

    report.figures = {
        "seconds": seconds,
        "domain_id": domain,
        "quoted": "periods between consecutive joint_states header stamps, measured in the "
        "bench process (p99.9, max, histogram); arrival periods and the controller's own "
        "status figures alongside",
        "baseline_thread_first_half": base_a,
        "baseline_thread_second_half": base_b,
        "baseline_thread": baseline,
        "baseline_echo_with_sensor_input": echo,
        "baseline_echo_poll_with_sensor_input": echo_poll,
        "baseline_timer": timer,
        "controller_graph": graph,
    }
    h = graph.get("header_stamp", {})
    nan = float("nan")
    # Rate: the controller's own cycle count over its status stamps (exact, and immune to
    # a sample this process might miss); the header-stamp rate is printed alongside.
    rate = graph.get("status", {}).get("rate_from_cycles_hz", nan)
    p99 = h.get("period_p99_ms", nan)
    report.targets = [
        Target(
            "controller rate error vs 1 kHz",
            abs(rate - 1000.0) / 10.0,
            0.1,
            "%",
            note=f"{rate:.3f} Hz from status cycles; "
            f"{h.get('rate_hz', nan):.3f} Hz from joint_states stamps",
        ),
        Target(
            "controller period p99 / baseline p99",
            p99 / baseline["period_p99_ms"],
            1.2,
            "×",
            note=f"{p99:.3f} ms vs {baseline['period_p99_ms']:.3f} ms",
        ),
        Target(
            "controller periods over 3 ms",
            float(h.get("periods_gt_3ms", nan)),
            0.0,
            "",
            note=f"max {h.get('period_max_ms', nan):.2f} ms",
        ),
    ]
    print_targets(report.targets)
    report.write(benchlib.results_dir_from(args.results_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
