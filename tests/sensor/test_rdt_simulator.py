"""The loopback Net F/T answers RDT requests as the manual describes (UDP on 127.0.0.1, no ROS)."""

from __future__ import annotations

import itertools
import socket
import time
from collections.abc import Iterator

import pytest
from ltsc_ftsensor_sim.netft.rdt import (
    Command,
    CountsScale,
    RdtRecord,
    decode_records,
    encode_request,
)
from ltsc_ftsensor_sim.netft.rdt_simulator import RdtSensorSimulator

TIMEOUT = 5.0  # s: generous, the machine is shared


class Client:
    """A bare RDT client: one connected UDP socket."""

    def __init__(self, address: tuple[str, int]) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(address)
        self.sock.settimeout(TIMEOUT)

    def send(self, command: Command, count: int = 0) -> None:
        self.sock.send(encode_request(command, count))

    def records(self, n: int) -> list[RdtRecord]:
        out: list[RdtRecord] = []
        while len(out) < n:
            out += decode_records(self.sock.recv(4096))
        return out

    def drain(self, quiet: float = 0.2) -> int:
        """Read until nothing arrives for ``quiet`` s; how many records came."""
        self.sock.settimeout(quiet)
        n = 0
        try:
            while True:
                n += len(decode_records(self.sock.recv(4096)))
        except TimeoutError:
            return n
        finally:
            self.sock.settimeout(TIMEOUT)

    def close(self) -> None:
        self.sock.close()


@pytest.fixture()
def simulator() -> Iterator[RdtSensorSimulator]:
    with RdtSensorSimulator(
        rate_hz=1000.0, scale=CountsScale(1e6, 1e5), wrench=(1.5, -2.0, 10.0, 0.01, 0.0, -0.2)
    ) as sim:
        yield sim


@pytest.fixture()
def client(simulator: RdtSensorSimulator) -> Iterator[Client]:
    c = Client(simulator.address)
    yield c
    c.close()


def test_it_binds_an_ephemeral_loopback_port(simulator: RdtSensorSimulator) -> None:
    host, port = simulator.address
    assert host == "127.0.0.1" and port > 0
    assert not simulator.streaming


def test_start_streams_numbered_records_with_the_wrench_in_counts(
    simulator: RdtSensorSimulator, client: Client
) -> None:
    client.send(Command.START_REALTIME_STREAMING)
    records = client.records(50)
    assert [r.rdt_sequence for r in records] == list(range(1, 51))
    assert all(r.counts == (1_500_000, -2_000_000, 10_000_000, 1000, 0, -20_000) for r in records)
    assert all(r.status == 0 for r in records)
    ft = [r.ft_sequence for r in records]
    assert all(b > a for a, b in itertools.pairwise(ft))  # 7 kHz counter, 1 kHz stream
    assert simulator.streaming and simulator.requests[Command.START_REALTIME_STREAMING] == 1


def test_the_rate_is_the_configured_one(simulator: RdtSensorSimulator, client: Client) -> None:
    client.send(Command.START_REALTIME_STREAMING)
    client.records(1)
    start = time.monotonic()
    records = client.records(500)
    elapsed = time.monotonic() - start
    assert records[-1].rdt_sequence == 501
    assert 0.3 < elapsed < 3.0  # 0.5 s at 1 kHz; bounds loose for a loaded machine


def test_stop_stops_and_a_finite_request_ends_by_itself(
    simulator: RdtSensorSimulator, client: Client
) -> None:
    client.send(Command.START_REALTIME_STREAMING)
    client.records(5)
    client.send(Command.STOP_STREAMING)
    client.drain()  # what was in flight
    assert not simulator.streaming
    assert client.drain() == 0
    client.send(Command.START_REALTIME_STREAMING, 25)
    assert client.drain(0.5) == 25
    assert not simulator.streaming


def test_drop_skips_sequence_numbers(simulator: RdtSensorSimulator, client: Client) -> None:
    client.send(Command.START_REALTIME_STREAMING)
    sequences = [r.rdt_sequence for r in client.records(10)]
    simulator.drop(7)
    beyond = simulator.stream_records + 7 + 5  # a few records past the dropped ones
    while sequences[-1] < beyond:
        sequences += [r.rdt_sequence for r in client.records(1)]
    steps = [b - a for a, b in itertools.pairwise(sequences)]
    assert sorted(steps)[-1] == 8 and steps.count(1) == len(steps) - 1
    assert simulator.dropped == 7


def test_status_bits_and_bias(simulator: RdtSensorSimulator, client: Client) -> None:
    client.send(Command.START_REALTIME_STREAMING)
    client.records(3)
    simulator.set_status(0x80020000)
    assert any(r.status == 0x80020000 for r in client.records(20))
    simulator.set_status(0)
    client.send(Command.SET_SOFTWARE_BIAS)
    client.records(20)
    assert all(r.counts == (0,) * 6 for r in client.records(10))
    assert simulator.bias_counts == (1_500_000, -2_000_000, 10_000_000, 1000, 0, -20_000)
    simulator.set_wrench((0.5, 0.0, 10.0, 0.0, 0.0, -0.2))
    client.records(5)
    assert client.records(1)[0].counts == (-1_000_000, 2_000_000, 0, -1000, 0, 0)


def test_a_new_start_restarts_the_sequence(simulator: RdtSensorSimulator, client: Client) -> None:
    client.send(Command.START_REALTIME_STREAMING)
    client.records(30)
    other = Client(simulator.address)  # a second client takes the stream over
    try:
        other.send(Command.START_REALTIME_STREAMING)
        assert other.records(1)[0].rdt_sequence == 1
    finally:
        other.close()


def test_first_sequence_and_sequence_channel_for_wrap_and_latency_tests() -> None:
    top = (1 << 32) - 2
    with RdtSensorSimulator(rate_hz=2000.0, first_rdt_sequence=top, sequence_channel=5) as sim:
        c = Client(sim.address)
        try:
            c.send(Command.START_REALTIME_STREAMING)
            records = c.records(4)
        finally:
            c.close()
    assert [r.rdt_sequence for r in records] == [top, top + 1, 0, 1]
    assert [r.counts[5] for r in records] == [top % (1 << 31), (top + 1) % (1 << 31), 0, 1]


def test_bad_requests_are_counted_and_ignored(
    simulator: RdtSensorSimulator, client: Client
) -> None:
    client.sock.send(b"\x00\x01\x02")
    client.sock.send(bytes.fromhex("4321000200000000"))
    client.send(Command.START_REALTIME_STREAMING)
    client.records(1)
    assert simulator.bad_requests == 2


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        RdtSensorSimulator(rate_hz=8000.0)
    with pytest.raises(ValueError, match="sequence_channel"):
        RdtSensorSimulator(sequence_channel=6)


def test_forget_client_goes_silent_until_the_next_start(
    simulator: RdtSensorSimulator, client: Client
) -> None:
    client.send(Command.START_REALTIME_STREAMING)
    client.records(5)
    simulator.forget_client()  # as a sensor that restarted
    client.drain()
    assert not simulator.streaming and client.drain() == 0
    client.send(Command.START_REALTIME_STREAMING)
    assert client.records(1)[0].rdt_sequence == 1
