"""The three control laws written out in plain numpy, for the tests only: the reference the
controller's compiled path (``ltsc_control.core.laws``, ``cycle_kernel``) is checked against.

Nothing here is called by the robot. Each function is the equation of ``docs/method.md``
with an explicit inverse Jᵀ (J Jᵀ + λ² I)⁻¹ and an explicit N = I − J⁺ J, no limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def damped_inverse(J: np.ndarray, damping: float) -> np.ndarray:
    """J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ with an explicit inverse (Eq. 2)."""
    return J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(J.shape[0]))


def null_space_projector(J: np.ndarray, damping: float) -> np.ndarray:
    """N = I − J⁺ J, formed (Eq. 4)."""
    return np.eye(J.shape[1]) - damped_inverse(J, damping) @ J


def clip_to_max_abs(vector: np.ndarray, limit: float) -> np.ndarray:
    """The vector scaled uniformly so that no element exceeds ``limit`` (a new array)."""
    largest = np.max(np.abs(vector))
    return vector * min(1.0, limit / largest) if largest > 0 else vector.copy()


def learned_objective(
    q: np.ndarray,
    position: np.ndarray,
    record_q: np.ndarray,
    record_position: np.ndarray,
    *,
    q_range: np.ndarray,
    w1: float,
    w2: float,
    qdot_max: float,
) -> float:
    """f(x, q) of Eq. (5): q̇_max w1 / (‖p*_rec − p‖ + w2) · ‖(q*_rec − q) ⊘ q_range‖² (rad/s)."""
    e = (record_q - q) / q_range
    return float(qdot_max * w1 / (np.linalg.norm(record_position - position) + w2) * (e @ e))


def learned_descent(
    q: np.ndarray,
    position: np.ndarray,
    record_q: np.ndarray,
    record_position: np.ndarray,
    *,
    q_range: np.ndarray,
    w1: float,
    w2: float,
    qdot_max: float,
    gradient: str = "normalised",
) -> np.ndarray:
    """−∇f of Eq. (5) with x held at x̂: in u = q ⊘ q_range ("normalised") or in q ("joint")."""
    g = qdot_max * w1 / (np.linalg.norm(record_position - position) + w2)
    scale = q_range if gradient == "normalised" else q_range**2
    return 2.0 * g * (record_q - q) / scale


def learned_joint_velocity(
    q: np.ndarray,
    position: np.ndarray,
    J: np.ndarray,
    twist: np.ndarray,
    *,
    record_q: np.ndarray,
    record_position: np.ndarray,
    damping: float,
    null_space_damping: float,
    q_range: np.ndarray,
    w1: float,
    w2: float,
    qdot_max: float,
    gradient: str = "normalised",
) -> np.ndarray:
    """Eq. (3)–(5): q̇ = J⁺ ẋ + clip(−N ∇f, q̇_max), N with λ_N."""
    descent = learned_descent(
        q,
        position,
        record_q,
        record_position,
        q_range=q_range,
        w1=w1,
        w2=w2,
        qdot_max=qdot_max,
        gradient=gradient,
    )
    reshaped = clip_to_max_abs(null_space_projector(J, null_space_damping) @ descent, qdot_max)
    return damped_inverse(J, damping) @ twist + reshaped


def pose_hold_twist(
    position: np.ndarray,
    rotation: np.ndarray,
    hold_position: np.ndarray,
    hold_rotation: np.ndarray,
    *,
    position_gain: float,
    orientation_gain: float,
    max_linear_speed: float,
    max_angular_speed: float,
) -> np.ndarray:
    """[K_p e_p; K_o e_o], each part norm-saturated, e_o = log3(R_hold Rᵀ)."""
    v = position_gain * (hold_position - position)
    w = orientation_gain * pin.log3(hold_rotation @ rotation.T)
    v *= min(1.0, max_linear_speed / np.linalg.norm(v)) if np.any(v) else 1.0
    w *= min(1.0, max_angular_speed / np.linalg.norm(w)) if np.any(w) else 1.0
    return np.concatenate((v, w))


def null_space_joint_velocity(
    force: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    *,
    J: np.ndarray,
    elbow_jacobian: np.ndarray,
    hold_position: np.ndarray,
    hold_rotation: np.ndarray,
    damping: float,
    null_space_damping: float,
    gain: float,
    qdot_max: float,
    position_gain: float,
    orientation_gain: float,
    max_linear_speed: float,
    max_angular_speed: float,
) -> np.ndarray:
    """Null-space mode: q̇ = clip(c_ns N J_elbowᵀ f, q̇_max) + J⁺ [K_p e_p; K_o e_o]."""
    reshape = clip_to_max_abs(
        null_space_projector(J, null_space_damping) @ (gain * elbow_jacobian.T @ force), qdot_max
    )
    hold = pose_hold_twist(
        position,
        rotation,
        hold_position,
        hold_rotation,
        position_gain=position_gain,
        orientation_gain=orientation_gain,
        max_linear_speed=max_linear_speed,
        max_angular_speed=max_angular_speed,
    )
    return reshape + damped_inverse(J, damping) @ hold
