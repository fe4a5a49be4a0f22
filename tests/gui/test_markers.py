"""Marker building from plain data (no ROS): obstacles, target colour, records, trail, text."""

from __future__ import annotations

import numpy as np
import pytest
from ltsc_control.core.rotations import rpy_to_rotation, wxyz_to_rotation
from ltsc_gui_bridge.markers import (
    OBSTACLE_COLLISION_RGBA,
    OBSTACLE_RGBA,
    TARGET_REACHED_RGBA,
    TARGET_RGBA,
    MarkerKind,
    Obstacle,
    SceneData,
    StatusView,
    TargetPose,
    TipTrail,
    build_markers,
    cone_mesh,
    mode_label,
    status_lines,
)

ALIVE = StatusView(controller_alive=True, mode=2, recorded_count=3, loop_rate_hz=999.6)


def _by_ns(markers):
    return {(m.ns, m.id): m for m in markers}


def _scene(**overrides):
    values = dict(
        obstacles=(Obstacle((0.5, 0.2, 0.7), 0.1), Obstacle((0.4, -0.3, 0.6), 0.05)),
        target=TargetPose(np.array([0.6, 0.0, 0.3]), rpy_to_rotation((np.pi, 0.0, 0.0))),
        status=ALIVE,
    )
    values.update(overrides)
    return SceneData(**values)


def test_obstacles_are_red_spheres_with_diameter_scale():
    markers = _by_ns(build_markers(_scene()))
    big, small = markers[("obstacles", 0)], markers[("obstacles", 1)]
    assert big.kind is MarkerKind.SPHERE and small.kind is MarkerKind.SPHERE
    assert big.position == (0.5, 0.2, 0.7)
    assert big.scale == pytest.approx((0.2, 0.2, 0.2))
    assert small.scale == pytest.approx((0.1, 0.1, 0.1))
    assert big.rgba == OBSTACLE_RGBA
    r, g, b, _ = big.rgba
    assert r > 0.8 and g < 0.2 and b < 0.2


def test_collision_highlights_the_obstacles():
    colliding = StatusView(controller_alive=True, in_collision=True)
    markers = _by_ns(build_markers(_scene(status=colliding)))
    assert markers[("obstacles", 0)].rgba == OBSTACLE_COLLISION_RGBA
    assert "COLLISION" in markers[("status", 0)].text


def test_target_cone_is_pink_then_green_when_reached():
    pink = _by_ns(build_markers(_scene()))[("target", 0)]
    green = _by_ns(
        build_markers(_scene(status=StatusView(controller_alive=True, target_reached=True)))
    )[("target", 0)]
    assert pink.kind is MarkerKind.TRIANGLE_LIST
    assert pink.rgba == TARGET_RGBA and green.rgba == TARGET_REACHED_RGBA
    assert pink.rgba[0] > 0.9 and pink.rgba[2] > 0.5  # pink: red and blue high
    assert green.rgba[1] > 0.7 and green.rgba[0] < 0.3
    assert len(pink.points) % 3 == 0 and len(pink.points) > 0
    # the pose is the target's: position and orientation (x, y, z, w) of a 180° roll
    assert pink.position == pytest.approx((0.6, 0.0, 0.3))
    assert np.abs(pink.orientation) == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-12)


def test_a_silent_controller_shows_no_reached_target_and_says_so():
    silent = StatusView(controller_alive=False, target_reached=True, in_collision=True)
    markers = _by_ns(build_markers(_scene(status=silent)))
    assert markers[("target", 0)].rgba == TARGET_RGBA
    assert markers[("obstacles", 0)].rgba == OBSTACLE_RGBA
    assert markers[("status", 0)].text == "controller: no status"


def test_cone_apex_at_origin_opening_back_along_minus_z_with_outward_normals():
    vertices, faces = cone_mesh(height=0.1, radius=0.02, segments=16)
    assert np.allclose(vertices[0], 0.0)
    assert vertices[:, 2].min() == pytest.approx(-0.1)
    assert np.max(np.hypot(vertices[:, 0], vertices[:, 1])) == pytest.approx(0.02)
    centroid = vertices.mean(axis=0)
    for a, b, c in faces:
        normal = np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a])
        face_center = (vertices[a] + vertices[b] + vertices[c]) / 3
        assert normal @ (face_center - centroid) > 0  # counter-clockwise seen from outside


def test_records_are_drawn_as_three_axes_each():
    R = wxyz_to_rotation((np.cos(0.3), 0.0, 0.0, np.sin(0.3)))
    records = ((np.array([0.1, 0.2, 0.3]), R), (np.array([0.5, 0.0, 0.4]), np.eye(3)))
    marker = _by_ns(build_markers(_scene(records=records), record_axes_length=0.05))[("records", 0)]
    assert marker.kind is MarkerKind.LINE_LIST
    assert len(marker.points) == 2 * 3 * 2 and len(marker.colors) == len(marker.points)
    start, end = np.array(marker.points[0]), np.array(marker.points[1])
    assert start == pytest.approx([0.1, 0.2, 0.3])
    assert end - start == pytest.approx(0.05 * R[:, 0])  # x axis of the record, red
    assert marker.colors[0][0] == 1.0 and marker.colors[0][1] == 0.0


def test_no_records_and_short_trail_give_no_such_markers():
    keys = set(_by_ns(build_markers(_scene(trail=np.array([[0.0, 0.0, 1.0]])))))
    assert ("records", 0) not in keys and ("trail", 0) not in keys
    assert {("obstacles", 0), ("obstacles", 1), ("target", 0), ("status", 0)} <= keys


def test_trail_is_a_line_strip_through_the_points():
    trail = np.array([[0.0, 0.0, 1.0], [0.0, 0.1, 1.0], [0.1, 0.1, 1.0]])
    marker = _by_ns(build_markers(_scene(trail=trail)))[("trail", 0)]
    assert marker.kind is MarkerKind.LINE_STRIP
    assert np.array(marker.points) == pytest.approx(trail)


def test_status_text_has_mode_buttons_records_and_limits():
    status = StatusView(
        controller_alive=True,
        mode=0,
        task_space=False,
        recorded_count=4,
        joint_limit=True,
        null_space_limit=True,
        input_stale=True,
        buttons_known=True,
        red_pressed=True,
        red_presses=2,
        green_presses=5,
        loop_rate_hz=1000.2,
    )
    text = "\n".join(status_lines(status))
    assert "mode: null space control" in text
    assert "red: pressed (2×)" in text and "green: released (5×)" in text
    assert "recorded poses: 4" in text
    assert "limit: joint, null-space" in text
    assert "handle input stale" in text
    assert "loop: 1000 Hz" in text
    quiet = "\n".join(status_lines(ALIVE))
    assert "limits: none active" in quiet and "learned task space control" in quiet
    assert "red: unknown" in quiet


@pytest.mark.parametrize(
    ("mode", "label"),
    [(0, "null space control"), (1, "naive task space control"), (2, "learned task space control")],
)
def test_mode_labels(mode, label):
    assert mode_label(mode) == label


def test_marker_order_and_ids_are_stable():
    first = [(m.ns, m.id) for m in build_markers(_scene())]
    second = [(m.ns, m.id) for m in build_markers(_scene())]
    assert first == second
    assert len(set(first)) == len(first)


def test_tip_trail_keeps_min_step_and_length():
    trail = TipTrail(length=3, min_step=0.01)
    assert trail.push([0.0, 0.0, 0.0])
    assert not trail.push([0.005, 0.0, 0.0])  # too close to the last point
    assert not trail.push([np.nan, 0.0, 0.0])
    for x in (0.02, 0.04, 0.06):
        assert trail.push([x, 0.0, 0.0])
    assert trail.points[:, 0] == pytest.approx([0.02, 0.04, 0.06])  # oldest dropped
    version = trail.version
    trail.clear()
    assert len(trail) == 0 and trail.points.shape == (0, 3) and trail.version > version
    with pytest.raises(ValueError, match="trail_length"):
        TipTrail(length=1, min_step=0.0)
    with pytest.raises(ValueError, match="trail_max_jump"):
        TipTrail(length=5, min_step=0.01, max_jump=0.01)


def test_a_jump_starts_the_trail_anew():
    trail = TipTrail(length=10, min_step=0.001, max_jump=0.05)
    for y in (0.0, 0.01, 0.02):
        trail.push([0.5, y, 0.3])
    trail.push([0.2, -0.3, 0.6])  # set_configuration: 0.55 m in one update
    assert trail.points == pytest.approx(np.array([[0.2, -0.3, 0.6]]))
    trail.push([0.2, -0.29, 0.6])
    assert len(trail) == 2
