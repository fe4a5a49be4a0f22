"""The control laws against independent numpy calculations (Eq. 2–5 and the null-space law).

``law_reference`` (tests/core) writes every law out with an explicit inverse and an explicit
N; ``ltsc_control.core.laws`` is what the controller runs (compiled where measured)."""

from __future__ import annotations

import math

import law_reference as ref
import numpy as np
import pinocchio as pin
import pytest
from ltsc_control.core import laws
from ltsc_control.core.controller import ControllerParams
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.kinematics import RobotKinematics

LAMBDA = 0.001  # Eq. (2) default damping
LAMBDA_N = 1e-6  # null_space_damping default
TS = 0.001  # s
W1, W2 = 0.07, 0.06  # m
QDOT_MAX = math.radians(30.0)  # rad/s
N_CONFIGS = 200


@pytest.fixture(scope="module")
def kin() -> RobotKinematics:
    return RobotKinematics.from_variant("iiwa14_r820")


@pytest.fixture(scope="module")
def configurations(kin: RobotKinematics) -> np.ndarray:
    rng = np.random.default_rng(20240601)
    return rng.uniform(kin.q_min, kin.q_max, size=(N_CONFIGS, kin.nq))


def random_twist(rng: np.random.Generator) -> np.ndarray:
    """A twist with random directions and magnitudes up to the saturation limits."""
    v, w = rng.normal(size=3), rng.normal(size=3)
    v *= rng.uniform(0.0, 0.035) / np.linalg.norm(v)
    w *= rng.uniform(0.0, 0.026) / np.linalg.norm(w)
    return np.concatenate((v, w))


def fd_jacobian(kin: RobotKinematics, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Tip Jacobian from pinocchio positions/rotations only (central differences)."""
    J = np.zeros((6, 7))
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        plus, minus = kin.compute(q + dq), kin.compute(q - dq)
        J[:3, i] = (plus.tip_position - minus.tip_position) / (2 * h)
        J[3:, i] = pin.log3(plus.tip_rotation @ minus.tip_rotation.T) / (2 * h)
    return J


def velocity(
    J: np.ndarray,
    twist: np.ndarray,
    z: np.ndarray | None = None,
    *,
    damping: float = LAMBDA,
    null_space_damping: float = LAMBDA_N,
) -> np.ndarray:
    """laws.joint_velocity with the controller's defaults."""
    return laws.joint_velocity(
        J, twist, z, damping=damping, null_space_damping=null_space_damping, qdot_max=QDOT_MAX
    )


def learned_law(kin: RobotKinematics, *, w1: float = W1, gradient: str = "normalised"):
    return laws.LearnedLaw(q_range=kin.q_range, w1=w1, w2=W2, qdot_max=QDOT_MAX, gradient=gradient)


# ----------------------------------------------------------------------------- Eq. (2)


def test_damped_pseudo_inverse_equals_the_explicit_formula(configurations: np.ndarray) -> None:
    rng = np.random.default_rng(1)
    for _ in range(100):
        J = rng.normal(size=(6, 7))
        np.testing.assert_allclose(
            laws.damped_pseudo_inverse(J, LAMBDA), ref.damped_inverse(J, LAMBDA), atol=1e-9
        )
    J = rng.normal(size=(3, 7))  # any m × n
    np.testing.assert_allclose(
        laws.damped_pseudo_inverse(J, 0.1), ref.damped_inverse(J, 0.1), atol=1e-12
    )


def test_damped_pseudo_inverse_tends_to_moore_penrose_and_stays_bounded() -> None:
    rng = np.random.default_rng(2)
    J = rng.normal(size=(6, 7))
    np.testing.assert_allclose(laws.damped_pseudo_inverse(J, 1e-7), np.linalg.pinv(J), atol=1e-9)
    # Rank-deficient J: every singular value σ ↦ σ/(σ²+λ²) ≤ 1/(2λ), never infinite.
    U, _, Vt = np.linalg.svd(rng.normal(size=(6, 7)))
    sigma = np.array([1.0, 0.5, 0.1, LAMBDA, 1e-9, 0.0])
    J = U @ np.diag(sigma) @ Vt[:6]
    gains = np.linalg.svd(laws.damped_pseudo_inverse(J, LAMBDA), compute_uv=False)
    np.testing.assert_allclose(np.sort(gains), np.sort(sigma / (sigma**2 + LAMBDA**2)), atol=1e-6)
    assert gains.max() <= 1.0 / (2 * LAMBDA) * (1 + 1e-9)


def test_naive_law_eq2_against_independent_numpy(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """q_cmd = q̂ + Ts Jᵀ(JJᵀ+λ²I)⁻¹ ẋ: Jacobian by finite differences, inverse by inv()."""
    rng = np.random.default_rng(3)
    for q in configurations:
        twist = random_twist(rng)
        J = kin.compute(q).jacobian
        J_fd = fd_jacobian(kin, q)
        # Part 1: the Jacobian (finite differences carry ~1e-10 rounding error).
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=2e-8)
        # Part 2: the damped inverse, on the same J, to 1e-9 after one cycle.
        expected = q + TS * ref.damped_inverse(J, LAMBDA) @ twist
        qdot = velocity(J, twist)
        np.testing.assert_allclose(q + TS * qdot, expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(qdot, (expected - q) / TS, rtol=1e-7, atol=1e-9)
        # Part 3: end to end from the finite-difference Jacobian (measured worst 1.6e-10).
        independent = q + TS * ref.damped_inverse(J_fd, LAMBDA) @ twist
        np.testing.assert_allclose(q + TS * qdot, independent, rtol=0, atol=1e-9)


def test_naive_law_tracks_the_twist_away_from_singularities(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """J J⁺ ẋ = ẋ up to the damping: relative error ≤ λ²/(σ_min² + λ²)."""
    rng = np.random.default_rng(4)
    for q in configurations:
        J = kin.compute(q).jacobian
        sigma_min = np.linalg.svd(J, compute_uv=False)[-1]
        twist = random_twist(rng)
        achieved = J @ velocity(J, twist)
        bound = LAMBDA**2 / (sigma_min**2 + LAMBDA**2)
        assert np.linalg.norm(achieved - twist) <= bound * np.linalg.norm(twist) * (1 + 1e-6)


# ----------------------------------------------------------------------------- N


def test_null_space_projection_and_its_damping_residual(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    rng = np.random.default_rng(5)
    for q in configurations[:50]:
        J = kin.compute(q).jacobian
        N = ref.null_space_projector(J, LAMBDA)
        z = rng.normal(size=7)
        projected = laws.project_null_space(J, laws.damped_pseudo_inverse(J, LAMBDA), z)
        np.testing.assert_allclose(projected, N @ z, atol=1e-9)
        # With λ > 0, J N = λ² (J Jᵀ + λ² I)⁻¹ J: small, not zero.
        np.testing.assert_allclose(
            J @ projected,
            LAMBDA**2 * np.linalg.inv(J @ J.T + LAMBDA**2 * np.eye(6)) @ J @ z,
            atol=1e-9,
        )


def test_force_at_the_tip_cannot_drive_null_space_motion(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """method.md: N J_eeᵀ w ≈ 0, which is why the null-space force acts on the elbow."""
    rng = np.random.default_rng(6)
    ratios = []
    for q in configurations:
        state = kin.compute(q)
        J = state.jacobian
        J_pinv = laws.damped_pseudo_inverse(J, LAMBDA)
        f = rng.normal(size=3)
        tip = laws.project_null_space(J, J_pinv, J[:3].T @ f)
        elbow = laws.project_null_space(J, J_pinv, state.elbow_jacobian.T @ f)
        assert np.linalg.norm(tip) <= LAMBDA * np.linalg.norm(J[:3].T @ f)
        ratios.append(np.linalg.norm(elbow) / np.linalg.norm(state.elbow_jacobian.T @ f))
    assert np.median(ratios) > 0.05  # the elbow force does reach the null space


# ----------------------------------------------------------------------------- Eq. (3)–(5)


@pytest.mark.parametrize("gradient", ["normalised", "joint"])
def test_learned_descent_is_minus_the_gradient_of_f(
    kin: RobotKinematics, configurations: np.ndarray, gradient: str
) -> None:
    """LearnedLaw.descent against central differences of f (Eq. 5, written out in
    law_reference): in the normalised joints u = q ⊘ q_range (default) or in q (the
    literal reading); and zero at the record, where f has its minimum."""
    rng = np.random.default_rng(7)
    q_range = kin.q_range
    law = learned_law(kin, gradient=gradient)
    # dq/du_i = q_range_i: a step h in u_i is a step h · q_range_i in q_i.
    step_scale = q_range if gradient == "normalised" else np.ones(7)
    for q in configurations[:50]:
        q_rec = rng.uniform(kin.q_min, kin.q_max)
        p = rng.normal(size=3)
        p_rec = p + rng.normal(size=3) * 0.1
        kwargs = {"q_range": q_range, "w1": W1, "w2": W2, "qdot_max": QDOT_MAX}
        descent = law.descent(q, p, q_rec, p_rec)
        fd = np.zeros(7)
        for i in range(7):  # x held at x̂: only q moves
            dq = np.zeros(7)
            dq[i] = 1e-6 * step_scale[i]
            fd[i] = (
                ref.learned_objective(q + dq, p, q_rec, p_rec, **kwargs)
                - ref.learned_objective(q - dq, p, q_rec, p_rec, **kwargs)
            ) / 2e-6
        np.testing.assert_allclose(descent, -fd, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(
            descent,
            ref.learned_descent(q, p, q_rec, p_rec, gradient=gradient, **kwargs),
            rtol=1e-13,
            atol=1e-15,
        )
        assert ref.learned_objective(q_rec, p, q_rec, p_rec, **kwargs) == 0.0
        np.testing.assert_array_equal(law.descent(q_rec, p, q_rec, p_rec), 0.0)


def test_normalised_gradient_is_a_joint_velocity_that_q_dot_max_can_limit(
    kin: RobotKinematics,
) -> None:
    """method.md's reasons (1)-(2): −∇_u f is q̇_max · (2 w1/w2) · e_u at the record position,
    so a full-range error asks for 2 · 0.07/0.06 · 30 °/s = 70 °/s > q̇_max and the clip
    acts; −∇_q f for the same error stays below 2 · 0.07/0.06 · 30 °/s / q_range ≤ 17 °/s."""
    q = np.zeros(7)
    q_rec = 0.5 * kin.q_range  # half of each range: e_u = 0.5
    p = np.zeros(3)
    normalised = learned_law(kin).descent(q, p, q_rec, p)
    joint = learned_law(kin, gradient="joint").descent(q, p, q_rec, p)
    np.testing.assert_allclose(normalised, QDOT_MAX * 2 * W1 / W2 * 0.5, rtol=1e-12)
    assert np.all(normalised > QDOT_MAX)  # the q̇_max clip acts
    assert np.all(joint < QDOT_MAX)  # it never can with the literal form
    np.testing.assert_allclose(joint, normalised / kin.q_range, rtol=1e-12)


def test_learned_law_takes_the_controller_parameters_and_refuses_unknown_gradients(
    kin: RobotKinematics,
) -> None:
    params = ControllerParams.from_mapping(
        {"learned_w1": 0.1, "learned_w2": 0.05, "qdot_max_deg_s": 20.0, "learned_gradient": "joint"}
    )
    law = laws.LearnedLaw.from_params(params, kin.q_range)
    assert (law.w1, law.w2, law.qdot_max, law.gradient) == (0.1, 0.05, math.radians(20), "joint")
    np.testing.assert_allclose(law.weights, 2.0 / kin.q_range**2, rtol=1e-15)
    assert not law.weights.flags.writeable
    with pytest.raises(ParameterError, match="learned_gradient"):
        learned_law(kin, gradient="radians")
    with pytest.raises(ParameterError, match="q_range"):
        laws.LearnedLaw(q_range=np.zeros(7), w1=W1, w2=W2, qdot_max=QDOT_MAX)


def test_without_reshaping_the_velocity_is_the_naive_law(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """Learned without a record (z None) and a zero z both give J⁺ ẋ exactly."""
    rng = np.random.default_rng(8)
    for q in configurations[:20]:
        J = kin.compute(q).jacobian
        twist = random_twist(rng)
        naive = velocity(J, twist)
        np.testing.assert_allclose(naive, ref.damped_inverse(J, LAMBDA) @ twist, atol=1e-9)
        np.testing.assert_array_equal(velocity(J, twist, np.zeros(7)), naive)


def test_learned_term_is_minus_n_grad_f_clipped_to_qdot_max(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    rng = np.random.default_rng(9)
    clipped = 0
    # w1 = 1 m: with the default 0.07 m the clip acts only for errors over ≈ 43 % of a range.
    law = learned_law(kin, w1=1.0)
    kwargs = {"q_range": kin.q_range, "w1": 1.0, "w2": W2, "qdot_max": QDOT_MAX}
    for q in configurations:
        state = kin.compute(q)
        J = state.jacobian
        q_rec = rng.uniform(kin.q_min, kin.q_max)
        p_rec = state.tip_position + rng.normal(size=3) * 0.01
        descent = law.descent(q, state.tip_position, q_rec, p_rec)
        term = velocity(J, np.zeros(6), descent, null_space_damping=LAMBDA)
        raw = ref.null_space_projector(J, LAMBDA) @ ref.learned_descent(
            q, state.tip_position, q_rec, p_rec, **kwargs
        )  # Eq. (4) with an explicit N
        scale = min(1.0, QDOT_MAX / np.max(np.abs(raw)))
        clipped += scale < 1.0
        np.testing.assert_allclose(term, scale * raw, rtol=1e-7, atol=1e-10)
        assert np.max(np.abs(term)) <= QDOT_MAX * (1 + 1e-12)
    assert clipped > 0  # the clip was exercised


def test_learned_and_null_space_terms_do_not_disturb_the_primary_task(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """J q̇_learned = J q̇_naive up to the damped projector's leak.

    The learned term −N∇f and the null-space term c_ns N J_elbowᵀ f are both passed
    through N = I − J⁺J with the damped J⁺ of Eq. (2) (λ_N = λ: the literal reading).
    J N = λ² (J Jᵀ + λ² I)⁻¹ J has the singular values λ²σ/(σ² + λ²) (≈ λ²/σ_min, at most
    λ/2): that bounds their tip motion per unit of the vector being projected.
    """
    rng = np.random.default_rng(10)
    law = learned_law(kin)
    null_space = laws.NullSpaceLaw.from_params(ControllerParams())
    for q in configurations:
        state = kin.compute(q)
        J = state.jacobian
        sigma = np.linalg.svd(J, compute_uv=False)
        leak = np.max(LAMBDA**2 * sigma / (sigma**2 + LAMBDA**2))
        twist = random_twist(rng)
        q_rec = q + rng.normal(size=7) * 0.3
        descent = law.descent(q, state.tip_position, q_rec, state.tip_position)
        term = velocity(J, twist, descent, null_space_damping=LAMBDA) - velocity(J, twist)
        assert np.linalg.norm(term) > 0.0
        assert np.linalg.norm(J @ term) <= leak * np.linalg.norm(descent) * (1 + 1e-6)
        wrench = np.concatenate((rng.normal(size=3) * 10, np.zeros(3)))
        pushed = null_space.reshaping(state, wrench)
        reshape = velocity(J, np.zeros(6), pushed, null_space_damping=LAMBDA)
        assert np.linalg.norm(J @ reshape) <= leak * np.linalg.norm(pushed) * (1 + 1e-6) + 1e-15


@pytest.mark.parametrize("damping", [1e-5, 1e-6])
def test_small_damping_keeps_j_qdot_equal_to_the_commanded_twist(
    kin: RobotKinematics, configurations: np.ndarray, damping: float
) -> None:
    """With the leak made negligible (λ ≤ 1e-5), J q̇ = ẋ to 1e-6 relative, away from
    singularities (σ_min ≥ 0.05), for the learned and the null-space velocities."""
    rng = np.random.default_rng(11)
    law = learned_law(kin)
    null_space = laws.NullSpaceLaw.from_params(ControllerParams())
    checked = 0
    for q in configurations:
        state = kin.compute(q)
        J = state.jacobian
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue
        checked += 1
        twist = random_twist(rng)
        descent = law.descent(
            q,
            state.tip_position,
            q + rng.normal(size=7) * 0.5,
            state.tip_position + rng.normal(size=3) * 0.05,
        )
        learned = velocity(J, twist, descent, damping=damping, null_space_damping=damping)
        assert np.linalg.norm(J @ learned - twist) <= 1e-6 * np.linalg.norm(twist)
        hold = random_twist(rng)  # the (unsaturated) pose-hold feedback is the commanded twist
        hold_twist = null_space.hold_twist(
            state,
            state.tip_position + hold[:3] / 2.0,
            pin.exp3(hold[3:] / 2.0) @ state.tip_rotation,
        )
        np.testing.assert_allclose(hold_twist, hold, rtol=1e-9, atol=1e-12)
        pushed = null_space.reshaping(state, rng.normal(size=6) * 10)
        qdot = velocity(J, hold_twist, pushed, damping=damping, null_space_damping=damping)
        assert np.linalg.norm(J @ qdot - hold) <= 1e-6 * np.linalg.norm(hold)
    assert checked >= 50


# ----------------------------------------------------------------------------- null space


def test_null_space_reshaping_is_the_elbow_torque_of_the_handle_force_in_the_base_frame(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """z = c_ns J_elbowᵀ R f: the handle force rotated into the base frame, on the elbow
    (the handle torque plays no part); compared with the elbow Jacobian by differences."""
    rpy = (0.3, -0.2, 1.1)
    params = ControllerParams.from_mapping({"handle_rotation_rpy": rpy, "null_space_gain": 0.08})
    law = laws.NullSpaceLaw.from_params(params)
    R = pin.rpy.rpyToMatrix(*rpy)
    rng = np.random.default_rng(13)
    for q in configurations[:20]:
        state = kin.compute(q)
        wrench = rng.normal(size=6) * 10
        elbow_fd = np.zeros((3, 7))
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = 1e-6
            plus, minus = kin.compute(q + dq), kin.compute(q - dq)
            elbow_fd[:, i] = (plus.elbow_position - minus.elbow_position) / 2e-6
        expected = 0.08 * elbow_fd.T @ (R @ wrench[:3])
        np.testing.assert_allclose(law.reshaping(state, wrench), expected, rtol=1e-6, atol=1e-8)


def test_null_space_joint_velocity_against_the_reference(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    params = ControllerParams()
    law = laws.NullSpaceLaw.from_params(params)
    rng = np.random.default_rng(14)
    for q in configurations[:50]:
        state = kin.compute(q)
        wrench = rng.normal(size=6) * 10
        hold_position = state.tip_position + rng.normal(size=3) * 0.01
        hold_rotation = pin.exp3(rng.normal(size=3) * 0.01) @ state.tip_rotation
        qdot = velocity(
            state.jacobian,
            law.hold_twist(state, hold_position, hold_rotation),
            law.reshaping(state, wrench),
        )
        expected = ref.null_space_joint_velocity(
            wrench[:3],
            state.tip_position,
            state.tip_rotation,
            J=state.jacobian,
            elbow_jacobian=state.elbow_jacobian,
            hold_position=hold_position,
            hold_rotation=hold_rotation,
            damping=LAMBDA,
            null_space_damping=LAMBDA_N,
            gain=params.null_space_gain,
            qdot_max=QDOT_MAX,
            position_gain=params.null_space_position_gain,
            orientation_gain=params.null_space_orientation_gain,
            max_linear_speed=params.max_linear_speed,
            max_angular_speed=params.max_angular_speed,
        )
        np.testing.assert_allclose(qdot, expected, rtol=1e-7, atol=1e-9)


# ----------------------------------------------------------------------------- pose hold


def test_pose_error_is_position_difference_and_rotation_vector() -> None:
    rng = np.random.default_rng(12)
    for _ in range(20):
        R = pin.exp3(rng.normal(size=3))
        delta = rng.normal(size=3) * 0.3
        p = rng.normal(size=3)
        dp = rng.normal(size=3) * 0.01
        error = laws.pose_error(p, R, p + dp, pin.exp3(delta) @ R)
        np.testing.assert_allclose(error[:3], dp, atol=1e-15)
        np.testing.assert_allclose(error[3:], delta, atol=1e-12)


def test_pose_hold_twist_gains_and_saturation() -> None:
    p, R = np.zeros(3), np.eye(3)
    kwargs = {
        "position_gain": 2.0,
        "orientation_gain": 3.0,
        "max_linear_speed": 0.035,
        "max_angular_speed": 0.026,
    }
    small = laws.pose_hold_twist(
        p, R, np.array([1e-3, 0, 0]), pin.exp3(np.array([0, 0, 1e-3])), **kwargs
    )
    np.testing.assert_allclose(small, [2e-3, 0, 0, 0, 0, 3e-3], atol=1e-15)
    large = laws.pose_hold_twist(
        p, R, np.array([0.3, 0.4, 0]), pin.exp3(np.array([0, 0.5, 0])), **kwargs
    )
    np.testing.assert_allclose(large, [0.021, 0.028, 0, 0, 0.026, 0], atol=1e-15)


def test_scale_to_max_abs_keeps_direction() -> None:
    v = np.array([1.0, -4.0, 2.0])
    assert laws.scale_to_max_abs(v, 2.0)
    np.testing.assert_allclose(v, [0.5, -2.0, 1.0])
    assert not laws.scale_to_max_abs(v, 2.0)
