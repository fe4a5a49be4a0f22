"""The ``ltsc`` command's pure parts: environment, executables, graph arguments, bag names/types."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from ltsc_control.cli import launch as graph
from ltsc_control.cli.bag import resolve_topic, retarget_topic
from ltsc_control.cli.bag_types import bag_typestore, find_msg_file
from ltsc_control.cli.environment import (
    BOOTSTRAP_GUARD,
    find_executable,
    list_executables,
    ros_wheels_environment,
)
from ltsc_control.cli.errors import CliError, ExecutableNotFoundError
from ltsc_control.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]


def _interpreter_starts(env: dict[str, str]) -> int:
    """How many times the interpreter starts for one ``python -c pass`` (each start imports
    ``encodings``; the bootstrapper's re-exec is a second start)."""
    out = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "pass"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return sum(1 for line in out.stderr.splitlines() if line.rstrip().endswith("| encodings"))


def test_child_environment_is_what_the_bootstrapper_sets_and_skips_its_reexec() -> None:
    from ros_wheels_bootstrapper import get_ros_paths  # the guard is set in this process

    bare = {k: v for k, v in os.environ.items() if k not in (BOOTSTRAP_GUARD, "LD_LIBRARY_PATH")}
    assert _interpreter_starts(bare) == 2  # the cost being avoided
    prepared = ros_wheels_environment(bare)
    assert prepared[BOOTSTRAP_GUARD] == "1"
    assert set(prepared["LD_LIBRARY_PATH"].split(os.pathsep)) == set(
        get_ros_paths().split(os.pathsep)
    ) | set(os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep)) - {""}
    assert _interpreter_starts(prepared) == 1


def test_child_environment_keeps_existing_library_paths_without_duplicates() -> None:
    env = ros_wheels_environment({"LD_LIBRARY_PATH": f"/opt/x{os.pathsep}{sys.prefix}/lib"})
    parts = env["LD_LIBRARY_PATH"].split(os.pathsep)
    assert "/opt/x" in parts
    assert len(parts) == len(set(parts))
    assert parts[0] == f"{sys.prefix}/lib"


def test_executables_resolve_like_ros2_run() -> None:
    exe = find_executable("ltsc_control", "controller_node")
    assert exe.entry_point == "ltsc_control.nodes.controller_node:main"
    assert exe.command(["--ros-args"]) == [
        sys.executable,
        "-m",
        "ltsc_control.cli.main",
        "run",
        "ltsc_control",
        "controller_node",
        "--ros-args",
    ]
    assert "ftsensor_sim_node" in list_executables("ltsc_ftsensor_sim")
    with pytest.raises(ExecutableNotFoundError, match="controller_node, ltsc, state_node"):
        find_executable("ltsc_control", "no_such_node")
    with pytest.raises(ExecutableNotFoundError, match="package 'no_such_package' not found"):
        find_executable("no_such_package", "x")


def test_ltsc_run_reports_an_unknown_executable_with_the_list(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "ltsc_control.cli.main", "run", "ltsc_ftsensor_sim", "nope"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert out.returncode == 2
    assert "has no executable 'nope'; its executables: ftsensor_sim_node" in out.stderr


def test_namespaces_and_node_selection() -> None:
    assert graph.normalize_namespace("ltsc") == "/ltsc"
    assert graph.normalize_namespace("/a/b/") == "/a/b"
    assert graph.normalize_namespace("") == "/"
    with pytest.raises(CliError, match="namespace"):
        graph.normalize_namespace("9lives")
    assert [n.name for n in graph.select_nodes(None)] == [
        "ftsensor_sim",
        "controller",
        "state",
        "gui_bridge",
    ]
    chosen = graph.select_nodes(["state,controller_node"])
    assert [n.name for n in chosen] == ["controller", "state"]
    with pytest.raises(CliError, match="unknown node 'rviz'"):
        graph.select_nodes(["rviz"])


def test_node_arguments_carry_namespace_files_and_overrides_last(tmp_path: Path) -> None:
    extra = tmp_path / "extra.yaml"
    extra.write_text("/**:\n  ros__parameters: {}\n", encoding="utf-8")
    scenario = tmp_path / "scene.yaml"
    scenario.write_text("x: 1\n", encoding="utf-8")
    config = graph.LaunchConfig.from_options(
        namespace="lab",
        params_files=[extra],
        scenario=scenario,
        input_source="topic",
        profile=scenario,
    )
    by_name = {n.name: n for n in config.nodes}
    sim = graph.ros_arguments(by_name["ftsensor_sim"], config)
    assert sim[:3] == ["--ros-args", "-r", "__ns:=/lab"]
    files = [sim[i + 1] for i, a in enumerate(sim) if a == "--params-file"]
    assert files[-1] == str(extra.resolve())
    assert sim[-4:] == [
        "-p",
        "input_source:='topic'",
        "-p",
        f"profile_file:='{scenario.resolve()}'",
    ]
    controller = graph.ros_arguments(by_name["controller"], config)
    assert controller[-2:] == ["-p", f"scenario_file:='{scenario.resolve()}'"]
    assert "input_source" not in " ".join(controller)
    state = graph.ros_arguments(by_name["state"], config)
    assert "-p" not in state
    with pytest.raises(CliError, match="--scenario: no such file"):
        graph.LaunchConfig.from_options(scenario=tmp_path / "missing.yaml")
    with pytest.raises(CliError, match="--input-source"):
        graph.LaunchConfig.from_options(input_source="keyboard")


def test_every_graph_node_has_an_executable_and_its_defaults_file() -> None:
    for node in graph.graph():
        assert find_executable(node.package, node.executable).entry_point
        assert (ROOT / node.package / node.defaults_file).is_file(), node.defaults_file
        assert graph.defaults_file(node) == ROOT / node.package / node.defaults_file


def test_parser_knows_every_command() -> None:
    parser = build_parser()
    args = parser.parse_args(["run", "ltsc_control", "state_node", "--ros-args", "-r", "a:=b"])
    assert args.args == ["--ros-args", "-r", "a:=b"]
    args = parser.parse_args(["bag", "record", "-o", "x", "joint_states", "--storage", "sqlite3"])
    assert (args.topics, args.storage) == (["joint_states"], "sqlite3")
    args = parser.parse_args(["bag", "play", "x", "--rate", "2", "--loop", "--topics", "a", "b"])
    assert (args.rate, args.loop, args.topics) == (2.0, True, ["a", "b"])
    with pytest.raises(SystemExit):
        parser.parse_args(["bag", "play", "x", "--rate", "0"])


def test_topic_names_resolve_against_the_namespace() -> None:
    assert resolve_topic("handle/wrench", "ltsc") == "/ltsc/handle/wrench"
    assert resolve_topic("joint_states", "/") == "/joint_states"
    assert resolve_topic("/abs/topic", "ltsc") == "/abs/topic"
    with pytest.raises(CliError):
        resolve_topic("~private", "ltsc")
    assert retarget_topic("/ltsc/joint_states", "/ltsc", "/other") == "/other/joint_states"
    assert retarget_topic("/elsewhere/x", "/ltsc", "/other") == "/elsewhere/x"
    assert retarget_topic("/x", "/", "/other") == "/other/x"


@pytest.mark.parametrize(
    "msgtype",
    [
        "ltsc_msgs/msg/ButtonState",
        "ltsc_msgs/msg/ControllerStatus",
        "ltsc_msgs/msg/RecordedPose",
        "ltsc_msgs/msg/RecordedPoseArray",
        "geometry_msgs/msg/WrenchStamped",
        "sensor_msgs/msg/JointState",
    ],
)
def test_bag_type_hashes_equal_the_ones_rosidl_generated(msgtype: str) -> None:
    typestore = bag_typestore([msgtype])
    package, _, name = msgtype.split("/")
    description = Path(sys.prefix) / "share" / package / "msg" / f"{name}.json"
    hashes = json.loads(description.read_text(encoding="utf-8"))["type_hashes"]
    expected = next(h["hash_string"] for h in hashes if h["type_name"] == msgtype)
    assert typestore.hash_rihs01(msgtype) == expected


def test_unknown_message_types_are_a_clear_error() -> None:
    assert find_msg_file("ltsc_msgs/msg/ButtonState") is not None
    with pytest.raises(CliError, match="no definition of message type 'nope_msgs/msg/X'"):
        bag_typestore(["nope_msgs/msg/X"])


def test_launch_with_the_gui_takes_the_virtual_handle_as_force_source(tmp_path: Path) -> None:
    assert graph.LaunchConfig.from_options().input_source == "topic"
    headless = graph.LaunchConfig.from_options(only=["ftsensor_sim", "controller", "state"])
    assert headless.input_source is None  # the YAML's input_source (zero) applies
    extra = tmp_path / "mine.yaml"
    extra.write_text("/**/ftsensor_sim:\n  ros__parameters:\n    input_source: zero\n")
    assert graph.LaunchConfig.from_options(params_files=[extra]).input_source is None
