"""``ltsc launch`` and ``ltsc run`` over real DDS: the graph starts in its namespace with the
options applied, Ctrl-C stops every node, a node that dies (or cannot start) stops the rest
with a message naming it, and ``ltsc run`` starts one node like ``ros2 run``."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from ltsc_cli import STARTUP, Commands, gone
from ros_graph import ROOT, wait_until

pytestmark = pytest.mark.ros


@pytest.fixture()
def run(ros_graph: Any, tmp_path: Path) -> Iterator[Commands]:
    env = dict(ros_graph.env, XDG_STATE_HOME=str(tmp_path / "state"))  # state node's library
    commands = Commands(env, tmp_path)
    yield commands
    commands.close(failed=ros_graph.failed)


def _parameter(client: Any, node: str, name: str) -> Any:
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters

    answer = client.call(
        GetParameters, f"{node}/get_parameters", GetParameters.Request(names=[name])
    )
    assert len(answer.values) == 1
    value = answer.values[0]
    assert value.type == ParameterType.PARAMETER_STRING, value
    return value.string_value


def test_launch_starts_the_graph_in_its_namespace_and_ctrl_c_stops_every_node(
    ros_graph: Any, run: Any
) -> None:
    from geometry_msgs.msg import WrenchStamped
    from ltsc_control.nodes.state_node import LIBRARY_QOS
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    from ltsc_msgs.msg import RecordedPoseArray

    client = ros_graph.client
    joints = client.subscribe(JointState, "joint_states", qos_profile_sensor_data)
    wrench = client.subscribe(WrenchStamped, "handle/wrench", qos_profile_sensor_data)
    library = client.subscribe(RecordedPoseArray, "recorded_poses", LIBRARY_QOS)
    scenario = ROOT / "ltsc_control" / "scenarios" / "paper.yaml"
    launch = run(
        "launch",
        "--only",
        "ftsensor_sim,controller",
        "--only",
        "state",
        "--namespace",
        ros_graph.namespace,
        "--input-source",
        "topic",
        "--scenario",
        str(scenario),
    )
    pids = launch.pids()
    assert set(pids) == {"ftsensor_sim", "controller", "state"}
    wait_until(
        lambda: joints.count > 0 and wrench.count > 0 and library.count > 0,
        STARTUP,
        "joint_states, handle/wrench and recorded_poses from the launched graph",
    )
    startup = time.monotonic() - launch.started
    print(f"ltsc launch: three nodes up and publishing {startup:.2f} s after the command")
    assert _parameter(client, "ftsensor_sim", "input_source") == "topic"
    assert _parameter(client, "controller", "scenario_file") == str(scenario)
    assert f"ltsc launch: namespace {ros_graph.namespace}" in launch.output()

    launch.signal(signal.SIGINT)
    assert launch.wait() == 0, launch.output()
    assert all(gone(pid) for pid in pids.values())
    assert "SIGINT received: stopping all nodes" in launch.output()
    assert "exited unexpectedly" not in launch.output()


def test_a_node_that_dies_stops_the_others_with_a_message_naming_it(
    ros_graph: Any, run: Any
) -> None:
    from std_srvs.srv import Trigger

    launch = run("launch", "--only", "ftsensor_sim,state", "--namespace", ros_graph.namespace)
    pids = launch.pids()
    ros_graph.client.wait_for_service(Trigger, "state/clear", STARTUP)
    os.kill(pids["state"], signal.SIGKILL)
    assert launch.wait() == 1, launch.output()
    assert (
        f"node 'state' (ltsc_control state_node, pid {pids['state']}) exited unexpectedly "
        "with signal SIGKILL; stopping the other nodes" in launch.output()
    )
    assert gone(pids["ftsensor_sim"])


def test_a_node_that_cannot_start_stops_the_launch(
    ros_graph: Any, run: Any, tmp_path: Path
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**/ftsensor_sim:\n  ros__parameters:\n    input_source: keyboard\n")
    launch = run(
        "launch",
        "--only",
        "ftsensor_sim,state",
        "--namespace",
        ros_graph.namespace,
        "--params",
        str(bad),
    )
    pids = launch.pids()
    assert launch.wait(STARTUP) == 1, launch.output()
    output = launch.output()
    assert "ftsensor_sim: cannot start: input_source: must be one of" in output
    assert "node 'ftsensor_sim' (ltsc_ftsensor_sim ftsensor_sim_node" in output
    assert "exited unexpectedly with exit code 2" in output
    assert gone(pids["state"])


def test_launch_refuses_bad_options_before_starting_anything(ros_graph: Any, run: Any) -> None:
    launch = run("launch", "--only", "rviz", "--namespace", ros_graph.namespace)
    assert launch.wait() == 2
    assert "ltsc launch: error: --only: unknown node 'rviz'; nodes: ftsensor_sim" in launch.output()
    launch = run("launch", "--scenario", "/no/such/scenario.yaml")
    assert launch.wait() == 2
    assert "--scenario: no such file: /no/such/scenario.yaml" in launch.output()


def test_ltsc_run_starts_one_node_like_ros2_run(ros_graph: Any, run: Any) -> None:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data

    wrench = ros_graph.client.subscribe(
        WrenchStamped, f"{ros_graph.namespace}/run/handle/wrench_raw", qos_profile_sensor_data
    )
    node = run(
        "run",
        "ltsc_ftsensor_sim",
        "ftsensor_sim_node",
        "--ros-args",
        "-r",
        f"__ns:={ros_graph.namespace}/run",
        "-p",
        "frame_id:=grip",
    )
    first = wrench.wait_next(STARTUP, "handle/wrench_raw from ltsc run")
    assert first.header.frame_id == "grip"
    node.signal(signal.SIGINT)
    assert node.wait() == 0, node.output()
