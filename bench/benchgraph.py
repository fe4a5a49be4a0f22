"""Helpers of the graph benchmarks (loop timing, latency): processes, DDS, /proc CPU.

The benchmark process picks a fresh ``ROS_DOMAIN_ID`` (and keeps discovery on this host)
before rclpy is imported, so other people's tests on the machine do not join the graph.
Waiting is always on a condition (matched publishers, first message), never a fixed sleep.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import benchlib
import numpy as np
import numpy.typing as npt

VENV_BIN = Path(sys.executable).parent
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def choose_domain_id(requested: int | None = None) -> int:
    """A ROS domain for this run: ``requested``, or a random one in 120…220 (valid for
    Fast DDS: ≤ 232), set in this process's environment so children inherit it."""
    domain = requested if requested is not None else random.SystemRandom().randint(120, 220)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


def child_environment(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """This process's environment prepared like the ros-wheels bootstrapper would do (so
    a child interpreter starts once), plus ``extra``."""
    from ltsc_control.cli.environment import ros_wheels_environment

    env = ros_wheels_environment()
    env["PYTHONUNBUFFERED"] = "1"
    if extra:
        env.update(extra)
    return env


# ----------------------------------------------------------------------------- processes


@dataclass
class Child:
    """A started process (own process group) and where its output goes."""

    name: str
    process: subprocess.Popen[bytes]
    log_path: Path

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def log_tail(self, lines: int = 30) -> str:
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])


def start(name: str, argv: Sequence[str], log_dir: Path, env: Mapping[str, str]) -> Child:
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f"{name}.log"
    log = log_path.open("wb")
    process = subprocess.Popen(
        list(argv), env=dict(env), stdout=log, stderr=subprocess.STDOUT, process_group=0
    )
    log.close()
    return Child(name, process, log_path)


def stop(child: Child, timeout: float = 15.0) -> int | None:
    """SIGINT to the child's group, then SIGTERM, then SIGKILL; returns its exit code."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if not child.alive():
            break
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            child.process.wait(timeout=wait)
    return child.process.poll()


def children_pids(pid: int) -> list[int]:
    """Direct children of ``pid`` (from /proc/<pid>/task/*/children)."""
    found: list[int] = []
    task_dir = Path(f"/proc/{pid}/task")
    with contextlib.suppress(OSError):
        for task in task_dir.iterdir():
            with contextlib.suppress(OSError):
                found += [int(x) for x in (task / "children").read_text().split()]
    return sorted(set(found))


def cmdline(pid: int) -> list[str]:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return []
    return [part.decode(errors="replace") for part in raw.split(b"\0") if part]


def cpu_seconds(pid: int) -> float | None:
    """utime + stime of a process (all its threads), s; None if it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # fields 14, 15 of stat(5)


def thread_cpu_seconds(pid: int) -> dict[int, tuple[str, float]]:
    """Per thread of ``pid``: (comm name, utime + stime in s)."""
    out: dict[int, tuple[str, float]] = {}
    with contextlib.suppress(OSError):
        for task in Path(f"/proc/{pid}/task").iterdir():
            with contextlib.suppress(OSError, ValueError, IndexError):
                stat = (task / "stat").read_text()
                fields = stat[stat.rindex(")") + 2 :].split()
                name = (task / "comm").read_text().strip()
                out[int(task.name)] = (name, (int(fields[11]) + int(fields[12])) / CLOCK_TICKS)
    return out


class ThreadCpuMeter:
    """CPU use (% of one core) of every thread of one process over a window."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self._start: dict[int, tuple[str, float]] = {}
        self._t0 = 0.0

    def begin(self) -> None:
        self._t0 = time.monotonic()
        self._start = thread_cpu_seconds(self.pid)

    def end(self) -> dict[int, dict[str, Any]]:
        elapsed = time.monotonic() - self._t0
        out: dict[int, dict[str, Any]] = {}
        for tid, (name, last) in thread_cpu_seconds(self.pid).items():
            first = self._start.get(tid, (name, 0.0))[1]
            out[tid] = {"comm": name, "cpu_percent": 100.0 * (last - first) / elapsed}
        return out


class CpuMeter:
    """CPU use (% of one core) of named processes between :meth:`begin` and :meth:`end`."""

    def __init__(self, pids: Mapping[str, int]) -> None:
        self.pids = dict(pids)
        self._start: dict[str, float | None] = {}
        self._t0 = 0.0

    def begin(self) -> None:
        self._t0 = time.monotonic()
        self._start = {name: cpu_seconds(pid) for name, pid in self.pids.items()}

    def end(self) -> dict[str, float]:
        elapsed = time.monotonic() - self._t0
        out: dict[str, float] = {}
        for name, pid in self.pids.items():
            first, last = self._start.get(name), cpu_seconds(pid)
            if first is None or last is None or elapsed <= 0:
                out[name] = float("nan")
            else:
                out[name] = 100.0 * (last - first) / elapsed
        return out


def wait_for(condition: Callable[[], bool], timeout: float, what: str, poll: float = 0.01) -> None:
    """Poll ``condition`` until it holds; raise TimeoutError naming ``what``."""
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(poll)


# ----------------------------------------------------------------------------- recording


def header_stamp_ns(cdr: bytes) -> int:
    """``header.stamp`` of a serialised message that starts with a std_msgs/Header (ns)."""
    sec, nanosec = struct.unpack_from("<iI", cdr, 4)  # after the 4-byte encapsulation
    return sec * 1_000_000_000 + nanosec


def joint_state_velocity(cdr: bytes) -> npt.NDArray[np.float64]:
    """``velocity`` of a serialised sensor_msgs/JointState (little-endian CDR), no copy."""
    body = memoryview(cdr)[4:]  # alignment is relative to the end of the encapsulation
    (length,) = struct.unpack_from("<I", body, 8)  # header.frame_id, after the stamp
    offset = 12 + length
    offset = (offset + 3) & ~3
    (names,) = struct.unpack_from("<I", body, offset)
    offset += 4
    for _ in range(names):
        offset = (offset + 3) & ~3
        (length,) = struct.unpack_from("<I", body, offset)
        offset += 4 + length
    for field in range(2):  # position, then velocity
        offset = (offset + 3) & ~3
        (count,) = struct.unpack_from("<I", body, offset)
        offset += 4
        if count:
            offset = (offset + 7) & ~7
        if field == 1:
            return np.frombuffer(body, dtype="<f8", count=count, offset=offset)
        offset += 8 * count
    raise AssertionError("unreachable")


OnMessage = Callable[[bytes, Mapping[str, Any]], None]


class PolledTopic:
    """A raw subscription on a node that no executor spins, drained by its own thread
    every ``poll_s``. ``on_message(cdr, info)`` gets the rmw message info: its
    ``received_timestamp`` (DDS reception in this process, CLOCK_REALTIME ns) does not
    depend on when the thread takes the message, so a slow or busy benchmark process
    does not add to the times it measures; ``publication_sequence_number`` shows drops.
    Reliable, deep queue by default: no sample is lost to a busy reader."""

    def __init__(
        self,
        node: Any,
        msg_type: Any,
        topic: str,
        on_message: OnMessage,
        *,
        poll_s: float = 0.001,
        qos: Any = None,
    ) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self._node = node
        self._msg_type = msg_type
        self._on_message = on_message
        self._poll_s = poll_s
        profile = (
            qos
            if qos is not None
            else QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        )
        self.subscription = node.create_subscription(
            msg_type, topic, lambda _m: None, profile, raw=True
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"poll {topic}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        handle = self.subscription.handle
        while not self._stop.wait(self._poll_s):
            while True:
                try:
                    with handle:
                        taken = handle.take_message(self._msg_type, True)
                except Exception:  # the context went away: stop quietly
                    return
                if taken is None:
                    break
                self._on_message(taken[0], taken[1])

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._node.destroy_subscription(self.subscription)


class StampRecorder:
    """Every message of a Header-first topic while ``enabled``, in preallocated arrays
    (ns, CLOCK_REALTIME = the ROS system clock): ``stamp`` (header.stamp, set by the
    publisher), ``source`` (DDS write time at the publisher), ``received`` (DDS reception
    here) and ``sequence`` (the publisher's sequence number: gaps are samples not
    received)."""

    def __init__(self, node: Any, msg_type: Any, topic: str, capacity: int) -> None:
        self.stamp = np.zeros(capacity, dtype=np.int64)
        self.source = np.zeros(capacity, dtype=np.int64)
        self.received = np.zeros(capacity, dtype=np.int64)
        self.sequence = np.zeros(capacity, dtype=np.int64)
        self.count = 0
        self.overflow = 0
        self.enabled = False
        self.first = threading.Event()
        self.topic = PolledTopic(node, msg_type, topic, self._store)

    def _store(self, data: bytes, info: Mapping[str, Any]) -> None:
        self.first.set()
        if not self.enabled:
            return
        i = self.count
        if i >= self.stamp.size:
            self.overflow += 1
            return
        self.stamp[i] = header_stamp_ns(data)
        self.source[i] = info["source_timestamp"]
        self.received[i] = info["received_timestamp"]
        self.sequence[i] = info.get("publication_sequence_number") or 0
        self.count = i + 1

    def reset(self) -> None:
        self.count = 0
        self.overflow = 0

    def arrays(self) -> dict[str, npt.NDArray[np.int64]]:
        n = self.count
        return {
            "stamp": self.stamp[:n].copy(),
            "source": self.source[:n].copy(),
            "received": self.received[:n].copy(),
            "sequence": self.sequence[:n].copy(),
        }

    def missed(self) -> int:
        """Samples published but not received while enabled (from sequence gaps)."""
        seq = self.sequence[: self.count]
        if seq.size < 2 or not seq.any():
            return 0
        return int(seq[-1] - seq[0] + 1 - seq.size)

    def close(self) -> None:
        self.topic.close()


def period_figures(times_ns: npt.NDArray[np.int64], overrun_ms: float = 1.5) -> dict[str, Any]:
    """Rate and period statistics (ms) of a sequence of event times (ns)."""
    if times_ns.size < 3:
        return {"n": int(times_ns.size)}
    periods_ms = np.diff(times_ns) / 1e6
    span_s = (times_ns[-1] - times_ns[0]) / 1e9
    p50, p99, p999 = np.percentile(periods_ms, [50.0, 99.0, 99.9])
    return {
        "n_periods": int(periods_ms.size),
        "span_s": float(span_s),
        "rate_hz": float(periods_ms.size / span_s) if span_s > 0 else float("nan"),
        "period_p50_ms": float(p50),
        "period_p99_ms": float(p99),
        "period_p999_ms": float(p999),
        "period_max_ms": float(periods_ms.max()),
        "period_min_ms": float(periods_ms.min()),
        "overruns_gt_1_5ms": int(np.count_nonzero(periods_ms > overrun_ms)),
        "periods_gt_3ms": int(np.count_nonzero(periods_ms > 3.0)),
        "histogram_ms": benchlib.histogram(
            periods_ms, [0.0, 0.5, 0.9, 1.1, 1.2, 1.5, 2.0, 3.0, 5.0]
        ),
    }


class RosSession:
    """rclpy context; ``node`` spun by an executor in a background thread, ``poll_node``
    for :class:`PolledTopic` subscriptions (never spun)."""

    def __init__(self, name: str, *, events_executor: bool = True) -> None:
        import rclpy

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        if events_executor:
            from rclpy.experimental import EventsExecutor

            self.executor: Any = EventsExecutor(context=self.context)
        else:
            from rclpy.executors import SingleThreadedExecutor

            self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # Polled subscriptions live on a node no executor spins (see PolledTopic).
        self.poll_node = rclpy.create_node(f"{name}_poll", context=self.context)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="bench_spin", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        with contextlib.suppress(ExternalShutdownException):
            while self.context.ok() and not self._stopping.is_set():
                self.executor.spin_once(timeout_sec=0.1)

    def close(self) -> None:
        """Stop spinning, shut the executor down and drop it, then the nodes and the context
        (an EventsExecutor left to the interpreter's exit can abort the process there)."""
        self._stopping.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.executor = None
        self.poll_node.destroy_node()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


# ----------------------------------------------------------------------------- profiling


#: Frames every sample of a node's thread has: left out of the summaries.
_BOILERPLATE_FRAMES = frozenset(
    (
        "Thread.run",
        "Thread._bootstrap",
        "Thread._bootstrap_inner",
        "_run_module_as_main",
        "_run_code",
        "<module>",
        "main",
        "_cmd_run",
        "run_executable",
        "run_node",
    )
)


def py_spy_executable() -> str | None:
    """``py-spy`` next to this interpreter or on PATH, None if not installed."""
    import shutil

    local = VENV_BIN / "py-spy"
    return str(local) if local.exists() else shutil.which("py-spy")


def py_spy_profile(
    pid: int, seconds: float, out_dir: Path, *, rate: int = 500, top: int = 25
) -> dict[str, Any]:
    """Sample ``pid`` with py-spy (non-blocking: the process is not paused; ``--gil``: only
    the thread holding the GIL is sampled) and summarise per thread: share of wall time
    holding the GIL, and the functions with the largest inclusive and self shares (% of
    wall time). py-spy counts a thread waiting in native code (e.g. an executor in
    pthread_cond_timedwait) as active, so without --gil its shares overstate CPU use."""
    spy = py_spy_executable()
    if spy is None:
        return {"error": "py-spy not installed (pip install py-spy)"}
    raw = out_dir / f"py_spy_{pid}.txt"
    command = [
        spy,
        "record",
        "--pid",
        str(pid),
        "--duration",
        str(round(seconds)),
        "--rate",
        str(rate),
        "--nonblocking",
        "--threads",
        "--gil",
        "--format",
        "raw",
        "-o",
        str(raw),
    ]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=seconds + 60)
    if completed.returncode != 0 or not raw.exists():
        return {"error": (completed.stderr or completed.stdout).strip()[-500:]}
    total = rate * round(seconds)
    threads: dict[str, dict[str, Any]] = {}
    for line in raw.read_text().splitlines():
        stack, _, count_text = line.rpartition(" ")
        if not stack:
            continue
        count = int(count_text)
        frames = stack.split(";")
        thread = frames[0]
        names = [frame.split(" (")[0] for frame in frames[1:]]
        names = [n for n in names if n not in _BOILERPLATE_FRAMES] or names[-1:]
        entry = threads.setdefault(thread, {"samples": 0, "inclusive": {}, "self": {}})
        entry["samples"] += count
        for name in set(names):
            entry["inclusive"][name] = entry["inclusive"].get(name, 0) + count
        if names:
            entry["self"][names[-1]] = entry["self"].get(names[-1], 0) + count
    summary: dict[str, Any] = {"seconds": seconds, "rate_hz": rate, "threads": {}}
    for thread, entry in sorted(threads.items(), key=lambda kv: -kv[1]["samples"]):

        def share(counts: dict[str, int]) -> dict[str, float]:
            ranked = sorted(counts.items(), key=lambda kv: -kv[1])[:top]
            return {name: round(100.0 * c / total, 2) for name, c in ranked}

        summary["threads"][thread] = {
            "gil_held_percent_of_wall": round(100.0 * entry["samples"] / total, 2),
            "inclusive_percent": share(entry["inclusive"]),
            "self_percent": share(entry["self"]),
        }
    return summary
