"""``ltsc topic`` and ``ltsc service`` over real DDS, as a user types them (issue 11 §6).

Each command runs as its own process (``.venv/bin/ltsc ...``) against the test client's
endpoints and against the running nodes: what ``pub`` sends arrives with its values, ``echo``
prints the YAML of what another process publishes, ``service call`` prints the response as
YAML, ``list`` shows the graph with types, and the README's lines push the handle and press
its buttons. Waits are on conditions; a list is read again until discovery has found the
names it must show.
"""

from __future__ import annotations

import signal
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from ltsc_cli import STARTUP, Commands, Launch
from ros_graph import VENV_BIN, RosGraph, wait_until

pytestmark = pytest.mark.ros

COMMAND_TIMEOUT = 60.0  # s, a generous bound for one short command on the shared machine


def _ltsc(
    graph: RosGraph, *args: str, stdin: str | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(VENV_BIN / "ltsc"), *args],
        env=graph.env,
        input=stdin,
        capture_output=True,
        text=True,
        timeout=COMMAND_TIMEOUT,
    )


def _documents(text: str) -> list[Any]:
    """The YAML documents ``echo`` printed, each ended by a ``---`` line."""
    assert text.endswith("---\n"), text
    return [yaml.safe_load(doc) for doc in text.split("---\n")[:-1]]


def _response(out: str) -> Any:
    """The YAML after ``response:`` in the output of ``service call``."""
    assert "\nresponse:\n" in out, out
    return yaml.safe_load(out.split("\nresponse:\n", 1)[1])


def _reliable(depth: int = 100) -> Any:
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture()
def ltsc(ros_graph: RosGraph, tmp_path: Path) -> Iterator[Commands]:
    """Background ``ltsc`` processes of a test (killed at its end)."""
    commands = Commands(ros_graph.env, tmp_path)
    yield commands
    commands.close(failed=ros_graph.failed)


def _stop(process: Launch) -> str:
    process.signal(signal.SIGINT)
    assert process.wait() == 0, process.output()
    return process.output()


# --- topic pub -----------------------------------------------------------------------------


def test_pub_once_and_times_reach_a_subscriber_with_their_values(ros_graph: RosGraph) -> None:
    from geometry_msgs.msg import WrenchStamped

    ns = ros_graph.namespace
    received = ros_graph.client.subscribe(WrenchStamped, f"{ns}/cli/wrench", _reliable())
    received.start_buffer()
    done = _ltsc(
        ros_graph,
        "topic",
        "pub",
        f"{ns}/cli/wrench",
        "geometry_msgs/msg/WrenchStamped",
        "{header: {frame_id: handle}, wrench: {force: {x: 5.0, y: -1}, torque: {z: 0.25}}}",
        "--once",
    )
    assert done.returncode == 0, done.stderr
    assert "Waiting for at least 1 matching subscription(s)..." in done.stdout
    assert "publishing #1: geometry_msgs.msg.WrenchStamped(" in done.stdout
    wait_until(lambda: received.count >= 1, 10.0, "the published wrench")
    msg = received.latest
    assert msg.header.frame_id == "handle"
    assert (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) == (5.0, -1.0, 0.0)
    assert (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) == (0.0, 0.0, 0.25)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)

    # The short type, --times at a rate, 'header: auto': three messages, each stamped now.
    before = ros_graph.client.node.get_clock().now().nanoseconds
    received.take_buffer()
    received.start_buffer()
    done = _ltsc(
        ros_graph,
        "topic", "pub", f"{ns}/cli/wrench", "geometry_msgs/WrenchStamped",
        "{header: auto, wrench: {force: {z: 2.5}}}", "-t", "3", "-r", "20", "-p", "0",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "publishing #" not in done.stdout  # -p 0: nothing printed per message
    wait_until(lambda: received.count >= 4, 10.0, "three more wrenches")
    after = ros_graph.client.node.get_clock().now().nanoseconds
    messages = [m for _, m in received.take_buffer()]
    assert len(messages) == 3
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in messages]
    assert before < stamps[0] < stamps[1] < stamps[2] < after
    assert all(m.wrench.force.z == 2.5 for m in messages)


def test_pub_at_a_rate_runs_until_ctrl_c(ros_graph: RosGraph, ltsc: Commands) -> None:
    from std_msgs.msg import String

    ns = ros_graph.namespace
    received = ros_graph.client.subscribe(String, f"{ns}/cli/chatter", _reliable())
    pub = ltsc(
        "topic", "pub", f"{ns}/cli/chatter", "std_msgs/msg/String", "data: hello", "-r", "50"
    )
    wait_until(lambda: received.count >= 10, STARTUP, "ten messages at 50 Hz")
    assert received.latest.data == "hello"
    out = _stop(pub)
    assert "publisher: beginning loop" in out


# --- topic echo ----------------------------------------------------------------------------


class _Publishing:
    """A topic the test process publishes at 20 Hz until closed (another process than echo)."""

    def __init__(self, graph: RosGraph, msg_type: Any, topic: str, msg: Any, qos: Any) -> None:
        self.publisher = graph.client.node.create_publisher(msg_type, topic, qos)
        self.msg = msg
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.05):
            self.publisher.publish(self.msg)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


def test_echo_once_prints_the_yaml_of_a_topic_found_in_the_graph(ros_graph: RosGraph) -> None:
    from sensor_msgs.msg import JointState

    ns = ros_graph.namespace
    msg = JointState(name=["iiwa_joint_1", "iiwa_joint_2"], position=[0.5, -1.25], velocity=[])
    msg.header.frame_id = "iiwa_link_0"
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 8
    stream = _Publishing(ros_graph, JointState, f"{ns}/cli/joints", msg, 10)
    try:
        done = _ltsc(ros_graph, "topic", "echo", f"{ns}/cli/joints", "--once")  # type from graph
        assert done.returncode == 0, done.stderr
        assert _documents(done.stdout) == [
            {
                "header": {"stamp": {"sec": 7, "nanosec": 8}, "frame_id": "iiwa_link_0"},
                "name": ["iiwa_joint_1", "iiwa_joint_2"],
                "position": [0.5, -1.25],
                "velocity": [],
                "effort": [],
            }
        ]
        field = _ltsc(
            ros_graph,
            "topic", "echo", f"{ns}/cli/joints", "sensor_msgs/msg/JointState",
            "--once", "--field", "position", "--qos-reliability", "reliable",
        )  # fmt: skip
        assert field.returncode == 0, field.stderr
        assert field.stdout == "- 0.5\n- -1.25\n---\n"
    finally:
        stream.close()


def test_echo_matches_a_latched_publisher(ros_graph: RosGraph) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    latched = QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    publisher = ros_graph.client.node.create_publisher(
        String, f"{ros_graph.namespace}/cli/latched", latched
    )
    publisher.publish(String(data="published once, before echo started"))
    done = _ltsc(ros_graph, "topic", "echo", f"{ros_graph.namespace}/cli/latched", "--once")
    assert done.returncode == 0, done.stderr
    assert _documents(done.stdout) == [{"data": "published once, before echo started"}]


def test_echo_of_a_name_without_its_namespace_says_where_the_topic_is(
    ros_graph: RosGraph,
) -> None:
    from std_msgs.msg import String

    ns = ros_graph.namespace
    stream = _Publishing(ros_graph, String, f"{ns}/cli/named", String(data="x"), 10)
    try:
        wait_until(lambda: ros_graph.client.publishers_of(f"{ns}/cli/named") > 0, 10, "publisher")
        done = _ltsc(ros_graph, "topic", "echo", "cli/named", "--once", "--timeout", "8")
    finally:
        stream.close()
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert f"the graph has {ns}/cli/named (ltsc launch puts its graph under /ltsc)" in lines[0]
    assert lines[-1] == (
        "ltsc topic echo: error: topic /cli/named did not appear in the graph within 8 s, so "
        "its type is unknown (give the TYPE argument to subscribe before it is published)"
    )


def test_invalid_names_are_one_line_errors(ros_graph: RosGraph) -> None:
    done = _ltsc(ros_graph, "topic", "echo", "bad name!", "std_msgs/msg/String", "--once")
    assert done.returncode == 2
    assert done.stderr.startswith("ltsc topic echo: error: invalid topic name 'bad name!'")
    assert done.stderr.count("\n") == 1
    done = _ltsc(ros_graph, "service", "call", "/a//b", "std_srvs/srv/Trigger")
    assert done.returncode == 2 and "invalid service name '/a//b'" in done.stderr


# --- service call against a test server ----------------------------------------------------


def test_service_call_prints_the_response_as_yaml(ros_graph: RosGraph) -> None:
    from std_srvs.srv import SetBool, Trigger

    calls: list[Any] = []

    def trigger(request: Any, response: Any) -> Any:
        calls.append(request)
        response.success = True
        response.message = f"call {len(calls)}: done"
        return response

    def set_bool(request: Any, response: Any) -> Any:
        calls.append(request)
        response.success = request.data
        response.message = "on" if request.data else "off"
        return response

    node = ros_graph.client.node
    node.create_service(Trigger, f"{ros_graph.namespace}/cli/trigger", trigger)
    node.create_service(SetBool, f"{ros_graph.namespace}/cli/set_bool", set_bool)
    done = _ltsc(
        ros_graph, "service", "call", f"{ros_graph.namespace}/cli/trigger", "std_srvs/srv/Trigger"
    )
    assert done.returncode == 0, done.stderr
    assert "requester: making request: std_srvs.srv.Trigger_Request()" in done.stdout
    assert _response(done.stdout) == {"success": True, "message": "call 1: done"}
    assert len(calls) == 1

    done = _ltsc(
        ros_graph,
        "service", "call", f"{ros_graph.namespace}/cli/set_bool", "std_srvs/SetBool",
        "{data: true}", "--timeout", "30",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert _response(done.stdout) == {"success": True, "message": "on"}
    assert calls[-1].data is True and len(calls) == 2


def test_service_call_gives_up_after_its_timeout(ros_graph: RosGraph) -> None:
    done = _ltsc(
        ros_graph,
        "service", "call", f"{ros_graph.namespace}/cli/nobody", "std_srvs/srv/Trigger",
        "--timeout", "2",
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stdout == "waiting for service to become available...\n"
    assert done.stderr == (
        f"ltsc service call: error: service {ros_graph.namespace}/cli/nobody did not become "
        "available within 2 s\n"
    )


# --- the running nodes: the README's lines -------------------------------------------------


@pytest.fixture(scope="module")
def nodes(ros_graph: RosGraph) -> RosGraph:
    """ftsensor_sim (reading handle/applied_wrench), controller and state, in the graph's
    namespace, as ``ltsc launch`` starts them under /ltsc."""
    ros_graph.add("ftsensor_sim", "ftsensor_sim_node", params={"input_source": "topic"}).start()
    ros_graph.add(
        "state",
        "state_node",
        params={"library_file": str(ros_graph.log_dir / "library" / "pose_library.yaml")},
    ).start()
    ros_graph.add("controller", "controller_node").start()
    client = ros_graph.client
    for service in ("handle/press", "controller/set_mode", "state/clear"):
        wait_until(
            lambda s=service: _service_known(client, f"{ros_graph.namespace}/{s}"),
            STARTUP,
            f"the service {service}",
        )
    return ros_graph


def _service_known(client: Any, name: str) -> bool:
    return any(n == name for n, _ in client.node.get_service_names_and_types())


def test_the_readme_lines_push_the_handle_and_press_its_buttons(
    nodes: RosGraph, ltsc: Commands
) -> None:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data

    from ltsc_msgs.msg import ControllerStatus

    ns = nodes.namespace
    client = nodes.client
    wrench = client.subscribe(WrenchStamped, "handle/wrench", qos_profile_sensor_data)
    status = client.subscribe(ControllerStatus, "status", 100)
    wait_until(lambda: status.latest is not None, STARTUP, "the controller's status")

    # ltsc topic pub /ltsc/handle/applied_wrench geometry_msgs/msg/WrenchStamped
    #     "{wrench: {force: {x: 5.0}}}" --rate 100
    push = ltsc(
        "topic", "pub", f"{ns}/handle/applied_wrench", "geometry_msgs/msg/WrenchStamped",
        "{wrench: {force: {x: 5.0}}}", "--rate", "100", "-p", "0",
    )  # fmt: skip
    wait_until(
        lambda: wrench.latest is not None and abs(wrench.latest.wrench.force.x - 5.0) < 0.3,
        STARTUP,
        "the filtered handle force to follow the 5 N push",
    )
    _stop(push)
    wait_until(lambda: abs(wrench.latest.wrench.force.x) < 0.3, 10.0, "the push to end")

    # ltsc service call /ltsc/handle/press ltsc_msgs/srv/PressButton "{button: 1}"  (green)
    before = status.latest.recorded_count
    done = _ltsc(
        nodes, "service", "call", f"{ns}/handle/press", "ltsc_msgs/srv/PressButton",
        "{button: 1}", "--timeout", "30",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert _response(done.stdout)["success"] is True
    wait_until(lambda: status.latest.recorded_count == before + 1, 10.0, "one more record")

    # The red button: task space -> null space.
    assert status.latest.task_space
    done = _ltsc(
        nodes, "service", "call", f"{ns}/handle/press", "ltsc_msgs/PressButton", "{button: 0}"
    )
    assert done.returncode == 0, done.stderr
    assert _response(done.stdout)["success"] is True
    wait_until(lambda: not status.latest.task_space, 10.0, "null space control")

    # An ltsc_msgs service of the controller, then its status read back with echo --field.
    done = _ltsc(
        nodes, "service", "call", f"{ns}/controller/set_mode", "ltsc_msgs/srv/SetMode",
        "{mode: 2}", "--timeout", "30",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert _response(done.stdout)["success"] is True
    wait_until(lambda: status.latest.mode == 2, 10.0, "learned mode")
    echoed = _ltsc(nodes, "topic", "echo", f"{ns}/status", "--once", "--field", "mode")
    assert echoed.returncode == 0, echoed.stderr
    assert echoed.stdout == "2\n---\n"
    refused = _ltsc(
        nodes, "service", "call", f"{ns}/controller/set_mode", "ltsc_msgs/srv/SetMode",
        "{mode: 7}", "--timeout", "30",
    )  # fmt: skip
    assert refused.returncode == 0, refused.stderr  # the call worked; the controller said no
    assert _response(refused.stdout)["success"] is False


def test_list_info_and_hz_show_the_running_graph(nodes: RosGraph) -> None:
    ns = nodes.namespace
    expected_topics = {
        f"{ns}/handle/wrench [geometry_msgs/msg/WrenchStamped]",
        f"{ns}/handle/applied_wrench [geometry_msgs/msg/WrenchStamped]",
        f"{ns}/joint_states [sensor_msgs/msg/JointState]",
        f"{ns}/status [ltsc_msgs/msg/ControllerStatus]",
        f"{ns}/recorded_poses [ltsc_msgs/msg/RecordedPoseArray]",
    }
    listed: dict[str, set[str]] = {}

    def topics_listed() -> bool:
        done = _ltsc(nodes, "topic", "list", "-t")
        assert done.returncode == 0, done.stderr
        listed["topics"] = set(done.stdout.splitlines())
        return expected_topics <= listed["topics"]

    wait_until(topics_listed, STARTUP, "the graph's topics in 'ltsc topic list -t'")
    assert not any("_ltsc_cli_" in line for line in listed["topics"])  # hidden, as ros2's

    expected_services = {
        f"{ns}/handle/press [ltsc_msgs/srv/PressButton]",
        f"{ns}/controller/set_mode [ltsc_msgs/srv/SetMode]",
        f"{ns}/state/clear [std_srvs/srv/Trigger]",
    }

    def services_listed() -> bool:
        done = _ltsc(nodes, "service", "list", "-t")
        assert done.returncode == 0, done.stderr
        return expected_services <= set(done.stdout.splitlines())

    wait_until(services_listed, STARTUP, "the graph's services in 'ltsc service list -t'")
    typed = _ltsc(nodes, "service", "type", f"{ns}/handle/press")
    assert typed.returncode == 0 and typed.stdout == "ltsc_msgs/srv/PressButton\n", typed.stderr

    info_lines: list[str] = []

    def info_complete() -> bool:
        done = _ltsc(nodes, "topic", "info", f"{ns}/handle/wrench")
        assert done.returncode == 0, done.stderr
        info_lines[:] = done.stdout.splitlines()
        return info_lines[1] == "Publisher count: 1"  # the handle simulator, once discovered

    wait_until(info_complete, STARTUP, "'ltsc topic info' to see the handle simulator")
    assert info_lines[0] == "Type: geometry_msgs/msg/WrenchStamped"
    subscriptions = int(info_lines[2].removeprefix("Subscription count: "))
    assert subscriptions >= 2  # the controller and this test

    # hz of the controller's status (status_rate 100 Hz): a rate of that order, not a count.
    hz = _ltsc(nodes, "topic", "hz", f"{ns}/status", "--timeout", "6")
    assert hz.returncode == 0, hz.stderr
    rates = [float(line.split()[-1]) for line in hz.stdout.splitlines() if "average rate" in line]
    assert rates, hz.stdout
    assert 50.0 < rates[-1] < 150.0, hz.stdout
