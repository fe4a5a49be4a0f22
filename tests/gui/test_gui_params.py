"""gui_bridge.yaml lists every declared default, and rcl applies it to the node in any namespace."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import from_mapping, to_mapping
from ltsc_gui_bridge.params import CONFIG_FILE, GuiBridgeParams, render_defaults_yaml

YAML = Path(__file__).resolve().parents[2] / "ltsc_gui_bridge" / "config" / "gui_bridge.yaml"
NODE_KEY = "/**/gui_bridge"


def _file_values(path: Path = YAML) -> dict:
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert list(data) == [NODE_KEY]
    assert list(data[NODE_KEY]) == ["ros__parameters"]
    return data[NODE_KEY]["ros__parameters"]


def test_yaml_equals_the_declared_defaults():
    assert _file_values() == to_mapping(GuiBridgeParams())


def test_yaml_values_validate():
    assert from_mapping(GuiBridgeParams, _file_values()) == GuiBridgeParams()


def test_yaml_is_what_the_generator_writes():
    assert CONFIG_FILE.resolve() == YAML.resolve()
    assert YAML.read_text(encoding="utf-8") == render_defaults_yaml()


@pytest.mark.ros
def test_shared_defaults_are_the_controllers_and_the_handles():
    from ltsc_control.core.controller import ControllerParams
    from ltsc_control.core.twist import TwistParams
    from ltsc_control.nodes.controller_node import ControllerNodeParams
    from ltsc_ftsensor_sim.params import FtSensorSimParams

    ours, controller = GuiBridgeParams(), ControllerParams()
    assert ours.scenario_file == ControllerNodeParams().scenario_file
    assert (ours.robot_variant, ours.endoscope_length) == (
        controller.robot_variant,
        controller.endoscope_length,
    )
    assert ours.handle_rotation_rpy == TwistParams().handle_rotation_rpy
    assert ours.handle_frame_id == FtSensorSimParams().frame_id


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("gui_port", 70000, "gui_port"),
        ("visualization_rate", 1000.0, "visualization_rate"),
        ("robot_variant", "ur5", "robot_variant"),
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
        params = declare_parameters(node)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert params.gui_port == 8123
    assert params.handle_stiffness == 111.0
    assert params.handle_position == (0.1, 0.2, 0.3)
    assert params.robot_variant == GuiBridgeParams().robot_variant
