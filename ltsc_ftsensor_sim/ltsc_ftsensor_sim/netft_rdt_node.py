"""netft_rdt_node: an ATI Net F/T over RDT (UDP) → ``handle/wrench_raw``.

Interface (names relative; ``ltsc launch`` would put them under ``/ltsc``):

- talks UDP to ``address``:``port`` (49152): at start it sends *start real-time
  streaming* (0x0002, unlimited), and *stop streaming* (0x0000) when it stops; when the
  stream goes stale it sends the start command again at once (a restarted sensor streams
  again), then every ``restart_interval`` while it stays stale.
- publishes ``handle/wrench_raw`` (geometry_msgs/WrenchStamped, N and N·m, frame
  ``frame_id``; ``qos_profile_sensor_data``: best effort, keep last 5): every
  ``publish_decimation``-th record received in order with a zero status word (also the
  others if ``publish_on_error``), force = counts / ``counts_per_force``, torque = counts /
  ``counts_per_torque``. Stamp: the host's time at reception (the system clock, the ROS
  clock's source; the node's ROS clock under ``use_sim_time``): RDT records carry no time.
- serves ``netft/bias`` (std_srvs/Trigger): sends *set software bias* (0x0042); the sensor
  subtracts its current reading from every later record. Refused while the stream is
  stale (the sensor may not be listening).
- publishes ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) at ``status_rate`` and at
  once when the stream goes stale, comes back or reports a sensor error: one status
  ``<node>: Net F/T <address>:<port>``, level OK, WARN (records lost, duplicated, late or
  malformed in the last period), ERROR (a non-zero status word in the last period) or
  STALE (no record for ``stale_timeout``), with every counter (``lost_records`` …) and the
  last status word decoded. The log says the same, rate-limited.

Protocol, sequence accounting and counts → SI are :mod:`ltsc_ftsensor_sim.netft.rdt`
(``RdtStream``); this node only owns the socket, the thread and the messages.
Threads: the **receive thread** (SCHED_FIFO ``realtime_priority`` if allowed) blocks in
``recv`` and publishes; the **executor** (main thread) runs the bias service and the
diagnostics timer. Ctrl-C / SIGTERM: stop streaming, exit status 0; a start-up error (bad
parameter, unresolvable address) is one line and exit status 2; 1 if the thread failed.
"""

from __future__ import annotations

import contextlib
import socket
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from ltsc_control.core.errors import ParameterError
from ltsc_control.nodes.base import DataclassParameters, LtscNode, run_node
from ltsc_control.nodes.description import NodeDescription, parameter_names
from ltsc_control.nodes.loop_timing import request_realtime
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from std_srvs.srv import Trigger

from ltsc_ftsensor_sim.conversions import (
    DIAGNOSTICS_QOS,
    DIAGNOSTICS_TOPIC,
    ERROR,
    OK,
    STALE,
    WARN,
    ReusedWrench,
    diagnostic_array,
    diagnostic_status,
)
from ltsc_ftsensor_sim.netft.params import NetFtRdtParams
from ltsc_ftsensor_sim.netft.rdt import Command, RdtStream, describe_status, encode_request

_PARAMETER_CLASSES = (NetFtRdtParams,)
DESCRIPTION = NodeDescription(
    name="netft_rdt",
    package="ltsc_ftsensor_sim",
    executable="netft_rdt_node",
    parameter_classes=_PARAMETER_CLASSES,
    read_only=parameter_names(*_PARAMETER_CLASSES),  # all: read once at start-up
)
OUTPUT_TOPIC, BIAS_SERVICE = "handle/wrench_raw", "netft/bias"
OUTPUT_QOS = qos_profile_sensor_data  # as the simulator's handle/wrench_raw
DATAGRAM_BUFFER = 65536  # bytes: the largest UDP datagram
GIL_SWITCH_INTERVAL = 2e-4  # s: the receive thread gets the GIL back within 0.2 ms, not 5 ms
LOG_INTERVAL = 1.0  # s: at most one log line of a kind per second
RATE_WINDOW_NS = 1_000_000_000  # rates are measured over at least 1 s
SO_RCVBUFFORCE = getattr(socket, "SO_RCVBUFFORCE", 33)  # Linux's number; Python may lack it


class NetFtRdtNode(LtscNode):
    """The Net F/T client (see the module docstring)."""

    DESCRIPTION = DESCRIPTION

    def __init__(self) -> None:
        super().__init__(DESCRIPTION.name)
        self._settings = DataclassParameters.of(self, DESCRIPTION)
        params = self._params = self._settings.get(NetFtRdtParams)
        self._stream = RdtStream(params.scale())
        try:
            found = socket.getaddrinfo(
                params.address, params.port, socket.AF_INET, socket.SOCK_DGRAM
            )
        except OSError as exc:
            raise ParameterError(f"address: cannot resolve {params.address!r} ({exc})") from None
        self._peer = found[0][4][:2]
        self._label = f"{params.address}:{params.port}"
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.receive_buffer = _set_receive_buffer(self._socket, params.receive_buffer)
        self._socket.connect(self._peer)  # only the sensor's datagrams are received
        # recv wakes up at least this often to check staleness and the stop flag.
        self._socket.settimeout(min(max(params.stale_timeout / 2.0, 0.001), 0.1))
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)

        self._publisher = self.create_publisher(WrenchStamped, OUTPUT_TOPIC, OUTPUT_QOS)
        self._output_topic = self.resolve_topic_name(OUTPUT_TOPIC)
        self._diagnostics = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS
        )
        self._diagnostics_lock = threading.Lock()  # timer and receive thread publish
        self.create_service(Trigger, BIAS_SERVICE, self._on_bias)
        self.create_timer(1.0 / params.status_rate, self._on_status_timer)

        self.published = 0
        self.restarts = 0  # start commands sent again while stale
        self.bias_commands = 0
        self.refused = 0  # ICMP "port unreachable": nothing listens at the address
        self.not_published_errors = 0  # records with a non-zero status left out
        self._publishable = 0  # records that may be published (decimation counts these)
        self._bias_pending = params.bias_on_start
        self._out = ReusedWrench(params.frame_id)
        self._last_record_ns: int | None = None  # monotonic, at the last accepted record
        self._stale_reported = True
        self._errors_reported = 0
        self._last_error_diagnostics = 0  # monotonic ns
        # Rates over windows of >= RATE_WINDOW_NS: (start ns, records, published).
        self._rate_window = (time.monotonic_ns(), 0, 0)
        self._rates = (0.0, 0.0)  # records/s in, published/s
        self._reported = (0, 0, 0)  # lost, duplicate/late/malformed, status errors
        self._last_report_ns = time.monotonic_ns()
        self._stop = threading.Event()
        self._failure: BaseException | None = None
        self._thread = threading.Thread(target=self._receive_loop, name="netft-rdt")
        self.get_logger().info(
            f"Net F/T at {self._label} ({self._peer[0]}), {params.counts_per_force:g} counts/N, "
            f"{params.counts_per_torque:g} counts/(N·m) → {self._output_topic} every "
            f"{params.publish_decimation} record(s); receive buffer {self.receive_buffer} "
            f"bytes; bias: {self.resolve_topic_name(BIAS_SERVICE)}"
        )
        if self.receive_buffer < params.receive_buffer:
            self.get_logger().warning(
                f"receive buffer {self.receive_buffer} bytes < {params.receive_buffer} asked "
                "(net.core.rmem_max limits it; raise it): fewer records survive a stall"
            )

    # -- executor side -----------------------------------------------------------------------

    def spin(self) -> None:
        self._thread.start()  # here, not in __init__: a failed start leaves no thread
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        try:
            while self.context.ok() and not self._stop.is_set():
                try:
                    executor.spin_once(timeout_sec=0.1)
                except Exception:
                    if self.context.ok():
                        raise
                    break  # Ctrl-C shut the context down between the check and the wait
        finally:
            executor.shutdown(timeout_sec=1.0)

    def _send(self, command: Command) -> str | None:
        """Send one request; the reason if it could not be sent."""
        try:
            self._socket.send(encode_request(command, 0))
        except OSError as exc:
            return f"{command.name} to {self._label} failed: {exc}"
        return None

    def _stale(self, now_ns: int) -> bool:
        last = self._last_record_ns
        return last is None or now_ns - last > self._params.stale_timeout * 1e9

    def _on_bias(self, _request: Trigger.Request, response: Trigger.Response) -> Any:
        if self._stale(time.monotonic_ns()):
            response.success = False
            response.message = f"not biased: no records from {self._label} (stale stream)"
        elif (problem := self._send(Command.SET_SOFTWARE_BIAS)) is not None:
            response.success, response.message = False, f"not biased: {problem}"
        else:
            self.bias_commands += 1
            response.success = True
            response.message = (
                f"software bias sent to {self._label}: its records are relative to the load of now"
            )
        if response.success:
            self.get_logger().info(response.message)
        else:
            self.get_logger().warning(response.message)
        return response

    def _on_status_timer(self) -> None:
        with self._diagnostics_lock:
            now = time.monotonic_ns()
            start, records0, published0 = self._rate_window
            if now - start >= RATE_WINDOW_NS:
                records, published = self._stream.sequence.accepted, self.published
                dt = (now - start) * 1e-9
                self._rates = ((records - records0) / dt, (published - published0) / dt)
                self._rate_window = (now, records, published)
            self._publish_diagnostics_locked()

    def _publish_diagnostics(self) -> None:
        with self._diagnostics_lock:
            self._publish_diagnostics_locked()

    def _publish_diagnostics_locked(self) -> None:
        """Publish the status now (caller holds the diagnostics lock)."""
        stream, sequence = self._stream, self._stream.sequence
        now = time.monotonic_ns()
        stale = self._stale(now)
        lost0, bad0, errors0 = self._reported
        bad = sequence.duplicates + sequence.late + stream.malformed
        self._reported = (sequence.lost, bad, stream.status_errors)
        new_lost, new_bad = sequence.lost - lost0, bad - bad0
        new_errors = stream.status_errors - errors0
        period = (now - self._last_report_ns) * 1e-9
        self._last_report_ns = now
        age = None if self._last_record_ns is None else (now - self._last_record_ns) * 1e-9
        if stale:
            level = STALE
            message = (
                f"stale: no record from {self._label} yet"
                if age is None
                else f"stale: no record for {age:.3f} s; nothing published"
            )
        elif new_errors:
            level = ERROR
            message = f"sensor status {describe_status(stream.last_status)} in {new_errors} records"
        elif new_lost or new_bad:
            level = WARN
            message = (
                f"{new_lost} records lost, {new_bad} duplicate/late/malformed in {period:.2f} s"
            )
        else:
            level = OK
            message = f"streaming {self._rates[0]:.0f} records/s"
        values: dict[str, object] = {
            "address": self._label,
            "output_topic": self._output_topic,
            "stale": stale,
            "records": sequence.accepted,
            "published": self.published,
            "lost_records": sequence.lost,
            "duplicate_records": sequence.duplicates,
            "late_records": sequence.late,
            "malformed_datagrams": stream.malformed,
            "status_error_records": stream.status_errors,
            "last_status": describe_status(stream.last_status),
            "last_ft_sequence": stream.last_ft_sequence
            if stream.last_ft_sequence is not None
            else "",
            "receive_rate_hz": self._rates[0],
            "publish_rate_hz": self._rates[1],
            "last_record_age_s": float("nan") if age is None else age,
            "restarts": self.restarts,
            "bias_commands": self.bias_commands,
            "port_unreachable": self.refused,
            "publish_decimation": self._params.publish_decimation,
            "receive_buffer_bytes": self.receive_buffer,
        }
        if stream.last_error:
            values["last_malformed"] = stream.last_error
        status = diagnostic_status(
            name=f"{self.get_name()}: Net F/T {self._label}",
            hardware_id=self._label,
            level=level,
            message=message,
            values=values,
        )
        self._diagnostics.publish(diagnostic_array(time.time_ns(), status))

    # -- receive thread ----------------------------------------------------------------------

    def _receive_loop(self) -> None:
        try:
            self._run_receive()
        except Exception as exc:  # an unexpected error must stop the node, not hide
            if self._stop.is_set() or not self.context.ok():
                return
            self._failure = exc
            self.get_logger().fatal(f"receive thread failed: {exc!r}")
            self._stop.set()
        finally:
            self._send(Command.STOP_STREAMING)  # the sensor stops sending to a dead port

    def _stamp_ns(self) -> int:
        return self.get_clock().now().nanoseconds if self._use_sim_time else time.time_ns()

    def _run_receive(self) -> None:
        params, logger = self._params, self.get_logger()
        refused = request_realtime(params.realtime_priority)
        if refused:
            logger.warning(f"{refused}; running with normal scheduling")
        sock = self._socket
        buffer = bytearray(DATAGRAM_BUFFER)
        view = memoryview(buffer)
        self._out = ReusedWrench(params.frame_id)
        restart_ns = round(params.restart_interval * 1e9)
        self._start_stream()
        last_start = time.monotonic_ns()
        # One wake-up per datagram: waking up every 0.5 or 1 ms and taking all pending ones
        # saved no CPU at 7 kHz here (23 % vs 28 % of a core, publishing every record) and
        # would add up to that much latency.
        while not self._stop.is_set():
            try:
                size = sock.recv_into(buffer)
            except TimeoutError:
                size = 0
            except ConnectionRefusedError:  # ICMP port unreachable after a request
                self.refused += 1
                size = 0
            now = time.monotonic_ns()
            if size:
                self._on_datagram(view[:size], now)
            if self._stale(now):
                if not self._stale_reported:
                    self._report_stale(True)
                if now - last_start >= restart_ns:
                    self._start_stream()
                    self.restarts += 1
                    last_start = now

    def _on_datagram(self, datagram: memoryview, now: int) -> None:
        """Account for, convert and publish the records of one datagram (receive thread)."""
        stream = self._stream
        stamp = self._stamp_ns()
        lost_before = stream.sequence.lost
        samples = stream.feed(datagram)
        if not samples:
            return
        self._last_record_ns = now
        if self._stale_reported:
            self._report_stale(False)
        decimation = self._params.publish_decimation
        for sample in samples:
            if sample.status and not self._params.publish_on_error:
                self.not_published_errors += 1
                continue
            self._publishable += 1
            if self._publishable % decimation == 0:
                self._publisher.publish(self._out.fill(sample.wrench, stamp))
                self.published += 1
        if stream.sequence.lost != lost_before:
            self.get_logger().warning(
                f"{stream.sequence.lost - lost_before} record(s) lost in transit "
                f"({stream.sequence.lost} since start)",
                throttle_duration_sec=LOG_INTERVAL,
            )
        if stream.status_errors != self._errors_reported:
            self._report_errors()
        if self._bias_pending:
            self._bias_pending = False
            if self._send(Command.SET_SOFTWARE_BIAS) is None:
                self.bias_commands += 1
                self.get_logger().info(f"bias_on_start: software bias sent to {self._label}")

    def _start_stream(self) -> None:
        problem = self._send(Command.START_REALTIME_STREAMING)
        self._stream.restart()
        if problem:
            self.get_logger().warning(problem, throttle_duration_sec=LOG_INTERVAL)

    def _report_stale(self, stale: bool) -> None:
        self._stale_reported = stale
        logger = self.get_logger()
        if stale:
            logger.warning(
                f"no record from {self._label} for {self._params.stale_timeout * 1e3:g} ms: "
                f"stream stale, {self._output_topic} not published; start command sent again "
                f"(then every {self._params.restart_interval:g} s)",
                throttle_duration_sec=LOG_INTERVAL,
            )
        elif self._stream.sequence.accepted <= 1:
            logger.info(f"streaming from {self._label}")
        else:
            logger.info(
                f"stream from {self._label} back ({self.restarts} restarts)",
                throttle_duration_sec=LOG_INTERVAL,
            )
        self._publish_diagnostics()

    def _report_errors(self) -> None:
        stream = self._stream
        self._errors_reported = stream.status_errors
        what = "published anyway" if self._params.publish_on_error else "not published"
        self.get_logger().error(
            f"sensor status {describe_status(stream.last_status)}: {stream.status_errors} "
            f"record(s) with a non-zero status since start ({what})",
            throttle_duration_sec=LOG_INTERVAL,
        )
        self._publish_diagnostics_throttled()

    def _publish_diagnostics_throttled(self) -> None:
        now = time.monotonic_ns()
        if now - self._last_error_diagnostics >= LOG_INTERVAL * 1e9:
            self._last_error_diagnostics = now
            self._publish_diagnostics()

    # -- shutdown ----------------------------------------------------------------------------

    @property
    def failure(self) -> BaseException | None:
        """The error that stopped the receive thread, if one did."""
        return self._failure

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        else:
            self._send(Command.STOP_STREAMING)
        self._socket.close()
        sequence = self._stream.sequence
        print(  # not the ROS logger: its /rosout publisher is gone after a Ctrl-C
            f"[INFO] {self.get_fully_qualified_name()}: {sequence.accepted} records from "
            f"{self._label}, {self.published} published, {sequence.lost} lost, "
            f"{sequence.duplicates + sequence.late} duplicate/late, {self._stream.malformed} "
            f"malformed, {self._stream.status_errors} with a sensor status, "
            f"{self.restarts} restarts",
            file=sys.stderr,
            flush=True,
        )


def _set_receive_buffer(sock: socket.socket, size: int) -> int:
    """Ask for a ``size``-byte receive buffer; the size the kernel reports afterwards.

    SO_RCVBUF is capped by net.core.rmem_max; a process with CAP_NET_ADMIN may exceed it
    with SO_RCVBUFFORCE (Linux), tried when the cap bit. Linux reports twice the size it
    keeps for data (the rest is its bookkeeping)."""
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, size)
    granted = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    if granted < size and sys.platform.startswith("linux"):
        with contextlib.suppress(OSError):  # EPERM without CAP_NET_ADMIN: keep what we got
            sock.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, size)
            granted = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    return int(granted)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``netft_rdt_node``; exit status 1 if the receive thread failed."""
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    nodes: list[NetFtRdtNode] = []

    def factory() -> NetFtRdtNode:
        node = NetFtRdtNode()
        nodes.append(node)
        return node

    factory.DESCRIPTION = DESCRIPTION  # type: ignore[attr-defined]  # named in start-up errors
    status = run_node(factory, args)
    if status == 0 and nodes and nodes[0].failure is not None:
        return 1
    return status


if __name__ == "__main__":
    sys.exit(main())
