"""The three velocity-level control laws of learned task space control (``shared/method.md``).

All vectors are in the base frame; twists are [v (m/s); ω (rad/s)], joint velocities rad/s.

- Eq. (2), naive:    q_cmd = q̂ + Ts · J⁺ ẋ_cmd,  J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹
- Eq. (3)–(5), learned: q_cmd = q̂ + Ts · (J⁺ ẋ_cmd + q̇_LRN),  q̇_LRN = −N ∇_u f |_(x̂, q̂),
  N = I − J⁺ J,  f = q̇_max · w1 / (‖p*_rec − p‖ + w2) · ‖(q*_rec − q) ⊘ q_range‖²,
  the gradient in the normalised joints u = q ⊘ q_range (or in q: ``gradient="joint"``)
- null space (reading): q̇ = c_ns · N · J_elbowᵀ f_base, saturated to q̇_max, plus J⁺ of a
  small twist that holds the tip pose captured on entering the mode.

Projections ``N z`` are computed as ``z − J⁺ (J z)`` (two mat-vecs, N is never formed).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ltsc_control.core import cycle_kernel as _kernel

FloatArray = npt.NDArray[np.float64]


def damped_pseudo_inverse(jacobian: FloatArray, damping: float) -> FloatArray:
    """Damped least-squares inverse J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ (Eq. 2), shape (n, m).

    jacobian: (m, n); damping: λ (same unit as the Jacobian entries, here m ≈ rad mixed).
    Solved, not inverted: J Jᵀ + λ² I is symmetric positive definite for λ > 0, so
    J⁺ = ((J Jᵀ + λ² I)⁻¹ J)ᵀ by one Cholesky factorisation (compiled,
    ``cycle_kernel``; LU should rounding break it). Each singular value σ of J maps to
    σ / (σ² + λ²) ≤ 1 / (2λ): bounded through singularities.
    """
    J = np.ascontiguousarray(jacobian, dtype=np.float64)
    if J.ndim != 2:
        raise ValueError(f"jacobian: expected a 2-D array, got shape {J.shape}")
    result: FloatArray = _kernel.damped_pseudo_inverse(J, float(damping))
    return result


def null_space_projector(
    jacobian: FloatArray, damping: float, *, pseudo_inverse: FloatArray | None = None
) -> FloatArray:
    """N = I − J⁺ J with the damped J⁺ (Eq. 4), shape (n, n).

    With λ > 0 it is not an exact projector: J N = λ² (J Jᵀ + λ² I)⁻¹ J, i.e. a residual
    of at most λ²/σ_min per unit of joint velocity. ``pseudo_inverse`` reuses a J⁺.
    """
    J = np.asarray(jacobian, dtype=np.float64)
    J_pinv = damped_pseudo_inverse(J, damping) if pseudo_inverse is None else pseudo_inverse
    projector: FloatArray = np.eye(J.shape[1]) - J_pinv @ J
    return projector


def project_null_space(
    jacobian: FloatArray, pseudo_inverse: FloatArray, vector: FloatArray
) -> FloatArray:
    """N z = z − J⁺ (J z), without forming N; a new array."""
    result: FloatArray = _kernel.project_null_space(
        np.ascontiguousarray(jacobian, dtype=np.float64),
        np.ascontiguousarray(pseudo_inverse, dtype=np.float64),
        np.ascontiguousarray(vector, dtype=np.float64),
    )
    return result


def _projector_inverse(
    jacobian: FloatArray, J_pinv: FloatArray, damping: float, null_space_damping: float | None
) -> FloatArray:
    """The J⁺ used inside N: the task's own when λ_N is None or equal to λ."""
    if null_space_damping is None or null_space_damping == damping:
        return J_pinv
    return damped_pseudo_inverse(jacobian, null_space_damping)


def scale_to_max_abs(vector: FloatArray, limit: float) -> bool:
    """Scale ``vector`` in place, uniformly, so that no element exceeds ``limit`` in magnitude.

    Uniform scaling keeps the direction, so a null-space vector stays in the null space.
    Returns True when it was scaled. ``vector``: a float64 numpy array.
    """
    if not (isinstance(vector, np.ndarray) and vector.dtype == np.float64):
        raise TypeError("vector: expected a float64 numpy array (scaled in place)")
    return bool(_kernel.scale_to_max_abs(vector, float(limit)))


# ----------------------------------------------------------------------------- Eq. (2)


def naive_joint_velocity(
    jacobian: FloatArray,
    twist: FloatArray,
    *,
    damping: float,
    pseudo_inverse: FloatArray | None = None,
) -> FloatArray:
    """q̇ = J⁺ ẋ_cmd (Eq. 2), rad/s. ``pseudo_inverse`` reuses a J⁺ of ``jacobian``."""
    J_pinv = damped_pseudo_inverse(jacobian, damping) if pseudo_inverse is None else pseudo_inverse
    result: FloatArray = J_pinv @ np.asarray(twist, dtype=np.float64)
    return result


def integrate(q: FloatArray, qdot: FloatArray, cycle_time: float) -> FloatArray:
    """q_cmd = q̂ + Ts · q̇ (Eq. 2 and 3), rad."""
    result: FloatArray = q + cycle_time * qdot
    return result


def naive_command(
    q: FloatArray,
    jacobian: FloatArray,
    twist: FloatArray,
    *,
    cycle_time: float,
    damping: float,
) -> FloatArray:
    """Eq. (2): q_cmd = q̂ + Ts · J⁺ ẋ_cmd (rad), without any limit."""
    return integrate(q, naive_joint_velocity(jacobian, twist, damping=damping), cycle_time)


# ----------------------------------------------------------------------------- Eq. (3)–(5)


def learned_gain(
    position: FloatArray, record_position: FloatArray, *, w1: float, w2: float, qdot_max: float
) -> float:
    """The factor q̇_max · w1 / (‖p*_rec − p‖ + w2) of Eq. (5), rad/s.

    position, record_position: tip positions (m, base frame); w1, w2 in m; q̇_max in rad/s.
    """
    distance = math.dist(position.tolist(), record_position.tolist())  # floats: cheap for 3
    return qdot_max * w1 / (distance + w2)


def learned_objective(
    q: FloatArray,
    position: FloatArray,
    record_q: FloatArray,
    record_position: FloatArray,
    *,
    q_range: FloatArray,
    w1: float,
    w2: float,
    qdot_max: float,
) -> float:
    """f(x, q) of Eq. (5): q̇_max w1 / (‖p*_rec − p‖ + w2) · ‖(q*_rec − q) ⊘ q_range‖² (rad/s)."""
    e = (record_q - q) / q_range
    gain = learned_gain(position, record_position, w1=w1, w2=w2, qdot_max=qdot_max)
    return gain * float(e @ e)


def learned_objective_gradient(
    q: FloatArray,
    position: FloatArray,
    record_q: FloatArray,
    record_position: FloatArray,
    *,
    q_range: FloatArray,
    w1: float,
    w2: float,
    qdot_max: float,
    gradient: str = "normalised",
) -> FloatArray:
    """The gradient of Eq. (5) with x held at x̂ (Eq. 4), shape (n,).

    gradient "normalised" (default, method.md "reading, revised"): ∇_u f with
    u = q ⊘ q_range, = −2 g (q*_rec − q) ⊘ q_range (rad/s); "joint": the literal ∇_q f
    = −2 g (q*_rec − q) ⊘ q_range² (1/s). g = q̇_max w1 / (‖p*_rec − p̂‖ + w2) does not
    depend on q because x is held at x̂.
    """
    gain = learned_gain(position, record_position, w1=w1, w2=w2, qdot_max=qdot_max)
    if gradient == "normalised":
        scale = q_range
    elif gradient == "joint":
        scale = q_range * q_range
    else:
        raise ValueError(f"gradient: expected 'normalised' or 'joint', got {gradient!r}")
    result: FloatArray = (-2.0 * gain) * (record_q - q) / scale
    return result


def learned_null_space_velocity(
    q: FloatArray,
    position: FloatArray,
    record_q: FloatArray,
    record_position: FloatArray,
    *,
    jacobian: FloatArray,
    pseudo_inverse: FloatArray,
    q_range: FloatArray,
    w1: float,
    w2: float,
    qdot_max: float,
    gradient: str = "normalised",
) -> FloatArray:
    """q̇_LRN = −N ∇f (Eq. 4), clipped so that no joint exceeds q̇_max (rad/s).

    ∇f as :func:`learned_objective_gradient` (``gradient``: "normalised" or "joint").
    The clip scales the whole vector (reading: keeps its direction and the null space).
    """
    descent = learned_objective_gradient(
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
    qdot = project_null_space(jacobian, pseudo_inverse, -descent)
    scale_to_max_abs(qdot, qdot_max)
    return qdot


def learned_joint_velocity(
    q: FloatArray,
    position: FloatArray,
    jacobian: FloatArray,
    twist: FloatArray,
    *,
    record_q: FloatArray | None,
    record_position: FloatArray | None,
    damping: float,
    q_range: FloatArray,
    w1: float,
    w2: float,
    qdot_max: float,
    null_space_damping: float | None = None,
    gradient: str = "normalised",
) -> FloatArray:
    """q̇ = J⁺ ẋ_cmd + q̇_LRN (Eq. 3), rad/s; equals the naive law without a record.

    ``null_space_damping`` (λ_N) is the damping of the J⁺ inside N = I − J⁺ J; None uses
    ``damping`` (the literal reading of the method).

    q, position: current q̂ (rad) and tip position p̂ (m); the record (q*_rec, p*_rec) is the
    closest one to x̂, e.g. from ``RecordLibrary.closest``.
    """
    J_pinv = damped_pseudo_inverse(jacobian, damping)
    qdot = naive_joint_velocity(jacobian, twist, damping=damping, pseudo_inverse=J_pinv)
    if record_q is None or record_position is None:
        return qdot
    N_pinv = _projector_inverse(jacobian, J_pinv, damping, null_space_damping)
    return qdot + learned_null_space_velocity(
        q,
        position,
        record_q,
        record_position,
        jacobian=jacobian,
        pseudo_inverse=N_pinv,
        q_range=q_range,
        w1=w1,
        w2=w2,
        qdot_max=qdot_max,
        gradient=gradient,
    )


# ----------------------------------------------------------------------------- null space


def elbow_null_space_velocity(
    force: FloatArray,
    *,
    jacobian: FloatArray,
    pseudo_inverse: FloatArray,
    elbow_jacobian: FloatArray,
    gain: float,
    qdot_max: float,
) -> FloatArray:
    """q̇ = c_ns · N · J_elbowᵀ f (reading of the null-space mode), scaled to |q̇_i| ≤ q̇_max.

    force: handle force (N) in the base frame, taken as acting on the elbow; gain c_ns in
    rad/(N·m·s); elbow_jacobian (3, n) linear, base-aligned.
    """
    qdot = project_null_space(jacobian, pseudo_inverse, gain * (elbow_jacobian.T @ force))
    scale_to_max_abs(qdot, qdot_max)
    return qdot


def pose_error(
    position: FloatArray,
    rotation: FloatArray,
    target_position: FloatArray,
    target_rotation: FloatArray,
) -> FloatArray:
    """Twist-like error [p* − p (m); log3(R* Rᵀ) (rad)] from the pose to the target, base frame.

    The orientation part is the rotation vector, in base axes, that turns R into R*.
    """
    error = np.empty(6)
    error[:3] = target_position - position
    error[3:] = pin.log3(target_rotation @ rotation.T)
    return error


def pose_hold_twist(
    position: FloatArray,
    rotation: FloatArray,
    hold_position: FloatArray,
    hold_rotation: FloatArray,
    *,
    position_gain: float,
    orientation_gain: float,
    max_linear_speed: float,
    max_angular_speed: float,
) -> FloatArray:
    """Feedback twist [K_p e_p; K_o e_o] toward the held pose, each part norm-saturated.

    Gains in 1/s; the result in m/s and rad/s, base frame. Used by the null-space mode.
    """
    twist = pose_error(position, rotation, hold_position, hold_rotation)
    px, py, pz, ox, oy, oz = twist.tolist()  # plain floats: cheaper than numpy for six
    position_error = math.sqrt(px * px + py * py + pz * pz)
    orientation_error = math.sqrt(ox * ox + oy * oy + oz * oz)
    # K e, or e scaled to the speed limit when K |e| exceeds it (direction kept).
    if position_gain * position_error > max_linear_speed:
        position_gain = max_linear_speed / position_error
    if orientation_gain * orientation_error > max_angular_speed:
        orientation_gain = max_angular_speed / orientation_error
    twist[:3] *= position_gain
    twist[3:] *= orientation_gain
    return twist


def null_space_joint_velocity(
    force: FloatArray,
    position: FloatArray,
    rotation: FloatArray,
    *,
    jacobian: FloatArray,
    elbow_jacobian: FloatArray,
    hold_position: FloatArray,
    hold_rotation: FloatArray,
    damping: float,
    gain: float,
    qdot_max: float,
    position_gain: float,
    orientation_gain: float,
    max_linear_speed: float,
    max_angular_speed: float,
    null_space_damping: float | None = None,
) -> FloatArray:
    """Null-space mode: q̇ = c_ns N J_elbowᵀ f (saturated) + J⁺ [K_p e_p; K_o e_o] (rad/s).

    The controller applies the same two terms, with the joint limit on the first one.
    ``null_space_damping`` as in :func:`learned_joint_velocity`.
    """
    J_pinv = damped_pseudo_inverse(jacobian, damping)
    reshape = elbow_null_space_velocity(
        force,
        jacobian=jacobian,
        pseudo_inverse=_projector_inverse(jacobian, J_pinv, damping, null_space_damping),
        elbow_jacobian=elbow_jacobian,
        gain=gain,
        qdot_max=qdot_max,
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
    result: FloatArray = reshape + J_pinv @ hold
    return result
