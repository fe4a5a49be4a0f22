"""Limits: joint position band, joint velocity, null-space stop, workspace box and sphere."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.limits import (
    JointLimits,
    LimitParams,
    clamp_joint_positions,
    inside_workspace,
    limit_joint_velocity,
    limit_workspace_velocity,
    manipulability,
    null_space_limit_scale,
)
from ltsc_control.core.params import from_mapping

TS = 0.001


@pytest.fixture(scope="module")
def kin() -> RobotKinematics:
    return RobotKinematics.from_variant("iiwa14_r820")


@pytest.fixture(scope="module")
def limits(kin: RobotKinematics) -> JointLimits:
    return JointLimits.from_model(kin.q_min, kin.q_max, kin.v_max, LimitParams())


def test_defaults_and_band(kin: RobotKinematics, limits: JointLimits) -> None:
    params = LimitParams()
    assert params.joint_limit_margin_deg == 2.0
    assert params.joint_limit_margin == pytest.approx(math.radians(2.0))
    np.testing.assert_allclose(limits.lower, kin.q_min + math.radians(2.0), rtol=1e-15)
    np.testing.assert_allclose(limits.upper, kin.q_max - math.radians(2.0), rtol=1e-15)
    np.testing.assert_array_equal(limits.hard_lower, kin.q_min)
    np.testing.assert_array_equal(limits.velocity, kin.v_max)
    half = JointLimits.from_model(
        kin.q_min, kin.q_max, kin.v_max, LimitParams(velocity_limit_fraction=0.5)
    )
    np.testing.assert_allclose(half.velocity, 0.5 * kin.v_max)
    assert limits.in_band(np.zeros(7))
    assert not limits.in_band(kin.q_max)


@pytest.mark.parametrize(
    ("values", "name"),
    [
        ({"joint_limit_margin_deg": -1.0}, "joint_limit_margin_deg"),
        ({"joint_limit_margin_deg": 45.0}, "joint_limit_margin_deg"),
        ({"velocity_limit_fraction": 0.0}, "velocity_limit_fraction"),
        ({"velocity_limit_fraction": 1.5}, "velocity_limit_fraction"),
        ({"velocity_limit_mode": "clip"}, "velocity_limit_mode"),
        ({"workspace_box_enabled": 1}, "workspace_box_enabled"),
        ({"workspace_box_min": [0.0, 0.0]}, "workspace_box_min"),
        ({"workspace_box_min": [0.0, 0.0, 2.0]}, "workspace_box_max"),
        ({"workspace_sphere_radius": 0.0}, "workspace_sphere_radius"),
        ({"workspace_sphere_center": [0.0, math.inf, 0.0]}, "workspace_sphere_center"),
    ],
)
def test_bad_parameters_raise_naming_the_parameter(values: dict[str, object], name: str) -> None:
    with pytest.raises(ParameterError, match=rf"^{name}"):
        from_mapping(LimitParams, values)
    with pytest.raises(ParameterError, match=rf"^{name}"):
        LimitParams(**values)  # type: ignore[arg-type]


def test_margin_that_leaves_no_range_is_rejected(kin: RobotKinematics) -> None:
    with pytest.raises(ParameterError, match="joint_limit_margin_deg"):
        JointLimits.from_model(kin.q_min, kin.q_min + math.radians(3.0), kin.v_max, LimitParams())


# ----------------------------------------------------------------------------- velocity


def test_uniform_velocity_limit_keeps_direction(limits: JointLimits) -> None:
    qdot = np.array([0.0, 0.0, 0.0, 2.0 * limits.velocity[3], 0.1, 0.0, -0.2])
    original = qdot.copy()
    assert limit_joint_velocity(qdot, limits)
    np.testing.assert_allclose(qdot, original / 2.0, rtol=1e-15)
    assert np.max(np.abs(qdot) / limits.velocity) == pytest.approx(1.0, rel=1e-15)
    small = original / 10.0
    assert not limit_joint_velocity(small, limits)
    np.testing.assert_array_equal(small, original / 10.0)


def test_per_joint_velocity_limit_clips(kin: RobotKinematics) -> None:
    limits = JointLimits.from_model(
        kin.q_min, kin.q_max, kin.v_max, LimitParams(velocity_limit_mode="per_joint")
    )
    qdot = np.array([0.0, 0.0, 0.0, -2.0 * limits.velocity[3], 0.1, 0.0, -0.2])
    assert limit_joint_velocity(qdot, limits)
    np.testing.assert_allclose(qdot, [0.0, 0.0, 0.0, -limits.velocity[3], 0.1, 0.0, -0.2])


# ----------------------------------------------------------------------------- position


def test_position_clamp_to_the_band(limits: JointLimits) -> None:
    q = np.zeros(7)
    q_cmd = np.zeros(7)
    assert not clamp_joint_positions(q, q_cmd, limits)
    q_cmd = limits.upper + 0.01
    q_cmd[0] = 0.0
    assert clamp_joint_positions(q, q_cmd, limits)
    np.testing.assert_array_equal(q_cmd[1:], limits.upper[1:])
    assert q_cmd[0] == 0.0
    q_cmd = limits.lower - 1.0
    assert clamp_joint_positions(q, q_cmd, limits)
    np.testing.assert_array_equal(q_cmd, limits.lower)


def test_joint_inside_the_margin_is_not_pulled_back_nor_pushed_out(limits: JointLimits) -> None:
    q = np.zeros(7)
    q[2] = limits.upper[2] + 0.01  # between the band and the URDF limit
    q_cmd = q.copy()
    assert not clamp_joint_positions(q, q_cmd, limits)  # staying there is allowed
    assert q_cmd[2] == q[2]
    q_cmd[2] = q[2] + 0.001  # further out: stopped where it is
    assert clamp_joint_positions(q, q_cmd, limits)
    assert q_cmd[2] == q[2]
    q_cmd[2] = q[2] - 0.001  # back in: allowed
    assert not clamp_joint_positions(q, q_cmd, limits)
    q[2] = limits.hard_upper[2] + 0.5  # even a bad estimate never yields a command outside
    q_cmd = q.copy()
    assert clamp_joint_positions(q, q_cmd, limits)
    assert q_cmd[2] == limits.hard_upper[2]


# ----------------------------------------------------------------------------- null space


def test_null_space_limit_scale(limits: JointLimits) -> None:
    q = np.zeros(7)
    qdot = np.full(7, 0.1)
    assert null_space_limit_scale(q, qdot, TS, limits) == 1.0
    q[4] = limits.upper[4] - 0.25 * TS * qdot[4]  # a quarter step from the band
    alpha = null_space_limit_scale(q, qdot, TS, limits)
    assert alpha == pytest.approx(0.25, rel=1e-9)
    assert limits.in_band(q + alpha * TS * qdot)
    q[4] = limits.upper[4]  # at the band, moving out: the reshaping stops
    assert null_space_limit_scale(q, qdot, TS, limits) == 0.0
    assert null_space_limit_scale(q, -qdot, TS, limits) == 1.0  # moving in: free
    q[4] = limits.upper[4] + 0.01  # outside the band, moving in: free; out: stopped
    assert null_space_limit_scale(q, -qdot, TS, limits) == 1.0
    assert null_space_limit_scale(q, qdot, TS, limits) == 0.0
    assert null_space_limit_scale(q, np.zeros(7), TS, limits) == 1.0


# ----------------------------------------------------------------------------- workspace


def box(**changes: object) -> LimitParams:
    values: dict[str, object] = {
        "workspace_box_min": [-0.5, -0.5, 0.1],
        "workspace_box_max": [0.5, 0.5, 1.0],
    }
    values.update(changes)
    return from_mapping(LimitParams, values)


def test_box_removes_only_the_outward_component_at_the_boundary() -> None:
    params = box()
    inside = np.array([0.0, 0.0, 0.5])
    v = np.array([0.03, -0.02, 0.01])
    assert not limit_workspace_velocity(inside, v, TS, params)
    np.testing.assert_array_equal(v, [0.03, -0.02, 0.01])
    at_wall = np.array([0.5, 0.0, 0.5])
    v = np.array([0.03, -0.02, 0.01])
    assert limit_workspace_velocity(at_wall, v, TS, params)
    np.testing.assert_array_equal(v, [0.0, -0.02, 0.01])  # sliding along the wall is kept
    v = np.array([-0.03, 0.0, 0.0])
    assert not limit_workspace_velocity(at_wall, v, TS, params)  # moving back in is free
    near = np.array([0.0, 0.0, 0.1 + 1e-5])
    v = np.array([0.0, 0.0, -0.03])
    assert limit_workspace_velocity(near, v, TS, params)
    assert near[2] + TS * v[2] == pytest.approx(0.1, abs=1e-15)  # reaches the floor exactly
    outside = np.array([0.0, 0.7, 0.5])
    v = np.array([0.0, 0.01, 0.0])
    assert limit_workspace_velocity(outside, v, TS, params)
    np.testing.assert_array_equal(v, 0.0)
    v = np.array([0.0, -0.01, 0.0])
    assert not limit_workspace_velocity(outside, v, TS, params)
    v = np.zeros(3)  # well outside and not pushed: no motion is invented
    assert not limit_workspace_velocity(outside, v, TS, params)
    overshoot = np.array([0.5 + 5e-7, 0.0, 0.5])  # tracking overshoot: pulled back
    v = np.zeros(3)
    assert limit_workspace_velocity(overshoot, v, TS, params)
    assert overshoot[0] + TS * v[0] == pytest.approx(0.5, abs=1e-15)


def test_sphere_removes_the_radial_component() -> None:
    params = box(
        workspace_box_enabled=False,
        workspace_sphere_enabled=True,
        workspace_sphere_center=[0.0, 0.0, 0.5],
        workspace_sphere_radius=0.4,
    )
    on_sphere = np.array([0.4, 0.0, 0.5])
    v = np.array([0.02, 0.01, -0.01])
    assert limit_workspace_velocity(on_sphere, v, TS, params)
    np.testing.assert_array_equal(v[1:], [0.01, -0.01])  # tangential motion kept
    assert -1e-6 < v[0] < 0.0  # tiny inward part: the tip lands on the sphere, no creep
    assert np.linalg.norm(on_sphere + TS * v - [0.0, 0.0, 0.5]) == pytest.approx(0.4, abs=1e-15)
    v = np.array([-0.02, 0.01, 0.0])
    assert not limit_workspace_velocity(on_sphere, v, TS, params)
    assert not limit_workspace_velocity(np.array([0.0, 0.1, 0.5]), v, TS, params)


def test_pushing_into_the_workspace_boundary_for_long_keeps_the_tip_inside() -> None:
    params = box(
        workspace_sphere_enabled=True,
        workspace_sphere_radius=0.6,
        workspace_sphere_center=[0.0, 0.0, 0.5],
    )
    p = np.array([0.0, 0.0, 0.5])
    rng = np.random.default_rng(0)
    push = np.array([0.03, 0.02, -0.01])
    flags = 0
    for _ in range(20000):
        v = push + rng.normal(size=3) * 0.005
        flags += limit_workspace_velocity(p, v, TS, params)
        p = p + TS * v
        assert inside_workspace(p, params, tolerance=1e-9)
    assert flags > 1000
    assert not inside_workspace(p + np.array([0.0, 0.0, -1.0]), params)


def test_manipulability_is_zero_at_a_singularity(kin: RobotKinematics) -> None:
    stretched = kin.compute(np.zeros(7)).jacobian  # fully stretched arm: singular
    assert manipulability(stretched) == pytest.approx(0.0, abs=1e-12)
    bent = kin.compute(np.radians([10, 40, 0, -70, 10, 50, 0])).jacobian
    expected = math.sqrt(np.linalg.det(bent @ bent.T))
    assert manipulability(bent) == pytest.approx(expected, rel=1e-12)
    assert expected > 1e-3
