"""``ltsc bag`` over real DDS: what a recording holds, playback timing and options, and the
round trip: record a session, play its handle stream into a fresh controller, the joint
trajectories agree."""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from ltsc_cli import STARTUP, Commands, Launch
from ros_graph import wait_until

pytestmark = pytest.mark.ros

JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]


@pytest.fixture()
def ltsc(ros_graph: Any, tmp_path: Path) -> Iterator[Commands]:
    env = dict(ros_graph.env, XDG_STATE_HOME=str(tmp_path / "state"))  # state node's library
    commands = Commands(env, tmp_path)
    yield commands
    commands.close(failed=ros_graph.failed)


def _wait_recording(recorder: Launch, topics: list[str]) -> None:
    for topic in topics:
        wait_until(
            lambda t=topic: f"recording {t} (" in recorder.output() or recorder.process.poll(),
            STARTUP,
            f"the recorder to subscribe to {topic}",
        )
    assert recorder.process.poll() is None, recorder.output()


def _wait_subscribed(client: Any, topics: list[str], count: int = 1) -> None:
    """Until the graph shows ``count`` subscriptions on each topic (discovery done)."""
    for topic in topics:
        wait_until(
            lambda t=topic: client.subscribers_of(t) >= count, STARTUP, f"subscribers of {topic}"
        )


def _stop(process: Launch) -> str:
    process.signal(signal.SIGINT)
    assert process.wait() == 0, process.output()
    return process.output()


def _messages(bag: Path, topic: str) -> list[tuple[int, Any]]:
    """(bag timestamp ns, message) of a topic, deserialized with the bag's own definitions."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        assert connections, f"{topic} not in {bag}: {[c.topic for c in reader.connections]}"
        return [
            (t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(connections)
        ]


def _joint_positions(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """Header stamps (s) and positions (n, 7) of a joint_states topic in a bag."""
    items = _messages(bag, topic)
    assert list(items[0][1].name) == JOINTS
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _t, m in items])
    return stamps, np.array([m.position for _t, m in items])


def test_a_recording_holds_every_stream_with_definitions_hashes_and_qos(
    ros_graph: Any, ltsc: Commands, tmp_path: Path
) -> None:
    ns = ros_graph.namespace
    graph = ltsc("launch", "--only", "ftsensor_sim,controller,state", "--namespace", ns)
    graph.pids()
    topics = [f"{ns}/{t}" for t in ("handle/wrench", "joint_states", "joint_command", "ee_pose")]
    topics.append(f"{ns}/status")
    wait_until(lambda: all(ros_graph.client.publishers_of(t) for t in topics), STARTUP, "graph")
    bag = tmp_path / "session"
    recorder = ltsc("bag", "record", "-o", str(bag), "--namespace", ns)  # the default topics
    _wait_recording(recorder, topics)
    started = time.monotonic()
    wait_until(lambda: time.monotonic() - started > 3.0, 10, "3 s of recording")  # a window
    output = _stop(recorder)
    sqlite = tmp_path / "session_sqlite"
    recorder = ltsc(
        "bag",
        "record",
        "-o",
        str(sqlite),
        "status",
        "--namespace",
        ns,
        "--storage",
        "sqlite3",
        "--duration",
        "4",
    )
    assert recorder.wait(STARTUP) == 0, recorder.output()
    _stop(graph)
    assert [p.suffix for p in sqlite.iterdir() if p.suffix in (".db3", ".mcap")] == [".db3"]
    assert len(_messages(sqlite, f"{ns}/status")) > 20

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    assert meta["custom_data"] == {"ltsc.namespace": ns}
    written = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert sorted(written) == sorted(topics)
    # What the recorder says it received is exactly what the bag holds: nothing lost at Ctrl-C.
    counts = dict(
        item.rsplit(": ", 1) for item in output.rsplit("(", 1)[1].rstrip(")\n").split(", ")
    )
    assert {t: int(n) for t, n in counts.items()} == {
        t: w["message_count"] for t, w in written.items()
    }
    assert sum(int(n) for n in counts.values()) == meta["message_count"]
    for topic, entry in written.items():
        info = entry["topic_metadata"]
        assert info["serialization_format"] == "cdr"
        package, _, name = info["type"].split("/")
        description = Path(sys.prefix) / "share" / package / "msg" / f"{name}.json"
        hashes = json.loads(description.read_text())["type_hashes"]
        assert info["type_description_hash"] == hashes[0]["hash_string"], topic
        assert info["offered_qos_profiles"], topic

    stamps, positions = _joint_positions(bag, f"{ns}/joint_states")
    span = stamps[-1] - stamps[0]
    assert span > 2.0
    assert len(stamps) / span == pytest.approx(1000.0, rel=0.05)
    assert np.isfinite(positions).all()
    wrenches = _messages(bag, f"{ns}/handle/wrench")
    timestamps = [t for t, _m in wrenches]
    assert timestamps == sorted(timestamps)
    assert len(wrenches) / ((timestamps[-1] - timestamps[0]) * 1e-9) == pytest.approx(
        1000.0, rel=0.05
    )
    statuses = _messages(bag, f"{ns}/status")  # a custom type, read from the bag's definition
    assert len(statuses) / span >= 45.0
    assert statuses[-1][1].__msgtype__ == "ltsc_msgs/msg/ControllerStatus"
    assert statuses[-1][1].cycles > 1000


def test_play_keeps_the_recorded_timing_scales_it_filters_and_loops(
    ros_graph: Any, ltsc: Commands, tmp_path: Path
) -> None:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import String

    # A bag written here: 100 wrenches 10 ms apart and 10 strings, under /recorded.
    typestore = get_typestore(Stores.ROS2_JAZZY)
    bag = tmp_path / "synthetic"
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3)
    writer.set_custom_data("ltsc.namespace", "/recorded")
    writer.open()
    wrench_type = typestore.types["geometry_msgs/msg/WrenchStamped"]
    header = typestore.types["std_msgs/msg/Header"]
    stamp = typestore.types["builtin_interfaces/msg/Time"]
    vector = typestore.types["geometry_msgs/msg/Vector3"]
    wrench_conn = writer.add_connection(
        "/recorded/handle/wrench", "geometry_msgs/msg/WrenchStamped", typestore=typestore
    )
    text_conn = writer.add_connection("/recorded/note", "std_msgs/msg/String", typestore=typestore)
    t0 = 1_000_000_000_000
    for i in range(100):
        msg = wrench_type(
            header=header(stamp=stamp(sec=0, nanosec=0), frame_id="handle"),
            wrench=typestore.types["geometry_msgs/msg/Wrench"](
                force=vector(x=float(i), y=0.0, z=0.0), torque=vector(x=0.0, y=0.0, z=0.0)
            ),
        )
        writer.write(
            wrench_conn, t0 + i * 10_000_000, typestore.serialize_cdr(msg, msg.__msgtype__)
        )
        if i % 10 == 0:
            note = typestore.types["std_msgs/msg/String"](data=f"note {i}")
            writer.write(
                text_conn, t0 + i * 10_000_000, typestore.serialize_cdr(note, note.__msgtype__)
            )
    writer.close()

    arrivals: list[tuple[float, float]] = []
    lock = threading.Lock()

    def on_wrench(msg: Any) -> None:
        with lock:
            arrivals.append((time.monotonic(), msg.wrench.force.x))

    client = ros_graph.client
    client.node.create_subscription(
        WrenchStamped,
        f"{ros_graph.namespace}/handle/wrench",
        on_wrench,
        QoSProfile(  # best effort like the recording, deep enough that this test drops nothing
            history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT
        ),
    )
    notes = client.subscribe(String, f"{ros_graph.namespace}/note", 100)

    def play(*options: str) -> tuple[list[tuple[float, float]], str]:
        with lock:
            arrivals.clear()
        player = ltsc("bag", "play", str(bag), "--namespace", ros_graph.namespace, *options)
        assert player.wait(STARTUP) == 0, player.output()
        # The player has published everything; the last messages may still be on their way.
        with contextlib.suppress(pytest.fail.Exception):
            wait_until(lambda: len(arrivals) >= 100, 5.0, "the last wrenches")
        with lock:
            return list(arrivals), player.output()

    got, output = play("--topics", "handle/wrench")
    assert "done: 100 messages" in output
    assert [x for _t, x in got] == [float(i) for i in range(100)]  # all, in order
    span = got[-1][0] - got[0][0]
    assert span == pytest.approx(0.99, abs=0.1)
    assert notes.count == 0  # filtered out

    got, output = play("--rate", "3")
    assert "done: 110 messages" in output
    assert len(got) == 100
    assert got[-1][0] - got[0][0] == pytest.approx(0.33, abs=0.1)
    wait_until(lambda: notes.count == 10, 10, "the 10 notes")

    player = ltsc(
        "bag", "play", str(bag), "--namespace", ros_graph.namespace, "--loop", "--rate", "4"
    )
    wait_until(lambda: len(arrivals) > 250, STARTUP, "the bag played more than twice")
    player.signal(signal.SIGINT)
    assert player.wait() == 0, player.output()
    assert "stopped: " in player.output()

    bad = ltsc("bag", "play", str(bag), "--topics", "nope")
    assert bad.wait(STARTUP) == 2
    assert "--topics: /recorded/nope not in the bag" in bad.output()


def _settled(poses: Any, window: float = 0.3) -> bool:
    """ee_pose has not changed over the last ``window`` seconds (the arm stopped)."""
    if poses.buffer is None or len(poses.buffer) < 2:
        return False
    recent = [(t, q) for t, q in list(poses.buffer) if t > time.monotonic_ns() - window * 1e9]
    if not recent or recent[0][0] > time.monotonic_ns() - 0.9 * window * 1e9:
        return False
    return bool(np.abs(np.array([q for _t, q in recent]) - recent[-1][1]).max() < 1e-9)


def _rate(stamps: np.ndarray) -> float:
    """Samples per second of a joint_states recording (one per control cycle)."""
    return float((len(stamps) - 1) / (stamps[-1] - stamps[0]))


def _motion(stamps: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Time since the onset of motion (s) and displacement from the start (n, 7)."""
    displacement = positions - positions[0]
    moving = np.flatnonzero(np.abs(displacement).max(axis=1) > 1e-5)
    assert moving.size, "the arm never moved"
    onset = moving[0]
    return stamps[onset:] - stamps[onset], displacement[onset:]


def test_a_recorded_session_replayed_into_a_fresh_controller_gives_the_same_trajectory(
    ros_graph: Any, ltsc: Commands, tmp_path: Path
) -> None:
    from geometry_msgs.msg import PoseStamped, WrenchStamped

    def tip(msg: Any) -> list[float]:
        return [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z]

    # Both sessions: same controller configuration; a generous watchdog so that a busy
    # machine's hiccup in the player does not stop the arm (it would, in both directions).
    # The handle is noise-free, so the arm is still before and after the push.
    params = tmp_path / "params.yaml"
    params.write_text(
        "/**/controller:\n  ros__parameters:\n    wrench_timeout: 0.5\n"
        "/**/ftsensor_sim:\n  ros__parameters:\n"
        "    force_noise_std: [0.0, 0.0, 0.0]\n    torque_noise_std: [0.0, 0.0, 0.0]\n"
        "    force_drift_10min: 0.0\n    torque_drift_10min: 0.0\n",
        encoding="utf-8",
    )
    first, second = f"{ros_graph.namespace}/first", f"{ros_graph.namespace}/second"
    client = ros_graph.client

    session = ltsc(
        "launch",
        "--only",
        "ftsensor_sim,controller",
        "--namespace",
        first,
        "--input-source",
        "topic",
        "--params",
        str(params),
    )
    session.pids()
    poses = client.subscribe(PoseStamped, f"{first}/ee_pose", 100, tip)  # 250 Hz: cheap
    poses.wait_next(STARTUP, "ee_pose of the first session")
    bag = tmp_path / "session"
    recorder = ltsc(
        "bag", "record", "-o", str(bag), "handle/wrench", "joint_states", "--namespace", first
    )
    _wait_recording(recorder, [f"{first}/handle/wrench", f"{first}/joint_states"])
    _wait_subscribed(client, [f"{first}/handle/wrench"], 2)  # controller and recorder
    _wait_subscribed(client, [f"{first}/joint_states"], 1)  # recorder

    push = client.node.create_publisher(WrenchStamped, f"{first}/handle/applied_wrench", 10)
    wait_until(lambda: push.get_subscription_count() > 0, STARTUP, "the handle to hear pushes")
    poses.start_buffer()
    started = time.monotonic()
    while time.monotonic() - started < 1.5:  # a 1.5 s push of 10 N along x, at 100 Hz
        msg = WrenchStamped()
        msg.wrench.force.x = 10.0
        push.publish(msg)
        threading.Event().wait(0.01)
    wait_until(lambda: _settled(poses), 30, "the arm to stop after the push")
    _stop(recorder)
    _stop(session)

    replay = ltsc("launch", "--only", "controller", "--namespace", second, "--params", str(params))
    replay.pids()
    fresh = client.subscribe(PoseStamped, f"{second}/ee_pose", 100, tip)
    fresh.wait_next(STARTUP, "ee_pose of the fresh controller")
    replayed = tmp_path / "replayed"
    recorder = ltsc("bag", "record", "-o", str(replayed), "joint_states", "--namespace", second)
    _wait_recording(recorder, [f"{second}/joint_states"])
    _wait_subscribed(client, [f"{second}/joint_states"], 1)
    player = ltsc("bag", "play", str(bag), "--namespace", second, "--topics", "handle/wrench")
    assert player.wait(STARTUP) == 0, player.output()
    assert "done: " in player.output()
    fresh.start_buffer()
    wait_until(lambda: _settled(fresh), 30, "the fresh arm to stop")
    _stop(recorder)
    _stop(replay)

    recorded = _joint_positions(bag, f"{first}/joint_states")
    again = _joint_positions(replayed, f"{second}/joint_states")
    # The arm moves by Ts·q̇ per control cycle: both controllers must have kept real time.
    timing = f"cycle rates {_rate(recorded[0]):.0f} Hz and {_rate(again[0]):.0f} Hz"
    t1, d1 = _motion(*recorded)
    t2, d2 = _motion(*again)
    scale = np.abs(d1[-1]).max()
    assert scale > 0.005  # rad: the push moved the arm
    np.testing.assert_allclose(d2[-1], d1[-1], atol=0.02 * scale + 2e-4, err_msg=timing)
    # Along the way: the replayed displacement at the same time after the onset.
    for j in range(7):
        along = np.interp(t1, t2, d2[:, j])
        assert np.abs(along - d1[:, j]).max() < 0.03 * scale + 2e-4, f"joint {j + 1}, {timing}"
    print(f"final displacement {np.round(d1[-1], 5)} vs replay {np.round(d2[-1], 5)}")
