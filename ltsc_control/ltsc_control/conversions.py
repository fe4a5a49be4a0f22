"""The one place where core types meet ROS messages and parameters.

Core types (numpy arrays, :class:`~ltsc_control.core.records.PoseRecord`,
:class:`~ltsc_control.core.record_library.RecordLibrary`,
:class:`~ltsc_control.core.kinematics.KinematicState`, parameter dataclasses) on one side;
ltsc_msgs / geometry_msgs / sensor_msgs messages and rcl parameters on the other. Nodes call
these functions and contain no conversion code of their own. Units are SI, poses in the
robot base frame ``iiwa_link_0``, quaternions (x, y, z, w), wrenches [f (N); τ (N·m)].
"""

from __future__ import annotations

import array
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from sensor_msgs.msg import JointState

from ltsc_control.core.errors import LtscError, NonFiniteInputError, ParameterError
from ltsc_control.core.kinematics import KinematicState
from ltsc_control.core.modes import Mode
from ltsc_control.core.params import ParamInfo
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord, RecordThresholds
from ltsc_control.core.robot_model import BASE_FRAME, JOINT_NAMES
from ltsc_control.core.rotations import quaternion_to_rotation, quaternion_xyzw
from ltsc_msgs.msg import ControllerStatus, RecordedPose, RecordedPoseArray

FloatArray = npt.NDArray[np.float64]

# ----------------------------------------------------------------------------- time


def time_from_ns(stamp_ns: int) -> Time:
    """builtin_interfaces/Time of a time in ns (ROS time, i.e. since the epoch)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def ns_from_time(stamp: Time) -> int:
    """Nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


# ----------------------------------------------------------------------------- parameters

_TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: "a boolean (true/false)",
    ParameterType.PARAMETER_INTEGER: "an integer",
    ParameterType.PARAMETER_DOUBLE: "a floating-point number (write 1.0, not 1)",
    ParameterType.PARAMETER_STRING: "a string",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "a list of floating-point numbers (write [1.0, 0.0])",
    ParameterType.PARAMETER_STRING_ARRAY: "a list of strings",
}


def parameter_type(info: ParamInfo) -> int:
    """The rcl parameter type (``ParameterType.PARAMETER_*``) of a declaration's default."""
    default = info.default
    if isinstance(default, bool):
        return int(ParameterType.PARAMETER_BOOL)
    if isinstance(default, int):
        return int(ParameterType.PARAMETER_INTEGER)
    if isinstance(default, float):
        return int(ParameterType.PARAMETER_DOUBLE)
    if isinstance(default, str):
        return int(ParameterType.PARAMETER_STRING)
    if isinstance(default, tuple):
        if default and all(isinstance(v, str) for v in default):
            return int(ParameterType.PARAMETER_STRING_ARRAY)
        return int(ParameterType.PARAMETER_DOUBLE_ARRAY)
    raise ParameterError(f"{info.name}: no ROS parameter type for {type(default).__name__}")


def parameter_type_name(parameter_type_id: int) -> str:
    """What a user must write for a parameter of this type, for error messages."""
    return _TYPE_NAMES.get(parameter_type_id, f"type {parameter_type_id}")


def parameter_descriptor(info: ParamInfo, *, read_only: bool = False) -> ParameterDescriptor:
    """A ParameterDescriptor whose description carries the unit and the paper equation."""
    text = info.description
    if info.unit:
        text += f" [{info.unit}]"
    if info.equation:
        text += f" ({info.equation})"
    return ParameterDescriptor(
        name=info.name,
        type=parameter_type(info),
        description=text,
        additional_constraints=info.bounds(with_unit=True),
        read_only=read_only,
    )


def parameter_default(info: ParamInfo) -> Any:
    """The declaration's default as a ROS parameter value (tuples become lists)."""
    default = info.default
    if isinstance(default, tuple):
        if parameter_type(info) == ParameterType.PARAMETER_DOUBLE_ARRAY:
            return [float(v) for v in default]
        return list(default)
    return default


def python_value(value: Any) -> Any:
    """A ROS parameter value as plain Python (arrays become lists), for ``from_mapping``."""
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        return list(value)
    return value


# ----------------------------------------------------------------------------- wrench


def wrench_from_msg(msg: WrenchStamped) -> FloatArray:
    """[fx, fy, fz, τx, τy, τz] (N, N·m) of a WrenchStamped, in its own frame; may be non-finite."""
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z], dtype=np.float64)


def wrench_to_msg(wrench: npt.ArrayLike, stamp_ns: int, frame_id: str = "") -> WrenchStamped:
    """A WrenchStamped of [f; τ] (N, N·m)."""
    w = np.asarray(wrench, dtype=np.float64).reshape(6)
    msg = WrenchStamped()
    msg.header.stamp = time_from_ns(stamp_ns)
    msg.header.frame_id = frame_id
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
    return msg


class MalformedMessageError(LtscError, ValueError):
    """A serialised message cannot be decoded (unknown encapsulation, truncated, bad string)."""


# A serialised message (rmw's CDR, as a raw subscription takes it) starts with the 4-byte
# encapsulation header: representation id (2 bytes, big-endian) and options (2 bytes).
# Classic CDR (XCDR1): 0x0000 big-endian, 0x0001 little-endian; alignment counts from the end
# of the header, each primitive aligned to its own size.
_CDR_BIG_ENDIAN = b"\x00\x00"
_CDR_LITTLE_ENDIAN = b"\x00\x01"
_ENCAPSULATION = 4
_UINT32 = {_CDR_LITTLE_ENDIAN: struct.Struct("<I"), _CDR_BIG_ENDIAN: struct.Struct(">I")}
_SIX_DOUBLES = {_CDR_LITTLE_ENDIAN: struct.Struct("<6d"), _CDR_BIG_ENDIAN: struct.Struct(">6d")}
_STAMP_SIZE = 8  # header.stamp: int32 sec, uint32 nanosec
_WRENCH_SIZE = 48  # force xyz, torque xyz: float64


def wrench_from_cdr(data: bytes) -> FloatArray:
    """[fx, fy, fz, τx, τy, τz] (N, N·m) of a serialised geometry_msgs/WrenchStamped.

    ``data`` is the message as rmw serialises it (``rclpy.serialization.serialize_message``,
    a ``raw=True`` subscription): encapsulation header, then std_msgs/Header (stamp: int32
    sec, uint32 nanosec; frame_id: uint32 length incl. the terminating NUL, the characters,
    the NUL) and geometry_msgs/Wrench (six float64, aligned to 8 bytes after the string).
    Little- and big-endian classic CDR are read; the values may be non-finite (the caller
    checks). Trailing bytes (padding) are ignored. Raises :class:`MalformedMessageError`
    for another encapsulation (e.g. XCDR2), a buffer too short for what it announces or a
    frame_id without its NUL.
    """
    size = len(data)
    if size < _ENCAPSULATION + _STAMP_SIZE + 4:
        raise MalformedMessageError(f"WrenchStamped: {size} bytes, too short for a header")
    kind = bytes(data[:2])
    uint32 = _UINT32.get(kind)
    if uint32 is None:
        raise MalformedMessageError(
            f"WrenchStamped: encapsulation 0x{kind.hex()} is not classic CDR (0x0000 / 0x0001)"
        )
    (length,) = uint32.unpack_from(data, _ENCAPSULATION + _STAMP_SIZE)
    string_end = _STAMP_SIZE + 4 + length  # relative to the end of the encapsulation
    offset = (string_end + 7) & ~7
    needed = _ENCAPSULATION + offset + _WRENCH_SIZE
    if size < needed:
        raise MalformedMessageError(
            f"WrenchStamped: {size} bytes, need {needed} (frame_id of {length} bytes)"
        )
    if length and data[_ENCAPSULATION + string_end - 1] != 0:
        raise MalformedMessageError("WrenchStamped: header.frame_id is not NUL-terminated")
    values = _SIX_DOUBLES[kind].unpack_from(data, _ENCAPSULATION + offset)
    return np.array(values, dtype=np.float64)


# ----------------------------------------------------------------------------- poses


def pose_from_arrays(position: npt.ArrayLike, rotation: npt.ArrayLike) -> Pose:
    """geometry_msgs/Pose of a position (m) and rotation matrix (3, 3)."""
    p = np.asarray(position, dtype=np.float64)
    x, y, z, w = quaternion_xyzw(rotation)
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = float(p[0]), float(p[1]), float(p[2])
    o = pose.orientation
    o.x, o.y, o.z, o.w = x, y, z, w
    return pose


def fill_pose_stamped(
    msg: PoseStamped, state: KinematicState, stamp: Time, frame_id: str = BASE_FRAME
) -> PoseStamped:
    """Write the tip pose of ``state`` (base frame) into ``msg`` (reused, no allocation)."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    p = state.tip_position
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (
        float(p[0]),
        float(p[1]),
        float(p[2]),
    )
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = quaternion_xyzw(state.tip_rotation)  # closed form: no leak (rotations)
    return msg


def position_rotation_from_pose(pose: Pose) -> tuple[FloatArray, FloatArray]:
    """(position (3,) m, rotation (3, 3)) of a Pose; raises on a zero or non-finite quaternion."""
    p = pose.position
    o = pose.orientation
    position = np.array([p.x, p.y, p.z], dtype=np.float64)
    if not np.isfinite(position).all():
        raise NonFiniteInputError(f"pose.position: must be finite, got {position.tolist()}")
    return position, quaternion_to_rotation([o.x, o.y, o.z, o.w])


# ----------------------------------------------------------------------------- joints


def fill_joint_state(
    msg: JointState,
    stamp: Time,
    names: Sequence[str],
    position: FloatArray,
    velocity: FloatArray | None = None,
) -> JointState:
    """Write positions (rad) and velocities (rad/s) into ``msg`` (reused each cycle)."""
    msg.header.stamp = stamp
    if len(msg.name) != len(names):
        msg.name = list(names)
    msg.position = position.tolist()
    msg.velocity = velocity.tolist() if velocity is not None else []
    return msg


def configuration_from_names(
    names: Sequence[str],
    positions: Sequence[float],
    joint_names: Sequence[str],
    current: npt.ArrayLike,
) -> FloatArray:
    """A full configuration (rad) from a (possibly partial, any-order) named request.

    Empty ``names``: ``positions`` are all joints in model order. Otherwise each name must
    be a model joint, once; joints not named keep their ``current`` value. Raises
    ParameterError (names, lengths) or NonFiniteInputError (NaN/inf).
    """
    values = [float(v) for v in positions]
    q = np.array(current, dtype=np.float64)
    if not names:
        if len(values) != len(joint_names):
            raise ParameterError(
                f"position: expected {len(joint_names)} values in the order "
                f"{', '.join(joint_names)} (or give names), got {len(values)}"
            )
        q = np.array(values, dtype=np.float64)
    else:
        if len(names) != len(values):
            raise ParameterError(f"name/position: {len(names)} names but {len(values)} positions")
        if len(set(names)) != len(names):
            raise ParameterError(f"name: duplicate joint names in {list(names)}")
        index = {n: i for i, n in enumerate(joint_names)}
        for name, value in zip(names, values, strict=True):
            if name not in index:
                raise ParameterError(
                    f"name: unknown joint {name!r}; the joints are {', '.join(joint_names)}"
                )
            q[index[name]] = value
    if not np.isfinite(q).all():
        raise NonFiniteInputError(f"position: must be finite, got {q.tolist()}")
    return q


# ----------------------------------------------------------------------------- records


def record_to_msg(record: PoseRecord, joint_names: Sequence[str] = JOINT_NAMES) -> RecordedPose:
    """A RecordedPose of a PoseRecord (tip pose in the base frame, q in rad)."""
    msg = RecordedPose()
    msg.pose = pose_from_arrays(record.position, record.rotation)
    msg.joint_names = list(joint_names)
    msg.joint_positions = record.q.tolist()
    msg.stamp = time_from_ns(record.stamp_ns)
    return msg


def record_from_msg(msg: RecordedPose, joint_names: Sequence[str] = JOINT_NAMES) -> PoseRecord:
    """A PoseRecord of a RecordedPose, q reordered to ``joint_names``.

    Raises ParameterError (joints differ, bad quaternion) or NonFiniteInputError.
    """
    names = list(msg.joint_names)
    values = [float(v) for v in msg.joint_positions]
    if sorted(names) != sorted(joint_names) or len(values) != len(names):
        raise ParameterError(
            f"record.joint_names: expected the joints {', '.join(joint_names)} with one "
            f"position each, got names {names} and {len(values)} positions"
        )
    by_name = dict(zip(names, values, strict=True))
    q = np.array([by_name[n] for n in joint_names], dtype=np.float64)
    position, rotation = position_rotation_from_pose(msg.pose)
    stamp_ns = ns_from_time(msg.stamp)
    return PoseRecord(position=position, rotation=rotation, q=q, stamp_ns=stamp_ns)


def library_to_msg(library: RecordLibrary, stamp: Time) -> RecordedPoseArray:
    """The whole library as a RecordedPoseArray (header frame: the base frame)."""
    msg = RecordedPoseArray()
    msg.header.stamp = stamp
    msg.header.frame_id = BASE_FRAME
    msg.records = [record_to_msg(r, library.joint_names) for r in library.records]
    return msg


def library_from_msg(
    msg: RecordedPoseArray,
    *,
    thresholds: RecordThresholds | None = None,
    joint_names: Sequence[str] = JOINT_NAMES,
) -> RecordLibrary:
    """A RecordLibrary holding the records of ``msg`` as published (no Eq. (1) re-merge)."""
    records = []
    for i, item in enumerate(msg.records):
        try:
            records.append(record_from_msg(item, joint_names))
        except (ParameterError, NonFiniteInputError) as exc:
            raise ParameterError(f"records[{i}]: {exc}") from exc
    return RecordLibrary.from_records(records, thresholds=thresholds, joint_names=joint_names)


# ----------------------------------------------------------------------------- status


@dataclass(frozen=True)
class LoopFigures:
    """Timing of the control loop over the statistics window (periods in s)."""

    rate_hz: float = 0.0
    period_p50: float = 0.0
    period_p99: float = 0.0
    period_max: float = 0.0
    overruns: int = 0
    cycles: int = 0


@dataclass(frozen=True)
class StatusFlags:
    """What ControllerStatus reports besides timing (limit flags: any since the last status)."""

    mode: int
    joint_limit: bool = False
    workspace_limit: bool = False
    null_space_limit: bool = False
    recorded_count: int = 0
    target_reached: bool = False
    in_collision: bool = False
    input_stale: bool = True
    rejected_wrenches: int = 0
    scenario: str = ""
    message: str = ""


def fill_status(
    msg: ControllerStatus, stamp: Time, flags: StatusFlags, loop: LoopFigures
) -> ControllerStatus:
    """Write a ControllerStatus (periods reported in ms, as the message names them)."""
    msg.header.stamp = stamp
    msg.header.frame_id = BASE_FRAME
    msg.mode = int(flags.mode)
    msg.task_space = int(flags.mode) != Mode.NULL_SPACE
    msg.joint_limit = bool(flags.joint_limit)
    msg.workspace_limit = bool(flags.workspace_limit)
    msg.null_space_limit = bool(flags.null_space_limit)
    msg.recorded_count = int(flags.recorded_count)
    msg.target_reached = bool(flags.target_reached)
    msg.in_collision = bool(flags.in_collision)
    msg.input_stale = bool(flags.input_stale)
    msg.rejected_wrenches = int(flags.rejected_wrenches)
    msg.cycles = int(loop.cycles)
    msg.loop_rate_hz = _finite(loop.rate_hz)
    msg.period_p50_ms = _finite(loop.period_p50 * 1e3)
    msg.period_p99_ms = _finite(loop.period_p99 * 1e3)
    msg.period_max_ms = _finite(loop.period_max * 1e3)
    msg.overruns = int(loop.overruns)
    msg.scenario = flags.scenario
    msg.message = flags.message
    return msg


def _finite(value: float) -> float:
    return float(value) if math.isfinite(value) else 0.0
