"""ATI Net F/T RDT (Raw Data Transfer) over UDP: messages, sequence accounting, counts → SI.

From the Net F/T manual (the same protocol serves the Ethernet Axia):

- **Request** (client → sensor, UDP port 49152), 8 bytes, big-endian: ``uint16 header =
  0x1234``, ``uint16 command``, ``uint32 sample_count`` (0 = stream until stopped).
  Commands used here: 0x0000 stop streaming, 0x0002 start real-time streaming, 0x0042 set
  the software bias (the sensor subtracts its current reading from later records).
- **Record** (sensor → the address and port the request came from), 36 bytes, big-endian:
  ``uint32 rdt_sequence``, ``uint32 ft_sequence``, ``uint32 status``, ``int32 Fx, Fy, Fz,
  Tx, Ty, Tz`` (counts).

  - ``rdt_sequence``: the record's place in the stream of one start request: 1 for the
    first, +1 per record, from 2³²−1 back to 0. A jump is records lost in transit.
  - ``ft_sequence``: the sensor's own sample number since power-up (7000 per second), not
    reset by a request; with an RDT output rate below 7 kHz it steps by more than 1.
  - ``status``: the system status word; 0 is healthy, anything else a sensor error (bit 31
    is the error summary bit).
  - counts: force = counts / counts-per-force, torque = counts / counts-per-torque, from
    the active calibration (``cfgcpf``, ``cfgcpt`` in the sensor's ``netftapi2.xml``), in
    the units the Net F/T is set to (N and N·m here: see :class:`CountsScale`).

  In real-time mode a datagram holds one record; in buffered mode (RDT buffer size > 1)
  several back to back, which :func:`decode_records` reads too.

UDP may lose, duplicate or reorder datagrams: :class:`SequenceTracker` counts what is
missing modulo 2³², and drops duplicates and late (reordered) records so that what is
published keeps the sensor's order. :class:`RdtStream` is what a client node needs per
datagram: decode, account, convert. Nothing here opens a socket.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from enum import IntEnum
from typing import NamedTuple

from ltsc_control.core.errors import LtscError, ParameterError

RDT_PORT = 49152  # the Net F/T's RDT port (UDP)
REQUEST_HEADER = 0x1234
REQUEST = struct.Struct(">HHI")  # header, command, sample count
RECORD = struct.Struct(">III6i")  # rdt_sequence, ft_sequence, status, Fx Fy Fz Tx Ty Tz
REQUEST_SIZE = REQUEST.size  # 8 bytes
RECORD_SIZE = RECORD.size  # 36 bytes
SEQUENCE_MODULUS = 1 << 32  # rdt_sequence and ft_sequence are uint32 and wrap
_HALF_RANGE = 1 << 31  # a forward step below this is a gap; at or above, a late record
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1
NET_FT_DEFAULT_COUNTS = 1_000_000.0  # Net F/T default counts per N and per N·m

# Status word bits named in the Net F/T manual that matter most for a handle; other set
# bits are listed by number (the manual's system status table has them all).
STATUS_BITS = (
    (31, "error summary"),
    (17, "transducer saturation or A/D error"),
    (16, "monitor condition latched"),
)


class RdtProtocolError(LtscError, ValueError):
    """Bytes that are not an RDT request or record (wrong size, header or command)."""


class Command(IntEnum):
    """RDT commands (the ``command`` field of a request)."""

    STOP_STREAMING = 0x0000
    START_REALTIME_STREAMING = 0x0002
    SET_SOFTWARE_BIAS = 0x0042


class RdtRequest(NamedTuple):
    """A decoded request: the command and how many records it asks for (0 = unlimited)."""

    command: Command
    sample_count: int


class RdtRecord(NamedTuple):
    """One decoded record: sequences, status word and the six counts (Fx … Tz)."""

    rdt_sequence: int
    ft_sequence: int
    status: int
    counts: tuple[int, int, int, int, int, int]


def encode_request(command: Command | int, sample_count: int = 0) -> bytes:
    """The 8 bytes of a request. ``sample_count``: records wanted, 0 = until stopped."""
    try:
        code = Command(command)
    except ValueError:
        raise RdtProtocolError(f"unknown RDT command 0x{int(command):04x}") from None
    if isinstance(sample_count, bool) or not 0 <= sample_count < SEQUENCE_MODULUS:
        raise RdtProtocolError(f"sample_count: must be a uint32, got {sample_count!r}")
    return REQUEST.pack(REQUEST_HEADER, int(code), sample_count)


def decode_request(data: bytes | bytearray | memoryview) -> RdtRequest:
    """A request from its 8 bytes; RdtProtocolError for another size, header or command."""
    if len(data) != REQUEST_SIZE:
        raise RdtProtocolError(f"RDT request: {len(data)} bytes, expected {REQUEST_SIZE}")
    header, command, count = REQUEST.unpack(data)
    if header != REQUEST_HEADER:
        raise RdtProtocolError(f"RDT request: header 0x{header:04x}, expected 0x1234")
    try:
        return RdtRequest(Command(command), count)
    except ValueError:
        raise RdtProtocolError(f"RDT request: unknown command 0x{command:04x}") from None


def encode_record(rdt_sequence: int, ft_sequence: int, status: int, counts: Sequence[int]) -> bytes:
    """The 36 bytes of a record; sequences and status are taken modulo 2³² (they wrap)."""
    if len(counts) != 6:
        raise RdtProtocolError(f"RDT record: expected 6 counts, got {len(counts)}")
    for value in counts:
        if not INT32_MIN <= value <= INT32_MAX:
            raise RdtProtocolError(f"RDT record: count {value} does not fit an int32")
    return RECORD.pack(
        rdt_sequence % SEQUENCE_MODULUS,
        ft_sequence % SEQUENCE_MODULUS,
        status % SEQUENCE_MODULUS,
        *counts,
    )


def decode_records(data: bytes | bytearray | memoryview) -> list[RdtRecord]:
    """The records of one datagram (one, or several in buffered mode), in order.

    Raises RdtProtocolError for an empty datagram or one whose size is not a multiple of
    36 bytes (a truncated or foreign packet: nothing of it is trusted).
    """
    size = len(data)
    if size == 0 or size % RECORD_SIZE:
        raise RdtProtocolError(
            f"RDT datagram of {size} bytes: not a multiple of the {RECORD_SIZE}-byte record"
        )
    records = []
    for offset in range(0, size, RECORD_SIZE):
        values = RECORD.unpack_from(data, offset)
        records.append(RdtRecord(values[0], values[1], values[2], values[3:]))
    return records


def describe_status(status: int) -> str:
    """The status word in hex with the names of its known set bits, e.g.
    ``0x80020000 (error summary, transducer saturation or A/D error)``."""
    if status == 0:
        return "0x00000000 (healthy)"
    names = dict(STATUS_BITS)
    parts = [names.get(bit, f"bit {bit}") for bit in range(31, -1, -1) if status >> bit & 1]
    return f"0x{status:08x} ({', '.join(parts)})"


class CountsScale(NamedTuple):
    """Counts ↔ SI for one calibration: ``counts_per_force`` (counts/N) and
    ``counts_per_torque`` (counts/(N·m)).

    The Net F/T reports its counts per unit of the force and torque units it is set to
    (``scfgfu`` / ``scfgtu``); for units other than N and N·m convert once, e.g. a torque
    unit of N·mm gives counts_per_torque = cfgcpt × 1000 counts/(N·m).
    """

    counts_per_force: float = NET_FT_DEFAULT_COUNTS
    counts_per_torque: float = NET_FT_DEFAULT_COUNTS

    def checked(self) -> CountsScale:
        """Itself, after checking both factors are finite and > 0 (ParameterError)."""
        for name, value in zip(self._fields, self, strict=True):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name}: must be a finite number > 0, got {value!r}")
        return self

    def to_wrench(self, counts: Sequence[int]) -> tuple[float, float, float, float, float, float]:
        """[fx, fy, fz (N), τx, τy, τz (N·m)] of six counts."""
        cpf, cpt = self.counts_per_force, self.counts_per_torque
        return (
            counts[0] / cpf,
            counts[1] / cpf,
            counts[2] / cpf,
            counts[3] / cpt,
            counts[4] / cpt,
            counts[5] / cpt,
        )

    def to_counts(self, wrench: Sequence[float]) -> tuple[int, int, int, int, int, int]:
        """The six counts (rounded to the nearest) of [f (N); τ (N·m)]; RdtProtocolError
        if a value is not finite or does not fit an int32 count."""
        if len(wrench) != 6:
            raise RdtProtocolError(f"wrench: expected 6 values, got {len(wrench)}")
        scales = (self.counts_per_force,) * 3 + (self.counts_per_torque,) * 3
        out = []
        for value, scale in zip(wrench, scales, strict=True):
            if not math.isfinite(value):
                raise RdtProtocolError(f"wrench: {value!r} has no count")
            count = round(value * scale)
            if not INT32_MIN <= count <= INT32_MAX:
                raise RdtProtocolError(f"wrench: {value!r} is {count} counts, beyond an int32")
            out.append(count)
        return (out[0], out[1], out[2], out[3], out[4], out[5])


class SequenceTracker:
    """``rdt_sequence`` accounting, modulo 2³².

    :meth:`observe` returns how many records are missing just before this one (0: in
    order), or −1 for a record to drop: a duplicate (the same number again) or a late one
    (behind the newest seen, i.e. reordered; it was already counted missing). A forward
    step of 2³¹ or more is taken as late, not as a gap of billions.
    """

    def __init__(self) -> None:
        self.lost = 0  # sequence numbers skipped (including late ones that came after)
        self.duplicates = 0
        self.late = 0
        self.accepted = 0
        self.last: int | None = None

    def restart(self) -> None:
        """A new start request: the next record begins a new sequence (counters kept)."""
        self.last = None

    def observe(self, sequence: int) -> int:
        """Account for one record; the gap before it (>= 0), or −1 if it must be dropped."""
        last = self.last
        if last is None:
            self.last = sequence
            self.accepted += 1
            return 0
        step = (sequence - last) % SEQUENCE_MODULUS
        if step == 0:
            self.duplicates += 1
            return -1
        if step >= _HALF_RANGE:
            self.late += 1
            return -1
        self.last = sequence
        self.accepted += 1
        self.lost += step - 1
        return step - 1


class RdtSample(NamedTuple):
    """A record accepted in order, converted: ``wrench`` is [f (N); τ (N·m)]."""

    rdt_sequence: int
    ft_sequence: int
    status: int
    wrench: tuple[float, float, float, float, float, float]


class RdtStream:
    """Everything a client does with a received datagram, without the socket.

    :meth:`feed` decodes it, drops what :class:`SequenceTracker` says to drop, converts the
    counts with ``scale`` and returns the samples in order; a malformed datagram is counted
    (``malformed``, ``last_error``) and yields nothing. Records with a non-zero status are
    returned too (the caller decides: they count in ``status_errors``). Not thread-safe.
    """

    def __init__(self, scale: CountsScale | None = None) -> None:
        self.scale = (scale or CountsScale()).checked()
        self.sequence = SequenceTracker()
        self.datagrams = 0
        self.malformed = 0
        self.records = 0  # records decoded (accepted or dropped)
        self.status_errors = 0  # accepted records whose status word was not 0
        self.last_status = 0
        self.last_ft_sequence: int | None = None
        self.last_error = ""

    def restart(self) -> None:
        """Call after sending a start request: rdt_sequence begins again at 1."""
        self.sequence.restart()

    def feed(self, datagram: bytes | bytearray | memoryview) -> list[RdtSample]:
        """The in-order samples of one datagram (see the class docstring)."""
        self.datagrams += 1
        if len(datagram) == RECORD_SIZE:  # real-time mode: one record (the 7 kHz path)
            rdt, ft, status, fx, fy, fz, tx, ty, tz = RECORD.unpack_from(datagram)
            self.records += 1
            if self.sequence.observe(rdt) < 0:
                return []
            if status:
                self.status_errors += 1
            self.last_status = status
            self.last_ft_sequence = ft
            cpf, cpt = self.scale
            return [
                RdtSample(
                    rdt, ft, status, (fx / cpf, fy / cpf, fz / cpf, tx / cpt, ty / cpt, tz / cpt)
                )
            ]
        try:
            records = decode_records(datagram)
        except RdtProtocolError as exc:
            self.malformed += 1
            self.last_error = str(exc)
            return []
        samples = []
        to_wrench = self.scale.to_wrench
        for record in records:
            self.records += 1
            if self.sequence.observe(record.rdt_sequence) < 0:
                continue
            status = record.status
            if status:
                self.status_errors += 1
            self.last_status = status
            self.last_ft_sequence = record.ft_sequence
            samples.append(
                RdtSample(record.rdt_sequence, record.ft_sequence, status, to_wrench(record.counts))
            )
        return samples
