"""The three control laws of learned task space control (``docs/method.md``), as the
controller runs them.

All vectors are in the base frame; twists are [v (m/s); ω (rad/s)], joint velocities rad/s.
Every law is the same joint velocity with its own task twist ẋ and reshaping vector z:

    q̇ = J⁺ ẋ + s(N z),   J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹,   N = I − J⁺_N J        (joint_velocity)

with s the uniform scaling to |q̇_i| ≤ q̇_max (direction kept, so N z stays in the null space):

- Eq. (2), naive: ẋ = the handle twist (``twist.wrench_to_twist``), no z.
- Eq. (3)–(5), learned: ẋ as naive, z = −∇_u f from the closest record
  (:meth:`LearnedLaw.descent`); without a record it is the naive law.
- null space (reading): ẋ = a feedback twist holding the tip pose captured on entering the
  mode (:meth:`NullSpaceLaw.hold_twist`), z = c_ns J_elbowᵀ f (:meth:`NullSpaceLaw.reshaping`).

The controller (``core/controller.py``) calls exactly these each cycle; its compiled cycle
(``cycle_kernel.joint_command``) evaluates :func:`joint_velocity` (the same compiled
``cycle_kernel.joint_velocity``), then the joint limits and the integration
q_cmd = q̂ + Ts q̇. The tests check these functions against plain numpy written out
independently (``tests/core/law_reference.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ltsc_control.core import cycle_kernel as _kernel
from ltsc_control.core.compiled import compiled
from ltsc_control.core.errors import ParameterError

if TYPE_CHECKING:
    from ltsc_control.core.controller import ControllerParams
    from ltsc_control.core.kinematics import KinematicState


FloatArray = npt.NDArray[np.float64]

#: The joints Eq. (5)'s gradient is taken in (``ControllerParams.learned_gradient``).
LEARNED_GRADIENTS = ("normalised", "joint")


# ----------------------------------------------------------------------------- shared


def damped_pseudo_inverse(jacobian: FloatArray, damping: float) -> FloatArray:
    """Damped least-squares inverse J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ (Eq. 2), shape (n, m).

    jacobian: (m, n); damping: λ (same unit as the Jacobian entries, here m ≈ rad mixed).
    Solved, not inverted: J Jᵀ + λ² I is symmetric positive definite for λ > 0, so
    J⁺ = ((J Jᵀ + λ² I)⁻¹ J)ᵀ by one Cholesky factorisation (compiled, the cycle's own,
    ``cycle_kernel``; LU should rounding break it). Each singular value σ of J maps to
    σ / (σ² + λ²) ≤ 1 / (2λ): bounded through singularities.
    """
    J = np.ascontiguousarray(jacobian, dtype=np.float64)
    if J.ndim != 2:
        raise ValueError(f"jacobian: expected a 2-D array, got shape {J.shape}")
    result: FloatArray = _kernel.damped_pseudo_inverse(J, float(damping))
    return result


def project_null_space(
    jacobian: FloatArray, pseudo_inverse: FloatArray, vector: FloatArray
) -> FloatArray:
    """N z = z − J⁺ (J z) (Eq. 4), without forming N; a new array.

    With a damped J⁺ (λ > 0) N is not an exact projector: J N = λ² (J Jᵀ + λ² I)⁻¹ J, a
    residual of at most λ²/σ_min per unit of the projected vector.
    """
    result: FloatArray = _kernel.project_null_space(
        np.ascontiguousarray(jacobian, dtype=np.float64),
        np.ascontiguousarray(pseudo_inverse, dtype=np.float64),
        np.ascontiguousarray(vector, dtype=np.float64),
    )
    return result


def scale_to_max_abs(vector: FloatArray, limit: float) -> bool:
    """Scale ``vector`` in place, uniformly, so that no element exceeds ``limit`` in magnitude.

    Uniform scaling keeps the direction, so a null-space vector stays in the null space.
    Returns True when it was scaled. ``vector``: a float64 numpy array.
    """
    if not (isinstance(vector, np.ndarray) and vector.dtype == np.float64):
        raise TypeError("vector: expected a float64 numpy array (scaled in place)")
    return bool(_kernel.scale_to_max_abs(vector, float(limit)))


def joint_velocity(
    jacobian: FloatArray,
    twist: FloatArray,
    reshaping: FloatArray | None = None,
    *,
    damping: float,
    null_space_damping: float,
    qdot_max: float,
) -> FloatArray:
    """q̇ = J⁺ ẋ + s(N z) of every law (module docstring), rad/s, before the joint limits.

    jacobian (6, n); twist ẋ (6,); reshaping z (n,) or None (naive law: q̇ = J⁺ ẋ);
    damping λ of J⁺ (Eq. 2) and null_space_damping λ_N of the J⁺ inside N (Eq. 4; equal
    to λ for the literal reading); qdot_max (rad/s) bounds every joint of s(N z).
    The controller's cycle computes exactly this (``cycle_kernel.joint_velocity``).
    """
    J = np.ascontiguousarray(jacobian, dtype=np.float64)
    x = np.ascontiguousarray(twist, dtype=np.float64)
    has_reshaping = reshaping is not None
    z = np.ascontiguousarray(reshaping if has_reshaping else np.zeros(J.shape[1]), np.float64)
    task, reshaped = _kernel.joint_velocity(
        J, x, z, has_reshaping, float(damping), float(null_space_damping), float(qdot_max)
    )
    result: FloatArray = task + reshaped
    return result


# ----------------------------------------------------------------------------- Eq. (3)–(5)


@compiled
def _learned_descent(
    q: FloatArray,
    position: FloatArray,
    record_q: FloatArray,
    record_position: FloatArray,
    weights: FloatArray,
    gain_numerator: float,
    w2: float,
) -> FloatArray:
    """z = g · w ⊙ (q*_rec − q̂), g = (q̇_max w1) / (‖p*_rec − p̂‖ + w2): see LearnedLaw."""
    dx = record_position[0] - position[0]
    dy = record_position[1] - position[1]
    dz = record_position[2] - position[2]
    gain = gain_numerator / (math.sqrt(dx * dx + dy * dy + dz * dz) + w2)
    z = np.empty(q.shape[0])
    for i in range(q.shape[0]):
        z[i] = gain * weights[i] * (record_q[i] - q[i])
    return z


@dataclass(frozen=True)
class LearnedLaw:
    """Eq. (3)–(5): the reshaping vector z = −∇f toward the closest record (x held at x̂).

        f(x, q) = q̇_max · w1 / (‖p*_rec − p‖ + w2) · ‖(q*_rec − q) ⊘ q_range‖²

    gradient "normalised" (default, ``docs/method.md`` "reading, revised"): the gradient in
    the normalised joints u = q ⊘ q_range, z = −∇_u f = g · (2 ⊘ q_range) ⊙ (q*_rec − q̂),
    a joint velocity (rad/s); "joint": the literal z = −∇_q f = g · (2 ⊘ q_range²) ⊙
    (q*_rec − q̂) (1/s). g = q̇_max w1 / (‖p*_rec − p̂‖ + w2) does not depend on q because x
    is held at x̂. The controller then adds s(N z) to the naive J⁺ ẋ (:func:`joint_velocity`).

    q_range: joint ranges q_max − q_min (rad, (n,)); w1, w2 in m; qdot_max in rad/s.
    """

    q_range: FloatArray
    w1: float
    w2: float
    qdot_max: float
    gradient: str = "normalised"
    weights: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        q_range = np.array(self.q_range, dtype=np.float64)
        if q_range.ndim != 1 or not (np.isfinite(q_range).all() and (q_range > 0.0).all()):
            raise ParameterError(f"q_range: expected positive joint ranges, got {q_range}")
        if self.gradient == "normalised":
            weights = 2.0 / q_range  # −∇_u f, u = q ⊘ q_range
        elif self.gradient == "joint":
            weights = 2.0 / (q_range * q_range)  # −∇_q f
        else:
            raise ParameterError(
                f"learned_gradient: expected one of {list(LEARNED_GRADIENTS)}, "
                f"got {self.gradient!r}"
            )
        for array in (q_range, weights):
            array.setflags(write=False)
        object.__setattr__(self, "q_range", q_range)
        object.__setattr__(self, "weights", weights)

    @classmethod
    def from_params(cls, params: ControllerParams, q_range: FloatArray) -> LearnedLaw:
        """The law with the controller's w1, w2, q̇_max and learned_gradient."""
        return cls(
            q_range=q_range,
            w1=params.learned_w1,
            w2=params.learned_w2,
            qdot_max=params.qdot_max,
            gradient=params.learned_gradient,
        )

    def descent(
        self,
        q: FloatArray,
        position: FloatArray,
        record_q: FloatArray,
        record_position: FloatArray,
    ) -> FloatArray:
        """z = −∇f at (x̂, q̂) (see the class docstring): a new (n,) array.

        q, position: q̂ (rad) and the tip position p̂ (m); record_q, record_position: the
        record's q*_rec and p*_rec. float64 arrays (the controller's own state and records;
        compiled code: one call costs about a microsecond).
        """
        z: FloatArray = _learned_descent(
            q,
            position,
            record_q,
            record_position,
            self.weights,
            self.qdot_max * self.w1,
            self.w2,
        )
        return z


# ----------------------------------------------------------------------------- null space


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

    Gains in 1/s; the result in m/s and rad/s, base frame (e: :func:`pose_error`).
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


@dataclass(frozen=True)
class NullSpaceLaw:
    """Null-space control (reading of ``docs/method.md``): the handle force reshapes the arm
    as a force on the elbow while the tip holds the pose captured on entering the mode.

        ẋ = [K_p e_p; K_o e_o] (each part saturated),   z = c_ns J_elbowᵀ R f

    then q̇ = J⁺ ẋ + s(N z) (:func:`joint_velocity`). gain c_ns in rad/(N·m·s);
    position_gain K_p and orientation_gain K_o in 1/s; speeds in m/s and rad/s;
    handle_rotation R (3, 3): handle frame → base frame. A force on the tip itself could
    not reshape the arm: N J_tipᵀ f ≈ 0.
    """

    gain: float
    position_gain: float
    orientation_gain: float
    max_linear_speed: float
    max_angular_speed: float
    handle_rotation: FloatArray

    @classmethod
    def from_params(cls, params: ControllerParams) -> NullSpaceLaw:
        """The law with the controller's null-space gains, speed limits and handle frame."""
        return cls(
            gain=params.null_space_gain,
            position_gain=params.null_space_position_gain,
            orientation_gain=params.null_space_orientation_gain,
            max_linear_speed=params.max_linear_speed,
            max_angular_speed=params.max_angular_speed,
            handle_rotation=params.handle_rotation,
        )

    def hold_twist(
        self, state: KinematicState, hold_position: FloatArray, hold_rotation: FloatArray
    ) -> FloatArray:
        """ẋ: the feedback twist from the tip pose of ``state`` toward the held pose."""
        return pose_hold_twist(
            state.tip_position,
            state.tip_rotation,
            hold_position,
            hold_rotation,
            position_gain=self.position_gain,
            orientation_gain=self.orientation_gain,
            max_linear_speed=self.max_linear_speed,
            max_angular_speed=self.max_angular_speed,
        )

    def reshaping(self, state: KinematicState, wrench: FloatArray) -> FloatArray:
        """z = c_ns J_elbowᵀ R f: the handle force f (N, handle frame; ``wrench[:3]``) taken
        in the base frame as a force on the elbow (a new (n,) array)."""
        force = self.handle_rotation @ wrench[:3]
        z: FloatArray = self.gain * (state.elbow_jacobian.T @ force)
        return z
