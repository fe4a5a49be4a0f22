"""The short-lived node of ``ltsc topic`` / ``ltsc service``, QoS options, graph look-ups.

Like ros2cli's direct node (this machine has no ros2 daemon): one hidden node,
``/_ltsc_cli_<pid>``, in the namespace ``/``, so relative names resolve against ``/`` exactly as
with ``ros2 topic ...`` (the ``ltsc launch`` graph is under ``/ltsc``: write
``/ltsc/handle/wrench``). The domain is ``ROS_DOMAIN_ID``, as for every node. rclpy's signal
handlers are not installed, so Ctrl-C (and SIGTERM) is a ``KeyboardInterrupt`` the commands
turn into a clean exit. The node has no parameter services, no type-description service and
no rosout publisher, so it adds nothing to the graph but its own endpoints.

QoS options take ros2cli's names and values (``--qos-profile``, ``--qos-reliability``,
``--qos-durability``, ``--qos-depth``, ``--qos-history``).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ltsc_control.cli.ros_errors import RosNameError

# rclpy's short keys (rclpy.qos.*.short_keys(), Jazzy), listed here so that building the
# parser does not import rclpy; a test keeps them equal to rclpy's.
QOS_PROFILES: tuple[str, ...] = (
    "unknown",
    "default",
    "system_default",
    "sensor_data",
    "services_default",
    "parameters",
    "parameter_events",
    "action_status_default",
    "best_available",
)
QOS_RELIABILITY: tuple[str, ...] = (
    "system_default",
    "reliable",
    "best_effort",
    "unknown",
    "best_available",
)
QOS_DURABILITY: tuple[str, ...] = (
    "system_default",
    "transient_local",
    "volatile",
    "unknown",
    "best_available",
)
QOS_HISTORY: tuple[str, ...] = ("system_default", "keep_last", "keep_all", "unknown")

DEFAULT_SPIN_TIME = 3.0
"""s: how long ``list`` and ``info`` wait for discovery (``service type`` stops as soon as the
name is found). ros2cli's direct node waits 0.5 s and usually has its daemon, which knows the
graph already; there is no daemon here, and a new process discovered a running graph after
0-2.7 s on the 2-core machine (Fast DDS, a participant found at the next announcement of the
other side), so the default is 3 s (``--spin-time`` sets it)."""

HINT_AFTER = 1.0
"""s: a command waiting for a name that is not in the graph looks for similar names (e.g. the
same under ``/ltsc``) after this long and then as often until it finds some, says so once,
and goes on waiting."""


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def positive_int(text: str) -> int:
    value = non_negative_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be > 0")
    return value


def add_spin_time_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--spin-time",
        type=positive_float,
        default=DEFAULT_SPIN_TIME,
        metavar="S",
        help=f"seconds to wait for discovery of the graph (default {DEFAULT_SPIN_TIME:g}; "
        "there is no ros2 daemon here to know it already)",
    )


def add_qos_arguments(parser: argparse.ArgumentParser, verb: str, default_profile: str) -> None:
    """ros2cli's QoS options (``ros2topic.api.add_qos_arguments``), for ``verb``
    (``publish`` / ``subscribe``)."""
    parser.add_argument(
        "--qos-profile",
        choices=QOS_PROFILES,
        default=default_profile,
        help=f"QoS preset profile to {verb} with (default: {default_profile})",
    )
    parser.add_argument(
        "--qos-depth",
        type=non_negative_int,
        metavar="N",
        help=f"queue size to {verb} with (overrides the profile's depth)",
    )
    parser.add_argument(
        "--qos-history",
        choices=QOS_HISTORY,
        help=f"history setting to {verb} with (overrides the profile's)",
    )
    parser.add_argument(
        "--qos-reliability",
        choices=QOS_RELIABILITY,
        help=f"reliability setting to {verb} with (overrides the profile's)",
    )
    parser.add_argument(
        "--qos-durability",
        choices=QOS_DURABILITY,
        help=f"durability setting to {verb} with (overrides the profile's)",
    )


@dataclass(frozen=True)
class QosOptions:
    """The QoS options of a command line."""

    profile: str
    depth: int | None = None
    history: str | None = None
    reliability: str | None = None
    durability: str | None = None

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> QosOptions:
        return cls(
            profile=args.qos_profile,
            depth=args.qos_depth,
            history=args.qos_history,
            reliability=args.qos_reliability,
            durability=args.qos_durability,
        )

    @property
    def overridden(self) -> bool:
        """Whether any policy was given on top of the profile."""
        return any(
            v is not None for v in (self.depth, self.history, self.reliability, self.durability)
        )

    def profile_object(self) -> Any:
        """The rclpy QoSProfile: the preset with the overrides, as ros2cli builds it (a
        transient-local profile of depth 0 gets depth 1)."""
        from rclpy.qos import (
            QoSDurabilityPolicy,
            QoSHistoryPolicy,
            QoSPresetProfiles,
            QoSReliabilityPolicy,
        )

        profile = QoSPresetProfiles.get_from_short_key(self.profile)
        if self.history:
            profile.history = QoSHistoryPolicy.get_from_short_key(self.history)
        if self.reliability:
            profile.reliability = QoSReliabilityPolicy.get_from_short_key(self.reliability)
        if self.durability:
            profile.durability = QoSDurabilityPolicy.get_from_short_key(self.durability)
        if self.depth is not None and self.depth > 0:
            profile.depth = self.depth
        elif profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 0:
            profile.depth = 1
        return profile


def subscription_qos_for_publishers(options: QosOptions, publishers: Sequence[Any]) -> Any:
    """``ros2 topic echo``'s choice: the profile as given if any policy was set; else the
    profile, reliable only if every publisher is, transient local only if every one is (so it
    matches them all)."""
    from rclpy.qos import QoSDurabilityPolicy, QoSReliabilityPolicy

    profile = options.profile_object()
    if options.overridden or not publishers:
        return profile
    reliable = all(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE for p in publishers)
    latched = all(
        p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for p in publishers
    )
    profile.reliability = (
        QoSReliabilityPolicy.RELIABLE if reliable else QoSReliabilityPolicy.BEST_EFFORT
    )
    profile.durability = (
        QoSDurabilityPolicy.TRANSIENT_LOCAL if latched else QoSDurabilityPolicy.VOLATILE
    )
    if latched and profile.depth == 0:
        profile.depth = 1
    return profile


def similar_names(name: str, known: Sequence[str]) -> list[str]:
    """Names in ``known`` that end like ``name`` (``/handle/press`` → ``/ltsc/handle/press``):
    the likely meaning of a name given without its namespace."""
    tail = name.rstrip("/")
    return [k for k in known if k != name and k.endswith(tail) and tail]


def hidden(name: str) -> bool:
    """ros2cli's rule: a topic or service is hidden when a part of its name starts with ``_``."""
    return any(part.startswith("_") for part in name.split("/") if part)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _terminate_as_interrupt() -> None:
    """SIGTERM ends a command as Ctrl-C does (its node closed, exit status 0)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)


class CliNode:
    """rclpy context, node and executor of one ``ltsc topic/service`` command."""

    def __init__(self, name: str | None = None) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions
        from rclpy.utilities import try_shutdown

        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node = rclpy.create_node(
                name or f"_ltsc_cli_{os.getpid()}",
                namespace="/",
                context=self.context,
                start_parameter_services=False,
                enable_rosout=False,
                parameter_overrides=[Parameter("start_type_description_service", value=False)],
                automatically_declare_parameters_from_overrides=True,
            )
        except Exception:
            try_shutdown(context=self.context)
            raise
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        _terminate_as_interrupt()

    def __enter__(self) -> CliNode:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        from rclpy.utilities import try_shutdown

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        try_shutdown(context=self.context)

    # -- names and the graph ---------------------------------------------------------------

    def resolve(self, name: str, what: str = "topic") -> str:
        """The fully qualified name (relative names resolve against ``/``, ``~`` against this
        node); an invalid name is a :class:`RosNameError`."""
        from rclpy.exceptions import NameValidationException
        from rclpy.expand_topic_name import expand_topic_name
        from rclpy.validate_full_topic_name import validate_full_topic_name

        try:
            full: str = expand_topic_name(name, self.node.get_name(), self.node.get_namespace())
            validate_full_topic_name(full, is_service=what == "service")
        except (ValueError, NameValidationException) as exc:
            detail = str(exc).splitlines()[0]
            raise RosNameError(f"invalid {what} name {name!r}: {detail}") from None
        return full

    def topics(self, *, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
        """``[(topic, [types])]`` known to this node now, sorted by name."""
        found = [
            (n, list(t))
            for n, t in self.node.get_topic_names_and_types()
            if include_hidden or not hidden(n)
        ]
        return sorted(found)

    def services(self, *, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
        """``[(service, [types])]`` known to this node now, sorted by name."""
        found = [
            (n, list(t))
            for n, t in self.node.get_service_names_and_types()
            if include_hidden or not hidden(n)
        ]
        return sorted(found)

    def say_waiting(self, name: str, what: str, *, kind: str = "topic") -> bool:
        """If the graph has names that end like ``name`` (the usual mistake: a name without
        its ``/ltsc`` namespace), one line on stderr saying so; whether it said it."""
        known = [n for n, _ in (self.services() if kind == "service" else self.topics())]
        similar = similar_names(name, known)
        if similar:
            print(
                f"still waiting for {what}; the graph has {', '.join(similar[:3])} "
                "(ltsc launch puts its graph under /ltsc)",
                file=sys.stderr,
                flush=True,
            )
        return bool(similar)

    def discover(self, seconds: float) -> None:
        """Let discovery run for ``seconds`` (the ``--spin-time`` of a graph look-up)."""
        self.spin_until(lambda: False, seconds)

    # -- waiting ---------------------------------------------------------------------------

    def spin_until(
        self,
        done: Callable[[], bool],
        timeout: float | None,
        *,
        on_slow: Callable[[], bool] | None = None,
    ) -> bool:
        """Spin callbacks until ``done()`` holds (True) or ``timeout`` s pass (False; None
        waits for ever). ``on_slow`` is called after HINT_AFTER and then every HINT_AFTER
        until it returns True (it has said what it had to say: discovery may show the
        names it looks for only later)."""
        start = time.monotonic()
        next_hint = None if on_slow is None else start + HINT_AFTER
        while not done():
            now = time.monotonic()
            elapsed = now - start
            if timeout is not None and elapsed >= timeout:
                return False
            if next_hint is not None and now >= next_hint:
                assert on_slow is not None
                next_hint = None if on_slow() else now + HINT_AFTER
            step = 0.05 if timeout is None else max(0.0, min(0.05, timeout - elapsed))
            self.executor.spin_once(timeout_sec=step)
        return True
