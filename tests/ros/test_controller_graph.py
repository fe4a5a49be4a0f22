"""Issue 4 acceptance across processes over DDS: controller_node + state_node, the test as
the operator (it publishes handle/wrench itself, best effort, like the handle simulator).

One graph for the module (started once, ~3 s); every test starts from the same state
(naive mode, the paper's initial configuration, empty library). Waits are on conditions.
"""

from __future__ import annotations

import itertools
import math
import signal
import time
from typing import Any

import numpy as np
import pytest
from ros_graph import CONFIG_DIR, RosGraph, WrenchStreamer, wait_until
from std_srvs.srv import Trigger

pytestmark = pytest.mark.ros

INITIAL_DEG = (0.0, 30.0, 0.0, -90.0, 0.0, 60.0, 0.0)  # scenarios/paper.yaml
JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]
C_P = 1.4e-3  # m/(N·s), force_gain_mm_per_n_s
V_MAX = 0.035  # m/s, max_linear_speed
WRENCH_TIMEOUT = 0.05  # s
EE_POSE_RATE = 250.0  # Hz in this graph (enough to measure speeds, cheaper for 2 cores)


def _quat_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle (rad) between two unit quaternions."""
    return 2.0 * math.acos(min(1.0, abs(float(np.dot(a, b)))))


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _pose(msg: Any) -> tuple[int, np.ndarray, np.ndarray]:
    p, o = msg.pose.position, msg.pose.orientation
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return stamp, np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])


def _joints(msg: Any) -> tuple[int, np.ndarray]:
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return stamp, np.array(msg.position)


class Session:
    """Subscriptions, the wrench stream and the service calls of the tests."""

    def __init__(self, graph: RosGraph) -> None:
        from geometry_msgs.msg import PoseStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        from ltsc_msgs.msg import ControllerStatus, RecordedPoseArray

        self.graph = graph
        c = graph.client
        # Deep reader queues: a test process starved for a moment (2 shared cores) must not
        # lose samples that DDS already delivered.
        self.client = c
        self.status = c.subscribe(ControllerStatus, "status", 1000)
        self.joints = c.subscribe(JointState, "joint_states", 5000, convert=_joints)
        self.poses = c.subscribe(PoseStamped, "ee_pose", 2000, convert=_pose)
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.library = c.subscribe(RecordedPoseArray, "recorded_poses", latched)
        self.wrench = WrenchStreamer(c, rate_hz=500.0)

    # -- services ------------------------------------------------------------------------

    def call(
        self,
        srv: str,
        service: str,
        /,
        timeout: float = 10.0,
        idempotent: bool = False,
        **fields: Any,
    ) -> Any:
        import std_srvs.srv

        import ltsc_msgs.srv

        srv_type = getattr(ltsc_msgs.srv, srv, None) or getattr(std_srvs.srv, srv)
        return self.client.call(
            srv_type, service, srv_type.Request(**fields), timeout=timeout, idempotent=idempotent
        )

    def set_mode(self, mode: int) -> None:
        reply = self.call("SetMode", "controller/set_mode", idempotent=True, mode=mode)
        assert reply.success, reply.message
        self.wait_status(lambda s: s.mode == mode, f"mode {mode} in status")

    def record(self) -> Any:
        return self.call("RecordPose", "controller/record_pose")

    # -- waiting -------------------------------------------------------------------------

    def wait_status(self, predicate: Any, what: str, timeout: float = 5.0) -> Any:
        """The first status published from now on for which ``predicate`` holds."""
        since = time.time_ns()

        def check() -> Any:
            s = self.status.latest
            if s is None or _stamp(s) < since:
                return None
            return s if predicate(s) else None

        return wait_until(check, timeout, what)

    def fresh_status(self) -> Any:
        return self.wait_status(lambda _: True, "a status message")

    def _fresh(self, recorder: Any, what: str) -> Any:
        since = time.time_ns()  # ROS time = system time: the nodes run on this machine
        return wait_until(
            lambda: recorder.latest if recorder.latest and recorder.latest[0] >= since else None,
            2.0,
            what,
        )

    def tip(self) -> tuple[int, np.ndarray, np.ndarray]:
        """The tip pose published from now on: (stamp ns, position m, quaternion xyzw)."""
        return self._fresh(self.poses, "an ee_pose message")

    def q(self) -> np.ndarray:
        """The joint positions (rad) published from now on."""
        return self._fresh(self.joints, "a joint_states message")[1]

    def collect(self, recorder: Any, duration: float) -> list[Any]:
        """Messages of ``recorder`` stamped from now on, spanning ``duration`` seconds."""
        since = time.time_ns()
        recorder.start_buffer()
        wait_until(
            lambda: recorder.latest and recorder.latest[0] >= since + duration * 1e9,
            duration + 5.0,
            f"{duration:g} s of messages",
        )
        return [item for _, item in recorder.take_buffer() if item[0] >= since]

    def push(self, *wrench: float) -> None:
        """Stream a wrench and wait until the controller uses it (input no longer stale)."""
        self.wrench.set(*wrench)
        self.wait_status(lambda s: not s.input_stale, "fresh wrench in status")

    def collect_moving(self, duration: float) -> tuple[list[Any], str]:
        """ee_pose samples over ``duration`` s, and how often the input was stale meanwhile."""
        self.status.start_buffer()
        samples = self.collect(self.poses, duration)
        statuses = [m for _, m in self.status.take_buffer()]
        stale = sum(m.input_stale for m in statuses)
        return samples, f"input stale in {stale} of {len(statuses)} status messages"

    def wait_still(self, timeout: float = 3.0) -> None:
        """Wait until the tip and joints stop moving (after a pause or in NAIVE, no force)."""

        def still() -> bool:
            a = self._fresh(self.joints, "joint_states")
            b = self.joints.wait_next(1.0, "joint_states")
            return bool(np.abs(a[1] - b[1]).max() < 1e-6)  # < 1 mrad/s: at rest

        wait_until(still, timeout, "the arm at rest")

    def reset(self) -> None:
        """Naive mode, paper initial configuration, no records, no wrench stream."""
        self.wrench.pause()
        self.wait_status(lambda s: s.input_stale, "input_stale after the stream stopped")
        self.set_mode(1)
        # names reversed: the service maps names to the model's joint order
        reply = self.call(
            "SetConfiguration",
            "controller/set_configuration",
            idempotent=True,
            name=JOINTS[::-1],
            position=[math.radians(v) for v in INITIAL_DEG[::-1]],
        )
        assert reply.success, reply.message
        assert self.call("Trigger", "state/clear", idempotent=True).success
        self.wait_status(lambda s: s.recorded_count == 0 and s.input_stale, "a reset controller")
        np.testing.assert_allclose(self.q(), np.radians(INITIAL_DEG), atol=1e-9)


@pytest.fixture(scope="module")
def session(ros_graph: RosGraph) -> Any:
    library_file = ros_graph.log_dir / "library" / "pose_library.yaml"
    ros_graph.add(
        "state",
        "state_node",
        params={"library_file": str(library_file)},
        params_file=CONFIG_DIR / "state.yaml",
    ).start()
    ros_graph.add(
        "controller",
        "controller_node",
        params={"ee_pose_rate": EE_POSE_RATE, "wrench_timeout": WRENCH_TIMEOUT},
        params_file=CONFIG_DIR / "controller.yaml",
    ).start()
    s = Session(ros_graph)
    s.library_file = library_file
    wait_until(lambda: s.status.latest is not None, 30.0, "the controller's status")
    wait_until(lambda: s.library.latest is not None, 30.0, "the state node's recorded_poses")
    wait_until(
        lambda: ros_graph.client.subscribers_of("handle/wrench") > 0, 10.0, "wrench subscriber"
    )
    ros_graph.client.wait_for_service(Trigger, "state/clear")
    yield s
    s.wrench.close()


@pytest.fixture
def fresh(session: Session) -> Session:
    session.reset()
    return session


def _velocity(samples: list[tuple[int, np.ndarray, np.ndarray]]) -> np.ndarray:
    """Tip velocity (m/s): median over consecutive (stamp ns, position, quaternion) samples.

    The median is the speed the controller commands while the input is fresh; a stall of
    the (shared, 2-core) machine long enough to trip the watchdog does not bias it. The
    tests also check the distance covered, so a controller that mostly stands fails.
    """
    t = np.array([s[0] for s in samples], dtype=np.float64) * 1e-9
    p = np.array([s[1] for s in samples])
    v = np.diff(p, axis=0) / np.diff(t)[:, None]
    return np.asarray(np.median(v, axis=0))


def _distance(samples: list[tuple[int, np.ndarray, np.ndarray]]) -> float:
    return float(np.linalg.norm(samples[-1][1] - samples[0][1]))


# ----------------------------------------------------------------------------- timing


def test_joint_states_arrive_at_1khz_over_10_s(session: Session) -> None:
    session.joints.start_buffer()
    t0 = session.joints.wait_next(2.0, "joint_states")[0]  # stamp (ns) opening the window
    t1 = t0 + 10_000_000_000
    wait_until(lambda: session.joints.latest[0] > t1 + 100_000_000, 15.0, "10 s of joint_states")
    items = session.joints.take_buffer()
    in_window = [stamp for _, (stamp, _) in items if t0 < stamp <= t1]
    received = [r for r, (stamp, _) in items if t0 < stamp <= t1]
    status = session.fresh_status()
    print(
        f"\njoint_states stamped in 10 s: {len(in_window)} (received over "
        f"{(received[-1] - received[0]) * 1e-9:.3f} s); controller loop: "
        f"{status.loop_rate_hz:.1f} Hz, p50 {status.period_p50_ms:.3f} ms, "
        f"p99 {status.period_p99_ms:.3f} ms, max {status.period_max_ms:.3f} ms, "
        f"overruns {status.overruns} of {status.cycles} cycles"
    )
    assert 9900 <= len(in_window) <= 10100, f"{len(in_window)} joint_states in 10 s"
    assert len(set(in_window)) == len(in_window)  # no duplicates
    assert status.loop_rate_hz == pytest.approx(1000.0, rel=0.01)
    assert 0.9 < status.period_p50_ms < 1.1


def test_status_rate_and_loop_figures(session: Session) -> None:
    first = session.fresh_status()
    n0 = session.status.count
    wait_until(lambda: session.status.count - n0 >= 50, 2.0, "50 status messages")
    last = session.status.latest
    elapsed = (last.header.stamp.sec - first.header.stamp.sec) + (
        last.header.stamp.nanosec - first.header.stamp.nanosec
    ) * 1e-9
    assert (session.status.count - n0) / elapsed >= 50.0
    assert last.cycles > first.cycles
    assert last.period_p50_ms <= last.period_p99_ms <= last.period_max_ms


# ----------------------------------------------------------------------------- naive


def test_naive_push_moves_tip_along_x_at_cp_times_force(fresh: Session) -> None:
    fresh.push(10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    samples, stale = fresh.collect_moving(1.0)
    fresh.wrench.pause()
    v = _velocity(samples)
    assert v[0] == pytest.approx(C_P * 10.0, rel=0.05), f"tip velocity {v} m/s; {stale}"
    # Guard against a tip that mostly stands; a stalled input stream (busy machine) trips
    # the watchdog for a while, by design, so the distance alone is not the measure.
    assert _distance(samples) > 0.5 * C_P * 10.0 * 1.0, f"the tip stood too long; {stale}"
    assert abs(v[1]) < 0.02 * v[0] and abs(v[2]) < 0.02 * v[0], f"tip velocity {v} m/s"
    turned = _quat_angle(samples[0][2], samples[-1][2])
    assert math.degrees(turned) < 0.01, f"orientation changed by {math.degrees(turned)} deg"


def test_naive_push_above_saturation_moves_at_max_linear_speed(fresh: Session) -> None:
    fresh.push(60.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # c_p · 60 N = 84 mm/s > 35 mm/s
    samples, stale = fresh.collect_moving(1.0)
    fresh.wrench.pause()
    v = _velocity(samples)
    assert float(np.linalg.norm(v)) == pytest.approx(V_MAX, rel=0.05), f"tip velocity {v}; {stale}"
    assert v[0] == pytest.approx(V_MAX, rel=0.05)
    assert _distance(samples) > 0.5 * V_MAX * 1.0, f"the tip stood too long; {stale}"


# ----------------------------------------------------------------------------- null space


def _reshape_in_null_space(s: Session, seconds: float = 1.0) -> None:
    reply = s.call("Trigger", "controller/toggle_space")
    assert reply.success and "NULL_SPACE" in reply.message, reply.message
    s.wait_status(lambda st: st.mode == 0 and not st.task_space, "null-space mode")
    s.push(0.0, 30.0, 0.0, 0.0, 0.0, 0.0)  # on the elbow, sideways
    s.collect(s.poses, seconds)
    s.wrench.pause()
    s.wait_still()


def test_toggle_space_push_moves_joints_and_holds_tip(fresh: Session) -> None:
    _, p0, q0 = fresh.tip()
    joints0 = fresh.q()
    _reshape_in_null_space(fresh)
    _, p1, q1 = fresh.tip()
    joints1 = fresh.q()
    moved = float(np.linalg.norm(joints1 - joints0))
    assert moved > 0.05, f"joints moved only {moved} rad"
    assert float(np.linalg.norm(p1 - p0)) < 1e-3, f"tip moved {np.linalg.norm(p1 - p0)} m"
    assert math.degrees(_quat_angle(q0, q1)) < 0.1
    reply = fresh.call("Trigger", "controller/toggle_space")  # back to the task mode
    assert reply.success and "NAIVE" in reply.message


def test_record_reshape_then_learned_returns_towards_record_with_tip_held(fresh: Session) -> None:
    reply = fresh.record()
    assert reply.success and reply.count == 1 and not reply.overwritten, reply.message
    q_rec = fresh.q()
    _, p_rec, o_rec = fresh.tip()
    fresh.wait_status(lambda s: s.recorded_count == 1, "the record in the controller")
    _reshape_in_null_space(fresh, seconds=1.5)
    away = float(np.linalg.norm(fresh.q() - q_rec))
    assert away > 0.1, f"reshaping moved the arm only {away} rad"
    fresh.set_mode(2)  # learned, zero force
    fresh.push(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    samples = fresh.collect(fresh.joints, 2.0)
    distances = [float(np.linalg.norm(q - q_rec)) for _, q in samples]
    assert distances[-1] < away - 0.01, f"distance to the record {away} -> {distances[-1]} rad"
    assert all(b <= a + 1e-9 for a, b in zip(distances[::100], distances[100::100], strict=False))
    _, p, o = fresh.tip()
    assert float(np.linalg.norm(p - p_rec)) < 1e-3
    assert math.degrees(_quat_angle(o, o_rec)) < 0.1


# ----------------------------------------------------------------------------- records


def test_two_close_records_leave_one_overwritten(fresh: Session) -> None:
    first = fresh.record()
    assert first.success and (first.index, first.count, first.overwritten) == (0, 1, False)
    fresh.push(20.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # a few cm: still within 0.15 m
    fresh.collect(fresh.poses, 0.3)
    fresh.wrench.pause()
    fresh.wait_still()
    second = fresh.record()
    assert second.success, second.message
    assert (second.index, second.count, second.overwritten) == (0, 1, True), second.message
    wait_until(
        lambda: fresh.library.latest is not None and len(fresh.library.latest.records) == 1,
        5.0,
        "one record on recorded_poses",
    )
    _, tip, _ = fresh.tip()
    stored = fresh.library.latest.records[0].pose.position
    assert np.allclose([stored.x, stored.y, stored.z], tip, atol=1e-9)


def test_state_node_restart_restores_records_while_controller_runs(fresh: Session) -> None:
    assert fresh.record().success
    wait_until(lambda: len(fresh.library.latest.records) == 1, 5.0, "one record on recorded_poses")
    recorded = fresh.library.latest.records[0]
    state = fresh.graph.nodes["state"]
    assert state.stop(signal.SIGKILL) is not None  # no clean shutdown: DDS still lists it
    assert fresh.library_file.is_file()
    # While the state node is down the controller keeps running and refuses to record: at
    # once if DDS knows the server is gone, else after state_service_timeout (2 s).
    before = fresh.joints.count
    started = time.monotonic()
    refused = fresh.record()
    took = time.monotonic() - started
    assert not refused.success and "state" in refused.message, refused.message
    assert took < 2.0 + 1.5, f"record_pose took {took:.2f} s without a state node"
    wait_until(lambda: fresh.joints.count - before >= 500, 5.0, "joint_states while state is down")
    assert fresh.status.latest.recorded_count == 1  # the controller keeps its snapshot
    state.start()
    wait_until(
        lambda: (
            fresh.library.latest.header.stamp != recorded.stamp
            and fresh.graph.client.publishers_of("recorded_poses") > 0
            and len(fresh.library.latest.records) == 1
            and fresh.library.latest.records[0].joint_positions.tolist()
            == recorded.joint_positions.tolist()
        ),
        30.0,
        "the restarted state node's library",
    )
    fresh.graph.client.wait_for_service(
        __import__("ltsc_msgs.srv").srv.AddRecord, "state/add_record"
    )
    fresh.wait_status(lambda s: s.recorded_count == 1, "the restored record in the controller")
    wait_until(lambda: fresh.record().success, 10.0, "record_pose working again")


# ----------------------------------------------------------------------------- bad input


def test_non_finite_wrenches_are_dropped_and_counted(fresh: Session) -> None:
    from sensor_msgs.msg import JointState

    commands = fresh.client.subscribe(JointState, "joint_command", 100, convert=_joints)
    wait_until(lambda: commands.count > 0, 5.0, "joint_command")
    rejected0 = fresh.fresh_status().rejected_wrenches
    commands0 = commands.count
    bad = [math.nan, math.inf, -math.inf]
    sent = 0
    for i in range(150):
        wrench = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        wrench[i % 6] = bad[i % 3]
        fresh.wrench.publish_once(*wrench)
        sent += 1
        commands.wait_next(1.0, "joint_command")
    # handle/wrench is best effort, keep last 5 (a late sample is useless): on a starved
    # machine some may be dropped before the controller sees them, so not all are counted.
    status = fresh.wait_status(
        lambda s: s.rejected_wrenches - rejected0 >= 0.5 * sent, "the rejected wrenches counted"
    )
    assert status.rejected_wrenches - rejected0 <= sent
    assert status.input_stale  # nothing usable arrived
    commands.start_buffer()
    commands.wait_next(1.0, "joint_command")
    assert commands.count - commands0 >= 150
    assert all(np.isfinite(q).all() for _, (_, q) in commands.take_buffer())
    fresh.client.unsubscribe(commands)
    np.testing.assert_allclose(fresh.q(), np.radians(INITIAL_DEG), atol=1e-12)  # not moved


def test_stopping_the_wrench_stream_stops_motion_within_watchdog_time(fresh: Session) -> None:
    fresh.push(10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    fresh.collect(fresh.poses, 0.2)
    fresh.poses.start_buffer()
    last_sent_ns = fresh.wrench.pause()
    fresh.wait_status(lambda s: s.input_stale, "input_stale after the stream stopped", 2.0)
    wait_until(lambda: fresh.poses.buffer[-1][1][0] > last_sent_ns + 0.3e9, 3.0, "0.3 s of ee_pose")
    samples = [item for _, item in fresh.poses.take_buffer()]
    last_motion = max(
        b[0] for a, b in itertools.pairwise(samples) if not np.array_equal(a[1], b[1])
    )
    stopped_after = (last_motion - last_sent_ns) * 1e-9
    # the watchdog time, plus one ee_pose period and the delivery of the last sample
    assert stopped_after <= WRENCH_TIMEOUT + 1.0 / EE_POSE_RATE + 0.01, f"{stopped_after} s"


def test_unknown_mode_bad_configuration_and_missing_scenario_are_refused(fresh: Session) -> None:
    reply = fresh.call("SetMode", "controller/set_mode", mode=7)
    assert not reply.success and "mode" in reply.message and "7" in reply.message
    reply = fresh.call(
        "SetConfiguration", "controller/set_configuration", name=["elbow"], position=[0.0]
    )
    assert not reply.success and "elbow" in reply.message
    reply = fresh.call(
        "SetConfiguration", "controller/set_configuration", position=[0.0, math.nan] + [0.0] * 5
    )
    assert not reply.success and "finite" in reply.message
    reply = fresh.call("SetConfiguration", "controller/set_configuration", position=[0.0] * 3)
    assert not reply.success and "7" in reply.message
    reply = fresh.call(
        "LoadScenario", "controller/load_scenario", path="/nonexistent/scenario.yaml"
    )
    assert not reply.success and "/nonexistent/scenario.yaml" in reply.message
    assert fresh.fresh_status().scenario == "paper"  # unchanged
    np.testing.assert_allclose(fresh.q(), np.radians(INITIAL_DEG), atol=1e-12)


def test_load_scenario_resets_configuration_and_reports_target(fresh: Session) -> None:
    fresh.call(
        "SetConfiguration", "controller/set_configuration", name=["iiwa_joint_1"], position=[0.3]
    )
    reply = fresh.call("LoadScenario", "controller/load_scenario", reset_configuration=True)
    assert reply.success and reply.name == "paper", reply.message
    np.testing.assert_allclose(fresh.q(), np.radians(INITIAL_DEG), atol=1e-12)
    status = fresh.fresh_status()
    assert status.scenario == "paper" and not status.target_reached and not status.in_collision


def test_parameters_are_validated_with_a_reason_naming_them(session: Session) -> None:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    def set_one(name: str, value: ParameterValue) -> Any:
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        return session.client.call(SetParameters, "controller/set_parameters", request).results[0]

    double = ParameterType.PARAMETER_DOUBLE
    bad = set_one("wrench_timeout", ParameterValue(type=double, double_value=-1.0))
    assert not bad.successful and "wrench_timeout" in bad.reason
    bad = set_one("max_linear_speed", ParameterValue(type=double, double_value=math.nan))
    assert not bad.successful and "max_linear_speed" in bad.reason
    ro = set_one("realtime_priority", ParameterValue(type=ParameterType.PARAMETER_INTEGER))
    assert not ro.successful
    good = set_one("status_rate", ParameterValue(type=double, double_value=60.0))
    assert good.successful, good.reason
    good = set_one("status_rate", ParameterValue(type=double, double_value=100.0))
    assert good.successful, good.reason
