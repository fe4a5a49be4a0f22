"""wrench_filter_node: any raw WrenchStamped stream → the paper's 100 ms moving median.

Interface (names relative; remap the input to another driver's stream, e.g.
``-r handle/wrench_raw:=/netft/wrench`` for ros-netft):

- subscribes ``handle/wrench_raw`` (geometry_msgs/WrenchStamped, N and N·m): best effort,
  keep last ``input_depth`` (matches best-effort and reliable publishers), taken by the
  filter thread itself (a raw subscription no executor spins, as the controller takes
  ``handle/wrench``), all pending samples every ``poll_period``, each with its DDS
  reception time: staleness is judged by arrival, so samples that queued while the thread
  was late are not mistaken for a silent input.
- publishes ``handle/wrench`` (WrenchStamped; ``qos_profile_sensor_data``, as the
  controller subscribes): after every ``output_decimation``-th accepted sample, the moving
  median over ``window_duration`` minus the tare bias (``WrenchFilter``). Stamp: the stamp
  of the newest input sample in the window (the one just taken), unchanged; frame_id: the
  input sample's, or ``frame_id`` if set. Nothing is published while the input is stale.
- serves ``handle/tare`` (std_srvs/Trigger): bias ← the current median of the full
  window, so the output is zero from the next sample on; refused (success = false, with
  the reason) while the input is stale or the window is not full.
- publishes ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, reliable, keep last 10) at
  ``status_rate`` and at once when the input goes stale or comes back: one status
  ``<node>: wrench filter``, level OK, WARN (non-finite or malformed samples rejected in
  the last period, or the measured input rate off ``input_rate_hz`` by more than
  ``rate_tolerance``) or STALE (no finite input for ``stale_timeout``), with the counters.
  The log says the same, rate-limited (at most one line a second per kind).

Threads: the **filter thread** (SCHED_FIFO ``realtime_priority`` if allowed) sleeps to
absolute deadlines every ``poll_period``, takes, filters and publishes; the **executor**
(main thread) runs the tare service and the diagnostics timer. The stage is shared under
a lock. Ctrl-C / SIGTERM stop both; exit status 0, 2 for a start-up error, 1 if the filter
thread failed.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from ltsc_control.conversions import MalformedMessageError
from ltsc_control.nodes.base import DataclassParameters, LtscNode, run_node
from ltsc_control.nodes.description import NodeDescription, parameter_names
from ltsc_control.nodes.loop_timing import DeadlineClock, request_realtime
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import Trigger

from ltsc_ftsensor_sim.conversions import (
    DIAGNOSTICS_QOS,
    DIAGNOSTICS_TOPIC,
    OK,
    STALE,
    WARN,
    ReusedWrench,
    diagnostic_array,
    diagnostic_status,
    wrench_stamped_from_cdr,
)
from ltsc_ftsensor_sim.raw_input import TimedWrenchSubscription
from ltsc_ftsensor_sim.sensor.median_filter import MedianFilterParams
from ltsc_ftsensor_sim.sensor.wrench_filter import TareError, WrenchFilter, WrenchFilterParams
from ltsc_ftsensor_sim.wrench_filter_params import WrenchFilterNodeParams

_PARAMETER_CLASSES = (WrenchFilterNodeParams, WrenchFilterParams, MedianFilterParams)
DESCRIPTION = NodeDescription(
    name="wrench_filter",
    package="ltsc_ftsensor_sim",
    executable="wrench_filter_node",
    parameter_classes=_PARAMETER_CLASSES,
    read_only=parameter_names(*_PARAMETER_CLASSES),  # all: read once at start-up
)
INPUT_TOPIC, OUTPUT_TOPIC, TARE_SERVICE = "handle/wrench_raw", "handle/wrench", "handle/tare"
OUTPUT_QOS = qos_profile_sensor_data  # as the controller subscribes, as the simulator publishes
GIL_SWITCH_INTERVAL = 2e-4  # s: the filter thread gets the GIL back within 0.2 ms, not 5 ms
LOG_INTERVAL = 1.0  # s: at most one log line of a kind per second
RATE_LOG_INTERVAL = 10.0  # s: the input-rate warning repeats at most this often
RATE_WINDOW_NS = 1_000_000_000  # the input rate is measured over at least 1 s


class WrenchFilterNode(LtscNode):
    """The filter stage between a raw wrench stream and the controller (module docstring)."""

    DESCRIPTION = DESCRIPTION

    def __init__(self) -> None:
        super().__init__(DESCRIPTION.name)
        self._settings = DataclassParameters.of(self, DESCRIPTION)
        self._params = self._settings.get(WrenchFilterNodeParams)
        self._stage = WrenchFilter(
            self._settings.get(WrenchFilterParams), self._settings.get(MedianFilterParams)
        )
        self._lock = threading.Lock()  # the stage: filter thread and tare service
        input_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self._params.input_depth,
            reliability=ReliabilityPolicy.BEST_EFFORT,
        )
        self._input = TimedWrenchSubscription(self, INPUT_TOPIC, input_qos)
        self._publisher = self.create_publisher(WrenchStamped, OUTPUT_TOPIC, OUTPUT_QOS)
        self._output_topic = self.resolve_topic_name(OUTPUT_TOPIC)
        self._diagnostics = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS
        )
        self._diagnostics_lock = threading.Lock()
        self.create_service(Trigger, TARE_SERVICE, self._on_tare)
        self.create_timer(1.0 / self._params.status_rate, self._on_status_timer)

        self.malformed = 0
        self.published = 0
        self._last_error = ""
        self._stale_reported = True  # what the log and diagnostics last said
        # Input rate over windows of >= RATE_WINDOW_NS: (start ns, received, stale episodes).
        self._rate_window = (time.monotonic_ns(), 0, 0)
        self._measured_rate = 0.0
        self._rate_off = False
        self._reported = (0, 0)  # rejected, malformed at the last diagnostics
        self._last_report_ns = time.monotonic_ns()
        self._stop = threading.Event()
        self._failure: BaseException | None = None
        self._thread = threading.Thread(target=self._filter_loop, name="wrench-filter")
        stage = self._stage.params
        self.get_logger().info(
            f"{self._input.topic} → {self._output_topic}: median over {self._stage.window} "
            f"samples ({self._settings.get(MedianFilterParams).window_duration:g} s at "
            f"{stage.input_rate_hz:g} Hz), stale after {stage.stale_timeout:g} s, "
            f"publishing every {self._params.output_decimation} sample(s); tare: "
            f"{self.resolve_topic_name(TARE_SERVICE)}"
        )

    # -- executor side -----------------------------------------------------------------------

    def spin(self) -> None:
        self._thread.start()  # here, not in __init__: a failed start leaves no thread
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        try:
            while self.context.ok() and not self._stop.is_set():
                try:
                    executor.spin_once(timeout_sec=0.1)
                except Exception:
                    if self.context.ok():
                        raise
                    break  # Ctrl-C shut the context down between the check and the wait
        finally:
            executor.shutdown(timeout_sec=1.0)

    def _on_tare(self, _request: Trigger.Request, response: Trigger.Response) -> Any:
        try:
            with self._lock:
                bias = self._stage.tare()
                window = self._stage.window
        except TareError as exc:
            response.success, response.message = False, f"not tared: {exc}"
            self.get_logger().warning(response.message)
            return response
        force = ", ".join(f"{v:.4g}" for v in bias[:3])
        torque = ", ".join(f"{v:.4g}" for v in bias[3:])
        response.success = True
        response.message = (
            f"tared: bias f = [{force}] N, τ = [{torque}] N·m (median of the last {window} "
            "samples); handle/wrench is relative to it from now on"
        )
        self.get_logger().info(response.message)
        return response

    def _on_status_timer(self) -> None:
        with self._diagnostics_lock:
            self._measure_rate(time.monotonic_ns())
            self._publish_diagnostics_locked()

    def _measure_rate(self, now: int) -> None:
        """The input rate over the last window of >= 1 s, and whether it is off the
        expected rate (only judged over a window without a stale episode)."""
        start, received0, episodes0 = self._rate_window
        if now - start < RATE_WINDOW_NS:
            return
        with self._lock:
            counters = self._stage.counters()
        self._rate_window = (now, counters.received, counters.stale_episodes)
        self._measured_rate = (counters.received - received0) / ((now - start) * 1e-9)
        fresh = not counters.stale and counters.stale_episodes == episodes0 and received0 > 0
        expected = self._stage.params.input_rate_hz
        self._rate_off = (
            fresh and abs(self._measured_rate / expected - 1.0) > self._params.rate_tolerance
        )
        if self._rate_off:
            spans = self._stage.window_duration_at(self._measured_rate)
            self.get_logger().warning(
                f"input at {self._measured_rate:.0f} Hz but input_rate_hz is {expected:g} Hz: "
                f"the median window of {self._stage.window} samples spans {spans * 1e3:.0f} ms"
                f", not {self._stage.median_params.window_duration * 1e3:g} ms; set "
                "input_rate_hz to the stream's rate",
                throttle_duration_sec=RATE_LOG_INTERVAL,
            )

    def _publish_diagnostics_locked(self) -> None:
        """Publish the status now (caller holds the diagnostics lock)."""
        now = time.monotonic_ns()
        with self._lock:
            counters = self._stage.counters()
            age_ns = self._stage.stale_for_ns(time.time_ns())
            bias = self._stage.bias
        rejected0, malformed0 = self._reported
        new_rejected, new_malformed = counters.rejected - rejected0, self.malformed - malformed0
        self._reported = (counters.rejected, self.malformed)
        period = (now - self._last_report_ns) * 1e-9
        self._last_report_ns = now
        expected = self._stage.params.input_rate_hz
        if counters.stale:
            level = STALE
            message = (
                "stale: no input yet"
                if age_ns is None
                else f"stale: no finite input for {age_ns * 1e-9:.3f} s; nothing published"
            )
        elif new_rejected or new_malformed:
            level = WARN
            message = (
                f"{new_rejected} non-finite and {new_malformed} malformed samples rejected "
                f"in the last {period:.2f} s"
            )
        elif self._rate_off:
            level = WARN
            message = f"input rate {self._measured_rate:.0f} Hz, expected {expected:g} Hz"
        else:
            level = OK
            message = f"filtering, input {self._measured_rate:.0f} Hz"
        values: dict[str, object] = {
            "input_topic": self._input.topic,
            "output_topic": self._output_topic,
            "input_rate_hz": self._measured_rate,
            "expected_input_rate_hz": expected,
            "window_samples": self._stage.window,
            "window_fill": counters.window_fill,
            "received": counters.received,
            "rejected_non_finite": counters.rejected,
            "rejected_malformed": self.malformed,
            "published": self.published,
            "stale": counters.stale,
            "stale_episodes": counters.stale_episodes,
            "last_input_age_s": float("nan") if age_ns is None else age_ns * 1e-9,
            "tares": counters.tares,
        }
        for name, value in zip(("fx", "fy", "fz", "tx", "ty", "tz"), bias.tolist(), strict=True):
            values[f"bias_{name}"] = value
        if self._last_error:
            values["last_malformed"] = self._last_error
        status = diagnostic_status(
            name=f"{self.get_name()}: wrench filter",
            hardware_id=self._input.topic,
            level=level,
            message=message,
            values=values,
        )
        self._diagnostics.publish(diagnostic_array(time.time_ns(), status))

    # -- filter thread -----------------------------------------------------------------------

    def _filter_loop(self) -> None:
        try:
            self._run_filter()
        except Exception as exc:  # an unexpected error must stop the node, not hide
            if self._stop.is_set() or not self.context.ok():
                return  # shutting down: the subscription went away under the loop
            self._failure = exc
            self.get_logger().fatal(f"filter thread failed: {exc!r}")
            self._stop.set()

    def _run_filter(self) -> None:
        refused = request_realtime(self._params.realtime_priority)
        if refused:
            self.get_logger().warning(f"{refused}; running with normal scheduling")
        take = self._input.take
        stage, lock, publish = self._stage, self._lock, self._publisher.publish
        out = ReusedWrench(self._params.frame_id)
        override = self._params.frame_id or None
        decimation = self._params.output_decimation
        max_takes = self._params.input_depth
        clock = DeadlineClock(round(self._params.poll_period * 1e9))
        logger = self.get_logger()
        accepted = 0
        while not self._stop.is_set():
            clock.wait()
            for _ in range(max_takes):
                taken = take()
                if taken is None:
                    break
                data, arrival = taken  # arrival: DDS reception, system clock (ns)
                try:
                    sample = wrench_stamped_from_cdr(data)
                except MalformedMessageError as exc:
                    self.malformed += 1
                    self._last_error = str(exc)
                    logger.warning(
                        f"{self._input.topic}: malformed sample rejected ({self.malformed} so "
                        f"far): {exc}",
                        throttle_duration_sec=LOG_INTERVAL,
                    )
                    continue
                with lock:
                    filtered = stage.push(sample.wrench, now_ns=arrival, stamp_ns=sample.stamp_ns)
                if filtered is None:
                    logger.warning(
                        f"{self._input.topic}: sample with NaN/inf rejected "
                        f"({stage.rejected} so far)",
                        throttle_duration_sec=LOG_INTERVAL,
                    )
                    continue
                if self._stale_reported:
                    self._report_stale(False, sample.frame_id)
                accepted += 1
                if accepted % decimation == 0:
                    publish(out.fill(filtered, sample.stamp_ns, override or sample.frame_id))
                    self.published += 1
            with lock:  # after the takes: samples queued while this thread was late are fresh
                stale = stage.check_stale(time.time_ns())
            if stale and not self._stale_reported:
                self._report_stale(True, "")

    def _report_stale(self, stale: bool, frame_id: str) -> None:
        """Log and publish a change of the input's state (filter thread)."""
        self._stale_reported = stale
        logger = self.get_logger()
        if stale:
            logger.warning(
                f"{self._input.topic}: no finite sample for "
                f"{self._stage.params.stale_timeout * 1e3:g} ms: input stale, "
                f"{self._output_topic} not published until it comes back",
                throttle_duration_sec=LOG_INTERVAL,
            )
        elif self._stage.stale_episodes == 0:
            logger.info(f"{self._input.topic}: first sample (frame '{frame_id}')")
        else:
            logger.info(
                f"{self._input.topic}: input back (stale episode {self._stage.stale_episodes})",
                throttle_duration_sec=LOG_INTERVAL,
            )
        with self._diagnostics_lock:
            self._publish_diagnostics_locked()

    # -- shutdown ----------------------------------------------------------------------------

    @property
    def failure(self) -> BaseException | None:
        """The error that stopped the filter thread, if one did."""
        return self._failure

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._input.destroy()
        counters = self._stage.counters()
        print(  # not the ROS logger: its /rosout publisher is gone after a Ctrl-C
            f"[INFO] {self.get_fully_qualified_name()}: {counters.received} samples in, "
            f"{self.published} published, {counters.rejected} non-finite and {self.malformed} "
            f"malformed rejected, {counters.stale_episodes} stale episodes, "
            f"{counters.tares} tares",
            file=sys.stderr,
            flush=True,
        )


def main(args: list[str] | None = None) -> int:
    """Entry point of ``wrench_filter_node``; exit status 1 if the filter thread failed."""
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    nodes: list[WrenchFilterNode] = []

    def factory() -> WrenchFilterNode:
        node = WrenchFilterNode()
        nodes.append(node)
        return node

    factory.DESCRIPTION = DESCRIPTION  # type: ignore[attr-defined]  # named in start-up errors
    status = run_node(factory, args)
    if status == 0 and nodes and nodes[0].failure is not None:
        return 1
    return status


if __name__ == "__main__":
    sys.exit(main())
