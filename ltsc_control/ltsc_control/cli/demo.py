"""``ltsc demo``: the paper scenario with the scripted operator, narrated on the terminal.

Runs the graph of ``ltsc launch`` (the GUI included unless ``--no-gui``) with the paper
scenario (``ltsc_control/scenarios/paper.yaml``) and the handle simulator playing
``ltsc_ftsensor_sim/config/profiles/paper_demo.yaml``: push to the target in naive mode,
reshape the arm in null space, record, then reach the target again in learned mode. The
state node keeps this run's records in a fresh file of its own, so the demo neither reads
nor changes the user's pose library.

While it runs, a monitor node in this process prints every change of mode, records, limits,
collision and target, and once a second the tip's distance to the target. It stops after
``--duration`` seconds (default: the profile's length plus a few seconds) or on Ctrl-C.
"""

from __future__ import annotations

import math
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import yaml

from ltsc_control.cli.launch import (
    GUI_NODE,
    LaunchConfig,
    Launcher,
    build_children,
    graph,
    missing_defaults,
    node_description,
)
from ltsc_control.core.modes import Mode

PROFILE = ("ltsc_ftsensor_sim", "config/profiles/paper_demo.yaml")
END_MARGIN = 5.0  # s after the profile's end, for the arm to settle and the last status
REPORT_PERIOD = 1.0  # s between progress lines


@dataclass
class _Latest:
    """The newest status and tip pose, written by the monitor's executor thread."""

    status: Any = None
    pose: Any = None
    buttons: Any = None


class DemoMonitor:
    """Subscribes to status, ee_pose and handle/buttons; formats what changed."""

    def __init__(self, namespace: str, scenario: Any, out: TextIO) -> None:
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions

        from ltsc_msgs.msg import ButtonState, ControllerStatus

        self._scenario = scenario
        self._out = out
        self._latest = _Latest()
        self._lock = threading.Lock()
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(
            "ltsc_demo_monitor", namespace=namespace, context=self.context
        )
        newest = QoSProfile(  # matches reliable and best-effort publishers; only the newest
            history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
        )
        self.node.create_subscription(ControllerStatus, "status", self._keep("status"), newest)
        self.node.create_subscription(PoseStamped, "ee_pose", self._keep("pose"), newest)
        self.node.create_subscription(ButtonState, "handle/buttons", self._keep("buttons"), newest)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name="demo-monitor", daemon=True)
        self._thread.start()
        self._shown: dict[str, Any] = {}
        self._started = time.monotonic()
        self._last_report = 0.0
        self.reached_in: list[str] = []  # modes in which the target was reached
        self.collided = False

    def _keep(self, field: str) -> Any:
        def store(msg: Any) -> None:
            with self._lock:
                setattr(self._latest, field, msg)

        return store

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.1)
            except Exception:  # the context went away under us: the demo is ending
                if self.context.ok():
                    raise
                return

    def _say(self, text: str) -> None:
        print(f"[{time.monotonic() - self._started:6.1f} s] {text}", file=self._out, flush=True)

    def tip_error(self, pose: Any) -> tuple[float, float] | None:
        """Distance (m) and angle (deg) from the tip to the scenario's target."""
        if pose is None:
            return None
        from ltsc_control.conversions import position_rotation_from_pose
        from ltsc_control.core.scenario import target_error

        position, rotation = position_rotation_from_pose(pose.pose)
        distance, angle = target_error(position, rotation, self._scenario)
        return distance, math.degrees(angle)

    def tick(self) -> None:
        """Print what changed since the last tick, and a progress line every second."""
        with self._lock:
            status, pose, buttons = self._latest.status, self._latest.pose, self._latest.buttons
        if status is None:
            if self._shown.get("waiting") is None:
                self._shown["waiting"] = True
                self._say("waiting for the controller's status ...")
            return
        try:
            mode = Mode(status.mode).name
        except ValueError:  # a controller newer than this tool
            mode = str(status.mode)
        limits = [
            name
            for name, on in (
                ("joint", status.joint_limit),
                ("workspace", status.workspace_limit),
                ("null space", status.null_space_limit),
            )
            if on
        ]
        changes = {
            "mode": mode,
            "records": status.recorded_count,
            "limits": ", ".join(limits) or "none",
            "collision": "yes" if status.in_collision else "no",
            "target reached": "yes" if status.target_reached else "no",
        }
        if buttons is not None:
            changes["buttons"] = f"red x{buttons.red_presses}, green x{buttons.green_presses}"
        for name, value in changes.items():
            if self._shown.get(name) != value:
                before = self._shown.get(name)
                self._shown[name] = value
                self._say(f"{name}: {value}" if before is None else f"{name}: {before} -> {value}")
        if status.in_collision:
            self.collided = True
        if status.target_reached and mode not in self.reached_in:
            self.reached_in.append(mode)
        now = time.monotonic()
        if now - self._last_report >= REPORT_PERIOD:
            self._last_report = now
            error = self.tip_error(pose)
            where = (
                f"tip to target {error[0] * 100:.1f} cm, {error[1]:.1f} deg"
                if error is not None
                else "tip pose not received yet"
            )
            stale = ", input stale" if status.input_stale else ""
            self._say(
                f"{mode:<10} {where}; records {status.recorded_count}; limits "
                f"{changes['limits']}; loop {status.loop_rate_hz:.0f} Hz{stale}"
            )

    def close(self) -> None:
        from rclpy.utilities import try_shutdown

        try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)


def gui_url() -> str:
    """Where the bridge serves the browser GUI, from its defaults YAML (127.0.0.1:8080)."""
    from ltsc_control.resources import ResourceNotFoundError, resource_path

    host, port = "127.0.0.1", 8080
    try:
        gui = node_description(GUI_NODE)
        data = yaml.safe_load(
            resource_path(gui.package, gui.defaults_file).read_text(encoding="utf-8")
        )
        values = next(iter(data.values()))["ros__parameters"]
        host, port = values.get("gui_host", host), values.get("gui_port", port)
    except (ResourceNotFoundError, OSError, yaml.YAMLError, AttributeError, KeyError, TypeError):
        pass
    return f"http://{host}:{port}"


def run_demo(
    *,
    duration: float | None = None,
    gui: bool = True,
    namespace: str = "ltsc",
    out: TextIO | None = None,
) -> int:
    """The ``ltsc demo`` command; returns the launcher's exit status."""
    from ltsc_ftsensor_sim.sensor.force_profile import ForceProfile

    from ltsc_control.core.scenario import DEFAULT_SCENARIO_FILE, load_scenario
    from ltsc_control.resources import resolve_scenario_file, resource_path

    log = out if out is not None else sys.stdout
    scenario_file = resolve_scenario_file(DEFAULT_SCENARIO_FILE)
    assert scenario_file is not None  # a package:// name, never empty
    profile_file = resource_path(*PROFILE)
    scenario = load_scenario(scenario_file)
    profile = ForceProfile.load(profile_file)
    with tempfile.TemporaryDirectory(prefix="ltsc-demo-") as scratch:
        library = Path(scratch) / "pose_library.yaml"
        state_params = Path(scratch) / "demo.yaml"
        state_params.write_text(
            yaml.safe_dump({"/**/state": {"ros__parameters": {"library_file": str(library)}}}),
            encoding="utf-8",
        )
        nodes = [n.name for n in graph() if gui or n.name != GUI_NODE]
        config = LaunchConfig.from_options(
            only=nodes,
            namespace=namespace,
            params_files=[state_params],
            scenario=scenario_file,
            input_source="profile",
            profile=profile_file,
        )
        for node in missing_defaults(config):
            print(f"ltsc demo: warning: {node.name} has no {node.defaults_file}", file=log)
        length = duration if duration is not None else profile.duration + END_MARGIN
        print(
            f"ltsc demo: scenario {scenario.name!r} ({scenario_file})\n"
            f"ltsc demo: operator {profile_file.name}: {profile.description} "
            f"({profile.duration:g} s; starts when the controller listens)\n"
            f"ltsc demo: running for {length:g} s in namespace {config.namespace}; Ctrl-C stops",
            file=log,
            flush=True,
        )
        if gui:
            print(f"ltsc demo: GUI at {gui_url()} (open it in a browser)", file=log, flush=True)
        launcher = Launcher(build_children(config), log=sys.stderr)
        launcher.start()  # before the monitor's threads: the children fork from one thread
        monitor = DemoMonitor(config.namespace, scenario, log)
        try:
            status = launcher.supervise(duration=length, on_tick=monitor.tick, tick_period=0.2)
        finally:
            monitor.close()
        reached = ", ".join(monitor.reached_in) or "never"
        print(
            f"ltsc demo: target reached in: {reached}; collision seen: "
            f"{'yes' if monitor.collided else 'no'}",
            file=log,
            flush=True,
        )
        return status
