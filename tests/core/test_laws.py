"""The control laws against independent numpy calculations (Eq. 2–5 and the null-space law)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from ltsc_control.core import laws
from ltsc_control.core.kinematics import RobotKinematics

LAMBDA = 0.001  # Eq. (2) default damping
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


def explicit_damped_inverse(J: np.ndarray, damping: float) -> np.ndarray:
    """Jᵀ (J Jᵀ + λ² I)⁻¹ written out with an explicit inverse (the reference)."""
    return J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(J.shape[0]))


# ----------------------------------------------------------------------------- Eq. (2)


def test_damped_pseudo_inverse_equals_the_explicit_formula(configurations: np.ndarray) -> None:
    rng = np.random.default_rng(1)
    for _ in range(100):
        J = rng.normal(size=(6, 7))
        np.testing.assert_allclose(
            laws.damped_pseudo_inverse(J, LAMBDA), explicit_damped_inverse(J, LAMBDA), atol=1e-9
        )
    J = rng.normal(size=(3, 7))  # any m × n
    np.testing.assert_allclose(
        laws.damped_pseudo_inverse(J, 0.1), explicit_damped_inverse(J, 0.1), atol=1e-12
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
        # Part 2: the damped inverse and the integration, on the same J, to 1e-9.
        expected = q + TS * explicit_damped_inverse(J, LAMBDA) @ twist
        q_cmd = laws.naive_command(q, J, twist, cycle_time=TS, damping=LAMBDA)
        np.testing.assert_allclose(q_cmd, expected, rtol=0, atol=1e-9)
        qdot = laws.naive_joint_velocity(J, twist, damping=LAMBDA)
        np.testing.assert_allclose(qdot, (expected - q) / TS, rtol=1e-7, atol=1e-9)
        # Part 3: end to end from the finite-difference Jacobian (measured worst 1.6e-10).
        independent = q + TS * explicit_damped_inverse(J_fd, LAMBDA) @ twist
        np.testing.assert_allclose(q_cmd, independent, rtol=0, atol=1e-9)


def test_naive_law_tracks_the_twist_away_from_singularities(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """J J⁺ ẋ = ẋ up to the damping: relative error ≤ λ²/(σ_min² + λ²)."""
    rng = np.random.default_rng(4)
    for q in configurations:
        J = kin.compute(q).jacobian
        sigma_min = np.linalg.svd(J, compute_uv=False)[-1]
        twist = random_twist(rng)
        achieved = J @ laws.naive_joint_velocity(J, twist, damping=LAMBDA)
        bound = LAMBDA**2 / (sigma_min**2 + LAMBDA**2)
        assert np.linalg.norm(achieved - twist) <= bound * np.linalg.norm(twist) * (1 + 1e-6)


# ----------------------------------------------------------------------------- N


def test_null_space_projector_and_its_damping_residual(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    rng = np.random.default_rng(5)
    for q in configurations[:50]:
        J = kin.compute(q).jacobian
        J_pinv = explicit_damped_inverse(J, LAMBDA)
        N = laws.null_space_projector(J, LAMBDA)
        np.testing.assert_allclose(N, np.eye(7) - J_pinv @ J, atol=1e-9)
        np.testing.assert_allclose(N, N.T, atol=1e-9)
        z = rng.normal(size=7)
        np.testing.assert_allclose(
            laws.project_null_space(J, laws.damped_pseudo_inverse(J, LAMBDA), z), N @ z, atol=1e-9
        )
        # With λ > 0, J N = λ² (J Jᵀ + λ² I)⁻¹ J: small, not zero.
        np.testing.assert_allclose(
            J @ N, LAMBDA**2 * np.linalg.inv(J @ J.T + LAMBDA**2 * np.eye(6)) @ J, atol=1e-9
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
def test_learned_objective_and_gradient(
    kin: RobotKinematics, configurations: np.ndarray, gradient: str
) -> None:
    """f of Eq. (5) written out, and its gradient against central differences: in the
    normalised joints u = q ⊘ q_range (default) or in q (the literal reading)."""
    rng = np.random.default_rng(7)
    q_range = kin.q_range
    # dq/du_i = q_range_i: a step h in u_i is a step h · q_range_i in q_i.
    step_scale = q_range if gradient == "normalised" else np.ones(7)
    for q in configurations[:50]:
        q_rec = rng.uniform(kin.q_min, kin.q_max)
        p = rng.normal(size=3)
        p_rec = p + rng.normal(size=3) * 0.1
        kwargs = {"q_range": q_range, "w1": W1, "w2": W2, "qdot_max": QDOT_MAX}
        f = laws.learned_objective(q, p, q_rec, p_rec, **kwargs)
        expected = QDOT_MAX * W1 / (np.linalg.norm(p_rec - p) + W2)
        expected *= np.sum(((q_rec - q) / q_range) ** 2)
        assert f == pytest.approx(expected, rel=1e-12)
        grad = laws.learned_objective_gradient(q, p, q_rec, p_rec, gradient=gradient, **kwargs)
        fd = np.zeros(7)
        for i in range(7):  # x held at x̂: only q moves
            dq = np.zeros(7)
            dq[i] = 1e-6 * step_scale[i]
            fd[i] = (
                laws.learned_objective(q + dq, p, q_rec, p_rec, **kwargs)
                - laws.learned_objective(q - dq, p, q_rec, p_rec, **kwargs)
            ) / 2e-6
        np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-9)
        # The minimum is at the record: the gradient vanishes there.
        assert laws.learned_objective(q_rec, p, q_rec, p_rec, **kwargs) == 0.0
        np.testing.assert_array_equal(
            laws.learned_objective_gradient(q_rec, p, q_rec, p_rec, gradient=gradient, **kwargs),
            0.0,
        )


def test_normalised_gradient_is_a_joint_velocity_that_q_dot_max_can_limit(
    kin: RobotKinematics,
) -> None:
    """method.md's reasons (1)-(2): −∇_u f is q̇_max · (2 w1/w2) · e_u at the record position,
    so a full-range error asks for 2 · 0.07/0.06 · 30 °/s = 70 °/s > q̇_max and the clip
    acts; −∇_q f for the same error stays below 2 · 0.07/0.06 · 30 °/s / q_range ≤ 17 °/s."""
    q = np.zeros(7)
    q_rec = 0.5 * kin.q_range  # half of each range: e_u = 0.5
    p = np.zeros(3)
    kwargs = {"q_range": kin.q_range, "w1": W1, "w2": W2, "qdot_max": QDOT_MAX}
    normalised = -laws.learned_objective_gradient(q, p, q_rec, p, **kwargs)
    joint = -laws.learned_objective_gradient(q, p, q_rec, p, gradient="joint", **kwargs)
    np.testing.assert_allclose(normalised, QDOT_MAX * 2 * W1 / W2 * 0.5, rtol=1e-12)
    assert np.all(normalised > QDOT_MAX)  # the q̇_max clip acts
    assert np.all(joint < QDOT_MAX)  # it never can with the literal form
    np.testing.assert_allclose(joint, normalised / kin.q_range, rtol=1e-12)
    with pytest.raises(ValueError, match="gradient"):
        laws.learned_objective_gradient(q, p, q_rec, p, gradient="radians", **kwargs)


def test_learned_law_without_record_is_the_naive_law(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    rng = np.random.default_rng(8)
    for q in configurations[:20]:
        state = kin.compute(q)
        twist = random_twist(rng)
        learned = laws.learned_joint_velocity(
            q,
            state.tip_position,
            state.jacobian,
            twist,
            record_q=None,
            record_position=None,
            damping=LAMBDA,
            q_range=kin.q_range,
            w1=W1,
            w2=W2,
            qdot_max=QDOT_MAX,
        )
        naive = laws.naive_joint_velocity(state.jacobian, twist, damping=LAMBDA)
        np.testing.assert_array_equal(learned, naive)


def test_learned_term_is_minus_n_grad_f_clipped_to_qdot_max(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    rng = np.random.default_rng(9)
    clipped = 0
    for q in configurations:
        state = kin.compute(q)
        J = state.jacobian
        q_rec = rng.uniform(kin.q_min, kin.q_max)
        p_rec = state.tip_position + rng.normal(size=3) * 0.01
        # w1 = 1 m: with the default 0.07 m, |∂f/∂q_i| ≤ 2 q̇_max (w1/w2)/range_i < q̇_max, so
        # the clip would hardly ever act.
        kwargs = {"q_range": kin.q_range, "w1": 1.0, "w2": W2, "qdot_max": QDOT_MAX}
        term = laws.learned_null_space_velocity(
            q,
            state.tip_position,
            q_rec,
            p_rec,
            jacobian=J,
            pseudo_inverse=laws.damped_pseudo_inverse(J, LAMBDA),
            **kwargs,
        )
        grad = laws.learned_objective_gradient(q, state.tip_position, q_rec, p_rec, **kwargs)
        raw = -laws.null_space_projector(J, LAMBDA) @ grad  # Eq. (4) with an explicit N
        scale = min(1.0, QDOT_MAX / np.max(np.abs(raw)))
        clipped += scale < 1.0
        np.testing.assert_allclose(term, scale * raw, rtol=1e-9, atol=1e-12)
        assert np.max(np.abs(term)) <= QDOT_MAX * (1 + 1e-12)
    assert clipped > 0  # the clip was exercised


def test_learned_and_null_space_terms_do_not_disturb_the_primary_task(
    kin: RobotKinematics, configurations: np.ndarray
) -> None:
    """J q̇_learned = J q̇_naive up to the damped projector's leak.

    The learned term −N∇f and the null-space term c_ns N J_elbowᵀ f are both passed
    through N = I − J⁺J with the damped J⁺ of Eq. (2). J N = λ² (J Jᵀ + λ² I)⁻¹ J has the
    singular values λ²σ/(σ² + λ²) (≈ λ²/σ_min, at most λ/2): that bounds their tip motion
    per unit of the vector being projected.
    """
    rng = np.random.default_rng(10)
    kwargs = {"q_range": kin.q_range, "w1": W1, "w2": W2, "qdot_max": QDOT_MAX}
    for q in configurations:
        state = kin.compute(q)
        J = state.jacobian
        sigma = np.linalg.svd(J, compute_uv=False)
        leak = np.max(LAMBDA**2 * sigma / (sigma**2 + LAMBDA**2))
        twist = random_twist(rng)
        q_rec = q + rng.normal(size=7) * 0.3
        learned = laws.learned_joint_velocity(
            q,
            state.tip_position,
            J,
            twist,
            record_q=q_rec,
            record_position=state.tip_position,
            damping=LAMBDA,
            **kwargs,
        )
        naive = laws.naive_joint_velocity(J, twist, damping=LAMBDA)
        gradient = laws.learned_objective_gradient(
            q, state.tip_position, q_rec, state.tip_position, **kwargs
        )
        term = learned - naive
        assert np.linalg.norm(term) > 0.0
        assert np.linalg.norm(J @ term) <= leak * np.linalg.norm(gradient) * (1 + 1e-6)
        force = rng.normal(size=3) * 10
        reshape = laws.elbow_null_space_velocity(
            force,
            jacobian=J,
            pseudo_inverse=laws.damped_pseudo_inverse(J, LAMBDA),
            elbow_jacobian=state.elbow_jacobian,
            gain=0.05,
            qdot_max=QDOT_MAX,
        )
        pushed = 0.05 * state.elbow_jacobian.T @ force
        assert np.linalg.norm(J @ reshape) <= leak * np.linalg.norm(pushed) * (1 + 1e-6) + 1e-15


@pytest.mark.parametrize("damping", [1e-5, 1e-6])
def test_small_damping_keeps_j_qdot_equal_to_the_commanded_twist(
    kin: RobotKinematics, configurations: np.ndarray, damping: float
) -> None:
    """With the leak made negligible (λ ≤ 1e-5), J q̇ = ẋ to 1e-6 relative, away from
    singularities (σ_min ≥ 0.05), for the learned and the null-space velocities."""
    rng = np.random.default_rng(11)
    checked = 0
    for q in configurations:
        state = kin.compute(q)
        J = state.jacobian
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue
        checked += 1
        twist = random_twist(rng)
        learned = laws.learned_joint_velocity(
            q,
            state.tip_position,
            J,
            twist,
            record_q=q + rng.normal(size=7) * 0.5,
            record_position=state.tip_position + rng.normal(size=3) * 0.05,
            damping=damping,
            q_range=kin.q_range,
            w1=W1,
            w2=W2,
            qdot_max=QDOT_MAX,
        )
        assert np.linalg.norm(J @ learned - twist) <= 1e-6 * np.linalg.norm(twist)
        hold = random_twist(rng)  # the (unsaturated) pose-hold feedback is the commanded twist
        qdot = laws.null_space_joint_velocity(
            rng.normal(size=3) * 10,
            state.tip_position,
            state.tip_rotation,
            jacobian=J,
            elbow_jacobian=state.elbow_jacobian,
            hold_position=state.tip_position + hold[:3] / 2.0,
            hold_rotation=pin.exp3(hold[3:] / 2.0) @ state.tip_rotation,
            damping=damping,
            gain=0.05,
            qdot_max=QDOT_MAX,
            position_gain=2.0,
            orientation_gain=2.0,
            max_linear_speed=0.035,
            max_angular_speed=0.026,
        )
        assert np.linalg.norm(J @ qdot - hold) <= 1e-6 * np.linalg.norm(hold)
    assert checked >= 50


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
