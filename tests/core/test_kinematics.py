"""Kinematics: forward kinematics against the datasheet, Jacobians against finite differences."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from ltsc_control.core.errors import ModelError, NonFiniteInputError
from ltsc_control.core.kinematics import KinematicState, RobotKinematics
from ltsc_control.core.robot_model import FLANGE_FRAME, JOINT_NAMES, VARIANTS, build_urdf

FD_STEP = 1e-6  # rad, central differences: truncation ~1e-12, rounding ~1e-10


@pytest.fixture(scope="module")
def kin() -> RobotKinematics:
    return RobotKinematics.from_variant("iiwa14_r820")


def random_configurations(kin: RobotKinematics, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(kin.q_min, kin.q_max, size=(count, kin.nq))


def fd_tip_jacobian(kin: RobotKinematics, q: np.ndarray) -> np.ndarray:
    """Central differences of the tip position and of log3 of the relative tip rotation."""
    J = np.zeros((6, kin.nq))
    for i in range(kin.nq):
        dq = np.zeros(kin.nq)
        dq[i] = FD_STEP
        plus, minus = kin.compute(q + dq), kin.compute(q - dq)
        J[:3, i] = (plus.tip_position - minus.tip_position) / (2 * FD_STEP)
        # ω in base axes: R(q+h) = exp(ω̂ 2h) R(q−h)
        J[3:, i] = pin.log3(plus.tip_rotation @ minus.tip_rotation.T) / (2 * FD_STEP)
    return J


@pytest.mark.parametrize(
    ("variant", "flange_z"),
    [("iiwa14_r820", 0.36 + 0.42 + 0.40 + 0.126), ("iiwa7_r800", 0.34 + 0.40 + 0.40 + 0.126)],
)
def test_zero_configuration_matches_the_datasheet(variant: str, flange_z: float) -> None:
    kin = RobotKinematics.from_variant(variant, endoscope_length=0.3)
    state = kin.compute(np.zeros(7))
    flange = kin.frame_positions(np.zeros(7), [FLANGE_FRAME])[0]
    np.testing.assert_allclose(flange, [0.0, 0.0, flange_z], atol=1e-12)
    np.testing.assert_allclose(state.tip_position, [0.0, 0.0, flange_z + 0.3], atol=1e-12)
    np.testing.assert_allclose(state.tip_rotation, np.eye(3), atol=1e-12)
    # Elbow = origin of joint 4: base→J2 plus J2→J4 offsets.
    elbow_z = {"iiwa14_r820": 0.36 + 0.42, "iiwa7_r800": 0.34 + 0.40}[variant]
    np.testing.assert_allclose(state.elbow_position, [0.0, 0.0, elbow_z], atol=1e-12)


def test_endoscope_length_moves_the_tip_along_the_flange_axis() -> None:
    kin = RobotKinematics.from_variant("iiwa14_r820", endoscope_length=0.2)
    q = np.radians([20, 35, -10, -80, 15, 40, 30])
    state = kin.compute(q)
    flange = kin.frame_placements(q)[FLANGE_FRAME]
    np.testing.assert_allclose(state.tip_position, flange[0] + 0.2 * flange[1][:, 2], atol=1e-12)
    np.testing.assert_allclose(state.tip_rotation, flange[1], atol=1e-12)


def test_limits_are_read_from_the_urdf(kin: RobotKinematics) -> None:
    spec = VARIANTS["iiwa14_r820"]
    limits = np.radians([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])
    assert kin.joint_names == JOINT_NAMES
    assert kin.nq == 7
    np.testing.assert_allclose(kin.q_min, -limits, rtol=1e-15)
    np.testing.assert_allclose(kin.q_max, limits, rtol=1e-15)
    np.testing.assert_allclose(kin.q_range, 2 * limits, rtol=1e-15)
    np.testing.assert_allclose(kin.v_max, np.radians(spec.velocity_limits_deg_s), rtol=1e-15)
    iiwa7 = RobotKinematics.from_variant("iiwa7_r800")
    np.testing.assert_allclose(
        iiwa7.v_max, np.radians(VARIANTS["iiwa7_r800"].velocity_limits_deg_s), rtol=1e-15
    )
    with pytest.raises(ValueError, match="read-only"):
        kin.q_max[0] = 0.0


def test_tip_jacobian_matches_finite_differences(kin: RobotKinematics) -> None:
    for q in random_configurations(kin, 50, seed=1):
        J = kin.compute(q).jacobian
        assert J.shape == (6, 7)
        np.testing.assert_allclose(J, fd_tip_jacobian(kin, q), rtol=0, atol=2e-8)


def test_elbow_jacobian_matches_finite_differences(kin: RobotKinematics) -> None:
    for q in random_configurations(kin, 50, seed=2):
        state = kin.compute(q)
        assert state.elbow_jacobian.shape == (3, 7)
        fd = np.zeros((3, 7))
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = FD_STEP
            fd[:, i] = (kin.compute(q + dq).elbow_position - kin.compute(q - dq).elbow_position) / (
                2 * FD_STEP
            )
        np.testing.assert_allclose(state.elbow_jacobian, fd, rtol=0, atol=2e-8)
        # Joints 4..7 do not move their own origin or anything before it.
        np.testing.assert_allclose(state.elbow_jacobian[:, 3:], 0.0, atol=1e-15)
        elbow = kin.frame_positions(q, ["iiwa_joint_4"])[0]
        np.testing.assert_allclose(state.elbow_position, elbow, atol=1e-15)


def test_compute_does_not_depend_on_history(kin: RobotKinematics) -> None:
    q1, q2 = random_configurations(kin, 2, seed=3)
    first = kin.compute(q1)
    kin.compute(q2)
    kin.frame_placements(q2)
    again = kin.compute(q1)
    for name in ("tip_position", "tip_rotation", "jacobian", "elbow_position", "elbow_jacobian"):
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name))


def test_state_is_frozen_and_only_built_by_compute(kin: RobotKinematics) -> None:
    q = np.radians([0, 30, 0, -60, 0, 60, 0])
    state = kin.compute(q)
    q[1] = 1.0  # the caller's array is copied
    assert state.q[1] == pytest.approx(math.radians(30))
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.q = q  # type: ignore[misc]
    for name in ("q", "tip_position", "tip_rotation", "jacobian", "elbow_position"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(state, name)[0] = 0.0
    with pytest.raises(TypeError, match="compute"):
        KinematicState(
            q=state.q,
            tip_position=state.tip_position,
            tip_rotation=state.tip_rotation,
            jacobian=state.jacobian,
            elbow_position=state.elbow_position,
            elbow_jacobian=state.elbow_jacobian,
        )


@pytest.mark.parametrize("bad", [[0.0] * 6, [[0.0] * 7], [0.0] * 8])
def test_compute_rejects_a_wrong_shape(kin: RobotKinematics, bad: list[object]) -> None:
    with pytest.raises(ValueError, match="shape"):
        kin.compute(bad)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_compute_rejects_non_finite_configurations(kin: RobotKinematics, value: float) -> None:
    q = np.zeros(7)
    q[3] = value
    with pytest.raises(NonFiniteInputError):
        kin.compute(q)


def test_frame_queries(kin: RobotKinematics) -> None:
    q = random_configurations(kin, 1, seed=4)[0]
    state = kin.compute(q)
    placements = kin.frame_placements(q)
    assert {"iiwa_link_0", "iiwa_link_7", FLANGE_FRAME, "endoscope_tip"} <= set(placements)
    np.testing.assert_allclose(placements["endoscope_tip"][0], state.tip_position, atol=1e-15)
    np.testing.assert_allclose(placements["endoscope_tip"][1], state.tip_rotation, atol=1e-15)
    positions = kin.frame_positions(q, ["iiwa_link_0", "endoscope_tip"])
    assert positions.shape == (2, 3)
    np.testing.assert_allclose(positions[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(positions[1], state.tip_position, atol=1e-15)
    with pytest.raises(ModelError, match="no frame named 'nope'"):
        kin.frame_positions(q, ["nope"])


def test_bad_models_raise_model_error() -> None:
    with pytest.raises(ModelError, match="urdf"):
        RobotKinematics.from_urdf("<robot name='x'><link")
    urdf = build_urdf("iiwa14_r820")
    with pytest.raises(ModelError, match="tip_frame"):
        RobotKinematics.from_urdf(urdf, tip_frame="missing_tip")
    with pytest.raises(ModelError, match="elbow_joint"):
        RobotKinematics.from_urdf(urdf, elbow_joint="iiwa_joint_9")
    with pytest.raises(ModelError, match="robot_variant"):
        RobotKinematics.from_variant("iiwa99")


def test_other_tip_frame(kin: RobotKinematics) -> None:
    flange = RobotKinematics.from_urdf(kin.urdf, tip_frame=FLANGE_FRAME)
    q = random_configurations(kin, 1, seed=5)[0]
    expected = kin.frame_positions(q, [FLANGE_FRAME])[0]
    np.testing.assert_allclose(flange.compute(q).tip_position, expected, atol=1e-15)
