"""wrench_filter_node over real DDS: the median of what it receives, stamps and frames passed
through, NaN rejected and counted, tare, stale input (nothing published, reported), remapping,
start-up errors."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from ros_graph import NodeProcess, wait_until

pytestmark = pytest.mark.ros

RATE_HZ = 1000.0
WINDOW = 100  # samples: 100 ms at 1 kHz
STALE_TIMEOUT = 0.25  # s, given to the node: longer than a stall of this test's publisher
STARTUP = 60.0  # s: generous, the machine is shared
PERIOD_NS = 1_000_000


def _qos(depth: int = 5000) -> Any:
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT
    )


class RawSource:
    """Publishes WrenchStamped on a topic from a thread at 1 kHz (absolute deadlines); each
    sample's stamp is its index k (k ms after t0), so an output names the input it ends at."""

    def __init__(self, client: Any, topic: str, frame_id: str = "sensor_frame") -> None:
        from geometry_msgs.msg import WrenchStamped

        self.publisher = client.node.create_publisher(WrenchStamped, topic, _qos(10))
        self._msg = WrenchStamped()
        self._msg.header.frame_id = frame_id
        self._lock = threading.Lock()
        self._next: Any = None  # callable k -> wrench (6,), or None: publish nothing
        self.sent: dict[int, np.ndarray] = {}  # stamp ns -> wrench
        self.k = 0
        self.t0_ns = time.time_ns()
        self.last_sent = 0.0  # monotonic s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def play(self, fn: Any) -> None:
        """Publish ``fn(k)`` for every following sample k; None stops."""
        with self._lock:
            self._next = fn

    def stamp(self, k: int) -> int:
        return self.t0_ns + k * PERIOD_NS

    def _run(self) -> None:
        deadline = time.perf_counter()
        while not self._stop.is_set():
            with self._lock:
                fn = self._next
            if fn is not None:
                k = self.k
                wrench = np.asarray(fn(k), dtype=float)
                stamp = self.stamp(k)
                msg = self._msg
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
                f, t = msg.wrench.force, msg.wrench.torque
                f.x, f.y, f.z, t.x, t.y, t.z = wrench.tolist()
                self.publisher.publish(msg)
                with self._lock:
                    self.sent[stamp] = wrench
                self.k += 1
                self.last_sent = time.monotonic()
            deadline += 1.0 / RATE_HZ
            delay = deadline - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -0.05:
                deadline = time.perf_counter()  # fell far behind: restart the schedule

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


class WrenchLog:
    """(stamp ns, frame_id, wrench) of every message of a topic."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.items: list[tuple[int, str, np.ndarray]] = []

    def __call__(self, msg: Any) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._lock:
            self.items.append(
                (stamp, msg.header.frame_id, np.array([f.x, f.y, f.z, t.x, t.y, t.z]))
            )

    def snapshot(self) -> list[tuple[int, str, np.ndarray]]:
        with self._lock:
            return list(self.items)

    def count(self) -> int:
        with self._lock:
            return len(self.items)

    def latest(self) -> np.ndarray | None:
        with self._lock:
            return self.items[-1][2] if self.items else None

    def clear(self) -> None:
        with self._lock:
            self.items.clear()


class Diagnostics:
    """The latest DiagnosticStatus of one name on /diagnostics, as (level, message, values)."""

    def __init__(self, client: Any, name_part: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self._name_part = name_part
        self._lock = threading.Lock()
        self.latest: tuple[int, str, dict[str, str]] | None = None
        self.count = 0
        client.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 50)

    def _on(self, msg: Any) -> None:
        for status in msg.status:
            if self._name_part in status.name:
                item = (
                    int.from_bytes(status.level, "little"),
                    status.message,
                    {kv.key: kv.value for kv in status.values},
                )
                with self._lock:
                    self.latest = item
                    self.count += 1

    def wait(self, predicate: Any, timeout: float, what: str) -> tuple[int, str, dict[str, str]]:
        def check() -> Any:
            with self._lock:
                item = self.latest
            return item if item is not None and predicate(*item) else None

        found: tuple[int, str, dict[str, str]] = wait_until(check, timeout, what)
        return found


class RemappedNode(NodeProcess):
    """A NodeProcess with extra ``-r from:=to`` rules on its command line."""

    def __init__(self, *args: Any, remaps: dict[str, str], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.remaps = remaps

    def argv(self) -> list[str]:
        args = super().argv()
        for old, new in self.remaps.items():
            args += ["-r", f"{old}:={new}"]
        return args


@pytest.fixture(scope="module")
def graph(ros_graph: Any) -> Iterator[dict[str, Any]]:
    from geometry_msgs.msg import WrenchStamped

    node = ros_graph.add(
        "filter",
        "wrench_filter_node",
        params={
            "input_rate_hz": RATE_HZ,
            "stale_timeout": STALE_TIMEOUT,
            "status_rate": 20.0,
            "poll_period": 0.0005,
        },
    )
    client = ros_graph.client
    output = WrenchLog()
    client.node.create_subscription(WrenchStamped, "handle/wrench", output, _qos())
    diagnostics = Diagnostics(client, "wrench_filter: wrench filter")
    source = RawSource(client, "handle/wrench_raw")
    node.start()
    wait_until(
        lambda: source.publisher.get_subscription_count() > 0 or not node.alive(),
        STARTUP,
        "the filter's subscription",
    )
    assert node.alive(), node.output()
    yield {"node": node, "output": output, "source": source, "diagnostics": diagnostics}
    source.close()
    assert node.stop() == 0, node.output()
    assert "samples in" in node.output()  # the closing summary


def _episodes_note(graph: dict[str, Any]) -> str:
    latest = graph["diagnostics"].latest
    episodes = latest[2].get("stale_episodes") if latest else "?"
    return f"(stale episodes so far: {episodes}; one restarts the window)"


def _play_until_output(graph: dict[str, Any], fn: Any, what: str, *, check: Any = None) -> None:
    graph["output"].clear()
    graph["source"].play(fn)
    wait_until(
        lambda: (
            graph["output"].latest() is not None
            and (check is None or check(graph["output"].latest()))
        ),
        20.0,
        what,
    )


def test_before_any_input_it_is_stale_and_a_tare_is_refused(
    graph: dict[str, Any], ros_graph: Any
) -> None:
    from std_srvs.srv import Trigger

    graph["diagnostics"].wait(lambda level, *_: level == 3, 20.0, "STALE before any input")
    answer = ros_graph.client.call(Trigger, "handle/tare", timeout=15.0, idempotent=True)
    assert not answer.success and "stale" in answer.message
    assert graph["output"].count() == 0


def test_the_output_is_the_median_of_what_it_receives(graph: dict[str, Any]) -> None:
    rng = np.random.default_rng(5)
    values = rng.normal(0.0, 1.0, (100_000, 6)) * [1, 2, 3, 0.1, 0.2, 0.3]
    values[::37] += 50.0  # spikes the median removes

    def varying(k: int) -> np.ndarray:
        return values[k % len(values)] + [10 * math.sin(k / 300), 0, 5, 0, 0, 0.01 * k % 1]

    _play_until_output(graph, varying, "the first filtered sample")
    wait_until(lambda: graph["output"].count() > 2500, 30.0, "2500 filtered samples")
    graph["source"].play(None)
    outputs = graph["output"].snapshot()
    with graph["source"]._lock:
        sent = dict(graph["source"].sent)
    received = {stamp for stamp, _f, _w in outputs}  # one output per sample the node took
    checked = 0
    for stamp, frame_id, wrench in outputs:
        assert frame_id == "sensor_frame"  # passed through
        assert stamp in sent  # the stamp of an input sample, unchanged
        window = [stamp - i * PERIOD_NS for i in range(WINDOW)]
        if not all(s in received and s in sent for s in window):
            continue  # a sample of this window was lost on the way in or out: ambiguous
        expected = np.median(np.array([sent[s] for s in window]), axis=0)
        np.testing.assert_allclose(
            wrench, expected, rtol=0, atol=1e-12, err_msg=_episodes_note(graph)
        )
        checked += 1
    print(f"{checked} of {len(outputs)} outputs checked against numpy.median")
    assert checked > 2000
    assert np.ptp([w[0] for _s, _f, w in outputs]) > 10.0  # the median really moved


def test_non_finite_samples_are_rejected_and_counted(graph: dict[str, Any]) -> None:
    bad = {k for k in range(200_000) if k % 5 == 2}

    def with_nans(k: int) -> list[float]:
        if k in bad:
            return [math.nan if k % 2 else math.inf, 0.0, 0.0, 0.0, 0.0, 0.0]
        return [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]

    start_k = graph["source"].k
    _play_until_output(graph, with_nans, "a filtered sample")
    wait_until(lambda: graph["output"].count() > 800, 20.0, "800 filtered samples")
    graph["source"].play(None)
    end_k = graph["source"].k
    outputs = graph["output"].snapshot()
    assert all(np.isfinite(w).all() for _s, _f, w in outputs)
    stamps = {s for s, _f, _w in outputs}
    source = graph["source"]
    assert not any(source.stamp(k) in stamps for k in bad if start_k <= k < end_k)
    sent_bad = sum(1 for k in range(start_k, end_k) if k in bad)
    _level, _message, values = graph["diagnostics"].wait(
        lambda _l, _m, v: int(v["rejected_non_finite"]) >= 0.9 * sent_bad, 10.0, "the count"
    )
    assert int(values["rejected_non_finite"]) <= int(values["received"])
    assert "NaN/inf rejected" in graph["node"].output()


def test_stale_input_publishes_nothing_is_reported_and_the_window_restarts(
    graph: dict[str, Any],
) -> None:
    _play_until_output(graph, lambda k: [7.0, 0, 0, 0, 0, 0], "7 N", check=lambda w: w[0] == 7.0)
    graph["source"].play(None)
    stopped = graph["source"].last_sent
    _level, message, values = graph["diagnostics"].wait(
        lambda level, *_: level == 3, 10.0, "STALE after the input stopped"
    )
    assert "no finite input for" in message and values["stale"] == "true"
    count = graph["output"].count()
    wait_until(lambda: time.monotonic() - stopped > 0.5, 5.0, "half a second of silence")
    assert graph["output"].count() == count  # stale is not zero: nothing at all
    assert "input stale" in graph["node"].output()
    # Back with another force: the first output is that force alone, not a median mixed
    # with the 7 N of before the gap (the window restarted).
    graph["output"].clear()
    graph["source"].play(lambda k: [-3.0, 0, 0, 0, 0, 0])
    wait_until(lambda: graph["output"].count() > 0, 10.0, "output after the input came back")
    first = graph["output"].snapshot()[0][2]
    assert first[0] == -3.0
    graph["diagnostics"].wait(lambda level, *_: level == 0, 10.0, "OK again")
    graph["source"].play(None)


def test_tare_zeroes_the_output_and_later_forces_are_relative(
    graph: dict[str, Any], ros_graph: Any
) -> None:
    from std_srvs.srv import Trigger

    offset = [1.5, -0.5, 12.0, 0.02, -0.01, 0.3]
    _play_until_output(graph, lambda k: offset, "the offset")
    # A full window of the offset (the output is offset − any earlier tare until then).
    wait_until(lambda: graph["output"].count() > 1.2 * WINDOW, 10.0, "a full median window")
    answer = ros_graph.client.call(Trigger, "handle/tare", timeout=15.0, idempotent=True)
    assert answer.success, answer.message
    assert "tared: bias f = [1.5, -0.5, 12] N" in answer.message
    wait_until(lambda: np.array_equal(graph["output"].latest(), np.zeros(6)), 10.0, "zero")
    push = [4.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    _play_until_output(
        graph,
        lambda k: np.add(offset, push),
        "the push relative to the tare",
        check=lambda w: np.allclose(w, push, atol=1e-12),
    )
    graph["diagnostics"].wait(lambda _l, _m, v: v["bias_fz"] == "12", 10.0, "the bias reported")


def test_remapped_input_and_decimated_output(ros_graph: Any) -> None:
    from geometry_msgs.msg import WrenchStamped

    ns = ros_graph.namespace
    (ros_graph.log_dir / "remapped").mkdir(exist_ok=True)
    node = RemappedNode(
        "wrench_filter_node",
        namespace=f"{ns}/remapped",
        env=ros_graph.env,
        log_dir=ros_graph.log_dir / "remapped",  # not the graph's wrench_filter_node.1.log
        params={"output_decimation": 4, "frame_id": "handle"},
        remaps={"handle/wrench_raw": f"{ns}/netft/wrench"},
    )
    ros_graph.nodes["remapped"] = node
    client = ros_graph.client
    output = WrenchLog()
    client.node.create_subscription(WrenchStamped, f"{ns}/remapped/handle/wrench", output, _qos())
    source = RawSource(client, f"{ns}/netft/wrench", frame_id="netft_link")
    try:
        node.start()
        wait_until(lambda: source.publisher.get_subscription_count() > 0, STARTUP, "the remap")
        source.play(lambda k: [0.0, 0.0, float(k % 3), 0.0, 0.0, 0.0])
        wait_until(lambda: output.count() >= 200, 20.0, "200 decimated outputs")
        source.play(None)
    finally:
        source.close()
    items = output.snapshot()
    assert {frame for _s, frame, _w in items} == {"handle"}  # frame_id parameter set
    ks = sorted((s - source.t0_ns) // PERIOD_NS for s, _f, _w in items)
    steps = np.diff(ks)
    assert np.median(steps) == 4  # every 4th accepted sample
    assert node.stop() == 0, node.output()


def test_a_bad_parameter_is_a_one_line_start_up_error(ros_graph: Any, tmp_path: Any) -> None:
    # Its own log folder: the graph's wrench_filter_node.1.log stays the running node's.
    node = NodeProcess(
        "wrench_filter_node",
        namespace=ros_graph.namespace,
        env=ros_graph.env,
        log_dir=tmp_path,
        params={"input_rate_hz": -1.0},
    )
    ros_graph.nodes["bad"] = node
    node.start()
    assert node.wait_exit(STARTUP) == 2
    assert "wrench_filter: cannot start: input_rate_hz: must be > 0.0 Hz, got -1.0" in node.output()
