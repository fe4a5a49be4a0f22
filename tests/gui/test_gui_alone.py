"""The browser GUI without the rest of the graph: what the page says when a service is
missing or never answers, and the wrench the virtual handle publishes (the spring law).

The graph is the bridge alone; the test plays the handle simulator: it subscribes to
``handle/applied_wrench`` and serves a ``handle/press`` that never answers.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gui_page import PAGE_TIMEOUT, canvas_box, free_port, project
from ltsc_gui_bridge.gui_bridge_node import RELEASE_ZEROS
from ltsc_gui_bridge.params import GuiBridgeParams
from ros_graph import RosGraph, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.browser]

SERVICE_TIMEOUT = 1.5  # s, the bridge's service_timeout in this module
GUI = GuiBridgeParams()
GUI_CONFIG = Path(__file__).resolve().parents[2] / "ltsc_gui_bridge" / "config" / "gui_bridge.yaml"


class SilentPress:
    """A ``handle/press`` service that takes requests and never answers (until closed)."""

    def __init__(self, graph: RosGraph) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from ltsc_msgs.srv import PressButton

        self.requests = 0
        self._release = threading.Event()
        context = graph.client.context
        self.node = rclpy.create_node("silent_handle", namespace=graph.namespace, context=context)
        self.node.create_service(PressButton, "handle/press", self._on_press)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.node.context.ok() and not self._release.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def _on_press(self, request: Any, response: Any) -> Any:
        self.requests += 1
        self._release.wait(timeout=60.0)  # blocks this executor only: no answer
        response.success = False
        return response

    def close(self) -> None:
        self._release.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


@pytest.fixture(scope="module")
def alone(ros_graph: RosGraph) -> Any:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data

    port = free_port()
    ros_graph.add(
        "gui_bridge",
        "gui_bridge_node",
        params={"gui_port": port, "service_timeout": SERVICE_TIMEOUT},
        params_file=GUI_CONFIG,
    ).start()
    wrenches = ros_graph.client.subscribe(
        WrenchStamped,
        "handle/applied_wrench",
        qos_profile_sensor_data,
        convert=lambda m: np.array(
            [
                m.wrench.force.x,
                m.wrench.force.y,
                m.wrench.force.z,
                m.wrench.torque.x,
                m.wrench.torque.y,
                m.wrench.torque.z,
            ]
        ),
    )
    from visualization_msgs.msg import MarkerArray

    markers = ros_graph.client.subscribe(MarkerArray, "markers", 5)
    press = SilentPress(ros_graph)
    wait_until(
        lambda: ros_graph.client.publishers_of("handle/applied_wrench") > 0,
        60.0,
        "the bridge's handle/applied_wrench publisher",
    )
    yield {
        "url": f"http://127.0.0.1:{port}/",
        "wrenches": wrenches,
        "markers": markers,
        "press": press,
    }
    press.close()


@pytest.fixture(scope="module")
def page(browser: Any, alone: dict) -> Any:
    page = browser.new_page()
    page.set_default_timeout(PAGE_TIMEOUT * 1000)
    page.goto(alone["url"])
    page.wait_for_selector("canvas")
    page.get_by_role("button", name="Green button").wait_for()
    return page


def test_the_page_says_the_controller_is_silent(page: Any) -> None:
    page.get_by_text("controller: no status").first.wait_for()


def test_a_missing_service_is_reported_at_once(page: Any) -> None:
    page.get_by_role("button", name="Clear", exact=True).click()
    page.get_by_text("clear records: no").first.wait_for()
    assert page.get_by_text("state/clear service (is its node running?)").count() > 0


def test_a_call_without_answer_times_out_with_a_message(page: Any, alone: dict) -> None:
    page.get_by_role("button", name="Red button").click()
    wait_until(lambda: alone["press"].requests >= 1, 30.0, "the press to reach the service")
    page.get_by_text(f"no answer within {SERVICE_TIMEOUT:g} s").first.wait_for()
    # the page and the bridge still work: the next action gets its own answer
    page.get_by_role("button", name="Save", exact=True).click()
    page.get_by_text("save records: no").first.wait_for()


def test_the_dragged_handle_publishes_the_spring_force_then_zero(page: Any, alone: dict) -> None:
    wrenches = alone["wrenches"]
    box = canvas_box(page)
    rest = np.array(GUI.handle_position)
    y_axis = np.array([0.0, 1.0, 0.0])
    grab = project(rest + 0.75 * GUI.handle_scale * y_axis, box)
    pull = project(rest + 1.15 * GUI.handle_scale * y_axis, box)  # 0.1 m along +y
    page.mouse.move(*grab)
    page.mouse.down()
    try:
        for k in range(1, 11):
            page.mouse.move(*(grab + (pull - grab) * k / 10))
        # 250 N/m · ~0.1 m along +y, nothing else; and it keeps coming while held still
        held = wait_until(
            lambda: (w := wrenches.latest) is not None and w[1] > 15.0 and tuple(w),
            PAGE_TIMEOUT,
            "the spring force of the dragged handle",
        )
        count = wrenches.count
        wait_until(lambda: wrenches.count >= count + 20, 10.0, "a steady stream while held")
    finally:
        page.mouse.up()
    force = np.array(held[:3])
    assert force[1] == pytest.approx(GUI.handle_stiffness * 0.1, rel=0.3)
    assert abs(force[0]) < 1.0 and abs(force[2]) < 1.0
    assert np.allclose(held[3:], 0.0, atol=1e-6)
    wait_until(
        lambda: (w := wrenches.latest) is not None and not np.any(w),
        10.0,
        "a zero wrench after letting go",
    )
    page.get_by_text("force (+0.0, +0.0, +0.0) N").first.wait_for()
    # then the bridge leaves the topic to others: over the next 10 marker arrays (1/3 s)
    # at most the few release zeros arrive, not a 100 Hz stream
    markers, count = alone["markers"], wrenches.count
    start = markers.count
    wait_until(lambda: markers.count >= start + 10, 30.0, "10 more marker arrays")
    assert wrenches.count - count <= RELEASE_ZEROS, "the bridge kept publishing after release"
