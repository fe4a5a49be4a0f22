"""The handle wrench taken by the control loop itself, without an executor.

At 1 kHz, an executor callback for ``handle/wrench`` in the controller's main thread holds
the GIL for every sample (the executor's wake-up and the WrenchStamped -> Python
conversion, ≈ 160 µs per sample measured), which the control loop thread then waits for.
Here the subscription is raw (``raw=True``: serialised CDR bytes) on a hidden helper node
that no executor ever spins; the loop drains it at the start of each cycle and reads the
six doubles straight from the bytes (:func:`~ltsc_control.conversions.wrench_from_cdr`).
DDS keeps receiving in its own threads meanwhile; Python runs only when the loop takes.

- :class:`WrenchSubscription`: the helper node and its raw subscription; ``take()`` returns
  the next serialised sample or None; ``destroy()`` removes both.
- :class:`WrenchInput`: the draining policy, independent of rclpy (``take`` is any
  callable): at most ``max_takes`` takes per cycle, the newest finite sample wins,
  non-finite and malformed samples are counted as rejected, malformed ones logged at most
  once per ``log_interval_ns`` with their count.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from ltsc_control.conversions import FloatArray, MalformedMessageError, wrench_from_cdr

# At most this many takes per cycle. The subscription keeps the last 5 samples
# (qos_profile_sensor_data), so 10 empties a full history after a stall plus as many
# arrivals during the drain, while a flood (a publisher far above 1 kHz) costs the loop at
# most 10 takes (≈ 3 µs each) per cycle: what is left is taken in the next cycle.
MAX_TAKES_PER_CYCLE = 10
MALFORMED_LOG_INTERVAL_NS = 1_000_000_000  # at most one log line per second for bad bytes


class WrenchSubscription:
    """A raw ``WrenchStamped`` subscription on a hidden node that no executor spins.

    The helper node (``_<node name>_wrench_input``, in ``node``'s namespace and context)
    has no parameter, type-description or rosout services, so nothing of it needs an
    executor. The topic is resolved (expanded and remapped) by ``node``, so the node's
    remapping rules apply as if it subscribed itself; ``qos`` is used unchanged.
    """

    def __init__(self, node: Node, topic: str, qos: QoSProfile) -> None:
        self.topic = node.resolve_topic_name(topic)
        self._node = Node(
            f"_{node.get_name()}_wrench_input",
            namespace=node.get_namespace(),
            context=node.context,
            use_global_arguments=False,
            enable_rosout=False,
            start_parameter_services=False,
            parameter_overrides=[Parameter("start_type_description_service", value=False)],
        )
        self._subscription = self._node.create_subscription(
            WrenchStamped, self.topic, _never_called, qos, raw=True
        )
        self._handle = self._subscription.handle

    def take(self) -> bytes | None:
        """The oldest pending sample (serialised CDR), or None if there is none."""
        with self._handle:
            taken = self._handle.take_message(WrenchStamped, True)
        return None if taken is None else taken[0]

    def destroy(self) -> None:
        """Destroy the subscription and the helper node (a later take raises)."""
        self._node.destroy_node()


def _never_called(_msg: object) -> None:  # pragma: no cover - no executor spins the node
    """The subscription's callback: required by rclpy, never run (nobody spins the node)."""


class WrenchInput:
    """The newest finite wrench among the pending samples, taken by the caller's thread.

    take: returns the next serialised WrenchStamped or None (:meth:`WrenchSubscription.take`).
    log: called with one line when malformed samples were rejected (rate-limited).
    Not thread-safe: one thread (the control loop) calls :meth:`take_latest` and reads the
    counters.
    """

    def __init__(
        self,
        take: Callable[[], bytes | None],
        log: Callable[[str], None],
        *,
        max_takes: int = MAX_TAKES_PER_CYCLE,
        log_interval_ns: int = MALFORMED_LOG_INTERVAL_NS,
    ) -> None:
        if max_takes < 1:
            raise ValueError(f"max_takes must be >= 1, got {max_takes}")
        self._take = take
        self._log = log
        self.max_takes = max_takes
        self._log_interval_ns = log_interval_ns
        self.rejected = 0  # samples dropped since start: non-finite or malformed
        self.malformed = 0  # of which could not be decoded
        self.last_error = ""  # why the last malformed sample was rejected
        self._unlogged = 0
        self._next_log_ns: int | None = None

    def take_latest(self, now_ns: int) -> FloatArray | None:
        """Take up to ``max_takes`` pending samples; the newest finite wrench, or None.

        now_ns: the caller's clock (ns), only for rate-limiting the log. Never raises for a
        bad sample; an error of ``take`` itself (e.g. the subscription was destroyed)
        propagates.
        """
        newest: FloatArray | None = None
        for _ in range(self.max_takes):
            data = self._take()
            if data is None:
                break
            try:
                wrench = wrench_from_cdr(data)
            except MalformedMessageError as exc:
                self.rejected += 1
                self.malformed += 1
                self._unlogged += 1
                self.last_error = str(exc)
                continue
            if np.isfinite(wrench).all():
                newest = wrench
            else:  # dropped: the watchdog sees no fresh sample
                self.rejected += 1
        if self._unlogged and (self._next_log_ns is None or now_ns >= self._next_log_ns):
            self._log(
                f"handle/wrench: {self._unlogged} malformed message(s) rejected "
                f"({self.malformed} since start), last: {self.last_error}"
            )
            self._unlogged = 0
            self._next_log_ns = now_ns + self._log_interval_ns
        return newest
