"""A raw WrenchStamped subscription taken by the caller's thread, with each sample's arrival time.

Like the controller's ``ltsc_control.nodes.wrench_input.WrenchSubscription`` (a hidden
helper node that no executor spins, so a 7 kHz stream never wakes one), but each take also
returns the DDS reception time of the sample (``received_timestamp``, the system clock, ns).
A filter that judges staleness by *arrival* then does not mistake its own late wake-up
(samples queued meanwhile) for a silent input.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile


def _never_called(_msg: object) -> None:  # pragma: no cover - no executor spins the node
    """The subscription's callback: required by rclpy, never run."""


class TimedWrenchSubscription:
    """``node``'s topic (resolved and remapped by ``node``), taken raw with arrival times."""

    def __init__(self, node: Node, topic: str, qos: QoSProfile) -> None:
        self.topic: str = node.resolve_topic_name(topic)
        self._node = Node(
            f"_{node.get_name()}_input",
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
        self._handle: Any = self._subscription.handle

    def take(self) -> tuple[bytes, int] | None:
        """The oldest pending sample (serialised CDR) and its reception time (ns since the
        epoch), or None if there is none."""
        with self._handle:
            taken = self._handle.take_message(WrenchStamped, True)
        if taken is None:
            return None
        data, info = taken
        return data, int(info["received_timestamp"])

    def publisher_count(self) -> int:
        """Publishers matched on the topic."""
        return int(self._node.count_publishers(self.topic))

    def destroy(self) -> None:
        """Destroy the subscription and the helper node."""
        self._node.destroy_node()
