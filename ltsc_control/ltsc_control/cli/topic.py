"""``ltsc topic``: what ``ros2 topic list / info / pub / echo / hz`` do, with their syntax.

    ltsc topic list [-t] [-c] [-v] [--include-hidden-topics] [--spin-time S]
    ltsc topic info TOPIC [-v] [--spin-time S]
    ltsc topic pub TOPIC TYPE ['YAML' | --stdin] [-r HZ] [-1 | -t N] [-p N] [-w N]
                   [--max-wait-time-secs S] [--keep-alive S] [-n NAME] [--qos-...]
    ltsc topic echo TOPIC [TYPE] [--once] [--timeout S] [--field F] [-f | -l N]
                    [--no-arr] [--no-str] [--flow-style] [--qos-...]
    ltsc topic hz TOPIC [-w N] [--timeout S]

Names resolve against ``/`` as with ``ros2`` (the ``ltsc launch`` graph is under ``/ltsc``).
Types are ``pkg/msg/Name`` or ``pkg/Name``; values are the YAML ``ros2 topic pub`` takes,
e.g. ``"{wrench: {force: {x: 5.0}}}"``. ``echo`` prints one YAML document per message,
each followed by ``---``. Bad input (type, YAML, field, value) is one line on stderr and exit
status 2, before anything is published. Ctrl-C ends ``pub``, ``echo`` and ``hz`` with exit
status 0. This module imports rclpy and the converters only when a command runs.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from ltsc_control.cli.ros_cli_node import (
    add_qos_arguments,
    add_spin_time_argument,
    non_negative_int,
    positive_float,
    positive_int,
)

ACK_TIMEOUT = 5.0
"""s: after its last message, ``pub`` waits up to this long for reliable subscribers to
acknowledge everything (then ``--keep-alive``), so a ``--once`` is not lost at exit."""

DEFAULT_TRUNCATE_LENGTH = 128  # ros2 topic echo's default
HZ_PRINT_PERIOD = 1.0  # s, as ros2 topic hz


def add_topic_command(commands: Any) -> None:
    """The ``topic`` sub-command and its verbs, on ``ltsc``'s sub-parsers."""
    topic = commands.add_parser("topic", help="list, inspect, publish and echo topics (ros2 topic)")
    verbs = topic.add_subparsers(dest="topic_command", required=True, metavar="COMMAND")

    lst = verbs.add_parser("list", help="the topics in the graph")
    lst.add_argument("-t", "--show-types", action="store_true", help="also show the types")
    lst.add_argument(
        "-c", "--count-topics", action="store_true", help="only print the number of topics"
    )
    lst.add_argument(
        "-v", "--verbose", action="store_true", help="publishers and subscribers per topic"
    )
    lst.add_argument("--include-hidden-topics", action="store_true", help="also hidden topics")
    add_spin_time_argument(lst)
    lst.set_defaults(handler=_cmd_list)

    info = verbs.add_parser("info", help="type, publisher and subscription count of a topic")
    info.add_argument("topic_name", metavar="TOPIC")
    info.add_argument(
        "-v", "--verbose", action="store_true", help="every endpoint: node, QoS, type hash"
    )
    add_spin_time_argument(info)
    info.set_defaults(handler=_cmd_info)

    pub = verbs.add_parser("pub", help="publish a message (YAML values) once, N times or at a rate")
    pub.add_argument("topic_name", metavar="TOPIC", help="e.g. /ltsc/handle/applied_wrench")
    pub.add_argument("message_type", metavar="TYPE", help="e.g. geometry_msgs/msg/WrenchStamped")
    values = pub.add_mutually_exclusive_group()
    values.add_argument(
        "values",
        nargs="?",
        default="{}",
        metavar="YAML",
        help='field values in YAML, e.g. "{wrench: {force: {x: 5.0}}}" (default: {}); '
        "'header: auto' stamps each message, a Time field 'now' too",
    )
    values.add_argument("--stdin", action="store_true", help="read the values from stdin")
    pub.add_argument(
        "-r", "--rate", type=positive_float, default=1.0, metavar="N", help="Hz (default 1)"
    )
    pub.add_argument(
        "-p",
        "--print",
        type=non_negative_int,
        default=1,
        metavar="N",
        help="print every N-th message published (default 1; 0: none)",
    )
    times = pub.add_mutually_exclusive_group()
    times.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    times.add_argument(
        "-t",
        "--times",
        type=non_negative_int,
        default=0,
        metavar="N",
        help="publish N messages and exit (default 0: until Ctrl-C)",
    )
    pub.add_argument(
        "-w",
        "--wait-matching-subscriptions",
        type=non_negative_int,
        metavar="N",
        help="wait for N matching subscriptions first (default 1 with --once/--times, else 0)",
    )
    pub.add_argument(
        "--max-wait-time-secs",
        type=positive_float,
        metavar="S",
        help="give up waiting for the subscriptions after S seconds (default: wait)",
    )
    pub.add_argument(
        "--keep-alive",
        type=positive_float,
        default=0.1,
        metavar="S",
        help="stay S seconds after the last message (default 0.1)",
    )
    pub.add_argument("-n", "--node-name", help="name of the publishing node")
    add_qos_arguments(pub, "publish", "default")
    pub.set_defaults(handler=_cmd_pub)

    echo = verbs.add_parser("echo", help="print the messages of a topic as YAML documents")
    echo.add_argument("topic_name", metavar="TOPIC")
    echo.add_argument(
        "message_type",
        nargs="?",
        metavar="TYPE",
        help="the type (default: the topic's type in the graph, waited for)",
    )
    add_qos_arguments(echo, "subscribe", "sensor_data")
    echo.add_argument("--once", action="store_true", help="print the first message and exit")
    echo.add_argument(
        "--timeout",
        type=positive_float,
        metavar="S",
        help="stop after S seconds (with --once and no message: an error)",
    )
    echo.add_argument("--field", help="print only this field, e.g. wrench.force")
    echo.add_argument(
        "-f", "--full-length", action="store_true", help="do not truncate strings and arrays"
    )
    echo.add_argument(
        "-l",
        "--truncate-length",
        type=non_negative_int,
        default=DEFAULT_TRUNCATE_LENGTH,
        metavar="N",
        help=f"truncate strings and arrays after N elements (default {DEFAULT_TRUNCATE_LENGTH})",
    )
    echo.add_argument("--no-arr", action="store_true", help="do not print array fields")
    echo.add_argument("--no-str", action="store_true", help="do not print string fields")
    echo.add_argument("--flow-style", action="store_true", help="YAML flow style ({a: 1})")
    echo.set_defaults(handler=_cmd_echo)

    hz = verbs.add_parser("hz", help="the receive rate of a topic, printed every second")
    hz.add_argument("topic_name", metavar="TOPIC")
    hz.add_argument(
        "-w",
        "--window",
        type=positive_int,
        default=10000,
        metavar="N",
        help="messages in the statistics window (default 10000)",
    )
    hz.add_argument(
        "--timeout", type=positive_float, metavar="S", help="stop after S seconds (ltsc only)"
    )
    hz.set_defaults(handler=_cmd_hz)


# --- list / info ---------------------------------------------------------------------------


def _interruptible(command: Callable[[argparse.Namespace], int]) -> Callable[..., int]:
    """Ctrl-C ends the command with exit status 0 (the node is closed on the way out)."""

    @functools.wraps(command)
    def run(args: argparse.Namespace) -> int:
        try:
            return command(args)
        except KeyboardInterrupt:
            return 0

    return run


@_interruptible
def _cmd_list(args: argparse.Namespace) -> int:
    from ltsc_control.cli.ros_cli_node import CliNode

    with CliNode() as cli:
        cli.discover(args.spin_time)
        topics = cli.topics(include_hidden=args.include_hidden_topics)
        counts = (
            {
                name: (cli.node.count_publishers(name), cli.node.count_subscribers(name))
                for name, _ in topics
            }
            if args.verbose
            else {}
        )
    out = sys.stdout
    if args.count_topics:
        out.write(f"{len(topics)}\n")
    elif args.verbose:
        for index, role in ((0, "publisher"), (1, "subscriber")):
            out.write("Published topics:\n" if index == 0 else "Subscribed topics:\n")
            for name, types in topics:
                count = counts[name][index]
                if count:
                    plural = "s" if count > 1 else ""
                    out.write(f" * {name} [{', '.join(types)}] {count} {role}{plural}\n")
            out.write("\n")
    else:
        for name, types in topics:
            out.write(f"{name} [{', '.join(types)}]\n" if args.show_types else f"{name}\n")
    return 0


@_interruptible
def _cmd_info(args: argparse.Namespace) -> int:
    from ltsc_control.cli.ros_cli_node import CliNode, similar_names
    from ltsc_control.cli.ros_errors import GraphError

    with CliNode() as cli:
        name = cli.resolve(args.topic_name)
        # The whole window, even once the topic is known: its other endpoints may belong to
        # participants discovered later (a subscriber seen before the publisher).
        cli.discover(args.spin_time)
        topics = dict(cli.topics(include_hidden=True))
        if name not in topics:
            similar = similar_names(name, list(topics))
            hint = f" (did you mean {', '.join(similar[:3])}?)" if similar else ""
            raise GraphError(f"unknown topic {name!r}{hint}")
        publishers = cli.node.get_publishers_info_by_topic(name)
        subscriptions = cli.node.get_subscriptions_info_by_topic(name)
    types = topics[name]
    end = "\n\n" if args.verbose else "\n"
    out = sys.stdout
    out.write(f"Type: {types[0] if len(types) == 1 else ', '.join(types)}{end}")
    out.write(f"Publisher count: {len(publishers)}{end}")
    if args.verbose:
        for endpoint in publishers:
            out.write(f"{endpoint}{end}")
    out.write(f"Subscription count: {len(subscriptions)}{end}")
    if args.verbose:
        for endpoint in subscriptions:
            out.write(f"{endpoint}{end}")
    return 0


# --- pub -----------------------------------------------------------------------------------


@_interruptible
def _cmd_pub(args: argparse.Namespace) -> int:
    from ltsc_control.cli.ros_interfaces import message_class
    from ltsc_control.cli.ros_yaml import parse_values, set_message_fields

    # Everything about the input is checked before a node exists.
    msg_type = message_class(args.message_type)
    text = sys.stdin.read() if args.stdin else args.values
    msg = msg_type()
    setters = set_message_fields(
        msg, parse_values(text), expand_header_auto=True, expand_time_now=True
    )
    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = 1 if times else 0
    return publish(
        args.topic_name,
        msg,
        setters,
        period=1.0 / args.rate,
        times=times,
        print_nth=args.print,
        wait_for=wait_for,
        max_wait=args.max_wait_time_secs,
        keep_alive=args.keep_alive,
        qos=_qos(args),
        node_name=args.node_name,
    )


def _qos(args: argparse.Namespace) -> Any:
    from ltsc_control.cli.ros_cli_node import QosOptions

    return QosOptions.from_args(args)


def publish(
    topic: str,
    msg: Any,
    setters: Sequence[Any],
    *,
    period: float,
    times: int,
    print_nth: int,
    wait_for: int,
    max_wait: float | None,
    keep_alive: float,
    qos: Any,
    node_name: str | None = None,
    out: TextIO | None = None,
) -> int:
    """Publish ``msg`` ``times`` times (0: until Ctrl-C) every ``period`` s, after
    ``wait_for`` subscriptions matched; stamps set by ``setters`` at each publish."""
    from rclpy.duration import Duration

    from ltsc_control.cli.ros_cli_node import CliNode
    from ltsc_control.cli.ros_errors import GraphError

    out = out or sys.stdout
    if wait_for == 0 and max_wait is not None:
        raise GraphError(
            "--max-wait-time-secs only applies with --wait-matching-subscriptions, --once or "
            "--times"
        )
    with CliNode(node_name) as cli:
        name = cli.resolve(topic)
        publisher = cli.node.create_publisher(type(msg), name, qos.profile_object())
        try:
            if wait_for and publisher.get_subscription_count() < wait_for:
                out.write(f"Waiting for at least {wait_for} matching subscription(s)...\n")
                out.flush()
                matched = cli.spin_until(
                    lambda: publisher.get_subscription_count() >= wait_for,
                    max_wait,
                    on_slow=lambda: cli.say_waiting(name, f"{wait_for} subscription(s) on {name}"),
                )
                if not matched:
                    raise GraphError(
                        f"timed out waiting for subscribers on {name}: expected {wait_for}, "
                        f"got {publisher.get_subscription_count()}"
                    )
            out.write("publisher: beginning loop\n")
            out.flush()
            count = 0
            deadline = time.perf_counter()
            while True:
                if setters:
                    stamp = cli.node.get_clock().now().to_msg()
                    for setter in setters:
                        setter(stamp)
                publisher.publish(msg)
                count += 1
                if print_nth and count % print_nth == 0:
                    out.write(f"publishing #{count}: {msg!r}\n\n")
                    out.flush()
                if times and count >= times:
                    break
                deadline += period
                delay = deadline - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -period:  # a stall: go on at the rate, do not burst to catch up
                    deadline = time.perf_counter()
            publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
            time.sleep(keep_alive)
        except KeyboardInterrupt:
            pass
    return 0


# --- echo ----------------------------------------------------------------------------------


@_interruptible
def _cmd_echo(args: argparse.Namespace) -> int:
    from ltsc_control.cli.ros_interfaces import message_class
    from ltsc_control.cli.ros_yaml import field_value

    msg_type = message_class(args.message_type) if args.message_type else None
    if msg_type is not None and args.field is not None:
        field_value(msg_type(), args.field)  # an unknown field fails now, not per message
    return echo(
        args.topic_name,
        msg_type,
        qos=_qos(args),
        once=args.once,
        timeout=args.timeout,
        field=args.field,
        truncate_length=None if args.full_length else args.truncate_length,
        no_arr=args.no_arr,
        no_str=args.no_str,
        flow_style=args.flow_style,
    )


def echo(
    topic: str,
    msg_type: Any | None,
    *,
    qos: Any,
    once: bool = False,
    timeout: float | None = None,
    field: str | None = None,
    truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
    out: TextIO | None = None,
) -> int:
    """Print each message of ``topic`` as a YAML document followed by ``---``."""
    from ltsc_control.cli.ros_cli_node import CliNode, subscription_qos_for_publishers
    from ltsc_control.cli.ros_errors import GraphError
    from ltsc_control.cli.ros_yaml import field_slot, field_value, message_to_yaml, value_to_yaml

    out = out or sys.stdout
    start = time.monotonic()
    received = 0
    try:
        with CliNode() as cli:
            name = cli.resolve(topic)
            if msg_type is None:
                msg_type = _wait_for_topic_type(cli, name, timeout)
                if field is not None:
                    field_value(msg_type(), field)
            slot = field_slot(msg_type(), field) if field is not None else None
            profile = subscription_qos_for_publishers(
                qos, cli.node.get_publishers_info_by_topic(name)
            )

            def on_message(msg: Any) -> None:
                nonlocal received
                if once and received:
                    return
                received += 1
                if field is None:
                    text = message_to_yaml(
                        msg,
                        truncate_length=truncate_length,
                        no_arr=no_arr,
                        no_str=no_str,
                        flow_style=flow_style,
                    )
                else:
                    text = value_to_yaml(
                        field_value(msg, field),
                        slot,
                        truncate_length=truncate_length,
                        no_arr=no_arr,
                        no_str=no_str,
                        flow_style=flow_style,
                    )
                out.write(text + "---\n")
                out.flush()

            cli.node.create_subscription(msg_type, name, on_message, profile)
            left = None if timeout is None else max(0.0, timeout - (time.monotonic() - start))
            cli.spin_until(lambda: once and received > 0, left)
    except KeyboardInterrupt:
        return 0
    if once and not received:
        raise GraphError(f"no message on {topic} within {timeout:g} s")
    return 0


def _wait_for_topic_type(cli: Any, name: str, timeout: float | None) -> Any:
    """The message class of ``name`` once the graph shows it (ros2 topic echo without TYPE)."""
    from ltsc_control.cli.ros_errors import GraphError, InterfaceTypeError
    from ltsc_control.cli.ros_interfaces import message_class

    found: list[list[str]] = []

    def known() -> bool:
        types = dict(cli.topics(include_hidden=True)).get(name)
        if types:
            found.append(types)
        return bool(types)

    if not cli.spin_until(
        known,
        timeout,
        on_slow=lambda: cli.say_waiting(name, f"topic {name} to appear (to learn its type)"),
    ):
        raise GraphError(
            f"topic {name} did not appear in the graph within {timeout:g} s, so its type is "
            "unknown (give the TYPE argument to subscribe before it is published)"
        )
    types = found[-1]
    if len(types) > 1:
        raise GraphError(f"topic {name} has more than one type: {', '.join(types)}; give TYPE")
    try:
        return message_class(types[0])
    except InterfaceTypeError as exc:
        raise InterfaceTypeError(f"topic {name} has the type {types[0]}, but: {exc}") from None


# --- hz ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RateStatistics:
    """Receive-rate figures over a window of arrival times, as ``ros2 topic hz`` prints them."""

    rate_hz: float  # 1 / mean interval
    min_s: float
    max_s: float
    std_s: float
    window: int  # messages in the window

    def line(self) -> str:
        return (
            f"average rate: {self.rate_hz:.3f}\n\tmin: {self.min_s:.3f}s max: {self.max_s:.3f}s "
            f"std dev: {self.std_s:.5f}s window: {self.window}"
        )


def rate_statistics(arrivals_ns: Sequence[int]) -> RateStatistics | None:
    """Figures of the intervals between consecutive arrivals (ns); None for fewer than two."""
    if len(arrivals_ns) < 2:
        return None
    intervals = [(b - a) / 1e9 for a, b in itertools.pairwise(arrivals_ns)]
    mean = sum(intervals) / len(intervals)
    std = math.sqrt(sum((x - mean) ** 2 for x in intervals) / len(intervals))
    return RateStatistics(
        rate_hz=1.0 / mean if mean > 0 else math.inf,
        min_s=min(intervals),
        max_s=max(intervals),
        std_s=std,
        window=len(arrivals_ns),
    )


@_interruptible
def _cmd_hz(args: argparse.Namespace) -> int:
    from rclpy.qos import qos_profile_sensor_data

    from ltsc_control.cli.ros_cli_node import CliNode

    arrivals: list[int] = []
    start = time.monotonic()
    try:
        with CliNode() as cli:
            name = cli.resolve(args.topic_name)
            msg_type = _wait_for_topic_type(cli, name, args.timeout)

            def on_message(_raw: bytes) -> None:
                arrivals.append(time.monotonic_ns())
                if len(arrivals) > args.window:
                    del arrivals[: len(arrivals) - args.window]

            cli.node.create_subscription(
                msg_type, name, on_message, qos_profile_sensor_data, raw=True
            )
            printed = 0
            while args.timeout is None or time.monotonic() - start < args.timeout:
                step = HZ_PRINT_PERIOD
                if args.timeout is not None:
                    step = min(step, args.timeout - (time.monotonic() - start))
                cli.discover(max(step, 0.0))
                if arrivals and arrivals[-1] != printed:
                    printed = arrivals[-1]
                    stats = rate_statistics(arrivals)
                    if stats is not None:
                        print(stats.line(), flush=True)
    except KeyboardInterrupt:
        return 0
    return 0
