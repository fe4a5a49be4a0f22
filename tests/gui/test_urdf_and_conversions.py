"""URDF visuals for the browser scene, MarkerSpec → MarkerArray, status messages → StatusView."""

from __future__ import annotations

import numpy as np
import pytest
from ltsc_control.core.robot_model import VARIANTS, build_urdf
from ltsc_gui_bridge.marker_conversions import marker_array_from_specs, status_view_from_messages
from ltsc_gui_bridge.markers import Obstacle, SceneData, StatusView, TargetPose, build_markers
from ltsc_gui_bridge.urdf_visuals import UrdfVisualError, parse_link_visuals
from visualization_msgs.msg import Marker

from ltsc_msgs.msg import ButtonState, ControllerStatus


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_link_of_the_iiwa_has_a_primitive_with_its_material(variant):
    visuals = parse_link_visuals(build_urdf(variant, endoscope_length=0.25))
    links = [v.link for v in visuals]
    assert links[:8] == ["iiwa_link_0"] + [f"iiwa_link_{i}" for i in range(1, 8)]
    assert "endoscope_shaft" in links
    shaft = next(v for v in visuals if v.link == "endoscope_shaft")
    assert shaft.kind == "cylinder" and shaft.size[1] == pytest.approx(0.25)
    assert shaft.position == pytest.approx((0.0, 0.0, 0.125))
    orange = {v.link for v in visuals if v.rgba == (1.0, 0.45, 0.0, 1.0)}
    assert orange == {"iiwa_link_2", "iiwa_link_4", "iiwa_link_6"}


def test_visual_origin_rpy_and_inline_colour():
    urdf = """<robot name="r"><link name="a"><visual>
      <origin xyz="1 2 3" rpy="0 0 1.5707963267948966"/>
      <geometry><box size="0.1 0.2 0.3"/></geometry>
      <material name="m"><color rgba="0 0 1 0.5"/></material></visual>
      <visual><geometry><sphere radius="0.04"/></geometry></visual></link></robot>"""
    box, sphere = parse_link_visuals(urdf)
    assert box.kind == "box" and box.size == (0.1, 0.2, 0.3) and box.position == (1, 2, 3)
    assert box.wxyz == pytest.approx((np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)))
    assert box.rgba == (0.0, 0.0, 1.0, 0.5)
    assert sphere.kind == "sphere" and sphere.size == (0.04,) and sphere.wxyz == (1, 0, 0, 0)


@pytest.mark.parametrize(
    ("urdf", "match"),
    [
        ("not xml <", "not valid XML"),
        ("<sdf/>", "not <robot>"),
        (
            '<robot name="r"><link name="a"><visual><geometry><mesh filename="x.stl"/>'
            "</geometry></visual></link></robot>",
            "link 'a'.*mesh",
        ),
        (
            '<robot name="r"><link name="b"><visual><geometry><cylinder radius="x" length="1"/>'
            "</geometry></visual></link></robot>",
            "link 'b' cylinder radius",
        ),
    ],
)
def test_undrawable_urdf_is_refused_clearly(urdf, match):
    with pytest.raises(UrdfVisualError, match=match):
        parse_link_visuals(urdf)


def test_marker_array_starts_with_deleteall_and_carries_every_spec():
    from builtin_interfaces.msg import Time

    scene = SceneData(
        obstacles=(Obstacle((0.1, 0.2, 0.3), 0.05),),
        target=TargetPose(np.zeros(3), np.eye(3)),
        records=((np.ones(3), np.eye(3)),),
        trail=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]),
        status=StatusView(controller_alive=True),
    )
    specs = build_markers(scene)
    array = marker_array_from_specs(specs, frame_id="iiwa_link_0", stamp=Time(sec=3, nanosec=5))
    assert array.markers[0].action == Marker.DELETEALL
    markers = array.markers[1:]
    assert len(markers) == len(specs)
    by_ns = {m.ns: m for m in markers}
    assert by_ns["obstacles"].type == Marker.SPHERE
    assert by_ns["obstacles"].pose.position.z == pytest.approx(0.3)
    assert by_ns["obstacles"].scale.x == pytest.approx(0.1)
    assert by_ns["target"].type == Marker.TRIANGLE_LIST and len(by_ns["target"].points) > 0
    assert by_ns["records"].type == Marker.LINE_LIST
    assert len(by_ns["records"].colors) == len(by_ns["records"].points) == 6
    assert by_ns["trail"].type == Marker.LINE_STRIP
    assert by_ns["status"].type == Marker.TEXT_VIEW_FACING and "mode:" in by_ns["status"].text
    assert all(m.header.frame_id == "iiwa_link_0" and m.header.stamp.sec == 3 for m in markers)
    assert all(m.action == Marker.ADD for m in markers)


def test_status_view_from_messages():
    status = ControllerStatus(mode=0, recorded_count=2, joint_limit=True, loop_rate_hz=998.0)
    buttons = ButtonState(red_pressed=True, red_presses=4, green_presses=1)
    view = status_view_from_messages(status, buttons, controller_alive=True)
    assert view.controller_alive and view.mode == 0 and view.recorded_count == 2
    assert view.active_limits == ["joint"] and view.loop_rate_hz == 998.0
    assert view.buttons_known and view.red_pressed and view.red_presses == 4
    silent = status_view_from_messages(status, None, controller_alive=False)
    assert not silent.controller_alive and not silent.buttons_known
    assert silent.recorded_count == 0


def test_marker_array_builder_reuses_unchanged_markers_with_a_fresh_stamp():
    from builtin_interfaces.msg import Time
    from ltsc_gui_bridge.marker_conversions import MarkerArrayBuilder

    scene = SceneData(
        obstacles=(Obstacle((0.1, 0.2, 0.3), 0.05),),
        target=TargetPose(np.zeros(3), np.eye(3)),
        status=StatusView(controller_alive=True),
    )
    builder = MarkerArrayBuilder("iiwa_link_0")
    first = builder.build(build_markers(scene), Time(sec=1))
    reached = SceneData(
        obstacles=scene.obstacles,
        target=scene.target,
        status=StatusView(controller_alive=True, target_reached=True),
    )
    second = builder.build(build_markers(reached), Time(sec=2))
    by_ns_1 = {m.ns: m for m in first.markers[1:]}
    by_ns_2 = {m.ns: m for m in second.markers[1:]}
    assert by_ns_2["obstacles"] is by_ns_1["obstacles"]  # unchanged: the same message
    assert by_ns_2["obstacles"].header.stamp.sec == 2
    assert by_ns_2["target"] is not by_ns_1["target"]  # colour changed: rebuilt
    assert by_ns_2["target"].color.g > 0.7
    assert second.markers[0].action == Marker.DELETEALL and second.markers[0].header.stamp.sec == 2
    expected = marker_array_from_specs(
        build_markers(reached), frame_id="iiwa_link_0", stamp=Time(sec=2)
    )
    assert second == expected


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_joint_tree_poses_equal_the_controllers_kinematics(variant):
    from ltsc_control.core.kinematics import RobotKinematics
    from ltsc_gui_bridge.urdf_visuals import link_paths, parse_joints, root_link

    urdf = build_urdf(variant)
    joints = parse_joints(urdf)
    root = root_link(joints)
    assert root == "iiwa_link_0"
    paths = link_paths(joints, root)
    assert paths["endoscope_tip"].startswith("/robot/iiwa_link_0/iiwa_link_1/")
    kinematics = RobotKinematics.from_urdf(urdf)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(kinematics.q_min, kinematics.q_max)
        angles = dict(zip(kinematics.joint_names, q, strict=True))
        poses = {root: (np.zeros(3), np.eye(3))}
        for joint in joints:  # document order is parent before child here
            p_parent, R_parent = poses[joint.parent]
            R_local = joint.child_rotation(angles.get(joint.name, 0.0))
            poses[joint.child] = (
                p_parent + R_parent @ np.array(joint.position),
                R_parent @ R_local,
            )
        expected = kinematics.frame_placements(q)
        for link, (p, R) in poses.items():
            assert p == pytest.approx(expected[link][0], abs=1e-9), link
            assert pytest.approx(expected[link][1], abs=1e-9) == R, link


def test_joint_parsing_refuses_what_it_cannot_draw():
    from ltsc_gui_bridge.urdf_visuals import link_paths, parse_joints

    prismatic = (
        '<robot name="r"><joint name="s" type="prismatic"><parent link="a"/>'
        '<child link="b"/></joint></robot>'
    )
    with pytest.raises(UrdfVisualError, match=r"joint 's'.*prismatic"):
        parse_joints(prismatic)
    two_parents = (
        '<robot name="r"><joint name="j1" type="fixed"><parent link="a"/><child link="c"/>'
        '</joint><joint name="j2" type="fixed"><parent link="a"/><child link="c"/></joint></robot>'
    )
    with pytest.raises(UrdfVisualError, match="two parents"):
        link_paths(parse_joints(two_parents), "a")
