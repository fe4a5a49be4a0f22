"""Rotations, in every convention met in ltsc: matrices, quaternions, roll-pitch-yaw, vectors.

A rotation matrix R (3, 3) has the rotated frame's axes as columns (base ← frame).
Quaternions are (x, y, z, w) as in ROS messages and pose library files; viser's (w, x, y, z)
order has its own two functions. Roll-pitch-yaw is URDF's: R = Rz(yaw) Ry(pitch) Rx(roll).
The rotation vector is axis · angle (rad, angle in [0, π]), the SO(3) logarithm.

The matrix → quaternion conversion is closed form (Shepperd's method) in plain floats: it
runs on periodic paths (the controller's ``ee_pose`` at 250 Hz, every published record).
``pinocchio.Quaternion(R)`` from a numpy matrix leaks about 80 bytes per call in pinocchio
4.1 (the controller's memory grew 1.17 MB/min), so it is not used; roll-pitch-yaw and the
logarithm come from pinocchio (``pin.rpy.rpyToMatrix``, ``pin.log3``: no leak measured).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ltsc_control.core.errors import NonFiniteInputError, ParameterError

FloatArray = npt.NDArray[np.float64]

MIN_QUATERNION_NORM = 1e-9  # below this a quaternion has no direction: rejected
ROTATION_TOLERANCE = 1e-6  # max |R^T R - I| and |det R - 1| accepted as a rotation matrix
_IDENTITY = np.eye(3)


def quaternion_xyzw(rotation: npt.ArrayLike) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w ≥ 0, of a finite rotation matrix, as floats.

    Shepperd's method: of 4w², 4x², 4y², 4z² (1 + trace R, 1 + 2 R_ii − trace R) the
    largest is taken as the square root and divided by, so nothing cancels near 180°.
    About 1.5 µs; allocates only floats (no leak: see the module docstring).
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(
        rotation, dtype=np.float64
    ).tolist()
    trace = r00 + r11 + r22
    if trace >= r00 and trace >= r11 and trace >= r22:
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))  # 4 w
        x, y, z, w = (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))  # 4 x
        x, y, z, w = 0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s
    elif r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))  # 4 y
        x, y, z, w = (r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))  # 4 z
        x, y, z, w = (r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        norm = -norm  # the same rotation with w >= 0
    return x / norm, y / norm, z / norm, w / norm


def rotation_to_quaternion(rotation: npt.ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w), w ≥ 0, of a finite rotation matrix, as an array."""
    return np.array(quaternion_xyzw(rotation), dtype=np.float64)


def unit_quaternion(quaternion: npt.ArrayLike, *, name: str = "quaternion") -> FloatArray:
    """A quaternion (4 numbers, any order) divided by its norm, as a new array.

    Raises ParameterError (not 4 numbers, zero norm) or NonFiniteInputError (NaN/inf),
    naming ``name``.
    """
    try:
        q = np.array(quaternion, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected 4 numbers, got {quaternion!r}") from None
    if q.shape != (4,):
        raise ParameterError(f"{name}: expected 4 numbers, got shape {q.shape}")
    if not np.isfinite(q).all():
        raise NonFiniteInputError(f"{name}: must be finite, got {q.tolist()}")
    norm = float(np.linalg.norm(q))
    if norm < MIN_QUATERNION_NORM:
        raise ParameterError(f"{name}: zero quaternion has no orientation, got {q.tolist()}")
    unit: FloatArray = q / norm
    return unit


def quaternion_to_rotation(xyzw: npt.ArrayLike, *, name: str = "quaternion") -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w); normalised first.

    Raises NonFiniteInputError for NaN/inf and ParameterError for a zero quaternion.
    """
    x, y, z, w = unit_quaternion(xyzw, name=name).tolist()
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ],
        dtype=np.float64,
    )


def rotation_to_wxyz(rotation: npt.ArrayLike) -> FloatArray:
    """Unit quaternion in viser's (w, x, y, z) order, w ≥ 0, of a finite rotation matrix."""
    x, y, z, w = quaternion_xyzw(rotation)
    return np.array((w, x, y, z), dtype=np.float64)


def wxyz_to_rotation(wxyz: npt.ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion in viser's (w, x, y, z) order; normalised first.

    Raises as :func:`quaternion_to_rotation`.
    """
    w, x, y, z = unit_quaternion(wxyz, name="wxyz").tolist()
    return quaternion_to_rotation((x, y, z, w), name="wxyz")


def rpy_to_rotation(rpy: Sequence[float]) -> FloatArray:
    """Rotation (3, 3) of roll, pitch, yaw (rad) as in URDF: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = (float(v) for v in rpy)
    rotation: FloatArray = np.array(pin.rpy.rpyToMatrix(roll, pitch, yaw), dtype=np.float64)
    return rotation


def rotation_vector(rotation: npt.ArrayLike) -> FloatArray:
    """Axis · angle (rad, angle in [0, π]) of a rotation matrix: the SO(3) logarithm."""
    vector: FloatArray = np.asarray(pin.log3(np.asarray(rotation, dtype=np.float64)))
    return vector


def check_rotation_matrix(value: object, *, name: str = "rotation") -> FloatArray:
    """``value`` as a new (3, 3) float array if it is a rotation matrix (orthonormal, det +1,
    within ``ROTATION_TOLERANCE``); raises ParameterError or NonFiniteInputError naming
    ``name``."""
    try:
        R = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected a 3x3 rotation matrix, got {value!r}") from None
    if R.shape != (3, 3):
        raise ParameterError(f"{name}: expected a 3x3 rotation matrix, got shape {R.shape}")
    if not np.isfinite(R).all():
        raise NonFiniteInputError(f"{name}: must be finite")
    orthogonality = float(np.abs(R.T @ R - _IDENTITY).max())
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)  # rules out mirrors
    if orthogonality > ROTATION_TOLERANCE or abs(det - 1.0) > ROTATION_TOLERANCE:
        raise ParameterError(f"{name}: not a rotation matrix (|R^T R - I| = {orthogonality:.3g})")
    return R
