"""Start-up and bad-input behaviour of controller_node and state_node as processes.

- A bad parameter value is a clear start-up error naming the parameter (exit status 2).
- A corrupt library file is kept aside and the state node starts empty; a failed load
  leaves the library untouched; save/load round trip.
- record_pose without a state node answers at once with success = false.
- The controller stamps with the system clock, or with /clock once use_sim_time is set.
"""

from __future__ import annotations

import math
import subprocess
import time
from typing import Any

import pytest
from ros_graph import RosGraph, wait_until

pytestmark = pytest.mark.ros


@pytest.mark.parametrize(
    ("executable", "parameter", "value", "expected"),
    [
        ("controller_node", "wrench_timeout", "-1.0", "wrench_timeout: must be > 0"),
        ("controller_node", "max_linear_speed", "1", "max_linear_speed: expected a floating"),
        ("controller_node", "scenario_file", "/nonexistent/s.yaml", "scenario_file: "),
        ("state_node", "rotation_threshold", "5.0", "rotation_threshold: must be <="),
    ],
)
def test_bad_parameter_is_a_start_up_error_naming_it(
    ros_graph: RosGraph, executable: str, parameter: str, value: str, expected: str
) -> None:
    node = ros_graph.add(f"bad_{parameter}", executable)
    argv = [*node.argv(), "-p", f"{parameter}:={value}"]  # verbatim, as typed by a user
    done = subprocess.run(argv, env=ros_graph.env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    assert expected in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


class LibraryClient:
    """Calls to a state node in ``<graph namespace>/lib``."""

    def __init__(self, graph: RosGraph) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from ltsc_msgs.msg import RecordedPoseArray

        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.client = graph.client
        self.library = graph.client.subscribe(RecordedPoseArray, "lib/recorded_poses", latched)

    def call(self, srv_type: Any, name: str, **fields: Any) -> Any:
        return self.client.call(srv_type, f"lib/{name}", srv_type.Request(**fields))

    def count(self) -> int:
        latest = self.library.latest
        return -1 if latest is None else len(latest.records)


def _record_msg(x: float) -> Any:
    from ltsc_msgs.msg import RecordedPose

    msg = RecordedPose()
    msg.pose.position.x, msg.pose.position.z = x, 0.5
    msg.pose.orientation.w = 1.0
    msg.joint_names = [f"iiwa_joint_{i}" for i in range(1, 8)]
    msg.joint_positions = [0.1 * i for i in range(7)]
    return msg


def test_corrupt_library_is_kept_aside_and_a_failed_load_changes_nothing(
    ros_graph: RosGraph,
) -> None:
    from ltsc_msgs.srv import AddRecord, PosesFile

    library_file = ros_graph.log_dir / "state" / "pose_library.yaml"
    library_file.parent.mkdir()
    corrupt = "format: ltsc-pose-library\nversion: 1\nrecords: [ {position: [0, 0"  # truncated
    library_file.write_text(corrupt)
    state = ros_graph.add(
        "state", "state_node", params={"library_file": str(library_file)}, sub_namespace="lib"
    ).start()
    lib = LibraryClient(ros_graph)
    wait_until(lambda: lib.count() == 0, 30.0, "an empty library from the state node")
    kept = list(library_file.parent.glob("pose_library.yaml.corrupt-*"))
    assert len(kept) == 1 and kept[0].read_text() == corrupt  # nothing lost
    assert "corrupt" in state.output() or "cannot read" in state.output()

    reply = lib.call(AddRecord, "state/add_record", record=_record_msg(0.4))
    assert reply.success and (reply.index, reply.count, reply.overwritten) == (0, 1, False)
    wait_until(lambda: lib.count() == 1, 5.0, "one record published")
    assert "records:" in library_file.read_text()  # persisted after the change
    reply = lib.call(AddRecord, "state/add_record", record=_record_msg(0.45))  # 5 cm: Eq. (1)
    assert reply.success and (reply.index, reply.count, reply.overwritten) == (0, 1, True)

    bad = _record_msg(math.nan)
    reply = lib.call(AddRecord, "state/add_record", record=bad)
    assert not reply.success and "finite" in reply.message and reply.count == 1

    (ros_graph.log_dir / "garbage.yaml").write_text("::: not yaml")
    reply = lib.call(PosesFile, "state/load", path=str(ros_graph.log_dir / "garbage.yaml"))
    assert not reply.success and "unchanged" in reply.message and reply.count == 1
    assert lib.count() == 1

    copy = ros_graph.log_dir / "copy" / "library.yaml"
    reply = lib.call(PosesFile, "state/save", path=str(copy))
    assert reply.success and reply.count == 1 and reply.path == str(copy)
    from std_srvs.srv import Trigger

    assert lib.call(Trigger, "state/clear").success
    wait_until(lambda: lib.count() == 0, 5.0, "the cleared library")
    reply = lib.call(PosesFile, "state/load", path=str(copy))
    assert reply.success and reply.count == 1, reply.message
    wait_until(lambda: lib.count() == 1, 5.0, "the loaded library")
    state.stop()
    restarted = state.start()
    wait_until(lambda: restarted.alive() and "1 record(s)" in restarted.output(), 30.0, "reload")


def test_record_pose_without_a_state_node_fails_at_once(ros_graph: RosGraph) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from ltsc_msgs.msg import ControllerStatus
    from ltsc_msgs.srv import RecordPose

    ros_graph.add(
        "controller",
        "controller_node",
        params={"scenario_file": "", "publish_robot_description": True},
    ).start()
    status = ros_graph.client.subscribe(ControllerStatus, "status")
    latched = QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    description = ros_graph.client.subscribe(String, "robot_description", latched)
    wait_until(lambda: status.latest is not None, 30.0, "the controller's status")
    assert status.latest.scenario == ""
    wait_until(lambda: description.latest is not None, 10.0, "the latched robot_description")
    assert "endoscope_tip" in description.latest.data
    started = time.monotonic()
    reply = ros_graph.client.call(RecordPose, "controller/record_pose")
    assert time.monotonic() - started < 1.0
    assert not reply.success and "state node is not running" in reply.message, reply.message


def test_controller_stamps_are_system_time_or_the_clock_topic_under_use_sim_time(
    ros_graph: RosGraph,
) -> None:
    from builtin_interfaces.msg import Time
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    ros_graph.add(
        "sim_controller", "controller_node", params={"scenario_file": ""}, sub_namespace="sim"
    ).start()
    client = ros_graph.client
    states = client.subscribe(JointState, "sim/joint_states")
    wait_until(lambda: states.latest is not None, 30.0, "the controller's joint_states")

    def stamp_ns() -> int:
        stamp = states.latest.header.stamp
        return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)

    def use_sim_time(on: bool) -> None:
        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=on)
        request = SetParameters.Request(parameters=[Parameter(name="use_sim_time", value=value)])
        result = client.call(SetParameters, "sim/controller/set_parameters", request).results[0]
        assert result.successful, result.reason

    def near_system_time() -> bool:  # the same clock: a stamp of the last ms, not of 1970
        return abs(stamp_ns() - time.time_ns()) < 1_000_000_000

    wait_until(near_system_time, 5.0, "joint_states stamped with the system clock")
    use_sim_time(True)
    clock = client.node.create_publisher(Clock, "/clock", 10)
    for sec, nanosec in ((1000, 0), (2000, 500_000_000)):
        expected = sec * 1_000_000_000 + nanosec

        def on_clock(sec: int = sec, nanosec: int = nanosec, expected: int = expected) -> bool:
            clock.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
            return stamp_ns() == expected

        wait_until(on_clock, 10.0, f"joint_states stamped {sec}.{nanosec:09d} s from /clock")
    use_sim_time(False)
    wait_until(near_system_time, 5.0, "joint_states back on the system clock")
    client.node.destroy_publisher(clock)
    ros_graph.nodes["sim_controller"].stop()
