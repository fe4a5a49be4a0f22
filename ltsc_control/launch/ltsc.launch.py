"""The ltsc node graph on a ROS 2 Jazzy install: ``ros2 launch ltsc_control ltsc.launch.py``.

The same four nodes, parameter files and options as ``ltsc launch`` (which is what this
repository's wheels-only environment uses, as it has no launch_ros):

    ros2 launch ltsc_control ltsc.launch.py namespace:=ltsc \
        scenario:=/path/scenario.yaml input_source:=profile profile:=/path/profile.yaml gui:=true

Empty ``scenario`` / ``input_source`` / ``profile`` keep the values of the nodes' YAML files.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (package, executable, node name, defaults YAML in the package's share folder)
GRAPH = (
    ("ltsc_ftsensor_sim", "ftsensor_sim_node", "ftsensor_sim", "config/ftsensor_sim.yaml"),
    ("ltsc_control", "controller_node", "controller", "config/controller.yaml"),
    ("ltsc_control", "state_node", "state", "config/state.yaml"),
    ("ltsc_gui_bridge", "gui_bridge_node", "gui_bridge", "config/gui_bridge.yaml"),
)
SCENARIO_NODES = ("controller", "gui_bridge")  # nodes with a scenario_file parameter
HANDLE_NODE = "ftsensor_sim"  # takes input_source and profile_file


def _nodes(context: LaunchContext) -> list[Node]:
    namespace = LaunchConfiguration("namespace").perform(context)
    scenario = LaunchConfiguration("scenario").perform(context)
    input_source = LaunchConfiguration("input_source").perform(context)
    profile = LaunchConfiguration("profile").perform(context)
    gui = LaunchConfiguration("gui").perform(context).lower() in ("true", "1", "yes")
    nodes = []
    for package, executable, name, params_file in GRAPH:
        if name == "gui_bridge" and not gui:
            continue
        parameters: list[str | dict[str, str]] = [
            os.path.join(get_package_share_directory(package), params_file)
        ]
        overrides = {}
        if scenario and name in SCENARIO_NODES:
            overrides["scenario_file"] = scenario
        if name == HANDLE_NODE and input_source:
            overrides["input_source"] = input_source
        if name == HANDLE_NODE and profile:
            overrides["profile_file"] = profile
        if overrides:
            parameters.append(overrides)
        nodes.append(
            Node(
                package=package,
                executable=executable,
                name=name,
                namespace=namespace,
                parameters=parameters,
                output="screen",
                emulate_tty=True,
            )
        )
    return nodes


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="ltsc", description="graph namespace"),
            DeclareLaunchArgument(
                "scenario", default_value="", description="scenario YAML (empty: the YAML's)"
            ),
            DeclareLaunchArgument(
                "input_source",
                default_value="",
                description="handle input: zero, profile or topic (empty: the YAML's)",
            ),
            DeclareLaunchArgument(
                "profile", default_value="", description="force profile for input_source profile"
            ),
            DeclareLaunchArgument("gui", default_value="true", description="start gui_bridge"),
            OpaqueFunction(function=_nodes),
        ]
    )
