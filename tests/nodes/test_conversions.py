"""Core types <-> ROS messages and parameter descriptors (ltsc_control.conversions)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from ltsc_control.core.controller import ControllerParams
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.params import describe
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.robot_model import JOINT_NAMES
from ltsc_control.core.rotations import quaternion_to_rotation
from ltsc_control.nodes.controller_node import ControllerNodeParams
from rcl_interfaces.msg import ParameterType

from ltsc_control import conversions as cv


def _record(x: float, yaw: float, stamp_ns: int = 12_345_678_901) -> PoseRecord:
    rotation = quaternion_to_rotation([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
    q = np.linspace(-0.5, 0.7, 7) + x
    return PoseRecord(np.array([x, 0.2, 0.3]), rotation, q, stamp_ns)


def test_record_round_trip_is_exact() -> None:
    record = _record(0.4, 0.3)
    back = cv.record_from_msg(cv.record_to_msg(record))
    np.testing.assert_allclose(back.position, record.position, atol=0, rtol=0)
    np.testing.assert_allclose(back.rotation, record.rotation, atol=1e-15)
    np.testing.assert_array_equal(back.q, record.q)
    assert back.stamp_ns == record.stamp_ns


def test_record_from_msg_reorders_joints_by_name() -> None:
    msg = cv.record_to_msg(_record(0.1, 0.0))
    msg.joint_names = list(reversed(msg.joint_names))
    msg.joint_positions = list(reversed(msg.joint_positions))
    np.testing.assert_array_equal(cv.record_from_msg(msg).q, _record(0.1, 0.0).q)


def test_record_from_msg_refuses_foreign_joints_and_bad_pose() -> None:
    msg = cv.record_to_msg(_record(0.1, 0.0))
    msg.joint_names = [*msg.joint_names[:6], "elbow"]
    with pytest.raises(ParameterError, match="joint_names"):
        cv.record_from_msg(msg)
    msg = cv.record_to_msg(_record(0.1, 0.0))
    msg.pose.orientation.w = msg.pose.orientation.z = 0.0
    with pytest.raises(ParameterError, match="quaternion"):
        cv.record_from_msg(msg)
    msg = cv.record_to_msg(_record(0.1, 0.0))
    msg.pose.position.x = math.nan
    with pytest.raises(NonFiniteInputError):
        cv.record_from_msg(msg)


def test_library_round_trip_keeps_order_and_count() -> None:
    library = RecordLibrary()
    for i in range(3):
        library.add(_record(0.5 * i, 0.0, stamp_ns=i))
    msg = cv.library_to_msg(library, cv.time_from_ns(5))
    assert msg.header.frame_id == "iiwa_link_0" and len(msg.records) == 3
    back = cv.library_from_msg(msg)
    assert back.records == library.records


def test_pose_stamped_of_a_kinematic_state() -> None:
    kinematics = RobotKinematics.from_variant()
    state = kinematics.compute(np.radians([10, 30, -20, -90, 15, 60, 5]))
    msg = cv.fill_pose_stamped(PoseStamped(), state, cv.time_from_ns(1_500_000_000))
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 500_000_000)
    position, rotation = cv.position_rotation_from_pose(msg.pose)
    np.testing.assert_allclose(position, state.tip_position, atol=1e-15)
    np.testing.assert_allclose(rotation, state.tip_rotation, atol=1e-12)


def test_wrench_round_trip_keeps_non_finite_values_for_the_node_to_count() -> None:
    w = np.array([1.0, -2.0, 3.5, 0.1, math.nan, math.inf])
    back = cv.wrench_from_msg(cv.wrench_to_msg(w, 7))
    np.testing.assert_array_equal(back, w)


def test_configuration_from_names() -> None:
    current = np.zeros(7)
    q = cv.configuration_from_names(
        ["iiwa_joint_4", "iiwa_joint_1"], [-1.0, 0.5], JOINT_NAMES, current
    )
    np.testing.assert_array_equal(q, [0.5, 0, 0, -1.0, 0, 0, 0])
    full = cv.configuration_from_names([], list(range(7)), JOINT_NAMES, current)
    np.testing.assert_array_equal(full, np.arange(7.0))
    with pytest.raises(ParameterError, match="unknown joint 'elbow'"):
        cv.configuration_from_names(["elbow"], [0.0], JOINT_NAMES, current)
    with pytest.raises(ParameterError, match="duplicate"):
        cv.configuration_from_names(["iiwa_joint_1"] * 2, [0.0, 0.0], JOINT_NAMES, current)
    with pytest.raises(ParameterError, match="expected 7 values"):
        cv.configuration_from_names([], [0.0] * 3, JOINT_NAMES, current)
    with pytest.raises(NonFiniteInputError):
        cv.configuration_from_names(["iiwa_joint_2"], [math.inf], JOINT_NAMES, current)


def test_status_reports_periods_in_ms_and_never_non_finite() -> None:
    from ltsc_msgs.msg import ControllerStatus

    figures = cv.LoopFigures(1000.0, 0.001, 0.0012, math.inf, overruns=3, cycles=10)
    flags = cv.StatusFlags(mode=0, input_stale=False, rejected_wrenches=4, scenario="paper")
    msg = cv.fill_status(ControllerStatus(), cv.time_from_ns(0), flags, figures)
    assert msg.period_p50_ms == pytest.approx(1.0) and msg.period_p99_ms == pytest.approx(1.2)
    assert msg.period_max_ms == 0.0  # a non-finite figure is not sent
    assert (msg.mode, msg.task_space, msg.rejected_wrenches, msg.overruns) == (0, False, 4, 3)


def test_every_parameter_has_a_typed_descriptor_with_its_unit() -> None:
    for cls in (ControllerParams, ControllerNodeParams):
        for info in describe(cls):
            descriptor = cv.parameter_descriptor(info)
            assert descriptor.name == info.name
            assert descriptor.type != ParameterType.PARAMETER_NOT_SET
            assert info.description in descriptor.description
            if info.unit:
                assert f"[{info.unit}]" in descriptor.description
            if info.equation:
                assert info.equation in descriptor.description
    by_name = {i.name: i for i in describe(ControllerParams)}
    assert cv.parameter_type(by_name["handle_rotation_rpy"]) == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert cv.parameter_default(by_name["handle_rotation_rpy"]) == [0.0, 0.0, 0.0]
    limits = cv.parameter_descriptor(by_name["max_linear_speed"]).additional_constraints
    assert "m/s" in limits


def test_ee_pose_quaternion_is_the_tip_rotation_with_w_positive() -> None:
    """The (x, y, z, w) of ee_pose against scipy's, with the records' convention w >= 0."""
    from geometry_msgs.msg import PoseStamped
    from scipy.spatial.transform import Rotation

    kinematics = RobotKinematics.from_variant()
    rng = np.random.default_rng(3)
    for _ in range(50):
        state = kinematics.compute(rng.uniform(-2.0, 2.0, 7))
        msg = cv.fill_pose_stamped(PoseStamped(), state, cv.time_from_ns(0))
        o = msg.pose.orientation
        expected = Rotation.from_matrix(state.tip_rotation).as_quat()
        expected = expected if expected[3] >= 0 else -expected
        np.testing.assert_allclose([o.x, o.y, o.z, o.w], expected, atol=1e-12)


def test_filling_ee_pose_at_250_hz_does_not_grow_memory() -> None:
    """The controller's ee_pose path (fill_pose_stamped into one reused message), 2·10⁵
    times (13 min at 250 Hz): the process's resident memory stays flat. With pinocchio's
    Quaternion(R) it grew by ~80 B a call (16 MB here)."""
    import gc

    from geometry_msgs.msg import PoseStamped

    def resident_bytes() -> int:
        with open("/proc/self/statm", encoding="ascii") as statm:
            return int(statm.read().split()[1]) * 4096

    state = RobotKinematics.from_variant().compute([0.1, 0.5, -0.2, -1.2, 0.3, 0.8, 0.0])
    msg, stamp = PoseStamped(), cv.time_from_ns(1)
    for _ in range(10_000):
        cv.fill_pose_stamped(msg, state, stamp)
    gc.collect()
    before = resident_bytes()
    for _ in range(200_000):
        cv.fill_pose_stamped(msg, state, stamp)
    gc.collect()
    assert resident_bytes() - before < 2_000_000


def test_the_message_mode_constants_are_the_modes_numbers() -> None:
    from ltsc_control.core.modes import Mode

    from ltsc_msgs.msg import ControllerStatus
    from ltsc_msgs.srv import SetMode

    for mode in Mode:
        assert getattr(SetMode.Request, mode.name) == int(mode)
        assert getattr(ControllerStatus, mode.name) == int(mode)
