"""ftsensor_sim_node: the simulated ATI Mini45 handle with its red and green buttons.

Interface (names relative; ``ltsc launch`` puts them under ``/ltsc``):

- publishes ``handle/wrench_raw`` (geometry_msgs/WrenchStamped, N and N·m, frame
  ``frame_id``; ``qos_profile_sensor_data``: best effort, keep last 5) once per sensor
  sample at ``rate_hz`` (1 kHz), and ``handle/wrench`` (same type and QoS; the controller
  subscribes with it): the moving median of the raw samples over ``window_duration``
  (100 ms), published with the same stamp. Stamps are the sample clock: evenly spaced by
  1 / ``rate_hz`` from the first sample.
- publishes ``handle/buttons`` (ltsc_msgs/ButtonState; reliable, transient local, depth 1)
  on every change and at ``button_state_rate``: a button reads pressed while its press is
  being forwarded; the counters count presses.
- subscribes ``handle/applied_wrench`` (geometry_msgs/WrenchStamped, the force a person
  applies in the handle frame, e.g. the GUI's virtual handle; best effort, keep last 1, so
  it matches any publisher) when ``input_source`` is ``topic``: the latest message is the
  applied force until it is older than ``applied_wrench_timeout``, then the force is zero.
  A message with NaN or infinity is dropped (and counted in the log).
- serves ``handle/press`` (ltsc_msgs/PressButton): RED → ``controller/toggle_space``
  (std_srvs/Trigger), GREEN → ``controller/record_pose`` (ltsc_msgs/RecordPose). The answer
  carries the controller's success and message; no controller within ``service_timeout``
  gives ``success=false`` with a message saying so; an unknown button, too.
- with ``input_source`` ``profile``: plays ``profile_file`` (from the first subscriber of
  ``handle/wrench`` on, so a controller that starts later misses nothing); its button
  events are forwarded like presses and its mode events call ``controller/set_mode``, at
  their times.

Threads: the **sensor loop** (own thread, SCHED_FIFO ``realtime_priority`` when the system
allows it) sleeps to absolute deadlines (``DeadlineClock``)
and runs the pure sensor layer (``Mini45Model``, ``WrenchFilter``, ``ForceProfile``)
once per sample; the **executor** (MultiThreadedExecutor) handles the subscription, the
services and the replies of the controller's services; the **forwarder** (own thread) makes
the controller calls one at a time, in press order, and waits (bounded) for their replies, so
neither the executor nor the loop ever waits on itself.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from concurrent.futures import Future as ConcurrentFuture
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from geometry_msgs.msg import WrenchStamped
from ltsc_control.conversions import time_from_ns, wrench_from_msg
from ltsc_control.core.modes import Mode
from ltsc_control.nodes.base import DataclassParameters, LtscNode, run_node
from ltsc_control.nodes.description import NodeDescription, parameter_names
from ltsc_control.nodes.loop_timing import DeadlineClock, LoopStatistics, request_realtime
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from std_srvs.srv import Trigger

from ltsc_ftsensor_sim.conversions import ReusedWrench
from ltsc_ftsensor_sim.params import FtSensorSimParams
from ltsc_ftsensor_sim.sensor.force_profile import ForceProfile, ProfileEvent
from ltsc_ftsensor_sim.sensor.median_filter import MedianFilterParams
from ltsc_ftsensor_sim.sensor.mini45 import Mini45Model, Mini45Params
from ltsc_ftsensor_sim.sensor.wrench_filter import WrenchFilter, WrenchFilterParams
from ltsc_msgs.msg import ButtonState
from ltsc_msgs.srv import PressButton, RecordPose, SetMode

FloatArray = npt.NDArray[np.float64]

_PARAMETER_CLASSES = (FtSensorSimParams, Mini45Params, MedianFilterParams)
DESCRIPTION = NodeDescription(
    name="ftsensor_sim",
    package="ltsc_ftsensor_sim",
    executable="ftsensor_sim_node",
    parameter_classes=_PARAMETER_CLASSES,
    read_only=parameter_names(*_PARAMETER_CLASSES),  # all: the sensor loop reads them once
)

WRENCH_QOS = qos_profile_sensor_data  # both wrench streams; the controller subscribes alike
APPLIED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)
BUTTONS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

RED, GREEN = PressButton.Request.RED, PressButton.Request.GREEN
BUTTON_NAMES = {RED: "red", GREEN: "green"}
READY_POLL = 0.01  # s between looks for a controller service that is not there yet
STATISTICS_WINDOW = 1000  # sensor periods in the loop statistics (1 s at 1 kHz)
GIL_SWITCH_INTERVAL = 1e-4  # s: the sensor loop gets the GIL back within 0.1 ms, not 5 ms


@dataclass
class _Forward:
    """A controller call for the forwarder thread, and where its outcome goes."""

    what: str  # "red button", "profile mode learned", ...
    button: int | None = None  # a press (counted in ButtonState) or None for a mode change
    mode: int | None = None
    outcome: ConcurrentFuture[tuple[bool, str]] = field(default_factory=ConcurrentFuture)


class FtSensorSimNode(LtscNode):
    """The handle: sensor loop, button service and forwarding (see the module docstring)."""

    DESCRIPTION = DESCRIPTION

    def __init__(self) -> None:
        super().__init__(DESCRIPTION.name)
        self._settings = DataclassParameters.of(self, DESCRIPTION)
        self._params = self._settings.get(FtSensorSimParams)
        sensor = self._settings.get(Mini45Params)
        self._profile = (
            ForceProfile.load(self._params.profile_file)
            if self._params.input_source == "profile"
            else None
        )
        self._model = Mini45Model(sensor)
        # The same stage as wrench_filter_node; its stale timeout and tare stay at their
        # defaults (the loop pushes every sample; its clock is the sample clock).
        self._filter = WrenchFilter(
            WrenchFilterParams(input_rate_hz=sensor.rate_hz),
            self._settings.get(MedianFilterParams),
        )
        self._period_ns = round(1e9 / sensor.rate_hz)

        self._raw_publisher = self.create_publisher(WrenchStamped, "handle/wrench_raw", WRENCH_QOS)
        self._publisher = self.create_publisher(WrenchStamped, "handle/wrench", WRENCH_QOS)
        self._buttons_publisher = self.create_publisher(ButtonState, "handle/buttons", BUTTONS_QOS)

        # Applied force from the topic: (wrench, monotonic ns at reception), swapped whole.
        self._applied: tuple[FloatArray, int] | None = None
        self._rejected_applied = 0
        if self._params.input_source == "topic":
            self.create_subscription(
                WrenchStamped, "handle/applied_wrench", self._on_applied_wrench, APPLIED_QOS
            )

        self._button_lock = threading.Lock()
        self._held = {RED: 0, GREEN: 0}  # presses being forwarded now
        self._presses = {RED: 0, GREEN: 0}
        # The press service blocks one executor thread until the forwarder is done; the
        # controller's replies arrive in another group, on another executor thread.
        self.create_service(
            PressButton, "handle/press", self._on_press, callback_group=ReentrantCallbackGroup()
        )
        replies = MutuallyExclusiveCallbackGroup()
        self._toggle_client = self.create_client(
            Trigger, "controller/toggle_space", callback_group=replies
        )
        self._record_client = self.create_client(
            RecordPose, "controller/record_pose", callback_group=replies
        )
        self._mode_client = self.create_client(
            SetMode, "controller/set_mode", callback_group=replies
        )
        self.create_timer(1.0 / self._params.button_state_rate, self._publish_buttons)

        self._stop = threading.Event()
        self._failure: BaseException | None = None
        self._forwards: queue.Queue[_Forward | None] = queue.Queue()
        self._forwarder = threading.Thread(target=self._forward_loop, name="forwarder")
        self._loop = threading.Thread(target=self._sensor_loop, name="mini45")
        self._statistics = LoopStatistics(STATISTICS_WINDOW, overrun_ns=2 * self._period_ns)
        self._samples = 0
        self._saturated_samples = 0
        self._publish_buttons()
        source = self._params.input_source
        if self._profile is not None:
            source += f" {self._params.profile_file} ({self._profile.duration:g} s)"
        self.get_logger().info(
            f"Mini45 {sensor.calibration} at {sensor.rate_hz:g} Hz, median over "
            f"{self._filter.window} samples; input: {source}"
        )

    # -- executor side ---------------------------------------------------------------------

    def spin(self) -> None:
        # The threads start here, not in __init__: a Ctrl-C during construction then leaves
        # no thread behind (run_node calls close() only for a node it got back).
        self._forwarder.start()
        self._loop.start()
        executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        executor.add_node(self)
        try:
            while self.context.ok() and not self._stop.is_set():
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown(timeout_sec=1.0)

    def _on_applied_wrench(self, msg: WrenchStamped) -> None:
        wrench = wrench_from_msg(msg)
        if not np.isfinite(wrench).all():
            self._rejected_applied += 1
            self.get_logger().warning(
                f"handle/applied_wrench with NaN/inf dropped ({self._rejected_applied} so far)",
                throttle_duration_sec=1.0,
            )
            return
        self._applied = (wrench, time.monotonic_ns())

    def _on_press(self, request: PressButton.Request, response: PressButton.Response) -> Any:
        if request.button not in BUTTON_NAMES:
            response.success = False
            response.message = (
                f"unknown button {request.button}: RED={RED} (toggle task/null space), "
                f"GREEN={GREEN} (record pose)"
            )
            return response
        job = _Forward(what=f"{BUTTON_NAMES[request.button]} button", button=request.button)
        self._forwards.put(job)
        # The forwarder bounds each wait by service_timeout; the margin covers the queue.
        try:
            response.success, response.message = job.outcome.result(
                timeout=4.0 * self._params.service_timeout + 1.0
            )
        except TimeoutError:
            response.success = False
            response.message = f"{job.what}: still waiting for earlier presses; not answered"
        return response

    def _button_state(self) -> ButtonState:
        with self._button_lock:
            state = ButtonState(
                red_pressed=self._held[RED] > 0,
                green_pressed=self._held[GREEN] > 0,
                red_presses=self._presses[RED],
                green_presses=self._presses[GREEN],
            )
        state.header.stamp = time_from_ns(self.get_clock().now().nanoseconds)
        return state

    def _publish_buttons(self) -> None:
        self._buttons_publisher.publish(self._button_state())

    # -- forwarder thread --------------------------------------------------------------------

    def _forward_loop(self) -> None:
        while (job := self._forwards.get()) is not None:
            if job.button is not None:
                self._set_held(job.button, +1)
            try:
                outcome = self._forward(job)
            except Exception as exc:  # a bug must still answer the press
                outcome = (False, f"{job.what}: forwarding failed: {exc!r}")
            finally:
                if job.button is not None:
                    self._set_held(job.button, -1)
            if not outcome[0]:
                self.get_logger().warning(outcome[1])
            else:
                self.get_logger().info(outcome[1])
            job.outcome.set_result(outcome)

    def _set_held(self, button: int, change: int) -> None:
        with self._button_lock:
            self._held[button] += change
            if change > 0:
                self._presses[button] += 1
        self._publish_buttons()

    def _forward(self, job: _Forward) -> tuple[bool, str]:
        if job.button == RED:
            answer, problem = self._call(self._toggle_client, Trigger.Request())
        elif job.button == GREEN:
            answer, problem = self._call(self._record_client, RecordPose.Request())
        else:
            answer, problem = self._call(self._mode_client, SetMode.Request(mode=job.mode))
        service = self._service_name(job)
        if answer is None:
            return False, f"{job.what}: {service}: {problem}"
        parts = []
        if job.button == GREEN and answer.success:
            kind = "overwrote" if answer.overwritten else "added"
            parts.append(f"{kind} record {answer.index} ({answer.count} in all)")
        if answer.message:
            parts.append(answer.message)
        outcome = "; ".join(parts) or ("done" if answer.success else "refused")
        return bool(answer.success), f"{job.what} -> {service}: {outcome}"

    def _service_name(self, job: _Forward) -> str:
        if job.button == RED:
            return self._toggle_client.srv_name
        if job.button == GREEN:
            return self._record_client.srv_name
        return self._mode_client.srv_name

    def _call(self, client: Any, request: Any) -> tuple[Any | None, str]:
        """Call ``client`` and wait for the answer, all within ``service_timeout``.

        Runs on the forwarder thread: the reply is taken by an executor thread and handed
        over through the future's done callback."""
        timeout = self._params.service_timeout
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if self._stop.is_set():
                return None, "node is shutting down"
            if time.monotonic() >= deadline:
                return None, f"not available after {timeout:g} s (is the controller running?)"
            time.sleep(READY_POLL)  # discovery happens in DDS threads; poll, bounded
        answered = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: answered.set())
        if not answered.wait(max(0.0, deadline - time.monotonic())):
            client.remove_pending_request(future)
            return None, f"no answer within {timeout:g} s"
        return future.result(), ""

    # -- sensor loop thread -------------------------------------------------------------------

    def _topic_wrench(self) -> FloatArray:
        """The latest applied wrench (6,) from the topic, or zero once it is stale."""
        applied = self._applied
        if applied is not None:
            timeout_ns = self._params.applied_wrench_timeout * 1e9
            if time.monotonic_ns() - applied[1] <= timeout_ns:
                return applied[0]
        return np.zeros(6)

    def _sensor_loop(self) -> None:
        try:
            self._run_sensor()
        except Exception as exc:  # an unexpected error must stop the node, not hide
            if self._stop.is_set() or not self.context.ok():
                return  # shutting down: the publishers went away under the loop
            self._failure = exc
            self.get_logger().fatal(f"sensor loop failed: {exc!r}")
            self._stop.set()

    def _run_sensor(self) -> None:
        refused = request_realtime(self._params.realtime_priority)
        if refused:
            self.get_logger().warning(f"{refused}; running with normal scheduling")
        period_ns = self._period_ns
        period = period_ns * 1e-9
        raw_msg = ReusedWrench(self._params.frame_id)
        filtered_msg = ReusedWrench(self._params.frame_id)
        clock = DeadlineClock(period_ns, max_lag=self._params.max_catch_up)
        profile_start: int | None = None  # sample index where the profile's t = 0 is
        events_from = 0.0  # profile time (s) from which events are still due
        first_stamp_ns = self.get_clock().now().nanoseconds
        k = 0  # sample index: the sample clock is first_stamp + k * period
        skipped = 0
        while not self._stop.is_set():
            now_ns = clock.wait()
            self._statistics.tick(now_ns)
            if clock.skipped != skipped:  # fell too far behind: the schedule restarted
                k += clock.skipped - skipped
                skipped = clock.skipped
            if (
                self._profile is not None
                and profile_start is None
                and self._publisher.get_subscription_count() > 0
            ):
                profile_start = k
                self.get_logger().info("handle/wrench has a subscriber: profile starts")
            t = k * period
            if self._profile is not None:
                applied = (
                    self._profile.wrench_at((k - profile_start) * period)
                    if profile_start is not None
                    else np.zeros(6)
                )
            elif self._params.input_source == "topic":
                applied = self._topic_wrench()
            else:
                applied = np.zeros(6)
            measured, saturated = self._model.measure(applied, t)
            stamp_ns = first_stamp_ns + k * period_ns
            filtered = self._filter.push(measured, now_ns=stamp_ns, stamp_ns=stamp_ns)
            if saturated:
                self._saturated_samples += 1
                self.get_logger().warning(
                    f"Mini45 saturated ({self._saturated_samples} samples so far)",
                    throttle_duration_sec=1.0,
                )
            self._raw_publisher.publish(raw_msg.fill(measured, stamp_ns))
            if filtered is not None:  # None only for a non-finite sample, which Mini45 never gives
                self._publisher.publish(filtered_msg.fill(filtered, stamp_ns))
            if self._profile is not None and profile_start is not None:
                events_to = (k - profile_start + 1) * period  # also what a skip jumped over
                for event in self._profile.events_between(events_from, events_to):
                    self._forwards.put(self._event_job(event))
                events_from = events_to
            k += 1
            self._samples += 1

    def _event_job(self, event: ProfileEvent) -> _Forward:
        if event.kind == "button":
            button = RED if event.value == "red" else GREEN
            return _Forward(what=f"profile {event.value} button at {event.t:g} s", button=button)
        return _Forward(
            what=f"profile mode {event.value} at {event.t:g} s", mode=int(Mode.parse(event.value))
        )

    # -- shutdown ---------------------------------------------------------------------------

    @property
    def failure(self) -> BaseException | None:
        """The error that stopped the sensor loop, if one did."""
        return self._failure

    def close(self) -> None:
        self._stop.set()
        if self._loop.is_alive():
            self._loop.join(timeout=2.0)
        self._forwards.put(None)
        if self._forwarder.is_alive():
            self._forwarder.join(timeout=self._params.service_timeout + 1.0)
        figures = self._statistics.figures()
        print(  # not the ROS logger: its /rosout publisher is gone after a Ctrl-C
            f"[INFO] {self.get_fully_qualified_name()}: published {self._samples} samples; "
            f"rate {figures.rate_hz:.1f} Hz, period p99 "
            f"{figures.period_p99 * 1e3:.3f} ms, max {figures.period_max * 1e3:.3f} ms over the "
            f"last {STATISTICS_WINDOW}; {figures.overruns} overruns, {self._saturated_samples} "
            f"saturated, {self._rejected_applied} non-finite applied wrenches dropped",
            file=sys.stderr,
            flush=True,
        )


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ftsensor_sim_node``; exit status 1 if the sensor loop failed."""
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    nodes: list[FtSensorSimNode] = []

    def factory() -> FtSensorSimNode:
        node = FtSensorSimNode()
        nodes.append(node)
        return node

    factory.DESCRIPTION = DESCRIPTION  # type: ignore[attr-defined]  # named in start-up errors
    status = run_node(factory, args)
    if status == 0 and nodes and nodes[0].failure is not None:
        return 1
    return status


if __name__ == "__main__":
    sys.exit(main())
