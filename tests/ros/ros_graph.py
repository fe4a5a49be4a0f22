"""Helpers for tests across processes over real DDS: node processes and a test-side client.

- Every test module gets its own ``ROS_DOMAIN_ID`` (and namespace), so modules, and other
  people's graphs on the same machine, cannot see each other.
- :class:`NodeProcess` starts an installed executable (``.venv/bin/controller_node ...``)
  with its stderr/stdout in a file, stops it with SIGINT (then SIGKILL) and prints its
  output when a test of the module failed.
- :class:`RosClient` is rclpy in the test process: its own Context on the module's domain,
  a node in the module's namespace, callbacks spun in a background thread. It waits on
  conditions (a message, a matched publisher, a service) with timeouts: never fixed sleeps.
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
CONFIG_DIR = ROOT / "ltsc_control" / "config"
_domains = itertools.count((os.getpid() % 80) * 2 + 20)  # 20..179, distinct per module


def unique_domain_id() -> int:
    """A ROS domain id for one test module (Fast DDS accepts 0..232)."""
    return next(_domains) % 200 + 20


class NodeProcess:
    """One node executable running in its own process, with its output in a log file."""

    def __init__(
        self,
        executable: str,
        *,
        namespace: str,
        env: dict[str, str],
        log_dir: Path,
        params: dict[str, Any] | None = None,
        params_file: Path | None = None,
    ) -> None:
        self.executable = executable
        self.namespace = namespace
        self.env = env
        self.params = dict(params or {})
        self.params_file = params_file
        self._log_dir = log_dir
        self._runs = 0
        self.process: subprocess.Popen[bytes] | None = None
        self.log_path: Path = log_dir / f"{executable}.log"

    @staticmethod
    def _value(value: Any) -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, str):
            return value if value else "''"
        if isinstance(value, (list, tuple)):
            return "[" + ", ".join(NodeProcess._value(v) for v in value) + "]"
        return repr(value)

    def argv(self) -> list[str]:
        """The command line, as a ROS user would type it."""
        args = [str(VENV_BIN / self.executable), "--ros-args", "-r", f"__ns:={self.namespace}"]
        if self.params_file is not None:
            args += ["--params-file", str(self.params_file)]
        for name, value in self.params.items():
            args += ["-p", f"{name}:={self._value(value)}"]
        return args

    def start(self) -> NodeProcess:
        """Start (or restart) the process; output goes to a new log file."""
        self._runs += 1
        self.log_path = self._log_dir / f"{self.executable}.{self._runs}.log"
        log = self.log_path.open("wb")
        self.process = subprocess.Popen(
            self.argv(), env=self.env, stdout=log, stderr=subprocess.STDOUT, cwd=self._log_dir
        )
        log.close()
        return self

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def pid(self) -> int:
        assert self.process is not None
        return self.process.pid

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int | None:
        """Send ``sig``, wait up to ``timeout`` s, then SIGKILL. Returns the exit status."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=5.0)
        return self.process.returncode

    def output(self) -> str:
        """Everything the process has written so far."""
        with contextlib.suppress(OSError):
            return self.log_path.read_text(errors="replace")
        return ""

    def wait_exit(self, timeout: float) -> int:
        assert self.process is not None
        return self.process.wait(timeout=timeout)


def wait_until(
    predicate: Callable[[], Any], timeout: float, what: str, *, poll: float = 0.005
) -> Any:
    """Poll ``predicate`` until it returns a truthy value; fail naming ``what`` after timeout."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}")
        threading.Event().wait(poll)  # polling interval of a condition wait, not a fixed delay


class Recorder:
    """Messages of one subscription: the latest, a count, and optionally a buffer."""

    def __init__(self, convert: Callable[[Any], Any] | None = None) -> None:
        self.latest: Any = None
        self.count = 0
        self.buffer: collections.deque[tuple[int, Any]] | None = None
        self._convert = convert
        self._lock = threading.Lock()
        self.subscription: Any = None

    def __call__(self, msg: Any) -> None:
        received = time.monotonic_ns()
        item = self._convert(msg) if self._convert else msg
        with self._lock:
            self.latest = item
            self.count += 1
            if self.buffer is not None:
                self.buffer.append((received, item))

    def start_buffer(self, maxlen: int = 100_000) -> None:
        with self._lock:
            self.buffer = collections.deque(maxlen=maxlen)

    def take_buffer(self) -> list[tuple[int, Any]]:
        with self._lock:
            items = list(self.buffer or [])
            self.buffer = None
        return items

    def wait_next(self, timeout: float, what: str) -> Any:
        start = self.count
        wait_until(lambda: self.count > start, timeout, what)
        return self.latest


class WrenchStreamer:
    """Publishes ``handle/wrench`` (best effort, as the handle simulator) at a fixed rate."""

    def __init__(self, client: RosClient, rate_hz: float = 500.0) -> None:
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import qos_profile_sensor_data

        self._client = client
        self._publisher = client.node.create_publisher(
            WrenchStamped, "handle/wrench", qos_profile_sensor_data
        )
        self._msg_type = WrenchStamped
        self._period = 1.0 / rate_hz
        self._wrench: tuple[float, ...] = (0.0,) * 6
        self._running = threading.Event()
        self._idle = threading.Event()
        self._stop = threading.Event()
        self.sent = 0
        self.last_sent_ns = 0  # ROS (system) time of the last message
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def set(self, *wrench: float) -> None:
        """Stream this wrench [fx, fy, fz, tx, ty, tz] (N, N·m) from now on."""
        assert len(wrench) == 6
        self._wrench = tuple(float(v) for v in wrench)
        self._running.set()

    def pause(self) -> int:
        """Stop publishing; returns the ROS time (ns) of the last message sent."""
        self._running.clear()
        self._idle.wait(timeout=1.0)
        return self.last_sent_ns

    def publish_once(self, *wrench: float) -> None:
        msg = self._msg_type()
        f, t = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = wrench
        msg.header.stamp = self._client.node.get_clock().now().to_msg()
        self._publisher.publish(msg)

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            if not self._running.is_set():
                self._idle.set()
                self._running.wait(timeout=0.1)
                next_t = time.monotonic()
                continue
            self._idle.clear()
            self.publish_once(*self._wrench)
            self.last_sent_ns = time.time_ns()
            self.sent += 1
            next_t += self._period
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)

    def close(self) -> None:
        self._stop.set()
        self._running.set()
        self._thread.join(timeout=2.0)


class RosClient:
    """rclpy in the test process on one domain and namespace (see module docstring)."""

    def __init__(self, domain_id: int, namespace: str) -> None:
        import rclpy
        from rclpy.experimental import EventsExecutor

        # The wrench streamer thread must get the GIL back quickly from the thread spinning
        # 1 kHz subscriptions (Python's default switch interval is 5 ms).
        sys.setswitchinterval(0.0005)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("test_client", namespace=namespace, context=self.context)
        # EventsExecutor: a 1 kHz subscription costs a fraction of a SingleThreadedExecutor's
        # CPU, so the test process keeps up with joint_states on 2 cores.
        self._executor = EventsExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        self._clients: dict[str, Any] = {}

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        with contextlib.suppress(ExternalShutdownException):
            while self.context.ok() and not self._stopping.is_set():
                self._executor.spin_once(timeout_sec=0.05)

    def subscribe(
        self, msg_type: type, topic: str, qos: Any = 10, convert: Callable[[Any], Any] | None = None
    ) -> Recorder:
        recorder = Recorder(convert)
        recorder.subscription = self.node.create_subscription(msg_type, topic, recorder, qos)
        return recorder

    def unsubscribe(self, recorder: Recorder) -> None:
        self.node.destroy_subscription(recorder.subscription)

    def client(self, srv_type: type, name: str) -> Any:
        if name not in self._clients:
            self._clients[name] = self.node.create_client(srv_type, name)
        return self._clients[name]

    def wait_for_service(self, srv_type: type, name: str, timeout: float = 30.0) -> None:
        client = self.client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            pytest.fail(f"service {name} did not appear within {timeout:g} s")

    def call(
        self,
        srv_type: type,
        name: str,
        request: Any = None,
        timeout: float = 10.0,
        *,
        idempotent: bool = False,
    ) -> Any:
        """Call a service and return its response (fails the test on timeout).

        ``wait_for_service`` sees the server's request reader; its reply writer may match
        our reader a moment later, and a reply sent before that is dropped by DDS. An
        ``idempotent`` request is therefore sent again every 2 s until ``timeout``.
        """
        client = self.client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            pytest.fail(f"service {name} not available within {timeout:g} s")
        request = request if request is not None else srv_type.Request()
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            done = threading.Event()
            future.add_done_callback(lambda _, done=done: done.set())  # type: ignore[misc]
            remaining = deadline - time.monotonic()
            if done.wait(timeout=min(2.0, remaining) if idempotent else remaining):
                return future.result()
            client.remove_pending_request(future)
            if not idempotent or time.monotonic() >= deadline:
                pytest.fail(f"no reply from {name} within {timeout:g} s")

    def publishers_of(self, topic: str) -> int:
        full = topic if topic.startswith("/") else f"{self.node.get_namespace()}/{topic}"
        return int(self.node.count_publishers(full))

    def subscribers_of(self, topic: str) -> int:
        full = topic if topic.startswith("/") else f"{self.node.get_namespace()}/{topic}"
        return int(self.node.count_subscribers(full))

    def close(self) -> None:
        """Stop spinning, then shut the executor down and drop it, then the node and the
        context: in that order, now. An EventsExecutor left to the interpreter's exit can
        abort the process there ("terminate called without an active exception")."""
        import rclpy

        self._stopping.set()
        self._thread.join(timeout=2.0)
        self._executor.shutdown(timeout_sec=1.0)
        self._executor = None  # the C++ executor is destroyed here, not at exit
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class RosGraph:
    """The processes and the client of one test module."""

    def __init__(self, name: str, log_dir: Path) -> None:
        self.domain_id = unique_domain_id()
        self.namespace = f"/test_{name}_{os.getpid()}"
        self.log_dir = log_dir
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id), PYTHONUNBUFFERED="1")
        self.env.pop("ROS_LOCALHOST_ONLY", None)
        self.nodes: dict[str, NodeProcess] = {}
        self._client: RosClient | None = None
        self.failed = False

    def add(
        self,
        key: str,
        executable: str,
        params: dict[str, Any] | None = None,
        params_file: Path | None = None,
        sub_namespace: str = "",
    ) -> NodeProcess:
        """A node in the graph's namespace (or ``<namespace>/<sub_namespace>``), not started."""
        node = NodeProcess(
            executable,
            namespace=f"{self.namespace}/{sub_namespace}" if sub_namespace else self.namespace,
            env=self.env,
            log_dir=self.log_dir,
            params=params,
            params_file=params_file,
        )
        self.nodes[key] = node
        return node

    @property
    def client(self) -> RosClient:
        if self._client is None:
            self._client = RosClient(self.domain_id, self.namespace)
        return self._client

    def dump(self) -> None:
        for key, node in self.nodes.items():
            text = node.output()
            sys.stderr.write(f"\n----- {key} ({' '.join(node.argv())}) -----\n{text[-20000:]}\n")

    def close(self) -> None:
        for node in self.nodes.values():
            node.stop()
        if self._client is not None:
            self._client.close()
        if self.failed:
            self.dump()


# --- pytest plumbing shared by tests/ros and tests/gui (imported by their conftest.py) ---


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()  # type: ignore[attr-defined]
    if report.failed:
        graph = getattr(item.module, "_ros_graph", None)
        if graph is not None:
            graph.failed = True


@pytest.fixture(scope="module")
def ros_graph(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[RosGraph]:
    """An empty graph for the module: add nodes, start them, use ``graph.client``."""
    name = request.module.__name__.rsplit(".", 1)[-1].removeprefix("test_")
    graph = RosGraph(name, tmp_path_factory.mktemp(f"ros_{name}"))
    request.module._ros_graph = graph
    try:
        yield graph
    finally:
        graph.close()
