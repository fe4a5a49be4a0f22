"""Issue 5 acceptance: the bridge's RViz topics, and the browser GUI driven like a person would.

One graph for the module: controller_node, state_node, ftsensor_sim_node (``input_source:
topic``) and gui_bridge_node, over real DDS, in their own namespace and domain. One headless
Chromium page (Playwright, Debian's chromium) for all browser tests: real clicks on the
page's buttons and selector, and a real mouse drag of the virtual handle's gizmo in the 3D
scene (its arrow is found by projecting the gizmo through the page's initial camera).
Effects are checked over ROS (status, ee_pose, markers). Waits are on conditions.

The screenshots go to build/screenshots/gui_*.png, or to the folder in the environment
variable LTSC_SCREENSHOT_DIR: ``make screenshots`` sets it to docs/images, whose copies the
README shows (so a plain test run leaves the checkout clean).
"""

from __future__ import annotations

import io
import os
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gui_page import PAGE_TIMEOUT, canvas_box, free_port, project
from ltsc_control.core.robot_model import RobotParams, build_urdf
from ltsc_control.core.scenario import load_scenario
from ltsc_gui_bridge.params import GuiBridgeParams
from ros_graph import CONFIG_DIR, RosGraph, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.browser]

ROOT = Path(__file__).resolve().parents[2]
IMAGES = Path(os.environ.get("LTSC_SCREENSHOT_DIR") or ROOT / "build" / "screenshots")
SIM_CONFIG = ROOT / "ltsc_ftsensor_sim" / "config" / "ftsensor_sim.yaml"
GUI_CONFIG = ROOT / "ltsc_gui_bridge" / "config" / "gui_bridge.yaml"
PAPER = load_scenario(ROOT / "ltsc_control" / "scenarios" / "paper.yaml")
JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]
NAIVE, NULL_SPACE, LEARNED = 1, 0, 2
EE_POSE_RATE = 100.0  # Hz in this graph: plenty for a tip position, cheaper for 2 cores
SENSOR_RATE = 250.0  # Hz of the simulated handle here (1 kHz by default): leaves CPU to Chromium
GUI = GuiBridgeParams()


def _pose(msg: Any) -> tuple[int, np.ndarray]:
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    p = msg.pose.position
    return stamp, np.array([p.x, p.y, p.z])


class Session:
    """The graph's processes, the test's subscriptions and the service calls."""

    def __init__(self, graph: RosGraph, port: int) -> None:
        from geometry_msgs.msg import PoseStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String
        from visualization_msgs.msg import MarkerArray

        from ltsc_msgs.msg import ControllerStatus

        self.graph = graph
        self.client = graph.client
        self.url = f"http://127.0.0.1:{port}/"
        self.status = self.client.subscribe(ControllerStatus, "status")
        self.poses = self.client.subscribe(PoseStamped, "ee_pose", 100, convert=_pose)
        self.markers = self.client.subscribe(MarkerArray, "markers", 5)
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.description = self.client.subscribe(String, "robot_description", latched)

    def call(self, srv_type: type, service: str, /, **fields: Any) -> Any:
        return self.client.call(srv_type, service, srv_type.Request(**fields), timeout=15.0)

    def wait_status(self, predicate: Any, what: str, timeout: float = 20.0) -> Any:
        def check() -> Any:
            status = self.status.latest
            return status if status is not None and predicate(status) else None

        return wait_until(check, timeout, what)

    def tip(self) -> np.ndarray:
        return self.poses.latest[1].copy()

    def tip_speed(self, window: float = 0.3) -> float | None:
        """Tip speed (m/s) over the newest ``window`` s of ee_pose, None until enough data."""
        samples = list(self.poses.buffer or [])
        if len(samples) < 2:
            return None
        newest = samples[-1][1][0]
        recent = [item for _, item in samples if newest - item[0] <= window * 1e9]
        if len(recent) < 2 or recent[-1][0] - recent[0][0] < 0.5 * window * 1e9:
            return None
        dt = (recent[-1][0] - recent[0][0]) * 1e-9
        return float(np.linalg.norm(recent[-1][1] - recent[0][1]) / dt)

    def reset(self) -> None:
        """Naive mode, the paper's initial configuration, no records."""
        from std_srvs.srv import Trigger

        from ltsc_msgs.srv import SetConfiguration, SetMode

        reply = self.call(SetMode, "controller/set_mode", mode=NAIVE)
        assert reply.success, reply.message
        reply = self.call(
            SetConfiguration,
            "controller/set_configuration",
            name=JOINTS,
            position=[float(v) for v in PAPER.initial_configuration],
        )
        assert reply.success, reply.message
        assert self.call(Trigger, "state/clear").success
        self.wait_status(
            lambda s: s.mode == NAIVE and s.recorded_count == 0, "naive mode and no records"
        )

    def latest_markers(self, predicate: Any, what: str, timeout: float = 20.0) -> dict:
        """The next MarkerArray (as {(ns, id): Marker}) for which ``predicate`` holds."""

        def check() -> Any:
            array = self.markers.latest
            if array is None:
                return None
            markers = {(m.ns, m.id): m for m in array.markers if m.action == 0}
            return markers if predicate(markers) else None

        return wait_until(check, timeout, what)


@pytest.fixture(scope="module")
def session(ros_graph: RosGraph) -> Any:
    from ltsc_msgs.srv import PressButton

    port = free_port()
    library_file = ros_graph.log_dir / "library" / "pose_library.yaml"
    ros_graph.add(
        "state",
        "state_node",
        params={"library_file": str(library_file)},
        params_file=CONFIG_DIR / "state.yaml",
    ).start()
    ros_graph.add(
        "controller",
        "controller_node",
        params={"ee_pose_rate": EE_POSE_RATE},
        params_file=CONFIG_DIR / "controller.yaml",
    ).start()
    ros_graph.add(
        "ftsensor_sim",
        "ftsensor_sim_node",
        # no zero drift: left alone, the drifting sensor would creep the tip out of the
        # target's 5 mm while the page is looked at (noise alone averages out in the median)
        params={
            "input_source": "topic",
            "rate_hz": SENSOR_RATE,
            "force_drift_10min": 0.0,
            "torque_drift_10min": 0.0,
        },
        params_file=SIM_CONFIG,
    ).start()
    ros_graph.add(
        "gui_bridge", "gui_bridge_node", params={"gui_port": port}, params_file=GUI_CONFIG
    ).start()
    s = Session(ros_graph, port)
    s.library_file = library_file
    wait_until(lambda: s.status.latest is not None, 60.0, "the controller's status")
    wait_until(lambda: s.markers.latest is not None, 60.0, "the bridge's markers")
    wait_until(lambda: s.poses.latest is not None, 30.0, "ee_pose")
    ros_graph.client.wait_for_service(PressButton, "handle/press", timeout=30.0)
    wait_until(
        lambda: ros_graph.client.publishers_of("handle/applied_wrench") > 0,
        30.0,
        "the bridge's handle/applied_wrench publisher",
    )
    s.poses.start_buffer(maxlen=2000)
    return s


@pytest.fixture
def fresh(session: Session) -> Session:
    session.reset()
    return session


# --- ROS side: robot_description and markers -------------------------------------------


def test_robot_description_is_the_variants_urdf_latched(session: Session) -> None:
    msg = wait_until(lambda: session.description.latest, 20.0, "robot_description")
    robot = RobotParams()
    assert msg.data == build_urdf(robot.robot_variant, endoscope_length=robot.endoscope_length)


def _colliding_configuration() -> np.ndarray:
    """A configuration near the start whose arm intersects a sphere (seeded search)."""
    from ltsc_control.core.collision import ArmCollisionModel
    from ltsc_control.core.kinematics import RobotKinematics

    kinematics = RobotKinematics.from_variant(PAPER.robot_variant)
    collision = ArmCollisionModel.from_kinematics(kinematics)
    rng = np.random.default_rng(0)
    for _ in range(10_000):
        q = np.clip(
            PAPER.initial_configuration + rng.uniform(-0.7, 0.7, 7),
            kinematics.q_min,
            kinematics.q_max,
        )
        if collision.in_collision(q, PAPER.obstacles):
            return q
    raise AssertionError("no colliding configuration found near the start")


def _rgba(marker: Any) -> tuple[float, float, float, float]:
    c = marker.color
    return (c.r, c.g, c.b, c.a)


def test_markers_show_obstacles_target_status_collision_and_the_green_cone(
    fresh: Session,
) -> None:
    from ltsc_msgs.srv import SetConfiguration

    markers = fresh.latest_markers(
        lambda m: (
            ("target", 0) in m
            and "recorded poses: 0" in m[("status", 0)].text
            and "red: released" in m[("status", 0)].text
        ),  # the handle's button state arrived
        "markers of the fresh graph with the handle's button state",
    )
    spheres = sorted((m for (ns, _), m in markers.items() if ns == "obstacles"), key=lambda m: m.id)
    assert len(spheres) == len(PAPER.obstacles)
    for marker, obstacle in zip(spheres, PAPER.obstacles, strict=True):
        assert marker.type == marker.SPHERE
        p = marker.pose.position
        assert (p.x, p.y, p.z) == pytest.approx(tuple(obstacle.center))
        assert marker.scale.x == pytest.approx(2 * obstacle.radius)
        r, g, b, _ = _rgba(marker)
        assert r > 0.8 and g < 0.2 and b < 0.2  # red
    target = markers[("target", 0)]
    assert target.type == target.TRIANGLE_LIST and len(target.points) >= 3
    p, o = target.pose.position, target.pose.orientation
    assert (p.x, p.y, p.z) == pytest.approx(tuple(PAPER.target_position))
    assert abs(np.dot([o.x, o.y, o.z, o.w], PAPER.target_orientation)) == pytest.approx(1.0)
    r, g, b, _ = _rgba(target)
    assert r > 0.9 and b > 0.5 and g < 0.6  # pink
    text = markers[("status", 0)]
    assert text.type == text.TEXT_VIEW_FACING
    assert "mode: naive task space control" in text.text
    assert "red: released" in text.text and "green: released" in text.text
    assert all(m.header.frame_id == "iiwa_link_0" for m in markers.values())
    # at the visualization rate (30 Hz), not at the controller's 1 kHz
    start, first = time.monotonic(), fresh.markers.count
    wait_until(lambda: fresh.markers.count >= first + 15, 10.0, "15 more marker arrays")
    rate = (fresh.markers.count - first) / (time.monotonic() - start)
    assert rate < 1.5 * GUI.visualization_rate, f"markers at {rate:.0f} Hz"

    # an arm through a sphere: the obstacles are highlighted and the text says so
    reply = fresh.call(
        SetConfiguration,
        "controller/set_configuration",
        name=JOINTS,
        position=[float(v) for v in _colliding_configuration()],
    )
    assert reply.success, reply.message
    fresh.wait_status(lambda s: s.in_collision, "in_collision")
    colliding = fresh.latest_markers(
        lambda m: "COLLISION" in m[("status", 0)].text, "the collision in the status text"
    )
    for (ns, _), marker in colliding.items():
        if ns == "obstacles":
            assert _rgba(marker)[3] > _rgba(spheres[0])[3]  # opaque: highlighted

    reply = fresh.call(
        SetConfiguration,
        "controller/set_configuration",
        name=JOINTS,
        position=[float(v) for v in PAPER.reference_configuration],
    )
    assert reply.success, reply.message
    fresh.wait_status(lambda s: s.target_reached, "target_reached at the reference")
    reached = fresh.latest_markers(
        lambda m: ("target", 0) in m and _rgba(m[("target", 0)])[1] > 0.7,
        "a green target cone",
    )
    r, g, b, _ = _rgba(reached[("target", 0)])
    assert g > 0.7 and r < 0.3  # green
    assert "target reached" in reached[("status", 0)].text


# --- the browser -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def page(browser: Any, session: Session) -> Any:
    page = browser.new_page()
    # Software WebGL on a shared 2-core machine: a frame or a screenshot can take seconds.
    page.set_default_timeout(PAGE_TIMEOUT * 1000)
    page.goto(session.url)
    page.wait_for_selector("canvas")
    page.get_by_role("button", name="Green button").wait_for()
    return page


def _screenshot(page: Any, name: str | None = None, *, mouse_free: bool = True) -> np.ndarray:
    """The page as an RGB array (height, width, 3); saved to IMAGES/<name> if named,
    with the status table in view and, if the mouse is free (not dragging), the headless
    browser's software-WebGL notice closed and the pointer off the gizmo."""
    import imageio.v3 as iio

    if name is not None:
        if mouse_free:
            notice = page.locator(".mantine-Notification-root", has_text="Software WebGL")
            if notice.count():
                notice.first.locator("button").first.click()
            page.mouse.move(5, 795)
        page.locator("tr", has_text="Mode").first.scroll_into_view_if_needed()
    png = page.screenshot()
    if name is not None:
        IMAGES.mkdir(parents=True, exist_ok=True)
        (IMAGES / name).write_bytes(png)
    return np.asarray(iio.imread(io.BytesIO(png)))[..., :3].astype(np.int32)


def _orange_pixels(image: np.ndarray, box: dict[str, float]) -> int:
    """Pixels of the iiwa's orange links (lit or shaded) inside the canvas."""
    x0, y0 = int(box["x"]), int(box["y"])
    scene = image[y0 : y0 + int(box["height"]), x0 : x0 + int(box["width"])]
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    return int(np.count_nonzero((r > 170) & (g > 50) & (g < 175) & (b < 90) & (r - g > 70)))


def _input(page: Any, label: str) -> Any:
    """The text input of the panel row labelled ``label``."""
    row = page.locator("label", has_text=label).first.locator("xpath=ancestor::div[2]")
    return row.locator("input").first


def _wait_row(page: Any, name: str, value: str) -> None:
    """Wait until the status panel's row ``name`` reads ``value``."""
    cell = page.locator("tr", has_text=name).first.locator("td").nth(1)
    wait_until(
        lambda: cell.inner_text().strip() == value,
        PAGE_TIMEOUT,
        f"the status panel's {name!r} row to read {value!r}",
        poll=0.1,
    )


def test_page_draws_the_robot_in_its_scene(page: Any, fresh: Session) -> None:
    box = canvas_box(page)
    assert box["width"] > 600 and box["height"] > 600
    # the robot's orange links are drawn (the scene loads over a few frames)
    wait_until(
        lambda: _orange_pixels(_screenshot(page), box) > 3000,
        PAGE_TIMEOUT,
        "the robot on the canvas",
    )
    _wait_row(page, "Mode", "naive task space control")
    image = _screenshot(page, "gui_overview.png")
    assert _orange_pixels(image, box) > 3000
    scene = image[: int(box["height"]), : int(box["width"])]
    assert np.count_nonzero(scene.sum(axis=2) < 600) > 0.02 * scene.shape[0] * scene.shape[1]


def test_green_button_records_a_pose(page: Any, fresh: Session) -> None:
    page.get_by_role("button", name="Green button").click()
    fresh.wait_status(lambda s: s.recorded_count == 1, "recorded_count 1 after the green button")
    _wait_row(page, "Recorded poses", "1")  # the page's status panel


def test_red_button_toggles_the_mode(page: Any, fresh: Session) -> None:
    red = page.get_by_role("button", name="Red button")
    red.click()
    fresh.wait_status(lambda s: s.mode == NULL_SPACE and not s.task_space, "null space mode")
    _wait_row(page, "Mode", "null space control")
    red.click()
    fresh.wait_status(lambda s: s.mode == NAIVE and s.task_space, "back to naive mode")


def test_mode_selector_and_record_controls(page: Any, fresh: Session) -> None:
    page.get_by_label("Mode", exact=True).click()
    page.get_by_role("option", name="learned").click()
    fresh.wait_status(lambda s: s.mode == LEARNED, "learned mode from the selector")
    _wait_row(page, "Mode", "learned task space control")

    page.get_by_role("button", name="Green button").click()
    fresh.wait_status(lambda s: s.recorded_count == 1, "one record")
    # the state node keeps its own library file current; save a copy elsewhere
    copy = fresh.graph.log_dir / "saved from the page.yaml"
    _input(page, "Records file").fill(str(copy))
    page.get_by_role("button", name="Save", exact=True).click()
    page.get_by_text(f"save records: 1 records, {copy}").first.wait_for()
    assert copy.is_file()
    page.get_by_role("button", name="Clear", exact=True).click()
    fresh.wait_status(lambda s: s.recorded_count == 0, "records cleared from the page")
    page.get_by_role("button", name="Load", exact=True).click()
    fresh.wait_status(lambda s: s.recorded_count == 1, "the saved record loaded back")
    _input(page, "Records file").fill("")


def _drag_arrow(page: Any, session: Session, axis: int, what: str) -> np.ndarray:
    """Drag the gizmo's ``axis`` arrow outwards with the mouse and hold it until the tip
    moved 15 mm; returns the tip displacement (m) at that moment (the mouse still down)."""
    box = canvas_box(page)
    rest = np.array(GUI.handle_position)
    direction = np.eye(3)[axis]
    grab = project(rest + 0.75 * GUI.handle_scale * direction, box)  # on the arrow's shaft
    pull = project(rest + 1.15 * GUI.handle_scale * direction, box)  # 0.1 m further out
    start = session.tip()
    page.mouse.move(*grab)
    page.mouse.down()
    try:
        for k in range(1, 11):
            page.mouse.move(*(grab + (pull - grab) * k / 10))
        if axis == 0:  # the panel shows the force pushing along +x, the robot starts moving
            page.get_by_text(re.compile(r"force \(\+[1-9]\d\.\d, ")).first.wait_for()
            _screenshot(page, "gui_virtual_handle.png", mouse_free=False)
        moved = wait_until(
            lambda: (d := session.tip() - start)[axis] > 0.015 and tuple(d),
            PAGE_TIMEOUT,
            f"the tip to follow the handle dragged {what}",
        )
    finally:
        page.mouse.up()
    return np.asarray(moved)


@pytest.mark.parametrize(("axis", "what"), [(0, "along +x"), (1, "along +y"), (2, "along +z")])
def test_dragging_the_virtual_handle_moves_the_tip_that_way(
    page: Any, fresh: Session, axis: int, what: str
) -> None:
    moved = _drag_arrow(page, fresh, axis, what)
    others = np.delete(moved, axis)
    assert np.all(np.abs(others) < 0.3 * moved[axis]), f"tip moved {moved} for a drag {what}"
    # the motion left a trail in the markers, along the same axis
    trail = fresh.latest_markers(
        lambda m: ("trail", 0) in m and len(m[("trail", 0)].points) >= 5, "a tip trail"
    )[("trail", 0)]
    points = np.array([[p.x, p.y, p.z] for p in trail.points])
    assert points[-1, axis] - points[0, axis] > 0.01
    # let go: the handle springs back, a zero wrench follows and the tip stops
    wait_until(
        lambda: (v := fresh.tip_speed()) is not None and v < 0.002,
        10.0,
        "the tip to stop after the handle was let go",
    )
    page.get_by_text("force (+0.0, +0.0, +0.0) N").wait_for()


def test_target_reached_turns_the_cone_green_in_the_page(page: Any, fresh: Session) -> None:
    from ltsc_msgs.srv import SetConfiguration

    box = canvas_box(page)
    x, y = project(PAPER.target_position, box).astype(int)

    def cone_pixels(image: np.ndarray) -> tuple[int, int]:
        patch = image[max(0, y - 40) : y + 40, max(0, x - 40) : x + 40]
        r, g, b = patch[..., 0], patch[..., 1], patch[..., 2]
        pink = np.count_nonzero((r > 200) & (b > 120) & (g < 170) & (r - g > 60))
        green = np.count_nonzero((g > 140) & (r < 120) & (b < 140) & (g - r > 60))
        return int(pink), int(green)

    wait_until(lambda: cone_pixels(_screenshot(page))[0] > 30, PAGE_TIMEOUT, "the pink cone")
    reply = fresh.call(
        SetConfiguration,
        "controller/set_configuration",
        name=JOINTS,
        position=[float(v) for v in PAPER.reference_configuration],
    )
    assert reply.success, reply.message
    fresh.wait_status(lambda s: s.target_reached, "target_reached")
    _wait_row(page, "Target", "reached")
    # the saved screenshot is the one that shows the green cone
    wait_until(
        lambda: cone_pixels(_screenshot(page, "gui_target_reached.png"))[1] > 30,
        PAGE_TIMEOUT,
        "the cone turning green",
    )
    assert fresh.status.latest.target_reached


def test_load_scenario_button_puts_the_robot_back_at_the_start(page: Any, fresh: Session) -> None:
    from ltsc_msgs.srv import SetConfiguration

    reply = fresh.call(
        SetConfiguration,
        "controller/set_configuration",
        name=JOINTS,
        position=[float(v) for v in PAPER.reference_configuration],
    )
    assert reply.success, reply.message
    fresh.wait_status(lambda s: s.target_reached, "the robot away from the start")
    page.get_by_role("button", name="Load scenario").click()  # empty path, move to start
    fresh.wait_status(lambda s: not s.target_reached, "the robot back at the start")
    page.get_by_text("load scenario: scenario 'paper' loaded").first.wait_for()
    from ltsc_control.core.kinematics import RobotKinematics

    expected = RobotKinematics.from_variant(PAPER.robot_variant).compute(
        PAPER.initial_configuration
    )
    # within 5 mm: the simulated sensor's noise and drift move the tip slowly meanwhile
    wait_until(
        lambda: np.linalg.norm(fresh.tip() - expected.tip_position) < 0.005,
        10.0,
        "the tip at the scenario's initial pose",
    )
