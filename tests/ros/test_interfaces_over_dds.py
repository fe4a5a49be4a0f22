"""Issue 2: ltsc_msgs works between two processes over real DDS (a service round trip)."""

from __future__ import annotations

import os
import random
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.ros

SERVER = textwrap.dedent(
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from ltsc_msgs.srv import SetMode

    def handle(request, response):
        response.success = request.mode in (SetMode.Request.NULL_SPACE, SetMode.Request.NAIVE,
                                            SetMode.Request.LEARNED)
        response.message = f"server saw mode {request.mode}"
        return response

    rclpy.init()
    node = rclpy.create_node("set_mode_server", namespace="issue2")
    node.create_service(SetMode, "set_mode", handle)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    """
)


def test_set_mode_service_round_trip_between_processes() -> None:
    import rclpy

    from ltsc_msgs.srv import SetMode

    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(100, 200)))
    server = subprocess.Popen([sys.executable, "-c", SERVER], env=env, stderr=subprocess.PIPE)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    try:
        node = rclpy.create_node("set_mode_client", namespace="issue2", context=context)
        client = node.create_client(SetMode, "set_mode")
        assert client.wait_for_service(timeout_sec=30.0), "server never appeared over DDS"
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        answers = {}
        for mode in (SetMode.Request.LEARNED, 7):
            # wait_for_service sees the request reader; the reply writer can match a moment
            # later and DDS drops a reply sent before that. The server is idempotent, so a
            # call without an answer is simply sent again (bounded: 6 x 5 s).
            for _attempt in range(6):
                future = client.call_async(SetMode.Request(mode=mode))
                executor.spin_until_future_complete(future, timeout_sec=5.0)
                if future.done():
                    break
                client.remove_pending_request(future)
            assert future.done(), "no answer within 6 attempts of 5 s"
            answers[mode] = future.result()
        assert answers[SetMode.Request.LEARNED].success
        assert answers[SetMode.Request.LEARNED].message == "server saw mode 2"
        assert not answers[7].success
    finally:
        rclpy.try_shutdown(context=context)
        server.terminate()
        _, err = server.communicate(timeout=10)
        assert server.returncode in (0, -15), err.decode(errors="replace")
