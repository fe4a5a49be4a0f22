"""End-to-end latency: a wrench on ``handle/wrench`` → the first ``joint_command`` that moves.

The controller node runs alone (``ltsc launch --only controller``, fresh ROS domain, naive
mode, no records), so this process is the only handle: a thread publishes WrenchStamped
at 1 kHz (like the sensor node, sleeping to absolute deadlines), zero most of the time.
A trial switches it to a push (5 N) and notes the time just before the first push message
is published; the latency is the time from there to the arrival, in this process, of the
first joint_command whose velocity (or position step) is not zero. Then the wrench goes
back to zero, the commands must come back to rest, and the next trial starts after a
random 20–60 ms, so trials fall at random phases of the 1 kHz control cycle.

Split, from the joint_command header stamp (the controller's clock at its cycle):
input = push published → controller cycle stamp (DDS in + waiting for the next cycle),
output = stamp → arrival here (step, publish, DDS out, this process's executor).

Target (issue 6): p99 ≤ 2 ms on one machine.

Usage: ``bench/latency.py [--quick] [--trials N]``.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import benchgraph
import benchlib
import numpy as np
from benchgraph import Child, RosSession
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
            if self._pending:
                msg.wrench.force.x = PUSH_N if self._push else 0.0
            msg.header.stamp = self._clock.now().to_msg()
            if self._pending:
                self._pending = False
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
    """joint_command arrivals: is the command moving, its header stamp, arrival time."""

    def __init__(self, node: Any, topic: str) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.lock = threading.Lock()
        self.changed = threading.Condition(self.lock)
        self.last_moving: bool | None = None
        self.events: list[tuple[int, int, bool]] = []  # (arrival ns, stamp ns, moving)
        self.count = 0
        self._previous: np.ndarray | None = None
        self.field = "unknown"
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.subscription = node.create_subscription(JointState, topic, self._on, qos)

    def _on(self, msg: Any) -> None:
        arrival = time.time_ns()
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if len(msg.velocity):
            self.field = "velocity"
            moving = bool(np.max(np.abs(np.asarray(msg.velocity))) > MOTION_EPS)
        else:
            self.field = "position step"
            position = np.asarray(msg.position)
            previous, self._previous = self._previous, position
            moving = previous is not None and bool(np.max(np.abs(position - previous)) > 1e-12)
        with self.changed:
            self.count += 1
            self.last_moving = moving
            self.events.append((arrival, stamp, moving))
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run (30 trials)")
    parser.add_argument("--trials", type=int, help="pushes (default 400, quick 30)")
    parser.add_argument("--domain-id", type=int, help="ROS domain (default: a random one)")
    parser.add_argument("--results-dir", help="where to write latency.json")
    args = parser.parse_args(argv)
    trials = args.trials or (30 if args.quick else 400)
    domain = benchgraph.choose_domain_id(args.domain_id)
    print(f"ROS_DOMAIN_ID={domain}, {trials} trials")

    latencies: list[int] = []
    inputs: list[int] = []
    outputs: list[int] = []
    lost = 0
    field = "unknown"
    with tempfile.TemporaryDirectory(prefix="ltsc_latency_") as tmp:
        session = RosSession("bench_latency", events_executor=True)
        watch = CommandWatch(session.node, f"/{NAMESPACE}/joint_command")
        handle = HandlePublisher(session.node, f"/{NAMESPACE}/handle/wrench")
        ltsc = benchgraph.VENV_BIN / "ltsc"
        argv_launch = [
            str(ltsc) if ltsc.exists() else "ltsc",
            "launch",
            "--only",
            "controller",
            "--namespace",
            NAMESPACE,
        ]
        launcher: Child = benchgraph.start(
            "ltsc_launch", argv_launch, Path(tmp), benchgraph.child_environment()
        )
        try:
            benchgraph.wait_for(
                lambda: watch.count > 0 or not launcher.alive(),
                START_TIMEOUT,
                "the first joint_command",
            )
            if not launcher.alive():
                raise RuntimeError(f"controller exited:\n{launcher.log_tail()}")
            benchgraph.wait_for(
                lambda: handle.publisher.get_subscription_count() > 0,
                START_TIMEOUT,
                "the controller's handle/wrench subscription",
            )
            if not watch.wait_rest(10.0):
                raise RuntimeError("joint_command never at rest with a zero wrench")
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
                back = watch.wait_state(False, handle.flip_ns, TRIAL_TIMEOUT)
                if back is None:
                    lost += 1
                watch.wait_rest(TRIAL_TIMEOUT)
                gap = rng.uniform(0.02, 0.06)  # random phase against the control cycle
                time.sleep(gap)
            field = watch.field
        finally:
            handle.close()
            benchgraph.stop(launcher)
            session.close()

    total = summary_us(latencies)
    split_in, split_out = summary_us(inputs), summary_us(outputs)
    print(f"detected by joint_command {field}; {len(latencies)} trials, {lost} lost")
    for name, s in (
        ("end to end", total),
        ("input (→ cycle stamp)", split_in),
        ("output (stamp → arrival)", split_out),
    ):
        print(
            f"  {name:26s} p50 {s['median'] / 1e3:.3f} ms  p99 {s['p99'] / 1e3:.3f} ms  "
            f"max {s['max'] / 1e3:.3f} ms"
        )

    report = Report("latency", args.quick)
    ms = {k: (v / 1e3 if isinstance(v, float) else v) for k, v in total.items()}
    report.figures = {
        "unit": "ms",
        "trials": trials,
        "lost": lost,
        "detected_by": field,
        "end_to_end_ms": ms,
        "input_ms": {k: (v / 1e3 if isinstance(v, float) else v) for k, v in split_in.items()},
        "output_ms": {k: (v / 1e3 if isinstance(v, float) else v) for k, v in split_out.items()},
        "measured_to": "callback arrival in the bench process (EventsExecutor): an upper bound",
    }
    report.targets = [
        Target(
            "wrench → joint_command latency p99",
            ms["p99"],
            2.0,
            "ms",
            note=f"p50 {ms['median']:.3f} ms, {lost} lost",
        )
    ]
    print_targets(report.targets)
    report.write(benchlib.results_dir_from(args.results_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
