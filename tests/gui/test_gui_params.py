"""The GUI bridge's parameters: the shared groups, bad values refused, and the defaults file
reaching the node in any namespace (the file itself: tests/nodes/test_params_yaml.py)."""

from __future__ import annotations

import pytest
import yaml
from ltsc_control.cli.params_dump import defaults_path
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import from_mapping
from ltsc_control.core.robot_model import RobotParams
from ltsc_control.core.scenario import ScenarioParams
from ltsc_gui_bridge.gui_bridge_node import DESCRIPTION
from ltsc_gui_bridge.params import GuiBridgeParams

NODE_KEY = "/**/gui_bridge"


def _file_values() -> dict:
    data = yaml.safe_load(defaults_path(DESCRIPTION).read_text(encoding="utf-8"))
    return dict(data[NODE_KEY]["ros__parameters"])


def test_the_bridge_declares_the_shared_robot_and_scenario_groups() -> None:
    assert DESCRIPTION.parameter_classes == (RobotParams, ScenarioParams, GuiBridgeParams)
    assert set(DESCRIPTION.read_only) == set(DESCRIPTION.parameter_names)  # read at start


def test_shared_defaults_are_the_controllers_and_the_handles():
    from ltsc_control.core.twist import TwistParams
    from ltsc_ftsensor_sim.params import FtSensorSimParams

    ours = GuiBridgeParams()
    assert ours.handle_rotation_rpy == TwistParams().handle_rotation_rpy
    assert ours.handle_frame_id == FtSensorSimParams().frame_id


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("gui_port", 70000, "gui_port"),
        ("visualization_rate", 1000.0, "visualization_rate"),
        ("handle_position", [0.0, 0.0], "handle_position"),
        ("handle_stiffness", -1.0, "handle_stiffness"),
        ("no_such_parameter", 1, "no_such_parameter"),
    ],
)
def test_bad_values_are_refused_naming_the_parameter(name, value, match):
    with pytest.raises(ParameterError, match=match):
        from_mapping(GuiBridgeParams, {name: value})


@pytest.mark.ros
def test_params_file_reaches_the_node_in_a_namespace(tmp_path):
    import rclpy
    from ltsc_gui_bridge.gui_bridge_node import declare_parameters

    values = _file_values()
    values.update(gui_port=8123, handle_stiffness=111.0, handle_position=[0.1, 0.2, 0.3])
    changed = tmp_path / "gui_bridge.yaml"
    changed.write_text(yaml.safe_dump({NODE_KEY: {"ros__parameters": values}}), encoding="utf-8")
    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(changed)], context=context)
    try:
        node = rclpy.create_node("gui_bridge", namespace="/some/where", context=context)
        settings = declare_parameters(node)
        params, robot = settings.get(GuiBridgeParams), settings.get(RobotParams)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert params.gui_port == 8123
    assert params.handle_stiffness == 111.0
    assert params.handle_position == (0.1, 0.2, 0.3)
    assert robot == RobotParams()
