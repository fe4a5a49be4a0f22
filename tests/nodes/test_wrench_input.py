"""handle/wrench from serialised CDR (conversions.wrench_from_cdr) and the loop's draining
policy (nodes.wrench_input.WrenchInput), without DDS.

The reference for the bytes is rmw's own serialiser (rclpy.serialization.serialize_message);
big-endian CDR, which it never writes here, comes from an encoder in this file that is first
checked byte for byte against it.
"""

from __future__ import annotations

import contextlib
import math
import random
import struct

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from ltsc_control.conversions import MalformedMessageError, wrench_from_cdr
from ltsc_control.nodes.wrench_input import MAX_TAKES_PER_CYCLE, WrenchInput
from rclpy.serialization import serialize_message

SPECIAL = [math.nan, -math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, 1.7976931348623157e308]


def _random_float(rng: random.Random) -> float:
    if rng.random() < 0.25:
        return rng.choice(SPECIAL)
    return rng.uniform(-1e3, 1e3) * 10.0 ** rng.randint(-6, 6)


def _message(rng: random.Random, frame_length: int) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp.sec = rng.randint(-(2**31), 2**31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 999_999_999)
    msg.header.frame_id = "".join(rng.choice("abcxyz_/019") for _ in range(frame_length))
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (_random_float(rng) for _ in range(6))
    return msg


def _values(msg: WrenchStamped) -> list[float]:
    f, t = msg.wrench.force, msg.wrench.torque
    return [f.x, f.y, f.z, t.x, t.y, t.z]


def _bits(values: object) -> list[int]:
    """The IEEE 754 bit patterns (NaN payloads and signed zeros compared exactly)."""
    return np.asarray(values, dtype=np.float64).view(np.uint64).tolist()


def _encode(msg: WrenchStamped, endian: str) -> tuple[bytes, range]:
    """Classic CDR of a WrenchStamped, written from the spec ('<' little, '>' big endian),
    and where its alignment padding lies (rmw leaves whatever was in its buffer there)."""
    frame = msg.header.frame_id.encode() + b"\0"
    body = struct.pack(f"{endian}iI", msg.header.stamp.sec, msg.header.stamp.nanosec)
    body += struct.pack(f"{endian}I", len(frame)) + frame
    padding = range(4 + len(body), 4 + len(body) + -len(body) % 8)
    body += b"\xa5" * len(padding)  # float64 aligned to 8 from the end of the header
    body += struct.pack(f"{endian}6d", *_values(msg))
    kind = b"\x00\x01" if endian == "<" else b"\x00\x00"
    return kind + b"\x00\x00" + body, padding


def _unpadded(data: bytes, padding: range) -> bytes:
    return data[: padding.start] + data[padding.stop :]


CASES = [(frame_length, seed) for frame_length in range(21) for seed in range(10)]


@pytest.mark.parametrize(("frame_length", "seed"), CASES)
def test_matches_rmw_serialisation(frame_length: int, seed: int) -> None:
    msg = _message(random.Random(1000 * frame_length + seed), frame_length)
    data = serialize_message(msg)
    assert _bits(wrench_from_cdr(data)) == _bits(_values(msg))


@pytest.mark.parametrize("frame_length", range(21))
def test_reference_encoder_is_rmws_bytes_and_big_endian_is_read(frame_length: int) -> None:
    msg = _message(random.Random(frame_length), frame_length)
    little, padding = _encode(msg, "<")
    rmw = serialize_message(msg)
    assert _unpadded(little, padding) == _unpadded(rmw, padding)  # the layout is rmw's
    big, _ = _encode(msg, ">")
    assert _unpadded(big, padding) != _unpadded(rmw, padding)
    assert _bits(wrench_from_cdr(big)) == _bits(_values(msg))


def test_result_is_a_float64_array_of_force_then_torque() -> None:
    msg = WrenchStamped()
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = 1.0, 2.0, 3.0, 4.0, 5.0, 6.0
    for data in (serialize_message(msg), _encode(msg, ">")[0]):
        w = wrench_from_cdr(data)
        assert w.dtype == np.float64 and w.shape == (6,) and w.flags.writeable
        np.testing.assert_array_equal(w, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


@pytest.mark.parametrize("frame_length", range(21))
def test_every_truncation_is_a_malformed_message(frame_length: int) -> None:
    msg = _message(random.Random(7 + frame_length), frame_length)
    for data in (serialize_message(msg), _encode(msg, ">")[0]):
        for size in range(len(data)):
            with pytest.raises(MalformedMessageError, match="WrenchStamped"):
                wrench_from_cdr(data[:size])


def test_trailing_padding_is_ignored() -> None:
    msg = _message(random.Random(3), 5)
    data = serialize_message(msg) + b"\0\0\0\0"
    assert _bits(wrench_from_cdr(data)) == _bits(_values(msg))


def test_other_encapsulations_are_refused_by_name() -> None:
    data = bytearray(serialize_message(_message(random.Random(4), 3)))
    for kind in (b"\x00\x07", b"\x00\x03", b"\x00\x09", b"\x01\x00"):  # XCDR2, PL_CDR, ...
        data[:2] = kind
        with pytest.raises(MalformedMessageError, match=f"0x{kind.hex()}"):
            wrench_from_cdr(bytes(data))


def test_a_frame_id_length_past_the_end_or_without_nul_is_refused() -> None:
    data = bytearray(serialize_message(_message(random.Random(5), 3)))  # frame_id length 4
    for length in (2**32 - 1, 2**31, len(data)):
        bad = bytearray(data)
        struct.pack_into("<I", bad, 12, length)
        with pytest.raises(MalformedMessageError, match="need"):
            wrench_from_cdr(bytes(bad))
    bad = bytearray(data)
    bad[16 + 3] = ord("x")  # the NUL after "abc"
    with pytest.raises(MalformedMessageError, match="NUL"):
        wrench_from_cdr(bytes(bad))


def test_an_empty_frame_id_written_without_its_nul_is_read() -> None:
    msg = _message(random.Random(6), 0)
    body = struct.pack("<iII", msg.header.stamp.sec, msg.header.stamp.nanosec, 0)
    data = b"\x00\x01\x00\x00" + body + b"\0" * 4 + struct.pack("<6d", *_values(msg))
    assert _bits(wrench_from_cdr(data)) == _bits(_values(msg))


def test_random_bytes_give_a_wrench_or_a_malformed_message_only() -> None:
    rng = random.Random(8)
    valid = serialize_message(_message(rng, 4))
    for _ in range(3000):
        data = bytearray(valid[: rng.randint(0, len(valid))])
        for _flip in range(rng.randint(0, 4)):
            if data:
                data[rng.randrange(len(data))] = rng.randrange(256)
        with contextlib.suppress(MalformedMessageError):
            assert wrench_from_cdr(bytes(data)).shape == (6,)


# ---------------------------------------------------------------- the draining policy


class FakeSubscription:
    """Pending samples in arrival order, as the raw subscription hands them out."""

    def __init__(self) -> None:
        self.pending: list[bytes] = []
        self.takes = 0

    def push(self, *wrench: float) -> None:
        msg = WrenchStamped()
        f, t = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in wrench)
        self.pending.append(serialize_message(msg))

    def take(self) -> bytes | None:
        self.takes += 1
        return self.pending.pop(0) if self.pending else None


def _input(**kwargs: int) -> tuple[FakeSubscription, WrenchInput, list[str]]:
    source, logged = FakeSubscription(), []
    return source, WrenchInput(source.take, logged.append, **kwargs), logged


def test_nothing_pending_gives_none_after_one_take() -> None:
    source, wrench_input, logged = _input()
    assert wrench_input.take_latest(0) is None
    assert source.takes == 1 and wrench_input.rejected == 0 and not logged


def test_the_newest_finite_sample_wins_and_non_finite_ones_are_counted() -> None:
    source, wrench_input, logged = _input()
    source.push(1, 0, 0, 0, 0, 0)
    source.push(2, 0, 0, 0, 0, 0)
    source.push(math.nan, 0, 0, 0, 0, 0)
    source.push(0, 0, 0, 0, 0, math.inf)
    w = wrench_input.take_latest(0)
    assert w is not None
    np.testing.assert_array_equal(w, [2, 0, 0, 0, 0, 0])
    assert wrench_input.rejected == 2 and wrench_input.malformed == 0 and not logged
    assert source.pending == []
    source.push(-math.inf, 0, 0, 0, 0, 0)
    assert wrench_input.take_latest(1) is None  # only a bad one: nothing fresh
    assert wrench_input.rejected == 3


def test_draining_is_bounded_per_cycle_and_resumes_next_cycle() -> None:
    source, wrench_input, _ = _input()
    total = 3 * MAX_TAKES_PER_CYCLE + 1
    for k in range(total):
        source.push(float(k), 0, 0, 0, 0, 0)
    seen = []
    while source.pending:
        before = source.takes
        w = wrench_input.take_latest(0)
        assert source.takes - before <= MAX_TAKES_PER_CYCLE
        assert w is not None
        seen.append(w[0])
    n = MAX_TAKES_PER_CYCLE  # cycle k keeps the newest of its n: the last of each block
    assert seen == [n - 1.0, 2 * n - 1.0, 3 * n - 1.0, 3 * n + 0.0]


def test_max_takes_is_checked() -> None:
    with pytest.raises(ValueError, match="max_takes"):
        WrenchInput(lambda: None, print, max_takes=0)


def test_malformed_samples_are_counted_and_logged_at_most_once_per_interval() -> None:
    source, wrench_input, logged = _input(log_interval_ns=1000)
    source.push(1, 2, 3, 4, 5, 6)
    source.pending.append(b"\x00\x01\x00\x00short")
    source.pending.append(b"")
    w = wrench_input.take_latest(0)
    assert w is not None  # a good sample in the same cycle is still used
    np.testing.assert_array_equal(w, [1, 2, 3, 4, 5, 6])
    assert (wrench_input.rejected, wrench_input.malformed) == (2, 2)
    assert len(logged) == 1 and "2 malformed" in logged[0] and "too short" in logged[0]
    for now in (10, 500, 999):  # within the interval: counted, not logged
        source.pending.append(b"\x00\x07\x00\x00" + bytes(80))
        assert wrench_input.take_latest(now) is None
    assert (wrench_input.rejected, wrench_input.malformed) == (5, 5) and len(logged) == 1
    assert wrench_input.take_latest(1000) is None  # the interval is over: the backlog is told
    assert len(logged) == 2 and "3 malformed" in logged[1] and "(5 since start)" in logged[1]
    assert "0x0007" in logged[1] and "0x0007" in wrench_input.last_error
    assert wrench_input.take_latest(5000) is None  # nothing new: nothing logged
    assert len(logged) == 2
