"""ftsensor_sim_node over real DDS: 1 kHz raw stream, median-filtered stream, topic and profile
input, NaN rejection, button presses forwarded to a (fake) controller, start-up errors."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros_graph import wait_until

pytestmark = pytest.mark.ros

RATE_HZ = 1000.0
WINDOW = 100  # samples: 100 ms at 1 kHz
SERVICE_TIMEOUT = 1.0  # s, given to the node
APPLIED_TIMEOUT = 0.2  # s, given to the node
STARTUP = 60.0  # s: generous, the machine is shared


def _stream_qos() -> Any:
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    # Best effort matches the sensor's publishers; a deep queue so this test loses nothing.
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT
    )


class WrenchLog:
    """(stamp ns, arrival ns in system time, wrench (6,)) of every message of a topic."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.items: list[tuple[int, int, np.ndarray]] = []

    def __call__(self, msg: Any) -> None:
        arrival = time.time_ns()
        f, t = msg.wrench.force, msg.wrench.torque
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._lock:
            self.items.append((stamp, arrival, np.array([f.x, f.y, f.z, t.x, t.y, t.z])))

    def snapshot(self) -> list[tuple[int, int, np.ndarray]]:
        with self._lock:
            return list(self.items)

    def clear(self) -> None:
        with self._lock:
            self.items.clear()

    def latest(self) -> np.ndarray | None:
        with self._lock:
            return self.items[-1][2] if self.items else None


class AppliedWrench:
    """Publishes handle/applied_wrench (reliable, as the GUI does) from a thread at 100 Hz."""

    def __init__(self, client: Any) -> None:
        from geometry_msgs.msg import WrenchStamped

        self._msg_type = WrenchStamped
        self._node = client.node
        self.publisher = client.node.create_publisher(WrenchStamped, "handle/applied_wrench", 10)
        self._wrench: tuple[float, ...] | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.last_sent = 0.0  # monotonic s of the last message
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def set(self, wrench: tuple[float, ...] | None) -> None:
        """Publish this wrench from now on; None stops publishing."""
        with self._lock:
            self._wrench = wrench

    def _run(self) -> None:
        while not self._stop.wait(0.01):  # 100 Hz, like a GUI handle
            with self._lock:
                wrench = self._wrench
            if wrench is None:
                continue
            msg = self._msg_type()
            f, t = msg.wrench.force, msg.wrench.torque
            f.x, f.y, f.z, t.x, t.y, t.z = wrench
            msg.header.stamp = self._node.get_clock().now().to_msg()
            self.publisher.publish(msg)
            self.last_sent = time.monotonic()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


class FakeController:
    """The controller's three services, answering at once and remembering the calls."""

    def __init__(self, client: Any) -> None:
        from std_srvs.srv import Trigger

        from ltsc_msgs.srv import RecordPose, SetMode

        self.calls: list[tuple[str, float, Any]] = []
        self._lock = threading.Lock()
        node = client.node
        self._services = [
            node.create_service(Trigger, "controller/toggle_space", self._toggle),
            node.create_service(RecordPose, "controller/record_pose", self._record),
            node.create_service(SetMode, "controller/set_mode", self._set_mode),
        ]

    def _note(self, name: str, value: Any) -> None:
        with self._lock:
            self.calls.append((name, time.monotonic(), value))

    def _toggle(self, _request: Any, response: Any) -> Any:
        self._note("toggle_space", None)
        response.success, response.message = True, "fake: now NULL_SPACE"
        return response

    def _record(self, _request: Any, response: Any) -> Any:
        self._note("record_pose", None)
        response.success, response.index, response.count = True, 0, 1
        response.overwritten, response.message = False, "fake record"
        return response

    def _set_mode(self, request: Any, response: Any) -> Any:
        self._note("set_mode", int(request.mode))
        response.success, response.message = True, f"fake mode {request.mode}"
        return response

    def names(self) -> list[str]:
        with self._lock:
            return [name for name, _t, _v in self.calls]


@pytest.fixture(scope="module")
def streams(ros_graph: Any) -> Iterator[dict[str, WrenchLog]]:
    from geometry_msgs.msg import WrenchStamped

    logs = {"raw": WrenchLog(), "filtered": WrenchLog()}
    ros_graph.client.node.create_subscription(
        WrenchStamped, "handle/wrench_raw", logs["raw"], _stream_qos()
    )
    ros_graph.client.node.create_subscription(
        WrenchStamped, "handle/wrench", logs["filtered"], _stream_qos()
    )
    yield logs


@pytest.fixture(scope="module")
def applied(ros_graph: Any) -> Iterator[AppliedWrench]:
    publisher = AppliedWrench(ros_graph.client)
    yield publisher
    publisher.close()


@pytest.fixture(scope="module")
def fake_controller(ros_graph: Any) -> FakeController:
    return FakeController(ros_graph.client)


def _start_sim(ros_graph: Any, key: str, streams: dict[str, WrenchLog], **params: Any) -> Any:
    sim = ros_graph.add(key, "ftsensor_sim_node", params=params)
    sim.start()
    for log in streams.values():
        log.clear()
    wait_until(
        lambda: streams["filtered"].latest() is not None or not sim.alive(),
        STARTUP,
        "the first handle/wrench sample",
    )
    assert sim.alive(), sim.output()
    return sim


@pytest.fixture()
def topic_sim(ros_graph: Any, streams: dict[str, WrenchLog]) -> Iterator[Any]:
    sim = _start_sim(
        ros_graph,
        "sim_topic",
        streams,
        input_source="topic",
        service_timeout=SERVICE_TIMEOUT,
        applied_wrench_timeout=APPLIED_TIMEOUT,
    )
    yield sim
    assert sim.stop() == 0, sim.output()


def _wait(predicate: Any, timeout: float, what: str) -> Any:
    return wait_until(predicate, timeout, what)


def test_raw_stream_runs_at_1khz_and_filtered_is_the_median_of_the_raw_window(
    topic_sim: Any, streams: dict[str, WrenchLog], applied: AppliedWrench
) -> None:
    # A varying push, so that the median is not trivially zero: 0..12 N ramps on fx, fz.
    stop = threading.Event()

    def vary() -> None:
        start = time.monotonic()
        while not stop.wait(0.01):
            phase = (time.monotonic() - start) * 2.0 * math.pi * 1.5
            applied.set((6.0 + 6.0 * math.sin(phase), 0.0, 3.0 * math.cos(phase), 0.0, 0.0, 0.1))

    thread = threading.Thread(target=vary, daemon=True)
    thread.start()
    try:
        _wait(lambda: abs(streams["filtered"].latest()[5] - 0.1) < 0.01, 10, "the push")
        for log in streams.values():
            log.clear()
        t0 = time.monotonic()
        _wait(lambda: time.monotonic() - t0 > 4.0, 10, "4 s of samples")  # a measurement window
        raw, filtered = streams["raw"].snapshot(), streams["filtered"].snapshot()
    finally:
        stop.set()
        thread.join()
        applied.set(None)

    period_ns = round(1e9 / RATE_HZ)
    stamps = np.array([s for s, _a, _w in raw])
    arrivals = np.array([a for _s, a, _w in raw])
    steps = np.diff(stamps)
    assert np.all(steps % period_ns == 0) and np.all(steps > 0), "stamps off the sample clock"
    expected = (stamps[-1] - stamps[0]) // period_ns + 1
    gaps = steps[steps > period_ns] // period_ns - 1
    assert len(stamps) >= 0.999 * expected, (
        f"{expected - len(stamps)} of {expected} raw samples missing, in gaps of "
        f"{sorted(gaps.tolist())} samples (a gap > max_catch_up = 100 is the sensor loop "
        "skipping after falling behind; smaller ones are lost in transport)"
    )
    # Real rate: the stamps advance 1 ms per sample and the samples arrive in step with them
    # (a sensor running slower than 1 kHz would fall further and further behind its clock).
    span = (arrivals[-1] - arrivals[0]) / 1e9
    rate = (len(arrivals) - 1) / span
    lag = (arrivals - stamps) / 1e6  # ms
    print(f"raw rate {rate:.1f} Hz over {span:.2f} s, lag p50 {np.median(lag):.2f} ms")
    assert abs(rate - RATE_HZ) < 0.01 * RATE_HZ
    # Falling behind shows as a lag that grows over the run; one stall of the shared machine
    # (a burst of late samples, then catch-up) does not, so compare the first and last quarter.
    quarter = len(lag) // 4
    assert abs(np.median(lag[-quarter:]) - np.median(lag[:quarter])) < 20.0

    by_stamp = {s: w for s, _a, w in raw}
    checked = 0
    for stamp, _arrival, wrench in filtered:
        window = [by_stamp.get(stamp - i * period_ns) for i in range(WINDOW)]
        if any(w is None for w in window):
            continue
        np.testing.assert_allclose(wrench, np.median(np.array(window), axis=0), atol=1e-9)
        checked += 1
    assert checked > 3000
    assert np.ptp([w[0] for _s, _a, w in filtered]) > 8.0  # the median really varied


def test_topic_input_is_followed_and_a_stale_push_decays_to_zero(
    topic_sim: Any, streams: dict[str, WrenchLog], applied: AppliedWrench
) -> None:
    applied.set((10.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    started = time.monotonic()
    _wait(lambda: abs(streams["filtered"].latest()[0] - 10.0) < 0.2, 10, "fx to reach 10 N")
    rise = time.monotonic() - started
    applied.set(None)
    _wait(lambda: time.monotonic() - applied.last_sent > 0.05, 5, "the last push message")
    last = applied.last_sent
    _wait(lambda: abs(streams["filtered"].latest()[0]) < 0.2, 10, "fx to fall back to 0 N")
    fall = time.monotonic() - last
    print(f"rise {rise * 1e3:.0f} ms, fall after the last message {fall * 1e3:.0f} ms")
    assert rise < 1.0
    # Held until applied_wrench_timeout, then half a median window to cross the middle.
    assert APPLIED_TIMEOUT < fall < APPLIED_TIMEOUT + 1.0


def test_non_finite_applied_wrench_is_dropped(
    topic_sim: Any, streams: dict[str, WrenchLog], applied: AppliedWrench
) -> None:
    applied.set((4.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    _wait(lambda: abs(streams["filtered"].latest()[0] - 4.0) < 0.2, 10, "fx to reach 4 N")
    for log in streams.values():
        log.clear()
    applied.set((math.nan, 0.0, math.inf, 0.0, 0.0, 0.0))
    sent = time.monotonic()
    _wait(lambda: time.monotonic() - sent > 0.5, 5, "NaN pushes for 0.5 s")
    applied.set(None)
    filtered = [w for _s, _a, w in streams["filtered"].snapshot()]
    raw = [w for _s, _a, w in streams["raw"].snapshot()]
    assert len(raw) > 300 and len(filtered) > 300
    assert np.isfinite(np.array(raw)).all() and np.isfinite(np.array(filtered)).all()
    # The NaN messages did not count as fresh input: the 4 N push went stale and decayed.
    assert abs(filtered[-1][0]) < 0.2 and abs(filtered[-1][2]) < 0.2
    assert topic_sim.alive()
    _wait(lambda: "NaN/inf dropped" in topic_sim.output(), 10, "the log line about the drop")


def test_press_without_a_controller_fails_with_a_message_within_the_timeout(
    topic_sim: Any, ros_graph: Any
) -> None:
    from ltsc_msgs.srv import PressButton

    started = time.monotonic()
    answer = ros_graph.client.call(
        PressButton, "handle/press", PressButton.Request(button=PressButton.Request.RED), 15
    )
    elapsed = time.monotonic() - started
    assert not answer.success
    assert "controller/toggle_space" in answer.message
    assert "not available after 1 s" in answer.message
    assert elapsed < SERVICE_TIMEOUT + 2.0


def test_presses_are_forwarded_to_the_controller(
    topic_sim: Any, ros_graph: Any, fake_controller: FakeController
) -> None:
    from ltsc_msgs.msg import ButtonState
    from ltsc_msgs.srv import PressButton

    buttons = ros_graph.client.subscribe(ButtonState, "handle/buttons", qos=10)
    client = ros_graph.client
    red = client.call(PressButton, "handle/press", PressButton.Request(button=0), 15)
    assert red.success, red.message
    assert "red button -> " in red.message and "toggle_space: fake: now NULL_SPACE" in red.message
    green = client.call(PressButton, "handle/press", PressButton.Request(button=1), 15)
    assert green.success, green.message
    assert "added record 0 (1 in all); fake record" in green.message
    assert fake_controller.names()[-2:] == ["toggle_space", "record_pose"]
    unknown = client.call(PressButton, "handle/press", PressButton.Request(button=7), 15)
    assert not unknown.success
    assert "unknown button 7" in unknown.message
    assert fake_controller.names()[-2:] == ["toggle_space", "record_pose"]
    # Both presses counted (red_presses also counts the press of the previous test).
    _wait(
        lambda: buttons.latest is not None and buttons.latest.green_presses == 1,
        10,
        "handle/buttons with the green press",
    )
    assert buttons.latest.red_presses >= 1
    assert not buttons.latest.red_pressed and not buttons.latest.green_pressed


def test_profile_input_plays_forces_and_forwards_its_events(
    ros_graph: Any, streams: dict[str, WrenchLog], fake_controller: FakeController, tmp_path: Path
) -> None:
    profile = tmp_path / "profile.yaml"
    profile.write_text(
        "keyframes:\n"
        "  - {t: 0.0, force: [0, 0, 0]}\n"
        "  - {t: 0.3, force: [0, 0, 0]}\n"
        "  - {t: 0.4, force: [0, 8, 0]}\n"
        "events:\n"
        "  - {t: 0.6, button: red}\n"
        "  - {t: 0.7, mode: learned}\n",
        encoding="utf-8",
    )
    calls_before = len(fake_controller.names())
    sim = _start_sim(
        ros_graph, "sim_profile", streams, input_source="profile", profile_file=str(profile)
    )
    try:
        _wait(lambda: abs(streams["filtered"].latest()[1] - 8.0) < 0.2, 10, "fy to reach 8 N")
        _wait(lambda: len(fake_controller.names()) >= calls_before + 2, 10, "both events")
        new = fake_controller.calls[calls_before:]
        assert [(name, value) for name, _t, value in new] == [
            ("toggle_space", None),
            ("set_mode", 2),
        ]
        _wait(lambda: "profile red button at 0.6 s" in sim.output(), 10, "the event log")
    finally:
        assert sim.stop() == 0, sim.output()


def test_unknown_input_source_is_a_clear_start_up_error(ros_graph: Any) -> None:
    sim = ros_graph.add("sim_bad", "ftsensor_sim_node", params={"input_source": "keyboard"})
    sim.start()
    assert sim.wait_exit(STARTUP) == 2
    assert (
        "ftsensor_sim: cannot start: input_source: must be one of "
        "['zero', 'profile', 'topic'], got 'keyboard'" in sim.output()
    )
