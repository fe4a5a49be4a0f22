"""Controller node: the 1 kHz learned task space control loop of the virtual iiwa.

Threads (see docs/nodes.md):

- **control loop** (own thread, optionally SCHED_FIFO): sleeps to absolute deadlines on the
  monotonic clock, applies queued requests between steps, takes the pending
  ``handle/wrench`` samples itself (at most ``MAX_TAKES_PER_CYCLE`` = 10 a cycle, from a
  raw subscription on a hidden helper node that no executor spins: see
  ``nodes/wrench_input.py``; the newest finite one is used, the watchdog counts from the
  cycle that took it), calls ``LearnedTaskSpaceController.step`` and publishes
  ``joint_command``, ``joint_states`` (every cycle, in that order), ``ee_pose`` and
  ``status`` (at their rates). It never waits on the executor.
- **executor** (main thread): ``recorded_poses``, services, parameters (and ``/clock`` with
  ``use_sim_time``). Callbacks only convert messages and enqueue requests for the loop; a
  service waits (bounded) for the loop's reply. The 1 kHz wrench stream never wakes it.
- **state client** (own thread): a hidden helper node whose executor handles the replies of
  ``state/add_record``, so the record service can wait for the state node without blocking
  its own executor on itself.

Topics, services and parameters are listed in docs/nodes.md; names are relative.
"""

from __future__ import annotations

import contextlib
import math
import queue
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.clock import ROSClock
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from ltsc_control.conversions import (
    configuration_from_names,
    fill_joint_state,
    fill_pose_stamped,
    fill_status,
    library_from_msg,
    record_to_msg,
    time_from_ns,
)
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController
from ltsc_control.core.errors import LtscError, ParameterError, ScenarioError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.modes import Mode
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import RecordThresholds
from ltsc_control.core.robot_model import JOINT_NAMES, RobotParams
from ltsc_control.core.scenario import Scenario, ScenarioParams, load_scenario
from ltsc_control.nodes.base import DataclassParameters, LtscNode, run_node
from ltsc_control.nodes.control_cycle import (
    LimitLatch,
    RateSchedule,
    WrenchWatchdog,
    status_flags,
)
from ltsc_control.nodes.description import NodeDescription, parameter_names
from ltsc_control.nodes.loop_timing import DeadlineClock, LoopStatistics, request_realtime
from ltsc_control.nodes.state_node import LIBRARY_QOS
from ltsc_control.nodes.wrench_input import WrenchInput, WrenchSubscription
from ltsc_control.resources import resolve_scenario_file
from ltsc_msgs.msg import ControllerStatus, RecordedPoseArray
from ltsc_msgs.srv import AddRecord, LoadScenario, RecordPose, SetConfiguration, SetMode

# Commands and state out, every cycle: reliable (a best-effort subscriber matches it too),
# 100 samples (0.1 s at 1 kHz) kept for a subscriber that is briefly late to acknowledge.
STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE
)
# The handle stream in: best effort, keep last 5 (qos_profile_sensor_data). It matches the
# handle simulator's best-effort publisher and any reliable one; a stale sample is useless.
# Taken by the control loop itself (nodes/wrench_input.py), not by the executor.
WRENCH_QOS = qos_profile_sensor_data
# robot_description: latched for late subscribers (as robot_state_publisher does).
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

R = TypeVar("R")


@dataclass(frozen=True)
class ControllerNodeParams:
    """Parameters of the controller node's plumbing (the method's are ControllerParams)."""

    initial_configuration: tuple[float, ...] = param(
        (0.0, 0.5236, 0.0, -1.5708, 0.0, 1.0472, 0.0),
        unit="rad",
        description="q̂ at start when no scenario is loaded (the scenario's initial "
        "configuration otherwise)",
        minimum=-math.pi,
        maximum=math.pi,
        length=7,
    )
    wrench_timeout: float = param(
        0.05,
        unit="s",
        description="watchdog: no fresh finite handle/wrench for this long -> zero twist, "
        "input_stale",
        minimum=0.0,
        maximum=10.0,
        exclusive_minimum=True,
    )
    ee_pose_rate: float = param(
        250.0,
        unit="Hz",
        description="rate of ee_pose (tip pose); at or above the loop rate: every cycle "
        "(joint_states carries every cycle; 250 Hz saves ~5 % of a core here)",
        minimum=1.0,
        maximum=10000.0,
    )
    status_rate: float = param(
        100.0,
        unit="Hz",
        description="rate of status (ControllerStatus)",
        minimum=50.0,
        maximum=1000.0,
    )
    stats_window: float = param(
        1.0,
        unit="s",
        description="window of the loop statistics in status (rate, p50/p99/max period)",
        minimum=0.01,
        maximum=60.0,
    )
    overrun_threshold: float = param(
        0.0015,
        unit="s",
        description="a loop period longer than this counts as an overrun",
        minimum=0.0,
        exclusive_minimum=True,
    )
    realtime_priority: int = param(
        10,
        unit="",
        description="SCHED_FIFO priority of the control thread; 0: normal scheduling. "
        "If the system refuses it the node warns and carries on",
        minimum=0,
        maximum=99,
    )
    switch_interval: float = param(
        0.0002,
        unit="s",
        description="Python's thread switch interval (sys.setswitchinterval), so the loop "
        "thread gets the GIL promptly; 0: leave Python's default (0.005 s)",
        minimum=0.0,
        maximum=0.1,
    )
    executor: str = param(
        "events",
        unit="",
        description="executor for subscriptions and services: events "
        "(rclpy.experimental.EventsExecutor, lower CPU) or single_threaded",
        choices=("events", "single_threaded"),
    )
    state_service_timeout: float = param(
        2.0,
        unit="s",
        description="how long record_pose waits for the state node's state/add_record reply",
        minimum=0.0,
        maximum=60.0,
        exclusive_minimum=True,
    )
    publish_robot_description: bool = param(
        False,
        unit="",
        description="publish the URDF on robot_description (latched); normally the GUI "
        "bridge does it",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


DESCRIPTION = NodeDescription(
    name="controller",
    package="ltsc_control",
    executable="controller_node",
    parameter_classes=(ControllerParams, RecordThresholds, ScenarioParams, ControllerNodeParams),
    read_only=(
        *parameter_names(RobotParams),
        "initial_configuration",
        "realtime_priority",
        "switch_interval",
        "executor",
        "stats_window",
        "publish_robot_description",
    ),
)


class _LoopRequest:
    """A function to run in the control loop between two steps, and its outcome."""

    __slots__ = ("done", "error", "function", "result")

    def __init__(self, function: Callable[[LearnedTaskSpaceController], Any]) -> None:
        self.function = function
        self.done = threading.Event()
        self.result: Any = None
        self.error: Exception | None = None


class LoopUnavailableError(LtscError):
    """The control loop did not answer a request in time (stopped or stalled)."""


class ControllerNode(LtscNode):
    """The controller node (see the module docstring)."""

    HANDLES_SIGNALS = True  # the EventsExecutor must be shut down before the context

    DESCRIPTION = DESCRIPTION

    def __init__(self) -> None:
        super().__init__(DESCRIPTION.name)
        self._settings = DataclassParameters.of(
            self, DESCRIPTION, on_change=self._on_parameters_changed
        )
        node_params = self._settings.get(ControllerNodeParams)
        params = self._settings.get(ControllerParams)
        if node_params.switch_interval > 0.0:
            sys.setswitchinterval(node_params.switch_interval)
        self._kinematics = RobotKinematics.from_variant(
            params.robot_variant, endoscope_length=params.endoscope_length
        )
        self._collision = ArmCollisionModel.from_kinematics(self._kinematics)
        self._scenario = self._load_scenario_parameter(
            self._settings.get(ScenarioParams).scenario_file
        )
        q_initial = (
            self._scenario.initial_configuration
            if self._scenario is not None
            else np.array(node_params.initial_configuration)
        )
        try:
            self._controller = LearnedTaskSpaceController(self._kinematics, params, q_initial)
        except ParameterError as exc:
            source = "scenario initial_configuration" if self._scenario else "initial_configuration"
            raise ParameterError(f"{source}: {exc}") from exc
        self._joint_names = list(self._kinematics.joint_names)

        # Loop <-> executor hand-over (the loop owns the controller and the scenario).
        self._requests: queue.SimpleQueue[_LoopRequest] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._loop_alive = False
        self._library: RecordLibrary | None = None

        self._joint_state_pub = self.create_publisher(JointState, "joint_states", STREAM_QOS)
        self._joint_command_pub = self.create_publisher(JointState, "joint_command", STREAM_QOS)
        self._ee_pose_pub = self.create_publisher(PoseStamped, "ee_pose", STREAM_QOS)
        self._status_pub = self.create_publisher(ControllerStatus, "status", STREAM_QOS)
        self._description_pub = None
        if node_params.publish_robot_description:
            self._description_pub = self.create_publisher(String, "robot_description", LATCHED_QOS)
            self._description_pub.publish(String(data=self._kinematics.urdf))

        # handle/wrench: taken by the loop (see module docstring), on a node of its own.
        self._wrench_subscription = WrenchSubscription(self, "handle/wrench", WRENCH_QOS)
        self._wrench_input = WrenchInput(self._wrench_subscription.take, self.get_logger().warning)
        self._watchdog = WrenchWatchdog(node_params.wrench_timeout * 1e9)
        self.create_subscription(
            RecordedPoseArray, "recorded_poses", self._on_recorded_poses, LIBRARY_QOS
        )
        self.create_service(Trigger, "controller/toggle_space", self._on_toggle_space)
        self.create_service(SetMode, "controller/set_mode", self._on_set_mode)
        self.create_service(RecordPose, "controller/record_pose", self._on_record_pose)
        self.create_service(
            SetConfiguration, "controller/set_configuration", self._on_set_configuration
        )
        self.create_service(LoadScenario, "controller/load_scenario", self._on_load_scenario)

        # A hidden helper node for the state node's service: its replies are taken by its
        # own executor thread, so record_pose can wait for them (see module docstring).
        self._client_node = Node(
            "_controller_state_client",
            namespace=self.get_namespace(),
            context=self.context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._add_record = self._client_node.create_client(AddRecord, "state/add_record")
        self._client_executor = SingleThreadedExecutor(context=self.context)
        self._client_executor.add_node(self._client_node)
        # Both threads start in spin(): a Ctrl-C while the node is built leaves none running.
        self._client_thread = threading.Thread(
            target=self._spin_client, name="ltsc-state-client", daemon=True
        )
        self._loop_thread = threading.Thread(
            target=self._run_loop, name="ltsc-control-loop", daemon=True
        )
        scenario = self._scenario.name if self._scenario else "none"
        self.get_logger().info(
            f"{params.robot_variant} + {params.endoscope_length} m endoscope, "
            f"Ts = {params.cycle_time * 1e3:g} ms, scenario {scenario}, "
            f"executor {node_params.executor}"
        )

    # -- scenario ------------------------------------------------------------------------

    def _load_scenario_parameter(self, value: str) -> Scenario | None:
        try:
            path = resolve_scenario_file(value)
            return None if path is None else self._read_scenario(path)
        except ScenarioError as exc:
            raise ScenarioError(f"scenario_file: {exc}") from exc

    def _read_scenario(self, path: Path) -> Scenario:
        scenario = load_scenario(path)
        params = self._settings.get(ControllerParams)
        if (scenario.robot_variant, scenario.endoscope_length) != (
            params.robot_variant,
            params.endoscope_length,
        ):
            self.get_logger().warning(
                f"scenario {scenario.name} was designed for {scenario.robot_variant} + "
                f"{scenario.endoscope_length} m endoscope; this controller runs "
                f"{params.robot_variant} + {params.endoscope_length} m"
            )
        return scenario

    # -- executor side: subscriptions ----------------------------------------------------

    def _on_recorded_poses(self, msg: RecordedPoseArray) -> None:
        try:
            library = library_from_msg(
                msg, thresholds=self._settings.get(RecordThresholds), joint_names=JOINT_NAMES
            )
        except LtscError as exc:
            self.get_logger().error(f"recorded_poses ignored: {exc}")
            return
        library.build_index()  # here, in the executor: the loop's snapshot shares it
        self._submit(lambda _: self._apply_records(library))

    # -- executor side: services ---------------------------------------------------------

    def _submit(self, function: Callable[[LearnedTaskSpaceController], Any]) -> _LoopRequest:
        request = _LoopRequest(function)
        self._requests.put(request)
        return request

    def _in_loop(self, function: Callable[[LearnedTaskSpaceController], R]) -> R:
        """Run ``function`` in the loop between two steps and return its result (or raise)."""
        if not self._loop_alive:
            raise LoopUnavailableError("the control loop is not running")
        request = self._submit(function)
        if not request.done.wait(timeout=1.0):
            raise LoopUnavailableError("the control loop did not answer within 1 s")
        if request.error is not None:
            raise request.error
        result: R = request.result
        return result

    def _on_toggle_space(
        self, request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        try:
            mode = self._in_loop(lambda c: c.toggle_space())
        except LtscError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success = True
        response.message = f"mode {mode.name}"
        return response

    def _on_set_mode(self, request: SetMode.Request, response: SetMode.Response) -> Any:
        try:
            self._in_loop(lambda c: c.set_mode(request.mode))
        except LtscError as exc:  # ParameterError for an unknown mode
            response.success, response.message = False, str(exc)
            return response
        response.success = True
        response.message = f"mode {Mode(request.mode).name}"
        return response

    def _on_record_pose(self, request: RecordPose.Request, response: RecordPose.Response) -> Any:
        service = self._add_record.srv_name
        if not self._add_record.service_is_ready():
            response.success = False
            response.message = f"not recorded: the state node is not running ({service} absent)"
            return response
        stamp_ns = self.get_clock().now().nanoseconds
        try:
            record = self._in_loop(lambda c: c.make_record(stamp_ns))
        except LtscError as exc:
            response.success, response.message = False, f"not recorded: {exc}"
            return response
        future = self._add_record.call_async(
            AddRecord.Request(record=record_to_msg(record, self._joint_names))
        )
        answered = threading.Event()
        future.add_done_callback(lambda _: answered.set())
        timeout = self._settings.get(ControllerNodeParams).state_service_timeout
        if not answered.wait(timeout=timeout) or future.result() is None:
            self._add_record.remove_pending_request(future)
            response.success = False
            response.message = f"not recorded: no reply from {service} within {timeout:g} s"
            return response
        reply = future.result()
        response.success = reply.success
        response.index = reply.index
        response.overwritten = reply.overwritten
        response.count = reply.count
        response.message = reply.message
        return response

    def _on_set_configuration(
        self, request: SetConfiguration.Request, response: SetConfiguration.Response
    ) -> Any:
        def apply(c: LearnedTaskSpaceController) -> None:
            q = configuration_from_names(
                list(request.name), list(request.position), self._joint_names, c.q
            )
            c.set_configuration(q)

        try:
            self._in_loop(apply)
        except (LtscError, ValueError) as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.message = True, "configuration set"
        return response

    def _on_load_scenario(
        self, request: LoadScenario.Request, response: LoadScenario.Response
    ) -> Any:
        value = request.path or self._settings.get(ScenarioParams).scenario_file
        try:
            path = resolve_scenario_file(value)
            scenario = None if path is None else self._read_scenario(path)
        except ScenarioError as exc:
            response.success, response.message = False, str(exc)
            return response

        def apply(c: LearnedTaskSpaceController) -> None:
            if scenario is not None and request.reset_configuration:
                c.set_configuration(scenario.initial_configuration)
            self._scenario = scenario

        try:
            self._in_loop(apply)
        except (LtscError, ValueError) as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success = True
        response.name = scenario.name if scenario else ""
        response.message = f"scenario {scenario.name} from {path}" if scenario else "no scenario"
        return response

    def _on_parameters_changed(self, changed: set[type]) -> None:
        if ControllerParams not in changed:
            return
        params = self._settings.get(ControllerParams)

        def rebuild(c: LearnedTaskSpaceController) -> None:
            new = LearnedTaskSpaceController(self._kinematics, params, c.q, mode=c.task_mode)
            if c.mode is Mode.NULL_SPACE:
                new.set_mode(Mode.NULL_SPACE)
            new.set_records(self._library)
            self._controller = new

        self._submit(rebuild)

    # -- the control loop ----------------------------------------------------------------

    def _apply_records(self, library: RecordLibrary) -> None:
        """In the loop: the learned law uses ``library`` from now on."""
        self._controller.set_records(library)
        self._library = library

    def _drain_requests(self) -> None:
        while True:
            try:
                request = self._requests.get_nowait()
            except queue.Empty:
                return
            try:
                request.result = request.function(self._controller)
            except Exception as exc:  # handed back to the waiting service callback
                request.error = exc
            request.done.set()

    def _run_loop(self) -> None:
        """The control loop: read (deadline, requests, handle/wrench) → rule (watchdog,
        step, limit latch) → write (joint_command, joint_states; ee_pose and status at their
        rates). The rules are ``nodes/control_cycle.py``."""
        node_params = self._settings.get(ControllerNodeParams)
        refused = request_realtime(node_params.realtime_priority)
        if refused:
            self.get_logger().warning(f"{refused}; running with normal scheduling")
        period_ns = round(self._settings.get(ControllerParams).cycle_time * 1e9)
        window = max(2, round(node_params.stats_window * 1e9 / period_ns))
        stats = LoopStatistics(window, round(node_params.overrun_threshold * 1e9))
        clock = DeadlineClock(period_ns)
        ros_clock = cast(ROSClock, self.get_clock())  # a Node's clock is a ROSClock
        wrench_input = self._wrench_input
        watchdog = self._watchdog
        limits = LimitLatch()
        pose_schedule, status_schedule = RateSchedule(), RateSchedule()
        joint_state = JointState()
        joint_command = JointState()
        pose = PoseStamped()
        status = ControllerStatus()
        names = self._joint_names
        self._loop_alive = True
        try:
            while not self._stop.is_set():
                # -- read
                now = clock.wait()
                stats.tick(now)
                if not self._requests.empty():
                    self._drain_requests()
                node_params = self._settings.get(ControllerNodeParams)
                watchdog.timeout_ns = node_params.wrench_timeout * 1e9
                wrench, stale = watchdog.update(wrench_input.take_latest(now), now)
                # -- rule
                result = self._controller.step(wrench)
                limits.add(result)
                # -- write. The ROS clock is the system clock unless use_sim_time is on;
                # Time from time_ns() costs 0.7 µs against 3 µs for Clock.now().to_msg().
                if ros_clock.ros_time_is_active:
                    stamp = ros_clock.now().to_msg()
                else:
                    stamp = time_from_ns(time.time_ns())
                # The command first: it is what the robot waits for (latency), then the state.
                fill_joint_state(joint_command, stamp, names, result.q_cmd, result.qdot)
                self._joint_command_pub.publish(joint_command)
                fill_joint_state(joint_state, stamp, names, result.q_cmd, result.qdot)
                self._joint_state_pub.publish(joint_state)
                if pose_schedule.due(now, node_params.ee_pose_rate, period_ns):
                    self._ee_pose_pub.publish(
                        fill_pose_stamped(pose, self._controller.state, stamp)
                    )
                if status_schedule.due(now, node_params.status_rate, period_ns):
                    stats.overrun_ns = round(node_params.overrun_threshold * 1e9)
                    flags = status_flags(
                        self._controller,
                        scenario=self._scenario,
                        collision=self._collision,
                        watchdog=watchdog,
                        stale=stale,
                        wrench_input=wrench_input,
                        limits=limits.take(),
                        now_ns=now,
                    )
                    self._status_pub.publish(fill_status(status, stamp, flags, stats.figures()))
                new_period = round(self._settings.get(ControllerParams).cycle_time * 1e9)
                if new_period != clock.period_ns:
                    clock.set_period(new_period)
                    period_ns = new_period
        except Exception as exc:
            if self._stop.is_set() or not self.context.ok():
                return  # shutting down: the context went first (Ctrl-C)
            self.get_logger().fatal(f"control loop stopped: {exc!r}")  # a bug: say so loudly
            raise
        finally:
            self._loop_alive = False
            self._fail_pending_requests()

    def _fail_pending_requests(self) -> None:
        while True:
            try:
                request = self._requests.get_nowait()
            except queue.Empty:
                return
            request.error = LoopUnavailableError("the control loop stopped")
            request.done.set()

    # -- spinning and shutdown -----------------------------------------------------------

    def _spin_client(self) -> None:
        with contextlib.suppress(ExternalShutdownException):
            self._client_executor.spin()

    def spin(self) -> None:
        """Start the loop and helper threads, then spin subscriptions and services here.

        Ctrl-C / SIGTERM set ``shutdown_requested`` (HANDLES_SIGNALS): spin_once wakes up at
        least every 0.1 s, and the executor is shut down while the context is valid.
        """
        self._client_thread.start()
        self._loop_thread.start()
        if self._settings.get(ControllerNodeParams).executor == "single_threaded":
            executor: Executor = SingleThreadedExecutor(context=self.context)
        else:
            from rclpy.experimental import EventsExecutor  # type: ignore[attr-defined]

            executor = EventsExecutor(context=self.context)
        executor.add_node(self)
        try:
            # spin_once in a loop: EventsExecutor.spin() of these wheels dropped subscription
            # callbacks in a probe (see docs/nodes.md), spin_once delivers them.
            stop = self.shutdown_requested
            while not stop.is_set() and self.context.ok() and self._loop_thread.is_alive():
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown(timeout_sec=1.0)
        if not stop.is_set() and not self._loop_thread.is_alive() and self.context.ok():
            raise LtscError("the control loop stopped; see the log above")

    def close(self) -> None:
        """Stop the loop and the helper thread; destroy the helper nodes."""
        self._stop.set()
        if self._loop_thread.is_alive():
            self._loop_thread.join(timeout=2.0)
        with contextlib.suppress(Exception):  # the context may be gone already (Ctrl-C)
            self._client_executor.shutdown(timeout_sec=1.0)
        self._client_node.destroy_node()
        # After the loop stopped (a loop still stuck in a take would stop on the error).
        self._wrench_subscription.destroy()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``controller_node``."""
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
