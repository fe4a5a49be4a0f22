"""The ltsc node graph on a ROS 2 Jazzy install: ``ros2 launch ltsc_control ltsc.launch.py``.

The same nodes, parameter files and options as ``ltsc launch`` (which is what this
repository's wheels-only environment uses, as it has no launch_ros), read from the same
place: each node module's ``DESCRIPTION`` (``ltsc_control.cli.launch.graph``) and the same
option-to-parameter rule (``launch_overrides``):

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
from ltsc_control.cli.launch import GUI_NODE, graph, input_sources, launch_overrides


def _nodes(context: LaunchContext) -> list[Node]:
    namespace = LaunchConfiguration("namespace").perform(context)
    scenario = LaunchConfiguration("scenario").perform(context)
    input_source = LaunchConfiguration("input_source").perform(context)
    profile = LaunchConfiguration("profile").perform(context)
    gui = LaunchConfiguration("gui").perform(context).lower() in ("true", "1", "yes")
    nodes = []
    for description in graph():
        if description.name == GUI_NODE and not gui:
            continue
        parameters: list[str | dict[str, str]] = [
            os.path.join(
                get_package_share_directory(description.package), description.defaults_file
            )
        ]
        overrides = launch_overrides(
            description, scenario=scenario, input_source=input_source, profile=profile
        )
        if overrides:
            parameters.append(dict(overrides))
        nodes.append(
            Node(
                package=description.package,
                executable=description.executable,
                name=description.name,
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
                description=f"handle input: {', '.join(input_sources())} (empty: the YAML's)",
            ),
            DeclareLaunchArgument(
                "profile", default_value="", description="force profile for input_source profile"
            ),
            DeclareLaunchArgument("gui", default_value="true", description=f"start {GUI_NODE}"),
            OpaqueFunction(function=_nodes),
        ]
    )
