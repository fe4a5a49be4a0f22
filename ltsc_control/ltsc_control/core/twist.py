"""Force to commanded twist: ẋ_cmd = [c_p f; c_o τ], each part norm-saturated.

The handle wrench ``[f (3) N; τ (3) N·m]`` is measured in the handle (sensor) frame and
rotated into the base frame ``iiwa_link_0`` by ``handle_rotation_rpy``. The gains are the
reading of ``shared/method.md``: c_p = 1.4 mm/(N·s), c_o = 1.0 °/(N·m·s); they are given
in those units and converted to SI once. Saturation scales the linear and the angular
part separately to at most 0.035 m/s and 0.026 rad/s, keeping each direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from ltsc_control.core.errors import NonFiniteInputError
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.rotations import rpy_to_rotation

FloatArray = npt.NDArray[np.float64]

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class TwistParams:
    """Gains and limits of the force → twist map (see the module docstring)."""

    force_gain_mm_per_n_s: float = param(
        1.4,
        unit="mm/(N·s)",
        description="c_p: commanded tip speed per handle force (paper unit, converted to m)",
        equation="v_cmd = c_p f",
        minimum=0.0,
    )
    torque_gain_deg_per_n_m_s: float = param(
        1.0,
        unit="°/(N·m·s)",
        description="c_o: commanded tip angular speed per handle torque (converted to rad)",
        equation="ω_cmd = c_o τ",
        minimum=0.0,
    )
    max_linear_speed: float = param(
        0.035,
        unit="m/s",
        description="saturation of |v_cmd| (norm, direction kept)",
        equation="|v_cmd| <= 0.035 m/s",
        minimum=0.0,
    )
    max_angular_speed: float = param(
        0.026,
        unit="rad/s",
        description="saturation of |ω_cmd| (norm, direction kept)",
        equation="|ω_cmd| <= 0.026 rad/s",
        minimum=0.0,
    )
    handle_rotation_rpy: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0),
        unit="rad",
        description="roll, pitch, yaw of the handle (sensor) frame in the base frame",
        equation="[f; τ]_base = blockdiag(R, R) [f; τ]_handle",
        minimum=-_TWO_PI,
        maximum=_TWO_PI,
        length=3,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def force_gain(self) -> float:
        """c_p in m/(N·s)."""
        return self.force_gain_mm_per_n_s * 1e-3

    @property
    def torque_gain(self) -> float:
        """c_o in rad/(N·m·s)."""
        return math.radians(self.torque_gain_deg_per_n_m_s)

    @cached_property
    def handle_rotation(self) -> FloatArray:
        """Rotation (3, 3) from the handle frame to the base frame (read-only)."""
        rotation = rpy_to_rotation(self.handle_rotation_rpy)
        rotation.setflags(write=False)
        return rotation

    @cached_property
    def wrench_to_twist_matrix(self) -> FloatArray:
        """blockdiag(c_p R, c_o R), (6, 6): handle wrench → unsaturated base twist."""
        matrix = np.zeros((6, 6))
        matrix[:3, :3] = self.force_gain * self.handle_rotation
        matrix[3:, 3:] = self.torque_gain * self.handle_rotation
        matrix.setflags(write=False)
        return matrix


def saturate_norm(vector: FloatArray, limit: float) -> bool:
    """Scale ``vector`` in place so that its 2-norm is at most ``limit``; keep its direction.

    Returns True when it was scaled. ``vector`` must be finite; a huge one (whose norm
    overflows) is scaled by its largest component first.
    """
    try:
        norm = math.hypot(*vector.tolist())  # no intermediate overflow of the squares
    except OverflowError:
        norm = math.inf
    if norm <= limit:
        return False
    if math.isinf(norm):  # the norm itself overflows: bring the vector to order 1 first
        vector /= float(abs(vector).max())
        norm = math.hypot(*vector.tolist())
    vector *= limit / norm
    return True


def wrench_to_twist(wrench: npt.ArrayLike, params: TwistParams) -> FloatArray:
    """Commanded tip twist [v (m/s); ω (rad/s)] in the base frame from a handle wrench.

    wrench: [f (3) N; τ (3) N·m] in the handle frame. v = c_p R f and ω = c_o R τ, each
    norm-saturated (max_linear_speed, max_angular_speed) keeping its direction.
    Raises ValueError for a wrong shape and NonFiniteInputError for NaN/inf.
    """
    w = np.asarray(wrench, dtype=np.float64)
    if w.shape != (6,):
        raise ValueError(f"wrench: expected shape (6,), got {w.shape}")
    # Six scalars: plain float arithmetic is several times cheaper than numpy calls here
    # (the controller calls this every cycle). A NaN/inf makes the sum non-finite.
    if not math.isfinite(sum(w.tolist())) and not np.isfinite(w).all():
        raise NonFiniteInputError(f"wrench: must be finite, got {w.tolist()}")
    twist: FloatArray = params.wrench_to_twist_matrix @ w
    vx, vy, vz, wx, wy, wz = twist.tolist()
    linear = vx * vx + vy * vy + vz * vz
    angular = wx * wx + wy * wy + wz * wz
    if not math.isfinite(linear + angular):  # a finite but huge wrench overflowed
        twist = _overflowed_twist(w, params)
        saturate_norm(twist[:3], params.max_linear_speed)
        saturate_norm(twist[3:], params.max_angular_speed)
        return twist
    limit = params.max_linear_speed
    if linear > limit * limit:
        twist[:3] *= limit / math.sqrt(linear)
    limit = params.max_angular_speed
    if angular > limit * limit:
        twist[3:] *= limit / math.sqrt(angular)
    return twist


def _overflowed_twist(w: FloatArray, params: TwistParams) -> FloatArray:
    """Saturated twist of a finite wrench whose product with the gains overflowed."""
    twist = np.zeros(6)
    parts = (
        (slice(0, 3), params.force_gain, params.max_linear_speed),
        (slice(3, 6), params.torque_gain, params.max_angular_speed),
    )
    for part, gain, limit in parts:
        scale = float(np.max(np.abs(w[part])))
        if gain == 0.0 or scale == 0.0:
            continue
        direction = params.handle_rotation @ (w[part] / scale)  # order 1: cannot overflow
        small = gain * direction
        if float(small @ small) * scale * scale <= limit * limit:
            twist[part] = small * scale  # finite after all (the other part overflowed)
        else:
            twist[part] = direction * (limit / math.sqrt(float(direction @ direction)))
    return twist
