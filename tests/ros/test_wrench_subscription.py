"""nodes.wrench_input.WrenchSubscription over real DDS, in one process: samples published on
the node's (remapped) topic are taken without any executor, and destroy() removes it."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from ltsc_control.conversions import wrench_from_cdr, wrench_to_msg
from ltsc_control.nodes.controller_node import WRENCH_QOS
from ltsc_control.nodes.wrench_input import WrenchInput, WrenchSubscription
from ros_graph import unique_domain_id, wait_until

pytestmark = pytest.mark.ros


@pytest.fixture
def context() -> Iterator[rclpy.Context]:
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=unique_domain_id())
    yield context
    rclpy.try_shutdown(context=context)


def test_samples_are_taken_without_an_executor_from_the_remapped_topic(
    context: rclpy.Context,
) -> None:
    node = rclpy.create_node(
        "ctl",
        namespace="wrench_test",
        context=context,
        cli_args=["--ros-args", "-r", "handle/wrench:=remapped/wrench"],
    )
    subscription = WrenchSubscription(node, "handle/wrench", WRENCH_QOS)
    assert subscription.topic == "/wrench_test/remapped/wrench"
    peer = rclpy.create_node("peer", namespace="wrench_test", context=context)
    publisher = peer.create_publisher(WrenchStamped, subscription.topic, 10)
    wait_until(lambda: publisher.get_subscription_count() > 0, 10.0, "the raw subscription")
    names = node.get_node_names_and_namespaces()
    assert ("_ctl_wrench_input", "/wrench_test") in names
    assert subscription.take() is None

    sent = [1.5, -2.0, 3.25, 0.0, math.nan, 1e-3]
    publisher.publish(wrench_to_msg(sent, 1_234_567_890, frame_id="handle"))
    data = wait_until(subscription.take, 10.0, "the sample taken by the subscription")
    np.testing.assert_array_equal(wrench_from_cdr(data), sent)

    # The loop's view: a burst is drained, the newest finite one kept, the NaN one counted.
    wrench_input = WrenchInput(subscription.take, print)
    for force_x in (1.0, 2.0, 3.0):
        publisher.publish(wrench_to_msg([force_x, 0, 0, 0, 0, 0], 0))
    publisher.publish(wrench_to_msg([math.inf, 0, 0, 0, 0, 0], 0))
    kept: list[float] = []

    def drained() -> bool:
        w = wrench_input.take_latest(0)
        if w is not None:
            kept.append(float(w[0]))
        return wrench_input.rejected == 1 and bool(kept) and kept[-1] == 3.0

    wait_until(drained, 10.0, "the burst drained")
    assert kept == sorted(kept) and set(kept) <= {1.0, 2.0, 3.0}

    subscription.destroy()
    wait_until(lambda: publisher.get_subscription_count() == 0, 10.0, "the subscription gone")
    with pytest.raises(Exception):  # noqa: B017 - rclpy's InvalidHandle, whatever its class
        subscription.take()
    peer.destroy_node()
    node.destroy_node()
