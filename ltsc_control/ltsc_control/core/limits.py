"""Limits applied to every command: joint position, joint velocity, workspace, null space.

- Joint position: commands stay inside the URDF limits shrunk by ``joint_limit_margin_deg``.
  A joint already inside the margin band (e.g. set there by ``set_configuration``) may
  not move further out, and is never pulled back by a jump.
- Joint velocity: ``|q̇_i| <= velocity_limit_fraction · v_max_i`` (URDF). ``uniform``
  scales the whole q̇ by one factor, keeping its direction (so J q̇ keeps the commanded
  direction and a null-space q̇ stays in the null space); ``per_joint`` clips each joint.
- Workspace: the tip stays in an axis-aligned box and/or a sphere (base frame). At the
  boundary the outward component of the commanded linear velocity is removed; the tip
  may slide along the boundary and move back in.
- Null space: reshaping motion (null-space mode, and the learned term q̇_LRN) is scaled
  down, uniformly, so that it stops at the margin band instead of being clipped joint by
  joint, which would break the held tip pose.

Singularities are handled by the damped pseudo-inverse (``laws.damped_pseudo_inverse``):
its gain is at most 1/(2λ), and the velocity limit bounds what is left. :func:`manipulability`
gives √det(J Jᵀ) for status displays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ltsc_control.core import cycle_kernel as _kernel
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import param, validate_fields

FloatArray = npt.NDArray[np.float64]

VELOCITY_LIMIT_MODES = ("uniform", "per_joint")


@dataclass(frozen=True)
class LimitParams:
    """Joint, velocity and workspace limits (see the module docstring)."""

    joint_limit_margin_deg: float = param(
        2.0,
        unit="°",
        description="commands stay this far inside the URDF position limits",
        equation="q_min + m <= q_cmd <= q_max - m",
        minimum=0.0,
        maximum=30.0,
    )
    velocity_limit_fraction: float = param(
        1.0,
        unit="1",
        description="fraction of the URDF joint velocity limits allowed",
        equation="|q̇_i| <= fraction · v_max_i",
        minimum=0.0,
        maximum=1.0,
        exclusive_minimum=True,
    )
    velocity_limit_mode: str = param(
        "uniform",
        unit="",
        description="uniform: scale the whole q̇ (direction kept); per_joint: clip each joint",
        choices=VELOCITY_LIMIT_MODES,
    )
    workspace_box_enabled: bool = param(
        True, unit="", description="keep the tip inside the axis-aligned workspace box"
    )
    workspace_box_min: tuple[float, float, float] = param(
        (-1.0, -1.0, 0.05),
        unit="m",
        description="lower corner of the workspace box (x, y, z), base frame",
        length=3,
    )
    workspace_box_max: tuple[float, float, float] = param(
        (1.0, 1.0, 1.7),
        unit="m",
        description="upper corner of the workspace box (x, y, z), base frame",
        length=3,
    )
    workspace_sphere_enabled: bool = param(
        False, unit="", description="keep the tip inside the workspace sphere"
    )
    workspace_sphere_center: tuple[float, float, float] = param(
        (0.0, 0.0, 0.36),
        unit="m",
        description="centre of the workspace sphere (x, y, z), base frame",
        length=3,
    )
    workspace_sphere_radius: float = param(
        1.2,
        unit="m",
        description="radius of the workspace sphere",
        minimum=0.0,
        exclusive_minimum=True,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        check_workspace_box(self.workspace_box_min, self.workspace_box_max)

    @property
    def joint_limit_margin(self) -> float:
        """Margin inside the URDF position limits, rad."""
        return math.radians(self.joint_limit_margin_deg)


def check_workspace_box(box_min: tuple[float, ...], box_max: tuple[float, ...]) -> None:
    """Raise ParameterError unless box_min < box_max on every axis."""
    for axis, (low, high) in enumerate(zip(box_min, box_max, strict=True)):
        if not low < high:
            raise ParameterError(
                f"workspace_box_max: must exceed workspace_box_min on axis {'xyz'[axis]}, "
                f"got min {low!r} >= max {high!r}"
            )


@dataclass(frozen=True)
class JointLimits:
    """Per-joint bounds used at run time (rad, rad/s), shape (n,) each, read-only.

    lower/upper: URDF limits shrunk by the margin (the band commands stay in);
    hard_lower/hard_upper: URDF limits; velocity: allowed |q̇| per joint.
    center/half_width: the band as centre ± half width; inverse_velocity: 1/velocity.
    The functions below run compiled (``cycle_kernel``): arrays are float64.
    """

    lower: FloatArray
    upper: FloatArray
    hard_lower: FloatArray
    hard_upper: FloatArray
    velocity: FloatArray
    uniform_velocity_scaling: bool
    center: FloatArray
    half_width: FloatArray
    inverse_velocity: FloatArray

    @classmethod
    def from_model(
        cls, q_min: FloatArray, q_max: FloatArray, v_max: FloatArray, params: LimitParams
    ) -> JointLimits:
        """Bounds from URDF limits (q_min, q_max in rad; v_max in rad/s) and ``params``."""
        hard_lower = np.array(q_min, dtype=np.float64)
        hard_upper = np.array(q_max, dtype=np.float64)
        margin = params.joint_limit_margin
        if np.any(hard_upper - hard_lower <= 2.0 * margin):
            raise ParameterError(
                f"joint_limit_margin_deg: {params.joint_limit_margin_deg} ° leaves no range "
                "for at least one joint"
            )
        lower = hard_lower + margin
        upper = hard_upper - margin
        velocity = params.velocity_limit_fraction * np.array(v_max, dtype=np.float64)
        arrays = {
            "lower": lower,
            "upper": upper,
            "hard_lower": hard_lower,
            "hard_upper": hard_upper,
            "velocity": velocity,
            "center": 0.5 * (lower + upper),
            "half_width": 0.5 * (upper - lower),
            "inverse_velocity": 1.0 / velocity,
        }
        for array in arrays.values():
            array.setflags(write=False)
        return cls(uniform_velocity_scaling=params.velocity_limit_mode == "uniform", **arrays)

    bounds: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # All of the above as one read-only (8, n) array, for ``cycle_kernel.joint_command``.
        bounds = _kernel.pack_bounds(
            self.lower,
            self.upper,
            self.hard_lower,
            self.hard_upper,
            self.center,
            self.half_width,
            self.velocity,
            self.inverse_velocity,
        )
        object.__setattr__(self, "bounds", bounds)

    def in_band(self, q: FloatArray) -> bool:
        """True if every joint of ``q`` (rad) is inside the margin band (False for NaN)."""
        return bool(_kernel.in_band(_as_float(q), self.center, self.half_width))


def _as_float(values: FloatArray) -> FloatArray:
    """A C-contiguous float64 view or copy (the compiled functions' argument type)."""
    return np.ascontiguousarray(values, dtype=np.float64)


def _check_in_place(values: FloatArray, name: str) -> None:
    if not (isinstance(values, np.ndarray) and values.dtype == np.float64):
        raise TypeError(f"{name}: expected a float64 numpy array (changed in place)")


def limit_joint_velocity(qdot: FloatArray, limits: JointLimits) -> bool:
    """Bring ``qdot`` (rad/s) inside the velocity limits, in place; True if it was limited.

    Uniform mode scales the whole vector by min_i(v_i / |q̇_i|); per-joint mode clips.
    """
    _check_in_place(qdot, "qdot")
    return bool(
        _kernel.limit_joint_velocity(
            qdot, limits.velocity, limits.inverse_velocity, limits.uniform_velocity_scaling
        )
    )


def clamp_joint_positions(q: FloatArray, q_cmd: FloatArray, limits: JointLimits) -> bool:
    """Clamp ``q_cmd`` (rad) in place to the margin band; True if any joint was clamped.

    A joint of ``q`` (current estimate) already outside the band may stay where it is but
    not move further out; nothing leaves the URDF limits.
    """
    _check_in_place(q_cmd, "q_cmd")
    return bool(
        _kernel.clamp_joint_positions(
            _as_float(q), q_cmd, limits.lower, limits.upper, limits.hard_lower, limits.hard_upper
        )
    )


def null_space_limit_scale(
    q: FloatArray, qdot: FloatArray, cycle_time: float, limits: JointLimits
) -> float:
    """Largest α in [0, 1] such that q + Ts·α·q̇ stays in the margin band for outward joints.

    A joint moving inward (or not at all) never limits α. Scaling a null-space q̇ by α keeps
    the tip pose: reshaping stops at the joint limit instead of breaking the held pose.
    """
    return float(
        _kernel.null_space_limit_scale(
            _as_float(q),
            _as_float(qdot),
            float(cycle_time),
            limits.lower,
            limits.upper,
            limits.center,
            limits.half_width,
        )
    )


def limit_workspace_velocity(
    position: FloatArray, velocity: FloatArray, cycle_time: float, params: LimitParams
) -> bool:
    """Remove, in place, the outward part of the tip velocity (m/s) at the workspace boundary.

    position: tip position (m, base frame). A velocity that would take the tip out of the
    box (per axis) or the sphere (radially) within one cycle is reduced so that the tip
    lands on the boundary; motion along it and back in is kept. An overshoot of up to
    ``WORKSPACE_RECOVERY`` (the tracking is not exact) is pulled back; a tip further
    outside (e.g. set there) only loses its outward motion. Returns True when changed.
    """
    limited = False
    if params.workspace_box_enabled:
        limited = _limit_box(position, velocity, cycle_time, params)
    if params.workspace_sphere_enabled:
        limited = _limit_sphere(position, velocity, cycle_time, params) or limited
    return limited


WORKSPACE_RECOVERY = 1e-6  # m: overshoot corrected back to the boundary (≤ 1 mm/s at 1 kHz)


def _allowed_speed(room: float, cycle_time: float) -> float:
    """Largest speed towards a boundary ``room`` metres away (negative room: beyond it)."""
    if room < -WORKSPACE_RECOVERY:
        return 0.0  # well outside: stop going further, but do not pull back
    return max(room, -WORKSPACE_RECOVERY) / cycle_time


def _limit_box(
    position: FloatArray, velocity: FloatArray, cycle_time: float, params: LimitParams
) -> bool:
    limited = False
    p = position.tolist()  # three scalars: plain floats are cheaper than numpy here
    v = velocity.tolist()
    low, high = params.workspace_box_min, params.workspace_box_max
    for axis in range(3):
        if low[axis] <= p[axis] + cycle_time * v[axis] <= high[axis]:
            continue  # lands inside: nothing to remove on this axis
        upper = _allowed_speed(params.workspace_box_max[axis] - p[axis], cycle_time)
        lower = -_allowed_speed(p[axis] - params.workspace_box_min[axis], cycle_time)
        if v[axis] > upper:
            velocity[axis] = upper
            limited = True
        elif v[axis] < lower:
            velocity[axis] = lower
            limited = True
    return limited


def _limit_sphere(
    position: FloatArray, velocity: FloatArray, cycle_time: float, params: LimitParams
) -> bool:
    offset = position - np.asarray(params.workspace_sphere_center)
    distance = math.sqrt(float(offset @ offset))
    if distance == 0.0:
        return False
    normal = offset / distance
    outward = float(velocity @ normal)
    tangential = velocity - outward * normal
    # Land on the sphere: (d + Ts v_n)² + Ts² |v_t|² = r², so moving along the
    # surface does not creep outward at second order.
    radius = params.workspace_sphere_radius
    step_t = cycle_time * math.sqrt(float(tangential @ tangential))
    reach = math.sqrt(max(radius * radius - step_t * step_t, 0.0))
    if distance > radius + WORKSPACE_RECOVERY:
        allowed = 0.0
    else:
        allowed = _allowed_speed(reach - distance, cycle_time)
    if outward <= allowed:
        return False
    velocity -= (outward - allowed) * normal
    return True


def inside_workspace(position: FloatArray, params: LimitParams, *, tolerance: float = 0.0) -> bool:
    """True if the tip position (m, base frame) is inside every enabled region (+ tolerance)."""
    if params.workspace_box_enabled:
        low = np.asarray(params.workspace_box_min) - tolerance
        high = np.asarray(params.workspace_box_max) + tolerance
        if np.any(position < low) or np.any(position > high):
            return False
    if params.workspace_sphere_enabled:
        offset = position - np.asarray(params.workspace_sphere_center)
        if float(np.linalg.norm(offset)) > params.workspace_sphere_radius + tolerance:
            return False
    return True


def manipulability(jacobian: FloatArray) -> float:
    """Yoshikawa's measure √det(J Jᵀ) (0 at a singularity), for status displays."""
    J = np.asarray(jacobian, dtype=np.float64)
    return math.sqrt(max(0.0, float(np.linalg.det(J @ J.T))))
