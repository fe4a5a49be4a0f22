"""gui_bridge_node: RViz-ready topics and the browser GUI of ltsc.

Publishes (names relative to the node's namespace, ``ltsc`` under ``ltsc launch``):

- ``robot_description`` (std_msgs/String; reliable, transient local, depth 1): the URDF of
  ``robot_variant`` / ``endoscope_length``, once at start (late subscribers get it).
- ``markers`` (visualization_msgs/MarkerArray; reliable, volatile, depth 1) at
  ``visualization_rate`` (30 Hz): obstacles, target cone, recorded poses, tip trail, text.
  Frame ``iiwa_link_0``. Each array starts with DELETEALL.
- ``handle/applied_wrench`` (geometry_msgs/WrenchStamped; reliable, depth 10) while the
  virtual handle is held, at ``handle_publish_rate``; a few zero wrenches when it is let go,
  then nothing (the topic is free for other publishers).

Reads ``joint_states`` (sensor_msgs/JointState, 1 kHz from the controller; the standard
topic that robot_state_publisher and RViz consume) through a keep-last-1 best-effort
subscription that is *not* in the executor: the visualization timer takes the newest sample
30 times a second, so the 1 kHz stream never wakes this process. ``status``
(ControllerStatus) is best-effort keep-last-1 (it matches reliable and best-effort
publishers); ``handle/buttons`` (ButtonState) and ``recorded_poses`` (RecordedPoseArray) are
reliable + transient local, as their publishers latch them.

The GUI's buttons call ``handle/press``, ``controller/set_mode``, ``controller/load_scenario``,
``state/clear``, ``state/save`` and ``state/load`` asynchronously; a call without an answer
within ``service_timeout`` is dropped with a message in the page. viser's threads only
enqueue; every ROS call happens on the executor thread.
"""

from __future__ import annotations

import math
import queue
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from ltsc_control.core.errors import LtscError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.robot_model import BASE_FRAME, RobotParams, build_urdf
from ltsc_control.core.rotations import quaternion_to_rotation
from ltsc_control.core.scenario import ScenarioParams
from ltsc_control.nodes.base import DataclassParameters, LtscNode, run_node
from ltsc_control.nodes.description import NodeDescription, parameter_names
from ltsc_control.resources import resolve_scenario_file
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from ltsc_gui_bridge.marker_conversions import MarkerArrayBuilder, status_view_from_messages
from ltsc_gui_bridge.markers import SceneData, StatusView, TipTrail, build_markers
from ltsc_gui_bridge.params import GuiBridgeParams
from ltsc_gui_bridge.scenario_view import ScenarioView, load_scenario_view
from ltsc_gui_bridge.urdf_visuals import parse_joints, parse_link_visuals
from ltsc_gui_bridge.virtual_handle import HandleSpring
from ltsc_gui_bridge.web_gui import GuiAction, WebGui
from ltsc_msgs.msg import ButtonState, ControllerStatus, RecordedPoseArray
from ltsc_msgs.srv import LoadScenario, PosesFile, PressButton, SetMode

LATEST_BEST_EFFORT = QoSProfile(
    depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT
)
LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
MARKERS_QOS = QoSProfile(
    depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
)
WRENCH_QOS = QoSProfile(
    depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
)
STATUS_PANEL_PERIOD = 0.1  # s: the status table changes at most 10 times a second
RELEASE_ZEROS = 5  # zero wrenches sent after the handle is let go (one lost sample cannot push)


@dataclass
class _PendingCall:
    what: str
    future: Any
    client: Any
    deadline: float
    on_answer: Callable[[Any], None]


_PARAMETER_CLASSES = (RobotParams, ScenarioParams, GuiBridgeParams)
DESCRIPTION = NodeDescription(
    name="gui_bridge",
    package="ltsc_gui_bridge",
    executable="gui_bridge_node",
    parameter_classes=_PARAMETER_CLASSES,
    read_only=parameter_names(*_PARAMETER_CLASSES),  # all: read once at start
)


def declare_parameters(node: Node) -> DataclassParameters:
    """Declare the bridge's parameters (DESCRIPTION: read at start only) and validate them."""
    return DataclassParameters.of(node, DESCRIPTION)


def _take_latest(subscription: Any) -> Any | None:
    """The newest sample waiting in a keep-last-1 subscription that no executor waits on."""
    latest = None
    while True:
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return latest
        latest = taken[0]


class GuiBridgeNode(LtscNode):
    """Message plumbing between the graph, the marker builder and the browser GUI."""

    DESCRIPTION = DESCRIPTION

    def __init__(self) -> None:
        super().__init__(DESCRIPTION.name)
        settings = declare_parameters(self)
        self.params = p = settings.get(GuiBridgeParams)
        self._default_scenario = settings.get(ScenarioParams).scenario_file
        robot = settings.get(RobotParams)
        urdf = build_urdf(robot.robot_variant, endoscope_length=robot.endoscope_length)
        self._kinematics = RobotKinematics.from_urdf(urdf)
        self._joint_index = {name: i for i, name in enumerate(self._kinematics.joint_names)}
        self._q: np.ndarray | None = None
        self._marker_builder = MarkerArrayBuilder(BASE_FRAME)
        self._trail = TipTrail(p.trail_length, p.trail_min_step, p.trail_max_jump)
        self._scenario = self._load_scenario(self._default_scenario, fatal=True)
        self._records: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
        self._status: ControllerStatus | None = None
        self._status_time = -math.inf
        self._buttons: ButtonState | None = None
        self._pending: list[_PendingCall] = []
        self._actions: queue.SimpleQueue[GuiAction] = queue.SimpleQueue()
        self._last_panel = -math.inf
        self._wrench = np.zeros(6)
        self._zeros_due = 0

        description = self.create_publisher(String, "robot_description", LATCHED)
        description.publish(String(data=urdf))
        self._markers_pub = self.create_publisher(MarkerArray, "markers", MARKERS_QOS)
        self.create_subscription(ControllerStatus, "status", self._on_status, LATEST_BEST_EFFORT)
        self.create_subscription(ButtonState, "handle/buttons", self._on_buttons, LATCHED)
        self.create_subscription(RecordedPoseArray, "recorded_poses", self._on_records, LATCHED)
        # joint_states: on a helper node that is never spun (see the module docstring).
        self._poll_node = rclpy.create_node(
            "_gui_bridge_joint_states",
            namespace=self.get_namespace(),
            context=self.context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._joint_states = self._poll_node.create_subscription(
            JointState, self.resolve_topic_name("joint_states"), lambda _m: None, LATEST_BEST_EFFORT
        )
        self._service_clients = {
            "handle/press": self.create_client(PressButton, "handle/press"),
            "controller/set_mode": self.create_client(SetMode, "controller/set_mode"),
            "controller/load_scenario": self.create_client(
                LoadScenario, "controller/load_scenario"
            ),
            "state/clear": self.create_client(Trigger, "state/clear"),
            "state/save": self.create_client(PosesFile, "state/save"),
            "state/load": self.create_client(PosesFile, "state/load"),
        }
        self._wake = self.create_guard_condition(self._drain_actions)
        self.gui: WebGui | None = None
        if p.gui_enabled:
            self._spring = HandleSpring.create(
                stiffness=p.handle_stiffness,
                torque_stiffness=p.handle_torque_stiffness,
                max_force=p.handle_max_force,
                max_torque=p.handle_max_torque,
                rest_position=p.handle_position,
                rest_rpy=p.handle_rotation_rpy,
            )
            self._wrench_pub = self.create_publisher(
                WrenchStamped, "handle/applied_wrench", WRENCH_QOS
            )
            self.gui = WebGui(
                host=p.gui_host,
                port=p.gui_port,
                visuals=parse_link_visuals(urdf),
                joints=parse_joints(urdf),
                spring=self._spring,
                handle_scale=p.handle_scale,
                on_action=self._enqueue,
                record_axes_length=p.record_axes_length,
            )
            self.create_timer(1.0 / p.handle_publish_rate, self._publish_handle)
            self.get_logger().info(f"browser GUI: {self.gui.url}")
        self.create_timer(1.0 / p.visualization_rate, self._visualize)

    # --- inputs ------------------------------------------------------------------------

    def _on_status(self, msg: ControllerStatus) -> None:
        self._status = msg
        self._status_time = time.monotonic()

    def _on_buttons(self, msg: ButtonState) -> None:
        self._buttons = msg

    def _on_records(self, msg: RecordedPoseArray) -> None:
        records = []
        for record in msg.records:
            p, o = record.pose.position, record.pose.orientation
            try:
                rotation = quaternion_to_rotation((o.x, o.y, o.z, o.w))
            except LtscError:
                continue  # a zero or non-finite quaternion cannot be drawn
            records.append((np.array([p.x, p.y, p.z]), rotation))
        self._records = tuple(records)

    def _update_configuration(self) -> None:
        msg = _take_latest(self._joint_states)
        if msg is None:
            return
        q = np.zeros(self._kinematics.nq) if self._q is None else self._q.copy()
        names = msg.name or self._kinematics.joint_names
        for name, value in zip(names, msg.position, strict=False):
            index = self._joint_index.get(name)
            if index is not None and math.isfinite(value):
                q[index] = value
        self._q = q

    def _load_scenario(self, value: str, *, fatal: bool) -> ScenarioView | None:
        """The scenario of a scenario_file value (package:// or a path; empty: none)."""
        try:
            path = resolve_scenario_file(value)
            return None if path is None else load_scenario_view(path)
        except LtscError as exc:
            if fatal:
                raise
            self.get_logger().error(f"scenario {value!r}: {exc}")
            return None

    # --- outputs -----------------------------------------------------------------------

    def _status_view(self) -> StatusView:
        alive = time.monotonic() - self._status_time < self.params.status_timeout
        return status_view_from_messages(self._status, self._buttons, controller_alive=alive)

    def _visualize(self) -> None:
        self._update_configuration()
        if self._q is not None:
            tip = self._kinematics.frame_positions(self._q, [self._kinematics.tip_frame])[0]
            self._trail.push(tip)
        status = self._status_view()
        scenario = self._scenario
        scene = SceneData(
            obstacles=scenario.obstacles if scenario else (),
            target=scenario.target if scenario else None,
            records=self._records,
            trail=self._trail.points,
            status=status,
        )
        specs = build_markers(scene, record_axes_length=self.params.record_axes_length)
        stamp = self.get_clock().now().to_msg()
        self._markers_pub.publish(self._marker_builder.build(specs, stamp))
        if self.gui is not None:
            if self._q is not None:
                self.gui.set_robot(dict(zip(self._kinematics.joint_names, self._q, strict=True)))
            self.gui.set_scene(scene)
            now = time.monotonic()
            if now - self._last_panel >= STATUS_PANEL_PERIOD:
                self._last_panel = now
                drawn = self._scenario.name if self._scenario is not None else ""
                self.gui.set_status(status, drawn_scenario=drawn)
                heard = self._wrench_pub.get_subscription_count() > 0
                self.gui.set_handle_wrench(self._wrench, heard=heard)
        self._expire_calls()

    def _publish_handle(self) -> None:
        assert self.gui is not None
        grip = self.gui.grip.snapshot()
        if grip.held:
            self._wrench = self._spring.wrench_from_wxyz(grip.position, grip.wxyz)
            self._zeros_due = 0
        elif grip.released or self._zeros_due > 0:
            self._wrench = np.zeros(6)
            self._zeros_due = RELEASE_ZEROS - 1 if grip.released else self._zeros_due - 1
        else:
            return  # not held: leave the topic to other publishers
        msg = WrenchStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.params.handle_frame_id
        f, t = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in self._wrench)
        self._wrench_pub.publish(msg)

    # --- GUI actions -> services ------------------------------------------------------

    def _enqueue(self, action: GuiAction) -> None:
        """Called on viser's threads: queue and wake the executor, nothing else."""
        self._actions.put(action)
        self._wake.trigger()

    def _drain_actions(self) -> None:
        while True:
            try:
                action = self._actions.get_nowait()
            except queue.Empty:
                return
            self._start_action(action)

    def _start_action(self, action: GuiAction) -> None:
        if action.kind == "press":
            name = "red button" if action.value == PressButton.Request.RED else "green button"
            self._call(
                "handle/press",
                PressButton.Request(button=action.value),
                "handle/press",
                lambda r: (r.success, r.message or f"{name} pressed"),
            )
        elif action.kind == "set_mode":
            self._call(
                "controller/set_mode",
                SetMode.Request(mode=action.value),
                "mode",
                lambda r: (r.success, r.message or "set"),
                on_failure=self._show_mode,
            )
        elif action.kind == "load_scenario":
            request = LoadScenario.Request(path=action.path, reset_configuration=action.flag)
            self._call(
                "controller/load_scenario",
                request,
                "load scenario",
                lambda r: self._scenario_loaded(action.path, r),
            )
        elif action.kind == "clear_records":
            self._call(
                "state/clear",
                Trigger.Request(),
                "clear records",
                lambda r: (r.success, r.message or "cleared"),
            )
        elif action.kind in ("save_records", "load_records"):
            verb = action.kind.split("_")[0]
            self._call(
                f"state/{verb}",
                PosesFile.Request(path=action.path),
                f"{verb} records",
                lambda r: (r.success, f"{r.count} records, {r.path}" if r.success else r.message),
            )
        else:  # a GUI bug, not a user error
            self.get_logger().error(f"unknown GUI action {action.kind!r}")

    def _show_mode(self) -> None:
        if self.gui is not None:
            self.gui.show_mode()

    def _scenario_loaded(self, requested: str, response: Any) -> tuple[bool, str]:
        if not response.success:
            return False, response.message
        # the controller loaded it: draw the same file (or none, for an empty value)
        self._scenario = self._load_scenario(requested or self._default_scenario, fatal=False)
        self._trail.clear()
        return True, f"scenario {response.name!r} loaded" + (
            f" ({response.message})" if response.message else ""
        )

    def _call(
        self,
        service: str,
        request: Any,
        what: str,
        describe_answer: Callable[[Any], tuple[bool, str]],
        on_failure: Callable[[], None] | None = None,
    ) -> None:
        client = self._service_clients[service]
        full_name = self.resolve_service_name(service)
        if not client.service_is_ready():
            self._report(False, f"{what}: no {full_name} service (is its node running?)")
            if on_failure is not None:
                on_failure()
            return

        def on_answer(response: Any) -> None:
            ok, text = describe_answer(response)
            self._report(ok, f"{what}: {text}")
            if not ok and on_failure is not None:
                on_failure()

        future = client.call_async(request)
        pending = _PendingCall(
            what=f"{what} ({full_name})",
            future=future,
            client=client,
            deadline=time.monotonic() + self.params.service_timeout,
            on_answer=on_answer,
        )
        self._pending.append(pending)
        future.add_done_callback(lambda f: self._answered(pending, f))

    def _answered(self, pending: _PendingCall, future: Any) -> None:
        if pending not in self._pending:
            return  # already timed out
        self._pending.remove(pending)
        if future.cancelled():
            return
        exc = future.exception()
        if exc is not None:
            self._report(False, f"{pending.what}: {exc}")
            return
        pending.on_answer(future.result())

    def _expire_calls(self) -> None:
        now = time.monotonic()
        for pending in [c for c in self._pending if now >= c.deadline]:
            self._pending.remove(pending)
            pending.client.remove_pending_request(pending.future)
            pending.future.cancel()
            self._report(
                False, f"{pending.what}: no answer within {self.params.service_timeout:g} s"
            )

    def _report(self, ok: bool, text: str) -> None:
        # Two call sites: rclpy refuses one call site logging at two severities.
        if ok:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        if self.gui is not None:
            self.gui.show_message(text, ok=ok)

    def close(self) -> None:
        if self.gui is not None:
            self.gui.stop()
            self.gui = None
        self._poll_node.destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``gui_bridge_node`` (``ros2 run ltsc_gui_bridge gui_bridge_node``)."""
    return run_node(GuiBridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
