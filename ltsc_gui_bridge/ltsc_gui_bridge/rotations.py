"""Rotations in the conventions met here: URDF roll-pitch-yaw, viser's (w, x, y, z) and
ROS's (x, y, z, w) quaternions, matrices whose columns are the rotated axes."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def rpy_to_rotation(rpy: Sequence[float]) -> FloatArray:
    """Rotation (3, 3) of roll, pitch, yaw (rad) as in URDF: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = (float(v) for v in rpy)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def wxyz_to_rotation(wxyz: npt.ArrayLike) -> FloatArray:
    """Rotation (3, 3) of a quaternion in viser's (w, x, y, z) order; normalised first."""
    q = np.asarray(wxyz, dtype=np.float64)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_to_wxyz(rotation: npt.ArrayLike) -> FloatArray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix."""
    R = np.asarray(rotation, dtype=np.float64)
    trace = float(np.trace(R))
    k = int(np.argmax((trace, R[0, 0], R[1, 1], R[2, 2])))
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + R[0, 0] - R[1, 1] - R[2, 2], 0.0))
        q = [(R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 + R[1, 1] - R[0, 0] - R[2, 2], 0.0))
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 + R[2, 2] - R[0, 0] - R[1, 1], 0.0))
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4]
    out: FloatArray = np.array(q, dtype=np.float64) / np.linalg.norm(q)
    return out if out[0] >= 0.0 else -out


def rotation_vector(rotation: npt.ArrayLike) -> FloatArray:
    """Axis · angle (rad, angle in [0, π]) of a rotation matrix (the SO(3) logarithm)."""
    R = np.asarray(rotation, dtype=np.float64)
    w, x, y, z = rotation_to_wxyz(R)
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return np.zeros(3)
    angle = 2.0 * math.atan2(s, w)
    return np.array([x, y, z]) * (angle / s)


def rotation_to_xyzw(rotation: npt.ArrayLike) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (ROS order)."""
    w, x, y, z = rotation_to_wxyz(rotation)
    return (float(x), float(y), float(z), float(w))
