"""Parameters of the GUI bridge itself, declared once (defaults, units, bounds).

The node declares them with the shared ``RobotParams`` and ``ScenarioParams`` (see
``gui_bridge_node.DESCRIPTION``); ``config/gui_bridge.yaml`` lists every default
(``ltsc params defaults`` writes it; a test checks they agree). No rclpy here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ltsc_control.core.params import param, validate_fields

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class GuiBridgeParams:
    """What the bridge shows, where it serves the page, and how the virtual handle pushes."""

    visualization_rate: float = param(
        30.0,
        unit="Hz",
        description="rate of the markers topic and of the browser scene updates",
        minimum=1.0,
        maximum=120.0,
    )
    trail_length: int = param(
        400,
        unit="points",
        description="number of tip positions kept in the tip trail",
        minimum=2,
        maximum=100000,
    )
    trail_min_step: float = param(
        0.002,
        unit="m",
        description="a tip position joins the trail when it is this far from the last one",
        minimum=0.0,
    )
    trail_max_jump: float = param(
        0.05,
        unit="m",
        description="a longer tip step between two updates is a jump (set_configuration, "
        "scenario reset), not motion: the trail starts anew",
        minimum=0.0,
        exclusive_minimum=True,
    )
    record_axes_length: float = param(
        0.06,
        unit="m",
        description="length of the axes drawn for each recorded pose",
        minimum=0.0,
        exclusive_minimum=True,
    )
    gui_enabled: bool = param(
        True,
        unit="",
        description="serve the browser GUI (false: ROS topics only, e.g. for RViz)",
    )
    gui_host: str = param(
        "127.0.0.1",
        unit="",
        description="address the browser GUI listens on (127.0.0.1: this machine only)",
    )
    gui_port: int = param(
        8080,
        unit="",
        description="TCP port of the browser GUI; 0 picks a free one (printed at start)",
        minimum=0,
        maximum=65535,
    )
    service_timeout: float = param(
        5.0,
        unit="s",
        description="a service call from the GUI fails with a message after this time",
        minimum=0.0,
        exclusive_minimum=True,
    )
    status_timeout: float = param(
        1.0,
        unit="s",
        description="the GUI reports the controller as silent after this long without status",
        minimum=0.0,
        exclusive_minimum=True,
    )
    handle_stiffness: float = param(
        250.0,
        unit="N/m",
        description="spring constant of the virtual handle: force per displacement from rest",
        equation="f = k_f Δp",
        minimum=0.0,
    )
    handle_torque_stiffness: float = param(
        3.0,
        unit="N·m/rad",
        description="torsion constant of the virtual handle: torque per rotation from rest "
        "(rotation vector)",
        equation="τ = k_τ θ u",
        minimum=0.0,
    )
    handle_max_force: float = param(
        60.0,
        unit="N",
        description="the virtual handle's force norm is capped here (direction kept)",
        minimum=0.0,
    )
    handle_max_torque: float = param(
        3.0,
        unit="N·m",
        description="the virtual handle's torque norm is capped here (direction kept)",
        minimum=0.0,
    )
    handle_publish_rate: float = param(
        100.0,
        unit="Hz",
        description="rate of handle/applied_wrench while the virtual handle is held",
        minimum=1.0,
        maximum=1000.0,
    )
    handle_position: tuple[float, float, float] = param(
        (0.25, -0.65, 0.35),
        unit="m",
        description="rest position of the virtual handle in the base frame (where it is drawn)",
        length=3,
    )
    handle_rotation_rpy: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0),
        unit="rad",
        description="roll, pitch, yaw of the handle frame in the base frame (the same as the "
        "controller's); the gizmo's axes are the handle axes",
        minimum=-_TWO_PI,
        maximum=_TWO_PI,
        length=3,
    )
    handle_frame_id: str = param(
        "handle",
        unit="",
        description="frame_id written into handle/applied_wrench",
    )
    handle_scale: float = param(
        0.25,
        unit="m",
        description="size of the virtual handle gizmo in the 3D scene",
        minimum=0.0,
        exclusive_minimum=True,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
