"""Recorded poses (x_rec, q_rec) of learned task space control and Eq. (1).

A record pairs an end-effector pose (tip position in m and rotation matrix, both in the
base frame ``iiwa_link_0``) with the joint configuration (rad) that reached it. Two poses
are *too close* (Eq. 1) when both hold::

    ||p_a - p_b||_2 < 0.15 m (position_threshold)
    ||I - R_a^T R_b||_F < 0.73 (rotation_threshold, about 30 deg)

Recording a pose too close to an existing record overwrites that record (pose and
configuration): :class:`~ltsc_control.core.record_library.RecordLibrary` does it; files of
records are :mod:`~ltsc_control.core.library_file`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.rotations import (
    check_rotation_matrix,
    quaternion_to_rotation,
    rotation_to_quaternion,
)

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class RecordThresholds:
    """Eq. (1) thresholds: two poses are too close when both metrics are below these."""

    position_threshold: float = param(
        0.15,
        unit="m",
        description="too close if the tip positions are nearer than this (Euclidean)",
        equation="Eq. (1)",
        minimum=0.0,
        exclusive_minimum=True,
    )
    rotation_threshold: float = param(
        0.73,
        unit="1 (Frobenius norm)",
        description="too close if ||I - R_a^T R_b||_F is below this (0.73 ~ 30 deg)",
        equation="Eq. (1)",
        minimum=0.0,
        maximum=2.0 * math.sqrt(2.0),
        exclusive_minimum=True,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


# ----------------------------------------------------------------------------- Eq. (1)


def pose_dissimilarity(
    p_a: npt.ArrayLike, R_a: npt.ArrayLike, p_b: npt.ArrayLike, R_b: npt.ArrayLike
) -> tuple[float, float]:
    """Eq. (1) metrics of two poses: ``(||p_a - p_b||_2 [m], ||I - R_a^T R_b||_F [1])``.

    Positions (3,) in m and rotations (3, 3) in one common frame (the base frame).
    """
    pa = np.asarray(p_a, dtype=np.float64)
    pb = np.asarray(p_b, dtype=np.float64)
    Ra = np.asarray(R_a, dtype=np.float64)
    Rb = np.asarray(R_b, dtype=np.float64)
    d_pos = float(np.linalg.norm(pa - pb))
    d_rot = float(np.linalg.norm(np.eye(3) - Ra.T @ Rb))  # Frobenius norm of I - R_delta
    return d_pos, d_rot


def too_close(
    p_a: npt.ArrayLike,
    R_a: npt.ArrayLike,
    p_b: npt.ArrayLike,
    R_b: npt.ArrayLike,
    thresholds: RecordThresholds | None = None,
) -> bool:
    """Eq. (1): both d_pos < position_threshold and d_rot < rotation_threshold."""
    limits = thresholds if thresholds is not None else RecordThresholds()
    d_pos, d_rot = pose_dissimilarity(p_a, R_a, p_b, R_b)
    return d_pos < limits.position_threshold and d_rot < limits.rotation_threshold


# ----------------------------------------------------------------------------- records


@dataclass(frozen=True, eq=False)
class PoseRecord:
    """One recorded pair (x_rec, q_rec).

    position: tip position (3,) in m, base frame. rotation: tip rotation (3, 3), base frame.
    q: joint configuration (nq,) in rad. stamp_ns: time of recording in ns (ROS time).
    Arrays are validated, copied and made read-only on construction.
    """

    position: FloatArray
    rotation: FloatArray
    q: FloatArray
    stamp_ns: int = 0

    def __post_init__(self) -> None:
        position = _finite_vector(self.position, 3, "PoseRecord.position")
        rotation = check_rotation_matrix(self.rotation, name="PoseRecord.rotation")
        try:
            q = np.array(self.q, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(f"PoseRecord.q: expected numbers, got {self.q!r}") from None
        if q.ndim != 1 or q.size == 0:
            raise ParameterError(f"PoseRecord.q: expected a 1-D configuration, got {q.shape}")
        if not np.isfinite(q).all():
            raise NonFiniteInputError(f"PoseRecord.q: must be finite, got {q.tolist()}")
        if isinstance(self.stamp_ns, bool) or not isinstance(self.stamp_ns, (int, np.integer)):
            raise ParameterError(f"PoseRecord.stamp_ns: expected an integer, got {self.stamp_ns!r}")
        if self.stamp_ns < 0:
            raise ParameterError(f"PoseRecord.stamp_ns: must be >= 0, got {self.stamp_ns}")
        for array in (position, rotation, q):
            array.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "stamp_ns", int(self.stamp_ns))

    @classmethod
    def from_quaternion(
        cls,
        position: npt.ArrayLike,
        quaternion_xyzw: npt.ArrayLike,
        q: npt.ArrayLike,
        stamp_ns: int = 0,
    ) -> PoseRecord:
        """A record from a quaternion (x, y, z, w), normalised; zero or non-finite is rejected."""
        rotation = quaternion_to_rotation(quaternion_xyzw)
        return cls(np.asarray(position, dtype=np.float64), rotation, np.asarray(q), stamp_ns)

    @property
    def quaternion(self) -> FloatArray:
        """Tip orientation as a unit quaternion (x, y, z, w), w >= 0."""
        return rotation_to_quaternion(self.rotation)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PoseRecord):
            return NotImplemented
        return (
            self.stamp_ns == other.stamp_ns
            and np.array_equal(self.position, other.position)
            and np.array_equal(self.rotation, other.rotation)
            and np.array_equal(self.q, other.q)
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: equal by value, not hashable


def _finite_vector(value: Any, length: int, where: str) -> FloatArray:
    """``value`` as a new float array of ``length`` finite numbers; raises naming ``where``."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: expected {length} numbers, got {value!r}") from None
    if arr.shape != (length,):
        raise ParameterError(f"{where}: expected {length} numbers, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(f"{where}: must be finite, got {arr.tolist()}")
    return arr
