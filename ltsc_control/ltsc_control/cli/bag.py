"""``ltsc bag record / play / info``: rosbag2 bags with the rosbags library, over rclpy.

Format: rosbag2 metadata version 9, ``mcap`` storage by default (``sqlite3`` on request),
CDR serialization, each connection with its full ``ros2msg`` definition, RIHS01 hash and the
QoS its publishers offered. ``custom_data`` holds ``ltsc.namespace`` (the namespace the
topics were recorded under), so ``play --namespace`` can move them to another graph.

Record subscribes with ``raw=True`` (the serialized CDR is written as it arrives, no
deserialization), with the QoS the publishers offer (reliable only when every publisher is),
and stamps each message with its DDS reception time. Play publishes the raw CDR bytes with
the recorded timing, scaled by ``--rate``, after waiting for subscribers. Both stop cleanly
on Ctrl-C or SIGTERM; record closes the bag with everything received written.
"""

from __future__ import annotations

import importlib
import itertools
import signal
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import yaml

from ltsc_control.cli.errors import CliError
from ltsc_control.cli.launch import DEFAULT_NAMESPACE, normalize_namespace

DEFAULT_TOPICS = ("handle/wrench", "joint_states", "joint_command", "ee_pose", "status")
NAMESPACE_KEY = "ltsc.namespace"  # custom_data key: namespace the bag was recorded under
RECORD_QUEUE_DEPTH = 1000  # messages per topic buffered by DDS while the recorder writes
GRAPH_POLL_PERIOD = 0.1  # s between looks for topics that have not appeared yet
DRAIN_PERIOD = 0.005  # s between writes of what arrived (the queues hold RECORD_QUEUE_DEPTH)


def resolve_topic(topic: str, namespace: str) -> str:
    """``handle/wrench`` under ``/ltsc`` → ``/ltsc/handle/wrench``; absolute names stay."""
    name = topic.strip()
    if not name or name.startswith("~") or "//" in name or name.endswith("/"):
        raise CliError(f"topic {topic!r}: not a valid topic name for a bag")
    if name.startswith("/"):
        return name
    ns = normalize_namespace(namespace)
    return f"{ns.rstrip('/')}/{name}"


class _StopFlag:
    """SIGINT/SIGTERM set a flag instead of raising, so no write is cut in half."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, _frame: FrameType | None) -> None:
        self.signum = signum

    def __bool__(self) -> bool:
        return self.signum is not None


@contextmanager
def _stop_on_signals() -> Iterator[_StopFlag]:
    flag = _StopFlag()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, flag)
    try:
        yield flag
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextmanager
def _ros_node(name: str) -> Iterator[Any]:
    """An rclpy context and node with no rclpy signal handlers (we handle the signals)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import try_shutdown

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node(name, context=context, start_parameter_services=False)
        try:
            yield node
        finally:
            node.destroy_node()
    finally:
        try_shutdown(context=context)


# --- QoS between rclpy and rosbags ------------------------------------------------------------


def _qos_time(duration: Any) -> Any:
    from rosbags.interfaces import QosTime

    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return QosTime(sec=sec, nsec=nsec)


def qos_to_bag(profile: Any) -> Any:
    """rclpy ``QoSProfile`` → rosbags ``Qos`` (what metadata version 9 stores)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
    )

    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def recording_qos(offered: Sequence[Any]) -> Any:
    """The subscription QoS that matches every offered (rclpy) profile, as ``ros2 bag`` does:
    reliable only if all publishers are, transient-local only if all are."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RECORD_QUEUE_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def playback_qos(recorded: Sequence[Any]) -> Any:
    """The publisher QoS for a connection from its recorded offered profiles: the recorded
    reliability and durability when the publishers agreed, else reliable and volatile."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.interfaces import QosDurability, QosHistory, QosReliability

    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    depth = 100
    if recorded and all(q.reliability == QosReliability.BEST_EFFORT for q in recorded):
        reliability = ReliabilityPolicy.BEST_EFFORT
    if recorded and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in recorded):
        durability = DurabilityPolicy.TRANSIENT_LOCAL
    if recorded and recorded[0].history == QosHistory.KEEP_LAST and recorded[0].depth > 0:
        depth = max(int(recorded[0].depth), 1)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability, durability=durability
    )


# --- record ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordOptions:
    output: str | Path
    topics: tuple[str, ...] = ()
    storage: str = "mcap"
    namespace: str = DEFAULT_NAMESPACE
    duration: float | None = None  # s; None: until Ctrl-C / SIGTERM


@dataclass
class _Recorder:
    """Subscribes to each topic as soon as the graph knows its type, writes raw CDR."""

    node: Any
    writer: Any
    topics: list[str]
    typestore: Any = None
    pending: list[str] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    subscriptions: list[tuple[str, Any, Any]] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.pending = list(self.topics)

    def poll_graph(self) -> None:
        if not self.pending:
            return
        known = dict(self.node.get_topic_names_and_types())
        for topic in list(self.pending):
            types = known.get(topic)
            # A topic is known as soon as anyone subscribes to it; wait for a publisher, so
            # that its QoS decides ours and goes into the bag.
            if not types or not self.node.get_publishers_info_by_topic(topic):
                continue
            self.pending.remove(topic)
            if len(types) != 1:
                self.problems.append(f"{topic}: several types {types}; not recorded")
                print(f"ltsc bag record: {self.problems[-1]}", file=sys.stderr)
                continue
            self._subscribe(topic, types[0])

    def _subscribe(self, topic: str, msgtype: str) -> None:
        from ltsc_control.cli.bag_types import bag_typestore, ensure_types

        if self.typestore is None:
            self.typestore = bag_typestore()
        try:
            ensure_types(self.typestore, [msgtype])
        except CliError as exc:
            self.problems.append(f"{topic}: {exc}; not recorded")
            print(f"ltsc bag record: {self.problems[-1]}", file=sys.stderr)
            return
        offered = [info.qos_profile for info in self.node.get_publishers_info_by_topic(topic)]
        connection = self.writer.add_connection(
            topic,
            msgtype,
            typestore=self.typestore,
            offered_qos_profiles=[qos_to_bag(p) for p in offered],
        )
        subscription = self.node.create_subscription(
            _message_class(msgtype), topic, _unused_callback, recording_qos(offered), raw=True
        )
        self.subscriptions.append((topic, connection, subscription))
        self.counts[topic] = 0
        print(f"ltsc bag record: recording {topic} ({msgtype})", file=sys.stderr, flush=True)

    def drain(self) -> int:
        """Write every message waiting in the subscriptions' queues; returns how many."""
        written = 0
        for topic, connection, subscription in self.subscriptions:
            while (taken := _take_raw(subscription)) is not None:
                data, info = taken
                stamp = int(info.get("received_timestamp", 0)) or time.time_ns()
                self.writer.write(connection, stamp, data)
                self.counts[topic] += 1
                written += 1
        return written


def _unused_callback(_data: bytes) -> None:
    """The recorder takes messages itself (see ``_take_raw``); no executor calls this."""


def _take_raw(subscription: Any) -> tuple[bytes, dict[str, int]] | None:
    """Take one serialized message and its info (reception time in ns) from the queue.

    This is the call rclpy's executors make for a subscription. The recorder makes it
    itself, for all waiting messages every ``DRAIN_PERIOD``: a 1 kHz topic through a
    SingleThreadedExecutor cost ~18 % of a core here, batched takes ~4 %
    (EventsExecutor: raw subscriptions with message info fail in rclpy 7.1).
    """
    with subscription.handle:
        taken: tuple[bytes, dict[str, int]] | None = subscription.handle.take_message(
            subscription.msg_type, True
        )
    return taken


def _message_class(msgtype: str) -> Any:
    package, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise CliError(f"message type {msgtype!r} is not importable here: {exc}") from exc


def _storage_plugin(storage: str) -> Any:
    from rosbags.rosbag2 import StoragePlugin

    plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    if storage not in plugins:
        raise CliError(f"--storage: must be one of {', '.join(plugins)}, got {storage!r}")
    return plugins[storage]


def record(options: RecordOptions) -> int:
    """Record until Ctrl-C / SIGTERM / ``duration``; returns 0 once the bag is closed."""
    from rosbags.rosbag2 import Writer, WriterError

    namespace = normalize_namespace(options.namespace)
    topics = list(
        dict.fromkeys(resolve_topic(t, namespace) for t in options.topics or DEFAULT_TOPICS)
    )
    output = Path(options.output)
    if output.exists():
        raise CliError(f"-o {output}: exists already; give a new folder")
    writer = Writer(output, version=9, storage_plugin=_storage_plugin(options.storage))
    writer.set_custom_data(NAMESPACE_KEY, namespace)
    try:
        writer.open()
    except WriterError as exc:
        raise CliError(f"-o {output}: {exc}") from exc
    with _stop_on_signals() as stop, _ros_node("ltsc_bag_recorder") as node:
        recorder = _Recorder(node=node, writer=writer, topics=topics)
        try:
            print(
                f"ltsc bag record: {output} ({options.storage}), topics: {', '.join(topics)}",
                file=sys.stderr,
                flush=True,
            )
            end = None if options.duration is None else time.monotonic() + options.duration
            next_poll = 0.0
            while not stop and (end is None or time.monotonic() < end):
                now = time.monotonic()
                if now >= next_poll:
                    recorder.poll_graph()
                    next_poll = now + GRAPH_POLL_PERIOD
                recorder.drain()
                time.sleep(DRAIN_PERIOD)  # batching period of the writes, not a wait for data
            recorder.drain()  # what DDS has delivered until the stop is still written
        finally:
            for _topic, _connection, subscription in recorder.subscriptions:
                node.destroy_subscription(subscription)
            writer.close()
    total = sum(recorder.counts.values())
    for topic in recorder.pending:
        print(f"ltsc bag record: warning: {topic} never appeared; not recorded", file=sys.stderr)
    summary = ", ".join(f"{t}: {n}" for t, n in recorder.counts.items()) or "nothing"
    print(f"ltsc bag record: wrote {total} messages to {output} ({summary})", file=sys.stderr)
    return 0


# --- play --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlayOptions:
    bag: str | Path
    rate: float = 1.0
    loop: bool = False
    topics: tuple[str, ...] = ()
    namespace: str | None = None  # None: the recorded namespace
    wait_for_subscribers: float = 10.0  # s
    delay: float = 0.5  # s after the subscribers matched, before the first message


def bag_custom_data(bag: Path) -> dict[str, str]:
    """``custom_data`` of a bag's ``metadata.yaml`` (empty if none)."""
    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
        custom = meta["rosbag2_bagfile_information"].get("custom_data") or {}
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in custom.items()}


def retarget_topic(topic: str, recorded_namespace: str, namespace: str) -> str:
    """Move a recorded topic from ``recorded_namespace`` to ``namespace`` (if under it)."""
    old = normalize_namespace(recorded_namespace).rstrip("/")
    new = normalize_namespace(namespace).rstrip("/")
    if old and topic.startswith(old + "/"):
        return new + topic[len(old) :]
    if not old:
        return new + topic
    return topic


def _open_reader(path: Path) -> Any:
    from rosbags.rosbag2 import Reader, ReaderError

    if not (path / "metadata.yaml").is_file():
        raise CliError(f"{path}: not a rosbag2 folder (no metadata.yaml)")
    reader = Reader(path)
    try:
        reader.open()
    except ReaderError as exc:
        raise CliError(f"{path}: {exc}") from exc
    return reader


def play(options: PlayOptions) -> int:
    """Publish the bag with its timing; returns 0 at its end (or on Ctrl-C)."""
    from rclpy.duration import Duration

    path = Path(options.bag)
    reader = _open_reader(path)
    try:
        recorded_ns = bag_custom_data(path).get(NAMESPACE_KEY, "/" + DEFAULT_NAMESPACE)
        target_ns = options.namespace if options.namespace is not None else recorded_ns
        names = {c.id: retarget_topic(c.topic, recorded_ns, target_ns) for c in reader.connections}
        wanted = {resolve_topic(t, target_ns) for t in options.topics}
        connections = [c for c in reader.connections if not wanted or names[c.id] in wanted]
        missing = wanted - {names[c.id] for c in connections}
        if missing:
            available = ", ".join(sorted(set(names.values())))
            raise CliError(f"--topics: {', '.join(sorted(missing))} not in the bag ({available})")
        if not connections:
            print(f"ltsc bag play: {path} has no messages to play", file=sys.stderr)
            return 0
        with _stop_on_signals() as stop, _ros_node("ltsc_bag_player") as node:
            publishers: dict[int, Any] = {}
            for c in connections:
                publishers[c.id] = node.create_publisher(
                    _message_class(c.msgtype),
                    names[c.id],
                    playback_qos(c.ext.offered_qos_profiles),
                )
            if _wait_for_subscribers(publishers, names, options.wait_for_subscribers, stop):
                # The publisher has matched the subscriber; the subscriber matches the
                # publisher a moment later, and a best-effort subscriber drops what comes
                # before that. No DDS event tells us when: give it a short, fixed delay.
                _sleep_unless_stopped(options.delay, stop)
            played = 0
            started = time.monotonic()
            while not stop:
                played += _play_once(reader, connections, publishers, options.rate, stop)
                if not options.loop:
                    break
            for publisher in publishers.values():
                publisher.wait_for_all_acked(Duration(seconds=2))
        elapsed = time.monotonic() - started
        how = "stopped" if stop else "done"
        print(
            f"ltsc bag play: {how}: {played} messages in {elapsed:.2f} s",
            file=sys.stderr,
            flush=True,
        )
        return 0
    finally:
        reader.close()


def _sleep_unless_stopped(seconds: float, stop: _StopFlag) -> None:
    end = time.monotonic() + seconds
    while not stop and (remaining := end - time.monotonic()) > 0:
        time.sleep(min(remaining, 0.1))


def _wait_for_subscribers(
    publishers: dict[int, Any], names: dict[int, str], timeout: float, stop: _StopFlag
) -> bool:
    """Wait (up to ``timeout``) until every publisher has matched a subscriber; True if so."""
    end = time.monotonic() + timeout
    while not stop and time.monotonic() < end:
        if all(p.get_subscription_count() > 0 for p in publishers.values()):
            return True
        time.sleep(0.01)  # discovery runs in DDS threads; nothing to spin here
    lonely = sorted(names[i] for i, p in publishers.items() if p.get_subscription_count() == 0)
    if lonely and timeout > 0:
        print(
            f"ltsc bag play: warning: no subscriber after {timeout:g} s for {', '.join(lonely)}; "
            "playing anyway",
            file=sys.stderr,
        )
    return not lonely


def _play_once(
    reader: Any, connections: list[Any], publishers: dict[int, Any], rate: float, stop: _StopFlag
) -> int:
    """One pass through the bag at ``rate`` × recorded speed; returns messages published."""
    messages = reader.messages(connections=connections)
    first = next(messages, None)  # opening the storage takes ~20 ms: not part of the timing
    if first is None:
        return 0
    first_stamp = first[1]
    start_ns = time.perf_counter_ns()
    count = 0
    for connection, stamp, data in itertools.chain([first], messages):
        due_ns = start_ns + int((stamp - first_stamp) / rate)
        while not stop:
            remaining = (due_ns - time.perf_counter_ns()) / 1e9
            if remaining <= 0:
                break
            time.sleep(min(remaining, 0.1))  # wake up to notice a stop request
        if stop:
            break
        publishers[connection.id].publish(bytes(data))
        count += 1
    return count


# --- info --------------------------------------------------------------------------------------


def info(bag: str | Path) -> int:
    """Print a bag's storage, duration, topics with types and counts."""
    path = Path(bag)
    reader = _open_reader(path)
    try:
        custom = bag_custom_data(path)
        print(f"bag:       {path}")
        suffixes = sorted({p.suffix for p in path.iterdir() if p.suffix in (".mcap", ".db3")})
        print(f"storage:   {', '.join(suffixes)}")
        print(f"duration:  {reader.duration / 1e9:.3f} s")
        print(f"messages:  {reader.message_count}")
        if custom:
            print(f"custom:    {custom}")
        for topic, topic_info in sorted(reader.topics.items()):
            print(f"  {topic}  {topic_info.msgtype}  {topic_info.msgcount}")
    finally:
        reader.close()
    return 0
