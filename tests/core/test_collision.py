"""Arm capsules against obstacle spheres: geometry from the URDF, exact distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ltsc_control.core.collision import ArmCollisionModel, Obstacle, segment_sphere_distances
from ltsc_control.core.errors import ModelError, NonFiniteInputError, ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.robot_model import VARIANTS, build_urdf

Q_READY = np.radians([0.0, 30.0, 0.0, -90.0, 0.0, 60.0, 0.0])
# Consecutive joint origins along the chain: the axis of each link's collision cylinder.
CHAIN = [
    "iiwa_link_0",
    "iiwa_joint_1",
    "iiwa_joint_2",
    "iiwa_joint_3",
    "iiwa_joint_4",
    "iiwa_joint_5",
    "iiwa_joint_6",
    "iiwa_joint_7",
    "iiwa_link_ee",
    "endoscope_tip",
]


@pytest.fixture(scope="module")
def model() -> ArmCollisionModel:
    return ArmCollisionModel.from_variant()


def sampled_distance(a: np.ndarray, b: np.ndarray, r: float, c: np.ndarray, rc: float) -> float:
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    points = a + t * (b - a)
    return float(np.min(np.linalg.norm(points - c, axis=1))) - r - rc


def test_segment_sphere_distance_matches_dense_sampling() -> None:
    rng = np.random.default_rng(3)
    starts = rng.uniform(-1, 1, (12, 3))
    ends = starts + rng.uniform(-0.5, 0.5, (12, 3))
    ends[0] = starts[0]  # a point (zero-length capsule = sphere)
    radii = rng.uniform(0.0, 0.1, 12)
    centers = rng.uniform(-1, 1, (9, 3))
    centers[0] = starts[1] + 0.3 * (ends[1] - starts[1])  # center on a segment axis
    sphere_radii = rng.uniform(0.01, 0.2, 9)
    exact = segment_sphere_distances(starts, ends, radii, centers, sphere_radii)
    assert exact.shape == (12, 9)
    for i in range(12):
        for j in range(9):
            sampled = sampled_distance(starts[i], ends[i], radii[i], centers[j], sphere_radii[j])
            # sampling overestimates by at most half a step along the segment
            assert exact[i, j] <= sampled + 1e-12
            assert sampled - exact[i, j] < 1e-4
    assert exact[1, 0] == pytest.approx(-radii[1] - sphere_radii[0])


def test_capsules_come_from_the_urdf_collision_cylinders(model: ArmCollisionModel) -> None:
    spec = VARIANTS["iiwa14_r820"]
    names = model.capsule_names
    assert names == (
        "iiwa_link_0",
        *(f"iiwa_link_{i}" for i in range(1, 8)),
        "endoscope_shaft",
    )
    r = spec.link_radius
    np.testing.assert_allclose(
        model.radii, [r + 0.02, r, r, r, r, r, 0.8 * r, 0.8 * r, 0.005], atol=1e-12
    )


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_capsules_join_consecutive_joint_origins(variant: str) -> None:
    kinematics = RobotKinematics.from_variant(variant)
    model = ArmCollisionModel.from_kinematics(kinematics)
    rng = np.random.default_rng(5)
    for q in [Q_READY, np.zeros(7), *rng.uniform(kinematics.q_min, kinematics.q_max, (5, 7))]:
        points = kinematics.frame_positions(q, CHAIN)
        segments = model.segments(q)
        np.testing.assert_allclose(segments[:, 0], points[:-1], atol=1e-12)
        np.testing.assert_allclose(segments[:, 1], points[1:], atol=1e-12)


def test_distances_per_capsule_and_clearance(model: ArmCollisionModel) -> None:
    segments = model.segments(Q_READY)
    elbow = segments[4, 0]  # joint 4 origin: start of link 4
    obstacle = Obstacle(center=elbow + np.array([0.0, 0.3, 0.0]), radius=0.1)
    d = model.distances(Q_READY, [obstacle])
    assert d.shape == (9,)
    brute = [
        sampled_distance(a, b, r, obstacle.center, obstacle.radius)
        for (a, b), r in zip(segments, model.radii, strict=True)
    ]
    np.testing.assert_allclose(d, brute, atol=1e-4)
    assert model.clearance(Q_READY, [obstacle]) == pytest.approx(min(d))
    assert model.clearance(Q_READY, [obstacle]) == pytest.approx(0.3 - 0.075 - 0.1, abs=1e-9)
    assert not model.in_collision(Q_READY, [obstacle])
    # one FK pass reused
    np.testing.assert_array_equal(model.distances(segments, [obstacle]), d)


def test_in_collision_and_colliding_capsules(model: ArmCollisionModel) -> None:
    elbow = model.segments(Q_READY)[4, 0]
    inside = Obstacle(center=elbow, radius=0.05)
    assert model.in_collision(Q_READY, [inside])
    assert set(model.colliding_capsules(Q_READY, [inside])) == {"iiwa_link_3", "iiwa_link_4"}
    far = Obstacle(center=np.array([2.0, 2.0, 2.0]), radius=0.2)
    assert not model.in_collision(Q_READY, [far])
    assert model.in_collision(Q_READY, [far, inside])
    matrix = model.distance_matrix(Q_READY, [far, inside])
    assert matrix.shape == (9, 2)
    assert matrix[:, 0].min() > 0.0 > matrix[:, 1].min()


def test_no_obstacles_means_infinite_clearance(model: ArmCollisionModel) -> None:
    assert model.clearance(Q_READY, []) == math.inf
    assert not model.in_collision(Q_READY, [])
    assert np.all(np.isinf(model.distances(Q_READY, [])))


def test_endoscope_tip_is_checked(model: ArmCollisionModel) -> None:
    flange, tip = model.segments(Q_READY)[-1]
    axis = (tip - flange) / np.linalg.norm(tip - flange)
    # 12 mm beyond the tip: within the 5 mm shaft radius + 10 mm obstacle radius
    touching_tip = Obstacle(center=tip + 0.012 * axis, radius=0.01)
    assert model.colliding_capsules(Q_READY, [touching_tip]) == ("endoscope_shaft",)
    assert model.clearance(Q_READY, [touching_tip]) == pytest.approx(0.012 - 0.015)


def test_obstacle_validation() -> None:
    with pytest.raises(ParameterError, match="radius"):
        Obstacle(center=np.zeros(3), radius=0.0)
    with pytest.raises(ParameterError, match="radius"):
        Obstacle(center=np.zeros(3), radius=float("inf"))
    with pytest.raises(NonFiniteInputError, match="center"):
        Obstacle(center=np.array([0.0, np.nan, 0.0]), radius=0.1)
    with pytest.raises(ParameterError, match="center"):
        Obstacle(center=np.zeros(2), radius=0.1)
    with pytest.raises(ParameterError, match="unknown field 'colour'"):
        Obstacle.from_mapping({"center": [0, 0, 0], "radius": 0.1, "colour": "red"})
    with pytest.raises(ParameterError, match="needs both"):
        Obstacle.from_mapping({"center": [0, 0, 0]})
    o = Obstacle.from_mapping({"center": [0.1, 0.2, 0.3], "radius": 0.05})
    assert Obstacle.from_mapping(o.to_mapping()) == o


def test_configuration_validation(model: ArmCollisionModel) -> None:
    with pytest.raises(ParameterError, match="7 joint values"):
        model.segments(np.zeros(6))
    with pytest.raises(NonFiniteInputError):
        model.clearance(np.full(7, np.nan), [])
    with pytest.raises(ParameterError, match="segments"):
        model.distances(np.zeros((3, 3)), [])


def test_unsupported_geometry_is_an_error() -> None:
    urdf = build_urdf().replace(
        '<geometry><cylinder radius="0.005" length="0.3"/></geometry>\n    </collision>',
        '<geometry><box size="0.01 0.01 0.3"/></geometry>\n    </collision>',
    )
    assert "<box" in urdf
    with pytest.raises(ModelError, match="Box"):
        ArmCollisionModel.from_urdf(urdf)


def test_excluded_links_are_left_out() -> None:
    model = ArmCollisionModel.from_urdf(build_urdf(), exclude_links=["iiwa_link_0"])
    assert "iiwa_link_0" not in model.capsule_names and len(model.capsules) == 8
