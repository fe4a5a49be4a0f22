"""A loopback ATI Net F/T: answers RDT requests over UDP and streams records (no sensor needed).

Written from the protocol as :mod:`ltsc_ftsensor_sim.netft.rdt` describes it: it binds a
UDP socket (default 127.0.0.1 on an ephemeral port: :attr:`RdtSensorSimulator.address`),
and answers

- 0x0002 start real-time streaming: records to the requester's address and port at
  ``rate_hz`` (up to 7 kHz), ``rdt_sequence`` from ``first_rdt_sequence`` (1, as the
  sensor) counting up and wrapping at 2³², for ``sample_count`` records or until stopped;
  a new start request (from anyone) takes the stream over and restarts the sequence, as
  the sensor does (one stream owner);
- 0x0000 stop streaming;
- 0x0042 set software bias: later records carry counts minus the counts of now.

The wrench (N, N·m → counts by ``scale``) and the status word are set at run time;
:meth:`RdtSensorSimulator.drop` skips records on purpose (their sequence numbers are used,
so a client sees a gap), ``drop_every`` drops every n-th; :meth:`~RdtSensorSimulator.forget_client`
goes silent as a restarted sensor would. ``ft_sequence`` counts at
``ft_rate_hz`` (7 kHz) from the simulator's start. For latency measurements,
``sequence_channel`` puts each record's ``rdt_sequence`` into one count channel and
``send_log`` keeps the send time (CLOCK_REALTIME ns) of each record of the current stream.

The streaming thread sleeps to absolute deadlines and, when late, sends the records that
fell due (up to ``max_burst`` at once, then it restarts its schedule): the average rate is
``rate_hz``. Also a console script, ``netft_rdt_simulator``, to try ``netft_rdt_node``
without a sensor (see ``docs/ftsensor.md``).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import select
import socket
import sys
import threading
import time
from collections import Counter
from collections.abc import Sequence
from types import TracebackType

import numpy as np
import numpy.typing as npt

from ltsc_ftsensor_sim.netft.rdt import (
    SEQUENCE_MODULUS,
    Command,
    CountsScale,
    RdtProtocolError,
    decode_request,
    encode_record,
)

MAX_RATE_HZ = 7000.0  # the Net F/T's fastest RDT output rate
IDLE_WAIT = 0.05  # s: how long the thread waits for a request when not streaming


class RdtSensorSimulator:
    """A Net F/T on a UDP socket (see the module docstring). Use as a context manager or
    :meth:`start` / :meth:`close`; every setter is safe from any thread."""

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        rate_hz: float = MAX_RATE_HZ,
        scale: CountsScale | None = None,
        wrench: Sequence[float] = (0.0,) * 6,
        status: int = 0,
        first_rdt_sequence: int = 1,
        ft_rate_hz: float = MAX_RATE_HZ,
        drop_every: int = 0,
        sequence_channel: int | None = None,
        send_log: int = 0,
        max_burst: int = 700,
    ) -> None:
        if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= MAX_RATE_HZ):
            raise ValueError(f"rate_hz: must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate_hz!r}")
        if sequence_channel is not None and not 0 <= sequence_channel < 6:
            raise ValueError(f"sequence_channel: must be 0..5 or None, got {sequence_channel}")
        if drop_every < 0 or max_burst < 1 or send_log < 0:
            raise ValueError("drop_every, send_log must be >= 0 and max_burst >= 1")
        self.rate_hz = float(rate_hz)
        self.scale = (scale or CountsScale()).checked()
        self.first_rdt_sequence = first_rdt_sequence % SEQUENCE_MODULUS
        self.ft_rate_hz = float(ft_rate_hz)
        self.drop_every = drop_every
        self.sequence_channel = sequence_channel
        self.max_burst = max_burst
        self._lock = threading.Lock()
        self._counts = self.scale.to_counts(wrench)
        self._bias = (0,) * 6
        self._status = status % SEQUENCE_MODULUS
        self._drop_pending = 0
        self._client: tuple[str, int] | None = None
        self._remaining: int | None = None  # records left of a finite request
        self._sequence = self.first_rdt_sequence
        self._stream_records = 0  # records of the current stream (sent or dropped)
        self.send_times_ns: npt.NDArray[np.int64] = np.zeros(send_log, dtype=np.int64)
        self.requests: Counter[Command] = Counter()
        self.bad_requests = 0
        self.sent = 0
        self.dropped = 0
        self.send_errors = 0
        self.skipped = 0  # records never sent because the thread fell > max_burst behind
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError:
            self._sock.close()
            raise
        self._sock.setblocking(False)
        self._stop = threading.Event()
        self._started = threading.Event()
        self._thread = threading.Thread(target=self._run, name="rdt-simulator", daemon=True)
        self._t0_ns = time.perf_counter_ns()

    # -- control -----------------------------------------------------------------------------

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) the simulator listens on."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def start(self) -> RdtSensorSimulator:
        """Start answering requests (idempotent)."""
        if not self._thread.is_alive() and not self._stop.is_set():
            self._thread.start()
            self._started.wait(5.0)
        return self

    def close(self) -> None:
        """Stop the thread and close the socket."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._sock.close()

    def __enter__(self) -> RdtSensorSimulator:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def set_wrench(self, wrench: Sequence[float]) -> None:
        """Stream this wrench [f (N); τ (N·m)] (before bias) from the next record on."""
        counts = self.scale.to_counts(wrench)
        with self._lock:
            self._counts = counts

    def set_status(self, status: int) -> None:
        """Put this status word in the next records (0 = healthy)."""
        with self._lock:
            self._status = status % SEQUENCE_MODULUS

    def drop(self, count: int) -> None:
        """Do not send the next ``count`` records (their sequence numbers are used)."""
        with self._lock:
            self._drop_pending += count

    def forget_client(self) -> None:
        """Stop streaming without a request, as a sensor that restarted: silence until the
        next start request."""
        with self._lock:
            self._client = None

    @property
    def streaming(self) -> bool:
        """Whether a client asked for records and still gets them."""
        with self._lock:
            return self._client is not None

    @property
    def bias_counts(self) -> tuple[int, ...]:
        """The counts subtracted since the last bias command (zeros before one)."""
        with self._lock:
            return self._bias

    @property
    def stream_records(self) -> int:
        """Records of the current stream so far (sent or dropped)."""
        with self._lock:
            return self._stream_records

    # -- thread ------------------------------------------------------------------------------

    def _run(self) -> None:
        self._started.set()
        period_ns = round(1e9 / self.rate_hz)
        deadline = time.perf_counter_ns()
        while not self._stop.is_set():
            now = time.perf_counter_ns()
            timeout = max(0.0, (deadline - now) * 1e-9) if self.streaming else IDLE_WAIT
            readable, _, _ = select.select([self._sock], [], [], timeout)
            if readable:
                restarted = self._take_requests()
                if restarted:
                    deadline = time.perf_counter_ns()
                if not self.streaming or restarted:
                    continue
            if not self.streaming:
                deadline = time.perf_counter_ns()
                continue
            now = time.perf_counter_ns()
            due = (now - deadline) // period_ns + 1 if now >= deadline else 0
            if due > self.max_burst:
                with self._lock:
                    self.skipped += due - self.max_burst
                deadline = now - (self.max_burst - 1) * period_ns
                due = self.max_burst
            for _ in range(due):
                self._send_one(deadline)
                deadline += period_ns

    def _take_requests(self) -> bool:
        """Apply every pending request; True if a stream (re)started."""
        restarted = False
        while True:
            try:
                data, sender = self._sock.recvfrom(64)
            except (BlockingIOError, InterruptedError):
                return restarted
            except OSError:  # e.g. an ICMP error of an earlier send: not a request
                continue
            try:
                request = decode_request(data)
            except RdtProtocolError:
                with self._lock:
                    self.bad_requests += 1
                continue
            with self._lock:
                self.requests[request.command] += 1
                if request.command is Command.START_REALTIME_STREAMING:
                    self._client = (str(sender[0]), int(sender[1]))
                    self._remaining = request.sample_count or None
                    self._sequence = self.first_rdt_sequence
                    self._stream_records = 0
                    self.send_times_ns[:] = 0
                    restarted = True
                elif request.command is Command.STOP_STREAMING:
                    self._client = None
                elif request.command is Command.SET_SOFTWARE_BIAS:
                    self._bias = self._counts

    def _send_one(self, scheduled_ns: int) -> None:
        with self._lock:
            client = self._client
            if client is None:
                return
            sequence = self._sequence
            self._sequence = (sequence + 1) % SEQUENCE_MODULUS
            index = self._stream_records
            self._stream_records += 1
            if self._remaining is not None:
                self._remaining -= 1
                if self._remaining <= 0:
                    self._client = None
            drop = self._drop_pending > 0 or (
                self.drop_every > 0 and (index + 1) % self.drop_every == 0
            )
            if self._drop_pending > 0:
                self._drop_pending -= 1
            counts = [c - b for c, b in zip(self._counts, self._bias, strict=True)]
            status = self._status
        if drop:
            self.dropped += 1
            return
        if self.sequence_channel is not None:
            counts[self.sequence_channel] = sequence % (1 << 31)
        ft_sequence = int((scheduled_ns - self._t0_ns) * self.ft_rate_hz * 1e-9)
        record = encode_record(sequence, ft_sequence, status, counts)
        if index < self.send_times_ns.size:
            self.send_times_ns[index] = time.time_ns()
        try:
            self._sock.sendto(record, client)
        except OSError:  # the client went away (ICMP port unreachable): keep streaming
            self.send_errors += 1
            return
        self.sent += 1


def main(argv: list[str] | None = None) -> int:
    """``netft_rdt_simulator``: a loopback Net F/T until Ctrl-C."""
    parser = argparse.ArgumentParser(
        description="A loopback ATI Net F/T (RDT over UDP) for netft_rdt_node without a sensor."
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (127.0.0.1)")
    parser.add_argument("--port", type=int, default=49152, help="UDP port (49152; 0: any)")
    parser.add_argument("--rate", type=float, default=MAX_RATE_HZ, help="records/s (7000)")
    parser.add_argument(
        "--wrench",
        type=float,
        nargs=6,
        default=[0.0] * 6,
        metavar=("FX", "FY", "FZ", "TX", "TY", "TZ"),
        help="the wrench streamed, N and N·m (zeros)",
    )
    parser.add_argument("--counts-per-force", type=float, default=1e6, help="counts/N (1e6)")
    parser.add_argument("--counts-per-torque", type=float, default=1e6, help="counts/(N·m)")
    parser.add_argument("--status", type=lambda s: int(s, 0), default=0, help="status word")
    parser.add_argument("--drop-every", type=int, default=0, help="drop every n-th record")
    args = parser.parse_args(argv)
    try:
        simulator = RdtSensorSimulator(
            host=args.host,
            port=args.port,
            rate_hz=args.rate,
            scale=CountsScale(args.counts_per_force, args.counts_per_torque),
            wrench=args.wrench,
            status=args.status,
            drop_every=args.drop_every,
        )
    except (OSError, ValueError) as exc:
        print(f"netft_rdt_simulator: cannot start: {exc}", file=sys.stderr)
        return 2
    host, port = simulator.address
    print(f"RDT simulator on {host}:{port}, {args.rate:g} records/s; Ctrl-C stops", flush=True)
    with simulator, contextlib.suppress(KeyboardInterrupt):
        while True:
            time.sleep(1.0)
    print(
        f"sent {simulator.sent}, dropped {simulator.dropped}, requests "
        f"{ {c.name: n for c, n in simulator.requests.items()} }",
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
