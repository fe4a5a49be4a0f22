"""netft_rdt_node over real DDS against the loopback RDT simulator: forces are counts over
counts-per-force, bias, dropped records counted, status words, staleness and restart, the
whole force path into wrench_filter_node, start-up errors."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from ltsc_ftsensor_sim.netft.rdt import Command, CountsScale
from ltsc_ftsensor_sim.netft.rdt_simulator import RdtSensorSimulator
from ros_graph import NodeProcess, wait_until

pytestmark = pytest.mark.ros

RATE_HZ = 1000.0  # records/s of the simulator: the test process keeps up with it
COUNTS_PER_FORCE = 2500.0  # not the default, so that the conversion shows
COUNTS_PER_TORQUE = 100_000.0
STALE_TIMEOUT = 0.2  # s, given to the node
RESTART_INTERVAL = 0.3  # s, given to the node
STARTUP = 60.0
WRENCH = (1.2, -3.4, 25.0, 0.05, -0.1, 0.2)  # N, N·m: whole counts at this calibration
OK, WARN, ERROR, STALE = 0, 1, 2, 3


def _qos() -> Any:
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT
    )


class WrenchLog:
    """(stamp ns, frame_id, wrench) of every message of a topic."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.items: list[tuple[int, str, tuple[float, ...]]] = []

    def __call__(self, msg: Any) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._lock:
            self.items.append((stamp, msg.header.frame_id, (f.x, f.y, f.z, t.x, t.y, t.z)))

    def count(self) -> int:
        with self._lock:
            return len(self.items)

    def latest(self) -> tuple[float, ...] | None:
        with self._lock:
            return self.items[-1][2] if self.items else None

    def since(self, n: int) -> list[tuple[int, str, tuple[float, ...]]]:
        with self._lock:
            return list(self.items[n:])


class Diagnostics:
    """The latest DiagnosticStatus whose name contains ``name_part``: (level, message, values)."""

    def __init__(self, client: Any, name_part: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self._part = name_part
        self._lock = threading.Lock()
        self.latest: tuple[int, str, dict[str, str]] | None = None
        self.history: list[tuple[int, str, dict[str, str]]] = []
        client.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 50)

    def _on(self, msg: Any) -> None:
        for status in msg.status:
            if self._part in status.name:
                item = (
                    int.from_bytes(status.level, "little"),
                    status.message,
                    {kv.key: kv.value for kv in status.values},
                )
                with self._lock:
                    self.latest = item
                    self.history.append(item)

    def mark(self) -> int:
        """Where the history is now, for :meth:`wait_seen`."""
        with self._lock:
            return len(self.history)

    def wait_seen(
        self, predicate: Any, since: int, timeout: float, what: str
    ) -> tuple[int, str, dict[str, str]]:
        """The first status after ``since`` that satisfies ``predicate``, even if a later one
        replaced it already (a state that lasted a millisecond)."""

        def check() -> Any:
            with self._lock:
                items = self.history[since:]
            return next((item for item in items if predicate(*item)), None)

        found: tuple[int, str, dict[str, str]] = wait_until(check, timeout, what)
        return found

    def wait(self, predicate: Any, timeout: float, what: str) -> tuple[int, str, dict[str, str]]:
        def check() -> Any:
            with self._lock:
                item = self.latest
            return item if item is not None and predicate(*item) else None

        found: tuple[int, str, dict[str, str]] = wait_until(check, timeout, what)
        return found


@pytest.fixture(scope="module")
def sensor() -> Iterator[RdtSensorSimulator]:
    with RdtSensorSimulator(
        rate_hz=RATE_HZ,
        scale=CountsScale(COUNTS_PER_FORCE, COUNTS_PER_TORQUE),
        wrench=WRENCH,
        first_rdt_sequence=(1 << 32) - 300,  # the node sees the uint32 sequence wrap
    ) as simulator:
        yield simulator


@pytest.fixture(scope="module")
def graph(ros_graph: Any, sensor: RdtSensorSimulator) -> Iterator[dict[str, Any]]:
    from geometry_msgs.msg import WrenchStamped

    host, port = sensor.address
    node = ros_graph.add(
        "netft",
        "netft_rdt_node",
        params={
            "address": host,
            "port": port,
            "counts_per_force": COUNTS_PER_FORCE,
            "counts_per_torque": COUNTS_PER_TORQUE,
            "frame_id": "ft_sensor",
            "stale_timeout": STALE_TIMEOUT,
            "restart_interval": RESTART_INTERVAL,
            "status_rate": 10.0,
        },
    )
    filter_node = ros_graph.add(
        "filter", "wrench_filter_node", params={"input_rate_hz": RATE_HZ, "status_rate": 10.0}
    )
    client = ros_graph.client
    raw, filtered = WrenchLog(), WrenchLog()
    client.node.create_subscription(WrenchStamped, "handle/wrench_raw", raw, _qos())
    client.node.create_subscription(WrenchStamped, "handle/wrench", filtered, _qos())
    diagnostics = Diagnostics(client, "netft_rdt: Net F/T")
    node.start()
    filter_node.start()
    wait_until(lambda: raw.count() > 0 or not node.alive(), STARTUP, "the first wrench")
    assert node.alive(), node.output()
    yield {
        "node": node,
        "filter": filter_node,
        "raw": raw,
        "filtered": filtered,
        "diagnostics": diagnostics,
    }
    assert node.stop() == 0, node.output()
    assert filter_node.stop() == 0, filter_node.output()
    # Stopping sends "stop streaming": the simulator stops sending to the dead port.
    wait_until(lambda: not sensor.streaming, 10.0, "the stop command")
    assert sensor.requests[Command.STOP_STREAMING] >= 1


def test_forces_are_counts_over_counts_per_force(graph: dict[str, Any]) -> None:
    counts = CountsScale(COUNTS_PER_FORCE, COUNTS_PER_TORQUE).to_counts(WRENCH)
    expected = tuple(c / COUNTS_PER_FORCE for c in counts[:3]) + tuple(
        c / COUNTS_PER_TORQUE for c in counts[3:]
    )
    assert counts == (3000, -8500, 62500, 5000, -10000, 20000)
    n = graph["raw"].count()
    wait_until(lambda: graph["raw"].count() > n + 500, 20.0, "500 records")
    items = graph["raw"].since(n)
    assert all(wrench == expected for _s, _f, wrench in items)  # exactly the division
    assert {frame for _s, frame, _w in items} == {"ft_sensor"}
    stamps = np.array([s for s, _f, _w in items])
    assert np.all(np.diff(stamps) >= 0)  # reception times, in order
    assert abs(time.time_ns() - stamps[-1]) < 60e9  # this machine's clock, not the sensor's
    _level, _message, values = graph["diagnostics"].wait(
        lambda level, _m, v: level == OK and int(v["records"]) > 300, 20.0, "an OK status"
    )
    # The simulator started at 2^32 - 300: the sequence wrapped without counting a loss.
    assert values["lost_records"] == "0" and values["late_records"] == "0"


def test_the_whole_path_filters_the_sensor(graph: dict[str, Any]) -> None:
    wait_until(
        lambda: (
            graph["filtered"].latest() is not None
            and np.allclose(graph["filtered"].latest(), WRENCH, atol=1e-12)
        ),
        20.0,
        "handle/wrench = the sensor's wrench, through wrench_filter_node",
    )


def test_dropped_records_are_counted(graph: dict[str, Any], sensor: RdtSensorSimulator) -> None:
    _l, _m, before = graph["diagnostics"].wait(lambda *_: True, 10.0, "a status")
    lost = int(before["lost_records"])
    sensor.drop(25)
    _l, _m, after = graph["diagnostics"].wait(
        lambda _l, _m, v: int(v["lost_records"]) > lost, 10.0, "the loss counted"
    )
    # Let the status catch up with a loss that may still be arriving, then compare exactly.
    final = graph["diagnostics"].wait(
        lambda _l, _m, v: int(v["records"]) > int(after["records"]) + 100, 10.0, "more records"
    )[2]
    assert int(final["lost_records"]) - lost == 25
    assert "record(s) lost in transit" in graph["node"].output()


def test_bias_zeroes_the_forces(
    graph: dict[str, Any], sensor: RdtSensorSimulator, ros_graph: Any
) -> None:
    from std_srvs.srv import Trigger

    answer = ros_graph.client.call(Trigger, "netft/bias", timeout=15.0, idempotent=True)
    assert answer.success, answer.message
    assert "software bias sent to 127.0.0.1" in answer.message
    wait_until(lambda: graph["raw"].latest() == (0.0,) * 6, 10.0, "zero after the bias")
    assert sensor.requests[Command.SET_SOFTWARE_BIAS] >= 1
    push = (WRENCH[0] + 2.0, *WRENCH[1:])
    sensor.set_wrench(push)
    wait_until(
        lambda: graph["raw"].latest() == (2.0, 0.0, 0.0, 0.0, 0.0, 0.0), 10.0, "2 N after bias"
    )
    sensor.set_wrench(WRENCH)


def test_a_sensor_error_is_reported_and_not_published(
    graph: dict[str, Any], sensor: RdtSensorSimulator
) -> None:
    sensor.set_status(0x80020000)
    _level, message, values = graph["diagnostics"].wait(
        lambda level, *_: level == ERROR, 10.0, "ERROR for the status word"
    )
    assert "transducer saturation or A/D error" in message
    n = graph["raw"].count()
    received = int(values["records"])
    graph["diagnostics"].wait(
        lambda _l, _m, v: int(v["records"]) > received + 200, 10.0, "records with the error"
    )
    assert graph["raw"].count() - n < 20  # only what was in flight before the status
    sensor.set_status(0)
    graph["diagnostics"].wait(lambda level, *_: level == OK, 10.0, "OK again")
    assert "sensor status 0x80020000" in graph["node"].output()


def test_a_silent_sensor_is_stale_and_restarted(
    graph: dict[str, Any], sensor: RdtSensorSimulator
) -> None:
    starts = sensor.requests[Command.START_REALTIME_STREAMING]
    since = graph["diagnostics"].mark()
    sensor.forget_client()  # as a sensor that rebooted: no more records until a start
    # The node sends the start command again at once, so STALE may last a millisecond.
    _level, message, _v = graph["diagnostics"].wait_seen(
        lambda level, *_: level == STALE, since, 10.0, "STALE when the records stop"
    )
    assert "no record for" in message
    wait_until(
        lambda: sensor.requests[Command.START_REALTIME_STREAMING] > starts and sensor.streaming,
        10.0,
        "the node's start command again",
    )
    n = graph["raw"].count()
    wait_until(lambda: graph["raw"].count() > n + 100, 10.0, "records again")
    _l, _m, values = graph["diagnostics"].wait(lambda level, *_: level == OK, 10.0, "OK")
    assert int(values["restarts"]) >= 1
    assert "stream stale" in graph["node"].output()


def _separate_log_node(
    ros_graph: Any, key: str, *, params: dict[str, Any], namespace: str | None = None
) -> NodeProcess:
    """Another netft_rdt_node of the graph with its own log folder, so that the graph's
    netft_rdt_node.1.log stays the running node's."""
    log_dir = ros_graph.log_dir / key
    log_dir.mkdir(exist_ok=True)
    node = NodeProcess(
        "netft_rdt_node",
        namespace=namespace or ros_graph.namespace,
        env=ros_graph.env,
        log_dir=log_dir,
        params=params,
    )
    ros_graph.nodes[key] = node
    return node


def test_bias_on_start_zeroes_the_load_at_start_up(ros_graph: Any) -> None:
    from geometry_msgs.msg import WrenchStamped

    with RdtSensorSimulator(rate_hz=500.0, wrench=(0.0, 0.0, 9.81, 0.0, 0.0, 0.0)) as other:
        host, port = other.address
        node = _separate_log_node(
            ros_graph,
            "bias_on_start",
            params={"address": host, "port": port, "bias_on_start": True},
            namespace=f"{ros_graph.namespace}/bias_on_start",
        )
        raw = WrenchLog()
        ros_graph.client.node.create_subscription(
            WrenchStamped, f"{ros_graph.namespace}/bias_on_start/handle/wrench_raw", raw, _qos()
        )
        node.start()
        wait_until(lambda: raw.latest() == (0.0,) * 6, STARTUP, "zero after the start-up bias")
        assert other.requests[Command.SET_SOFTWARE_BIAS] == 1
        assert other.bias_counts == (0, 0, 9_810_000, 0, 0, 0)
        assert node.stop() == 0, node.output()
        assert "bias_on_start: software bias sent" in node.output()


def test_bad_parameters_are_one_line_start_up_errors(ros_graph: Any) -> None:
    for key, params, line in (
        (
            "bad_counts",
            {"counts_per_force": 0.0},
            "netft_rdt: cannot start: counts_per_force: must be > 0.0 counts/N, got 0.0",
        ),
        (
            "bad_address",
            {"address": "not an address"},
            "netft_rdt: cannot start: address: expected an IPv4 address or host name",
        ),
    ):
        node = _separate_log_node(ros_graph, key, params=params)
        node.start()
        assert node.wait_exit(STARTUP) == 2, node.output()
        assert line in node.output()
