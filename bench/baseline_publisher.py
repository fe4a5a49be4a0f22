"""Baseline of the loop-timing benchmark: an rclpy process that only publishes JointState.

Two ways, as the controller could do it:

- ``--mode thread``: a dedicated thread sleeping to absolute deadlines (perf_counter_ns,
  period 1 ms; a late cycle keeps the schedule, a lag over ``--max-lag`` periods restarts
  it), optionally SCHED_FIFO and a shorter GIL switch interval; the main thread only waits
  for the stop signal. This mirrors the controller node's loop without its work.
- ``--mode timer``: an rclpy timer at 1 ms on a SingleThreadedExecutor (for reference).
- ``--mode echo``: the latency baseline: the thread loop publishes ``joint_command`` with
  velocity = 1e-3 · the latest ``handle/wrench`` force x, received by an EventsExecutor
  in the main thread (as the controller node did until it took its input itself), so it
  has that plumbing without the control work.
- ``--mode echo_poll``: the same, but the loop thread takes the latest ``handle/wrench``
  itself each cycle (a raw subscription on a node no executor spins), so no executor
  thread wakes for the 1 kHz input: the controller node's plumbing now
  (``ltsc_control/nodes/wrench_input.py``) without its control work.

Each cycle stamps ``header.stamp`` with the node clock and publishes a 7-joint JointState
on ``joint_states`` (relative name: namespace with ``--ros-args -r __ns:=/x``). The loop's
own periods are written as JSON to ``--stats-out`` on SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import sys
import threading
import time
from types import FrameType
from typing import Any

import numpy as np

JOINT_NAMES = [f"iiwa_joint_{i}" for i in range(1, 8)]


def _set_fifo(priority: int) -> str:
    if priority <= 0:
        return "SCHED_OTHER"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return f"SCHED_OTHER (SCHED_FIFO refused: {exc})"
    return f"SCHED_FIFO {priority}"


def wrench_force_x(cdr: bytes) -> float:
    """``wrench.force.x`` of a serialised geometry_msgs/WrenchStamped (little-endian CDR)."""
    (length,) = struct.unpack_from("<I", cdr, 12)  # header.frame_id, after the stamp
    offset = (12 + length + 7) & ~7  # relative to the end of the 4-byte encapsulation
    (force_x,) = struct.unpack_from("<d", cdr, 4 + offset)
    return float(force_x)


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    args_in = sys.argv if argv is None else argv
    non_ros = rclpy.utilities.remove_ros_args(args_in)[1:]
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--mode", choices=("thread", "timer", "echo", "echo_poll"), default="thread"
    )
    parser.add_argument("--rate", type=float, default=1000.0, help="Hz")
    parser.add_argument("--qos-depth", type=int, default=10)
    parser.add_argument("--fifo-priority", type=int, default=0, help="0: SCHED_OTHER")
    parser.add_argument("--switch-interval", type=float, default=0.0, help="sys.setswitchinterval")
    parser.add_argument("--max-lag", type=int, default=20, help="periods behind before a restart")
    parser.add_argument("--stats-out", help="JSON file for the loop's own periods")
    args = parser.parse_args(non_ros)

    if args.switch_interval > 0:
        sys.setswitchinterval(args.switch_interval)
    rclpy.init(args=args_in)
    node = rclpy.create_node("baseline_publisher")
    echo = args.mode in ("echo", "echo_poll")
    topic = "joint_command" if echo else "joint_states"
    publisher = node.create_publisher(JointState, topic, QoSProfile(depth=args.qos_depth))
    message = JointState()
    message.name = JOINT_NAMES
    message.position = [0.0] * 7
    message.velocity = [0.0] * 7
    clock = node.get_clock()
    period_ns = round(1e9 / args.rate)
    cycle_starts: list[int] = []
    stop = threading.Event()
    scheduling = "SCHED_OTHER"

    latest_force = [0.0]
    if args.mode == "echo":  # the controller's former plumbing (an executor), no control
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import qos_profile_sensor_data

        def on_wrench(msg: Any) -> None:
            latest_force[0] = msg.wrench.force.x

        node.create_subscription(WrenchStamped, "handle/wrench", on_wrench, qos_profile_sensor_data)
    take: Any = None
    if args.mode == "echo_poll":  # the loop takes the latest wrench itself: no executor
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import qos_profile_sensor_data

        input_node = rclpy.create_node("baseline_input")  # never spun by an executor
        input_sub = input_node.create_subscription(
            WrenchStamped, "handle/wrench", lambda _m: None, qos_profile_sensor_data, raw=True
        )

        def take() -> None:
            handle = input_sub.handle
            while True:
                with handle:
                    taken = handle.take_message(WrenchStamped, True)
                if taken is None:
                    return
                latest_force[0] = wrench_force_x(taken[0])

    def cycle() -> None:
        cycle_starts.append(time.perf_counter_ns())
        if take is not None:
            take()
        if echo:
            message.velocity = [1e-3 * latest_force[0]] + [0.0] * 6
        message.header.stamp = clock.now().to_msg()
        publisher.publish(message)

    def loop() -> None:
        # The controller node's policy (ltsc_control.nodes.loop_timing.DeadlineClock):
        # deadlines t0 + k·period; a late cycle keeps the schedule (caught up), and only
        # a lag of more than max_lag periods restarts it from now.
        nonlocal scheduling
        scheduling = _set_fifo(args.fifo_priority)
        deadline = time.perf_counter_ns() + period_ns
        while not stop.is_set():
            remaining = deadline - time.perf_counter_ns()
            if remaining > 0:
                time.sleep(remaining * 1e-9)
            now = time.perf_counter_ns()
            deadline += period_ns
            if now - deadline > args.max_lag * period_ns:
                deadline = now + period_ns
            cycle()

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        if args.mode == "thread":
            worker = threading.Thread(target=loop, name="publish_loop", daemon=True)
            worker.start()
            while not stop.wait(0.2):  # nothing to spin: the process only publishes
                pass
            worker.join(timeout=2.0)
        elif args.mode == "echo_poll":
            worker = threading.Thread(target=loop, name="publish_loop", daemon=True)
            worker.start()
            while not stop.wait(0.2):  # nothing to spin: the loop takes its input
                pass
            worker.join(timeout=2.0)
        elif args.mode == "echo":  # as the controller node: EventsExecutor.spin_once loop
            from rclpy.experimental import EventsExecutor

            worker = threading.Thread(target=loop, name="publish_loop", daemon=True)
            worker.start()
            events: Any = EventsExecutor()
            events.add_node(node)
            while not stop.is_set():
                events.spin_once(timeout_sec=0.1)
            worker.join(timeout=2.0)
        else:
            node.create_timer(1.0 / args.rate, cycle)
            executor: Any = SingleThreadedExecutor()
            executor.add_node(node)
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if args.stats_out:
            starts = np.asarray(cycle_starts, dtype=np.int64)
            periods_ms = (np.diff(starts) / 1e6).tolist() if starts.size > 1 else []
            with open(args.stats_out, "w", encoding="utf-8") as out:
                json.dump(
                    {"mode": args.mode, "scheduling": scheduling, "periods_ms": periods_ms}, out
                )
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
