"""Messages of the force/torque nodes ↔ plain values: serialised WrenchStamped, diagnostics.

The six doubles of a serialised WrenchStamped are read by the controller's own
:func:`ltsc_control.conversions.wrench_from_cdr` (which also checks the encapsulation,
the sizes and the frame_id's NUL); this module adds the header (stamp, frame_id) that a
filter passing them through needs. Diagnostics follow diagnostic_msgs' convention (what
rqt_robot_monitor and Foxglove read on ``/diagnostics``).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from typing import NamedTuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from ltsc_control.conversions import FloatArray, time_from_ns, wrench_from_cdr
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

_HEADER = {b"\x00\x01": struct.Struct("<iII"), b"\x00\x00": struct.Struct(">iII")}
_HEADER_OFFSET = 4  # after the CDR encapsulation
_FRAME_OFFSET = _HEADER_OFFSET + 12  # stamp (8 bytes) and the frame_id length (4)

DIAGNOSTICS_TOPIC = "/diagnostics"  # absolute, as every diagnostics consumer expects
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
OK, WARN, ERROR, STALE = (
    DiagnosticStatus.OK,
    DiagnosticStatus.WARN,
    DiagnosticStatus.ERROR,
    DiagnosticStatus.STALE,
)


class StampedWrench(NamedTuple):
    """A decoded WrenchStamped: stamp (ns since the epoch), frame_id, [f (N); τ (N·m)]."""

    stamp_ns: int
    frame_id: str
    wrench: FloatArray


def wrench_stamped_from_cdr(data: bytes) -> StampedWrench:
    """Stamp, frame_id and wrench of a serialised geometry_msgs/WrenchStamped (classic CDR,
    either endianness, as a ``raw=True`` subscription takes it). The wrench may be
    non-finite (the caller checks). Raises MalformedMessageError like ``wrench_from_cdr``."""
    wrench = wrench_from_cdr(data)  # validates the layout first
    sec, nanosec, length = _HEADER[bytes(data[:2])].unpack_from(data, _HEADER_OFFSET)
    frame_id = (
        bytes(data[_FRAME_OFFSET : _FRAME_OFFSET + length - 1]).decode("utf-8", "replace")
        if length
        else ""
    )
    return StampedWrench(sec * 1_000_000_000 + nanosec, frame_id, wrench)


class ReusedWrench:
    """One WrenchStamped refilled per sample (publishing serialises it at once): ~1 µs,
    against ~9 µs for a new message, which counts at 7 kHz."""

    def __init__(self, frame_id: str = "") -> None:
        self.msg = WrenchStamped()
        self.msg.header.frame_id = frame_id
        self._stamp = self.msg.header.stamp
        self._force = self.msg.wrench.force
        self._torque = self.msg.wrench.torque

    def fill(
        self, wrench: FloatArray | tuple[float, ...], stamp_ns: int, frame_id: str | None = None
    ) -> WrenchStamped:
        """The message with ``wrench`` [f N; τ N·m], ``stamp_ns`` and, if given, ``frame_id``."""
        self._stamp.sec, self._stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        if frame_id is not None and frame_id != self.msg.header.frame_id:
            self.msg.header.frame_id = frame_id
        f, t = self._force, self._torque
        values = wrench if isinstance(wrench, tuple) else wrench.tolist()
        f.x, f.y, f.z, t.x, t.y, t.z = values
        return self.msg


def diagnostic_status(
    *,
    name: str,
    hardware_id: str,
    level: bytes,
    message: str,
    values: Mapping[str, object],
) -> DiagnosticStatus:
    """A DiagnosticStatus; ``values`` become KeyValue strings (floats with 6 digits)."""

    def text(value: object) -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, float):
            return f"{value:.6g}"
        return str(value)

    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=key, value=text(value)) for key, value in values.items()],
    )


def diagnostic_array(stamp_ns: int, *statuses: DiagnosticStatus) -> DiagnosticArray:
    """A DiagnosticArray of ``statuses`` stamped ``stamp_ns`` (ns since the epoch)."""
    array = DiagnosticArray(status=list(statuses))
    stamp: Time = time_from_ns(stamp_ns)
    array.header.stamp = stamp
    return array
