"""End-to-end latency: a wrench on ``handle/wrench`` → the first ``joint_command`` that moves.

The controller node runs alone (``ltsc launch --only controller``, fresh ROS domain, naive
mode, no records), so this process is the only handle: a thread publishes WrenchStamped
at 1 kHz (like the sensor node, sleeping to absolute deadlines), zero most of the time.
A trial switches it to a push (5 N) and notes the time just before the first push message
is published; the latency is the time from there to the DDS reception, in this process
(rmw ``received_timestamp``, so this process's own scheduling does not count), of the
first joint_command whose velocity is not zero. Then the wrench goes
back to zero, the commands must come back to rest, and the next trial starts after a
random 20–60 ms, so trials fall at random phases of the 1 kHz control cycle.

Split, from the joint_command header stamp (the controller's clock at its cycle):
input = push published → controller cycle stamp (DDS in + waiting for the next cycle),
output = stamp → reception here (publish, DDS out).

Side by side in the same run, without control work (a SCHED_FIFO 1 kHz thread publishing
joint_command with velocity = 1e-3 · force x): ``baseline_publisher.py --mode echo_poll``,
the controller node's plumbing (the loop takes handle/wrench itself from a raw
subscription no executor spins), and ``--mode echo``, the former one (an EventsExecutor
for handle/wrench in the main thread). The three take turns: ``--rounds`` (4) rounds of
trials/rounds pushes each, a fresh process per round, so that a stall of the shared machine
does not land on one of them only; the samples are pooled, each round's p99 is reported.

Target (issue 6): p99 ≤ 2 ms on one machine.

Usage: ``bench/latency.py [--quick] [--trials N] [--rounds R]``.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import benchgraph
import benchlib
import numpy as np
from benchgraph import Child, PolledTopic, RosSession
from benchlib import Report, Target, print_targets, summary_us

NAMESPACE = "ltsc_bench_latency"
PUSH_N = 5.0  # N along x of the handle frame: 7 mm/s at c_p = 1.4 mm/(N·s)
MOTION_EPS = 1e-9  # rad/s: a command moves when any |q̇| exceeds this
START_TIMEOUT = 90.0
TRIAL_TIMEOUT = 2.0  # s without the expected command: the trial is counted as lost


class HandlePublisher:
    """WrenchStamped at 1 kHz from a thread sleeping to absolute deadlines; ``set_push``
    switches the value and returns (via ``flip_ns``) the time of its first publish."""

    def __init__(self, node: Any, topic: str) -> None:
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import QoSProfile

        self.publisher = node.create_publisher(WrenchStamped, topic, QoSProfile(depth=10))
        self.message = WrenchStamped()
        self.message.header.frame_id = "handle"
        self._clock = node.get_clock()
        self._push = False
        self._pending = False
        self.flip_ns = 0
        self.flipped = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="handle_1khz", daemon=True)
        self._thread.start()

    def set_push(self, push: bool) -> None:
        self.flipped.clear()
        self._push = push
        self._pending = True

    def _loop(self) -> None:
        period = 1_000_000
        deadline = time.perf_counter_ns()
        msg = self.message
        while not self._stop.is_set():
            # _pending read once: set_push() between two reads used to record a flip while
            # publishing the old value (a lost trial, or a too-short latency on the next).
            pending = self._pending
            if pending:
                self._pending = False
                msg.wrench.force.x = PUSH_N if self._push else 0.0
            msg.header.stamp = self._clock.now().to_msg()
            if pending:
                self.flip_ns = time.time_ns()
                self.publisher.publish(msg)
                self.flipped.set()
            else:
                self.publisher.publish(msg)
            deadline += period
            now = time.perf_counter_ns()
            if now - deadline > period:
                deadline = now
            if deadline > now:
                time.sleep((deadline - now) * 1e-9)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


class CommandWatch:
    """joint_command samples (polled raw subscription, see benchgraph.PolledTopic): is the
    command moving, its header stamp, and its DDS reception time in this process."""

    def __init__(self, node: Any, topic: str) -> None:
        from sensor_msgs.msg import JointState

        self.lock = threading.Lock()
        self.changed = threading.Condition(self.lock)
        self.last_moving: bool | None = None
        self.events: list[tuple[int, int, bool]] = []  # (received ns, stamp ns, moving)
        self.count = 0
        self.field = "velocity"
        self.topic = PolledTopic(node, JointState, topic, self._on, poll_s=0.0005)

    def _on(self, data: bytes, info: Mapping[str, Any]) -> None:
        received = int(info["received_timestamp"])
        stamp = benchgraph.header_stamp_ns(data)
        velocity = benchgraph.joint_state_velocity(data)
        moving = bool(velocity.size) and bool(np.max(np.abs(velocity)) > MOTION_EPS)
        with self.changed:
            self.count += 1
            self.last_moving = moving
            self.events.append((received, stamp, moving))
            if len(self.events) > 4000:
                del self.events[:2000]
            self.changed.notify_all()

    def wait_state(self, moving: bool, after_ns: int, timeout: float) -> tuple[int, int] | None:
        """The first (arrival, stamp) at or after ``after_ns`` with that motion state."""
        end = time.monotonic() + timeout
        with self.changed:
            while True:
                for arrival, stamp, state in self.events:
                    if arrival >= after_ns and state is moving:
                        return arrival, stamp
                remaining = end - time.monotonic()
                if remaining <= 0:
                    return None
                self.changed.wait(remaining)

    def wait_rest(self, timeout: float) -> bool:
        """Wait until the last command received is at rest."""
        end = time.monotonic() + timeout
        with self.changed:
            while self.last_moving is not False:
                remaining = end - time.monotonic()
                if remaining <= 0:
                    return False
                self.changed.wait(remaining)
            return True


def _ms(stats: dict[str, float]) -> dict[str, float]:
    return {k: (v / 1e3 if k != "n" else v) for k, v in stats.items()}


def run_trials(
    session: RosSession, name: str, argv: list[str], namespace: str, trials: int, log_dir: Path
) -> dict[str, Any]:
    """Start ``argv`` (a process serving ``namespace``), push ``trials`` times, stop it."""
    watch = CommandWatch(session.poll_node, f"{namespace}/joint_command")
    handle = HandlePublisher(session.node, f"{namespace}/handle/wrench")
    child: Child = benchgraph.start(name, argv, log_dir, benchgraph.child_environment())
    latencies: list[int] = []
    inputs: list[int] = []
    outputs: list[int] = []
    lost = 0
    try:
        benchgraph.wait_for(
            lambda: watch.count > 0 or not child.alive(), START_TIMEOUT, "the first joint_command"
        )
        if not child.alive():
            raise RuntimeError(f"{name} exited:\n{child.log_tail()}")
        benchgraph.wait_for(
            lambda: handle.publisher.get_subscription_count() > 0,
            START_TIMEOUT,
            f"the handle/wrench subscription of {name}",
        )
        if not watch.wait_rest(10.0):
            raise RuntimeError(f"{name}: joint_command never at rest with a zero wrench")
        rng = random.Random(6)
        for _ in range(trials):
            handle.set_push(True)
            handle.flipped.wait(1.0)
            flip = handle.flip_ns
            hit = watch.wait_state(True, flip, TRIAL_TIMEOUT)
            handle.set_push(False)
            handle.flipped.wait(1.0)
            if hit is None:
                lost += 1
            else:
                arrival, stamp = hit
                latencies.append(arrival - flip)
                inputs.append(stamp - flip)
                outputs.append(arrival - stamp)
            if watch.wait_state(False, handle.flip_ns, TRIAL_TIMEOUT) is None:
                lost += 1
            watch.wait_rest(TRIAL_TIMEOUT)
            time.sleep(rng.uniform(0.02, 0.06))  # a random phase against the 1 kHz cycle
    finally:
        handle.close()
        benchgraph.stop(child)
        watch.topic.close()
        session.node.destroy_publisher(handle.publisher)
    return {
        "trials": trials,
        "lost": lost,
        "detected_by": watch.field,
        "latencies": latencies,
        "inputs": inputs,
        "outputs": outputs,
    }


def combine(rounds: list[dict[str, Any]]) -> dict[str, Any]:
    """One process's rounds as one result: the samples pooled, each round's p99 kept."""
    latencies = [x for r in rounds for x in r["latencies"]]
    return {
        "trials": sum(r["trials"] for r in rounds),
        "rounds": len(rounds),
        "lost": sum(r["lost"] for r in rounds),
        "detected_by": rounds[0]["detected_by"],
        "end_to_end_ms": _ms(summary_us(latencies)),
        "input_ms": _ms(summary_us([x for r in rounds for x in r["inputs"]])),
        "output_ms": _ms(summary_us([x for r in rounds for x in r["outputs"]])),
        "end_to_end_p99_ms_per_round": [
            _ms(summary_us(r["latencies"]))["p99"] if r["latencies"] else None for r in rounds
        ],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run (30 trials)")
    parser.add_argument("--trials", type=int, help="pushes (default 400, quick 30)")
    parser.add_argument(
        "--rounds",
        type=int,
        help="the processes take turns, trials/rounds pushes each per round, so a noisy "
        "minute of the machine hits them alike (default 4, quick 1)",
    )
    parser.add_argument("--domain-id", type=int, help="ROS domain (default: a random one)")
    parser.add_argument("--results-dir", help="where to write latency.json")
    args = parser.parse_args(argv)
    trials = args.trials or (30 if args.quick else 400)
    rounds = max(1, args.rounds or (1 if args.quick else 4))
    per_round = [trials // rounds + (1 if i < trials % rounds else 0) for i in range(rounds)]
    domain = benchgraph.choose_domain_id(args.domain_id)
    print(f"ROS_DOMAIN_ID={domain}, {trials} trials per process in {rounds} interleaved rounds")
    sys.setswitchinterval(0.0002)  # this process: a publisher thread and an executor

    ltsc = benchgraph.VENV_BIN / "ltsc"
    echo_ns = f"/{NAMESPACE}_echo"
    poll_ns = f"/{NAMESPACE}_echo_poll"
    phases = {
        "baseline_echo_poll": (
            [
                sys.executable,
                str(benchlib.BENCH_DIR / "baseline_publisher.py"),
                "--mode",
                "echo_poll",
                "--fifo-priority",
                "10",
                "--switch-interval",
                "0.0002",
                "--ros-args",
                "-r",
                f"__ns:={poll_ns}",
            ],
            poll_ns,
        ),
        "baseline_echo": (
            [
                sys.executable,
                str(benchlib.BENCH_DIR / "baseline_publisher.py"),
                "--mode",
                "echo",
                "--fifo-priority",
                "10",
                "--switch-interval",
                "0.0002",
                "--ros-args",
                "-r",
                f"__ns:={echo_ns}",
            ],
            echo_ns,
        ),
        "controller": (
            [
                str(ltsc) if ltsc.exists() else "ltsc",
                "launch",
                "--only",
                "controller",
                "--namespace",
                NAMESPACE,
            ],
            f"/{NAMESPACE}",
        ),
    }
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="ltsc_latency_") as tmp:
        session = RosSession("bench_latency", events_executor=True)
        try:
            done: dict[str, list[dict[str, Any]]] = {name: [] for name in phases}
            for count in per_round:
                for name, (command, namespace) in phases.items():
                    done[name].append(
                        run_trials(session, name, command, namespace, count, Path(tmp))
                    )
            results = {name: combine(r) for name, r in done.items()}
        finally:
            session.close()

    for name, result in results.items():
        print(
            f"{name}: detected by joint_command {result['detected_by']}; "
            f"{trials} trials, {result['lost']} lost; p99 per round (ms): "
            + ", ".join(f"{v:.2f}" for v in result["end_to_end_p99_ms_per_round"] if v is not None)
        )
        for part, key in (
            ("end to end", "end_to_end_ms"),
            ("input (→ cycle stamp)", "input_ms"),
            ("output (stamp → arrival)", "output_ms"),
        ):
            s = result[key]
            print(
                f"  {part:26s} p50 {s['median']:.3f} ms  p90 {s['p90']:.3f} ms  "
                f"p99 {s['p99']:.3f} ms  "
                f"max {s['max']:.3f} ms"
            )

    controller = results["controller"]["end_to_end_ms"]
    echo = results["baseline_echo"]["end_to_end_ms"]
    poll = results["baseline_echo_poll"]["end_to_end_ms"]
    report = Report("latency", args.quick)
    report.figures = {
        "unit": "ms",
        "measured_to": "DDS reception of the joint_command in the bench process (rmw "
        "received_timestamp), from the time just before the push was published",
        "baseline": "baseline_publisher.py, velocity = 1e-3 · force x, no control work: "
        "--mode echo_poll, the controller's threads and QoS (the loop takes the wrench itself, "
        "no executor for the input); --mode echo, the former plumbing (an EventsExecutor "
        "callback for the input)",
        **results,
    }
    report.targets = [
        Target(
            "wrench → joint_command latency p99",
            controller["p99"],
            2.0,
            "ms",
            note=f"p50 {controller['median']:.3f} ms; echo_poll baseline (the same plumbing) "
            f"p50 {poll['median']:.3f} / p99 {poll['p99']:.3f} ms; echo (executor input) "
            f"{echo['median']:.3f} / {echo['p99']:.3f} ms",
        )
    ]
    print_targets(report.targets)
    report.write(benchlib.results_dir_from(args.results_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
