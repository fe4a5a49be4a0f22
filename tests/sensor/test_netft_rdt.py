"""The RDT protocol module against bytes built by hand from the Net F/T manual's layout."""

from __future__ import annotations

import math

import pytest
from ltsc_control.core.errors import ParameterError
from ltsc_ftsensor_sim.netft.rdt import (
    RECORD_SIZE,
    REQUEST_SIZE,
    Command,
    CountsScale,
    RdtProtocolError,
    RdtStream,
    SequenceTracker,
    decode_records,
    decode_request,
    describe_status,
    encode_record,
    encode_request,
)


def _be(value: int, size: int, *, signed: bool = False) -> bytes:
    return value.to_bytes(size, "big", signed=signed)


def _record_bytes(rdt: int, ft: int, status: int, counts: tuple[int, ...]) -> bytes:
    """A record as the manual lays it out: three uint32 then six int32, big-endian."""
    return (
        _be(rdt, 4) + _be(ft, 4) + _be(status, 4) + b"".join(_be(c, 4, signed=True) for c in counts)
    )


# ----------------------------------------------------------------------------- requests


@pytest.mark.parametrize(
    ("command", "count", "expected"),
    [
        (Command.STOP_STREAMING, 0, "1234 0000 00000000"),
        (Command.START_REALTIME_STREAMING, 0, "1234 0002 00000000"),
        (Command.SET_SOFTWARE_BIAS, 0, "1234 0042 00000000"),
        (Command.START_REALTIME_STREAMING, 1000, "1234 0002 000003e8"),
        (0x0002, 0xFFFFFFFF, "1234 0002 ffffffff"),
    ],
)
def test_requests_are_the_manuals_eight_bytes(command: int, count: int, expected: str) -> None:
    data = encode_request(command, count)
    assert len(data) == REQUEST_SIZE == 8
    assert data == bytes.fromhex(expected.replace(" ", ""))
    assert decode_request(data) == (Command(command), count)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (bytes.fromhex("4321000200000000"), "header 0x4321"),
        (bytes.fromhex("1234007700000000"), "unknown command 0x0077"),
        (bytes.fromhex("12340002000000"), "7 bytes"),
        (b"", "0 bytes"),
    ],
)
def test_bad_requests_are_refused(data: bytes, match: str) -> None:
    with pytest.raises(RdtProtocolError, match=match):
        decode_request(data)


def test_request_arguments_are_checked() -> None:
    with pytest.raises(RdtProtocolError, match="unknown RDT command 0x0009"):
        encode_request(9)
    with pytest.raises(RdtProtocolError, match="uint32"):
        encode_request(Command.START_REALTIME_STREAMING, 1 << 32)
    with pytest.raises(RdtProtocolError, match="uint32"):
        encode_request(Command.START_REALTIME_STREAMING, -1)


# ----------------------------------------------------------------------------- records


def test_a_record_decodes_from_hand_built_bytes() -> None:
    counts = (1_500_000, -2_000_000, 0, 2_147_483_647, -2_147_483_648, -1)
    data = _record_bytes(7, 123_456, 0x80020000, counts)
    assert len(data) == RECORD_SIZE == 36
    (record,) = decode_records(data)
    assert record.rdt_sequence == 7
    assert record.ft_sequence == 123_456
    assert record.status == 0x80020000
    assert record.counts == counts
    assert encode_record(7, 123_456, 0x80020000, counts) == data


def test_the_first_bytes_are_big_endian_sequence_numbers() -> None:
    data = encode_record(0x01020304, 0x0A0B0C0D, 0, (1, 0, 0, 0, 0, -2))
    assert data[:8] == bytes([1, 2, 3, 4, 10, 11, 12, 13])
    assert data[12:16] == b"\x00\x00\x00\x01"
    assert data[32:] == b"\xff\xff\xff\xfe"


def test_a_buffered_datagram_holds_several_records_in_order() -> None:
    data = b"".join(_record_bytes(n, 10 * n, 0, (n, 0, 0, 0, 0, 0)) for n in (5, 6, 7))
    assert [r.rdt_sequence for r in decode_records(data)] == [5, 6, 7]
    assert [r.counts[0] for r in decode_records(memoryview(data))] == [5, 6, 7]


@pytest.mark.parametrize("size", [0, 1, 35, 37, 71, 8])
def test_short_or_odd_datagrams_are_refused(size: int) -> None:
    with pytest.raises(RdtProtocolError, match=f"{size} bytes"):
        decode_records(bytes(size))


def test_counts_outside_int32_are_refused() -> None:
    with pytest.raises(RdtProtocolError, match="int32"):
        encode_record(1, 1, 0, (1 << 31, 0, 0, 0, 0, 0))
    with pytest.raises(RdtProtocolError, match="6 counts"):
        encode_record(1, 1, 0, (0, 0, 0))


def test_sequences_wrap_when_encoded() -> None:
    (record,) = decode_records(encode_record(1 << 32, (1 << 32) + 5, 0, (0,) * 6))
    assert (record.rdt_sequence, record.ft_sequence) == (0, 5)


def test_status_words_are_described() -> None:
    assert describe_status(0) == "0x00000000 (healthy)"
    assert describe_status(0x80020000) == (
        "0x80020000 (error summary, transducer saturation or A/D error)"
    )
    assert describe_status(0x80000004) == "0x80000004 (error summary, bit 2)"


# ----------------------------------------------------------------------------- counts


def test_forces_are_counts_over_counts_per_force() -> None:
    scale = CountsScale(counts_per_force=1_000_000.0, counts_per_torque=1_000_000.0)
    assert scale.to_wrench((1_500_000, -250_000, 3, 20_000, 0, -1)) == (
        1.5,
        -0.25,
        3e-6,
        0.02,
        0.0,
        -1e-6,
    )
    mini45 = CountsScale(counts_per_force=16.0, counts_per_torque=752.0)  # SI-145-5 resolution
    wrench = mini45.to_wrench((16, 32, -48, 752, -376, 0))
    assert wrench == (1.0, 2.0, -3.0, 1.0, -0.5, 0.0)
    assert mini45.to_counts(wrench) == (16, 32, -48, 752, -376, 0)


def test_counts_round_to_the_nearest_and_refuse_what_has_none() -> None:
    scale = CountsScale(1000.0, 10.0)
    assert scale.to_counts((0.0014, -0.0016, 1.0, 0.26, -0.24, 0.0)) == (1, -2, 1000, 3, -2, 0)
    with pytest.raises(RdtProtocolError, match="no count"):
        scale.to_counts((math.nan, 0, 0, 0, 0, 0))
    with pytest.raises(RdtProtocolError, match="beyond an int32"):
        scale.to_counts((1e7, 0, 0, 0, 0, 0))


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_a_bad_calibration_is_a_parameter_error(bad: float) -> None:
    with pytest.raises(ParameterError, match="counts_per_torque"):
        CountsScale(1e6, bad).checked()
    with pytest.raises(ParameterError, match="counts_per_force"):
        RdtStream(CountsScale(bad, 1e6))


# ----------------------------------------------------------------------------- sequences


def test_in_order_records_have_no_gap() -> None:
    tracker = SequenceTracker()
    assert [tracker.observe(n) for n in range(1, 101)] == [0] * 100
    assert (tracker.lost, tracker.accepted, tracker.duplicates, tracker.late) == (0, 100, 0, 0)


def test_gaps_count_the_missing_records() -> None:
    tracker = SequenceTracker()
    gaps = [tracker.observe(n) for n in (1, 2, 5, 6, 10, 11)]
    assert gaps == [0, 0, 2, 0, 3, 0]
    assert tracker.lost == 5


def test_the_uint32_sequence_wraps_without_a_gap() -> None:
    tracker = SequenceTracker()
    top = (1 << 32) - 1
    assert [tracker.observe(n) for n in (top - 2, top - 1, top, 0, 1)] == [0, 0, 0, 0, 0]
    assert tracker.lost == 0
    # ... and a gap across the wrap is the records missing in between (top, 0, 1 lost).
    tracker = SequenceTracker()
    assert [tracker.observe(n) for n in (top - 1, 2)] == [0, 3]
    assert tracker.lost == 3


def test_duplicates_and_late_records_are_dropped_and_counted() -> None:
    tracker = SequenceTracker()
    results = [tracker.observe(n) for n in (1, 2, 2, 4, 3, 5)]
    assert results == [0, 0, -1, 1, -1, 0]
    assert (tracker.duplicates, tracker.late, tracker.lost, tracker.accepted) == (1, 1, 1, 4)
    assert tracker.last == 5


def test_a_late_record_across_the_wrap_is_late_not_a_huge_gap() -> None:
    tracker = SequenceTracker()
    top = (1 << 32) - 1
    assert [tracker.observe(n) for n in (top, 0, 1, top)] == [0, 0, 0, -1]
    assert (tracker.late, tracker.lost) == (1, 0)


def test_restart_begins_a_new_sequence() -> None:
    tracker = SequenceTracker()
    for n in (1, 2, 3, 900):
        tracker.observe(n)
    tracker.restart()
    assert tracker.observe(1) == 0  # a new stream starts at 1: neither late nor a gap
    assert (tracker.lost, tracker.late) == (896, 0)


# ----------------------------------------------------------------------------- stream


def test_the_stream_converts_accounts_and_counts_malformed_datagrams() -> None:
    stream = RdtStream(CountsScale(1e6, 1e6))
    first = stream.feed(_record_bytes(1, 100, 0, (2_000_000, 0, 0, 0, 0, 500_000)))
    assert [s.wrench for s in first] == [(2.0, 0.0, 0.0, 0.0, 0.0, 0.5)]
    assert stream.feed(b"\x12\x34" * 5) == []  # 10 bytes: not a record
    assert stream.feed(_record_bytes(1, 101, 0, (0,) * 6)) == []  # duplicate: dropped
    buffered = _record_bytes(4, 104, 0, (0,) * 6) + _record_bytes(5, 105, 0x80000000, (0,) * 6)
    samples = stream.feed(buffered)
    assert [(s.rdt_sequence, s.status) for s in samples] == [(4, 0), (5, 0x80000000)]
    assert stream.malformed == 1 and "10 bytes" in stream.last_error
    assert stream.datagrams == 4 and stream.records == 4
    assert stream.sequence.lost == 2 and stream.sequence.duplicates == 1
    assert stream.status_errors == 1 and stream.last_status == 0x80000000
    assert stream.last_ft_sequence == 105
    # A single-record datagram (the real-time path) with a status, and one that is late.
    (sample,) = stream.feed(_record_bytes(6, 106, 0x80010000, (-2_500_000, 0, 0, 0, 0, 1)))
    assert sample.status == 0x80010000 and sample.wrench == (-2.5, 0.0, 0.0, 0.0, 0.0, 1e-6)
    assert stream.feed(_record_bytes(3, 103, 0, (0,) * 6)) == []
    assert stream.status_errors == 2 and stream.sequence.late == 1 and stream.records == 6
