"""Rotations: the closed-form quaternion against an independent calculation, the other
conventions, validation, and no memory growth on the periodic paths."""

from __future__ import annotations

import gc
import math
import tracemalloc

import numpy as np
import pytest
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.rotations import (
    check_rotation_matrix,
    quaternion_to_rotation,
    quaternion_xyzw,
    rotation_to_quaternion,
    rotation_to_wxyz,
    rotation_vector,
    rpy_to_rotation,
    unit_quaternion,
    wxyz_to_rotation,
)
from record_helpers import random_rotations, rot
from scipy.spatial.transform import Rotation


def axis_angle_quaternion(axis: np.ndarray, angle: float) -> np.ndarray:
    """(x, y, z, w) = (sin(θ/2) u, cos(θ/2)) written from the definition, w >= 0."""
    u = axis / np.linalg.norm(axis)
    q = np.append(math.sin(angle / 2) * u, math.cos(angle / 2))
    return q if q[3] >= 0 else -q


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """R = I + sin θ K + (1 − cos θ) K² (K: the cross-product matrix of the unit axis)."""
    x, y, z = axis / np.linalg.norm(axis)
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_quaternion_of_a_rotation_matrix_against_axis_angle_and_scipy() -> None:
    """Shepperd's closed form against the axis-angle definition (matrices by Rodrigues'
    formula) and scipy, over random axes and angles including 0, near and at 180°, where
    each of its four branches is taken."""
    rng = np.random.default_rng(1)
    angles = [0.0, 1e-9, 0.5, 2.0, math.pi - 1e-7, math.pi, *rng.uniform(0, math.pi, 300)]
    axes = [np.eye(3)[0], np.eye(3)[1], np.eye(3)[2], *rng.normal(size=(300, 3))]
    for i, angle in enumerate(angles):
        axis = axes[i % len(axes)]
        R = rodrigues(axis, angle)
        expected = axis_angle_quaternion(axis, angle)
        q = rotation_to_quaternion(R)
        assert q[3] >= 0.0
        if abs(q[3]) < 1e-12:  # 180°: q and −q are the same rotation, w = 0 either way
            expected = expected if expected @ q >= 0 else -expected
        np.testing.assert_allclose(q, expected, atol=1e-12)
        by_scipy = Rotation.from_matrix(R).as_quat()  # (x, y, z, w)
        np.testing.assert_allclose(abs(float(q @ by_scipy)), 1.0, atol=1e-12)
        assert quaternion_xyzw(R) == tuple(q.tolist())
        assert all(type(v) is float for v in quaternion_xyzw(R))


def test_quaternion_conversions_round_trip_and_validate() -> None:
    rng = np.random.default_rng(4)
    for R in [*random_rotations(rng, 200), rot("x", 180.0), rot("y", 180.0), rot("z", 180.0)]:
        quat = rotation_to_quaternion(R)
        assert quat[3] >= 0.0
        assert np.linalg.norm(quat) == pytest.approx(1.0)
        np.testing.assert_allclose(quaternion_to_rotation(quat), R, atol=1e-12)
        w, x, y, z = rotation_to_wxyz(R)
        np.testing.assert_array_equal((x, y, z, w), quat)
        np.testing.assert_allclose(wxyz_to_rotation((w, x, y, z)), R, atol=1e-12)
    np.testing.assert_allclose(quaternion_to_rotation([0, 0, 0, 2.0]), np.eye(3))
    np.testing.assert_allclose(unit_quaternion([0, 3.0, 0, 4.0]), [0, 0.6, 0, 0.8])
    with pytest.raises(ParameterError, match="zero quaternion"):
        quaternion_to_rotation([0, 0, 0, 0])
    with pytest.raises(NonFiniteInputError):
        quaternion_to_rotation([0, 0, np.nan, 1])
    with pytest.raises(ParameterError, match="target: expected 4 numbers"):
        unit_quaternion([1.0, 0.0, 0.0], name="target")


@pytest.mark.parametrize(
    "rpy", [(0.0, 0.0, 0.0), (0.3, -1.2, 2.5), (np.pi, 0.0, 0.0), (0.0, np.pi / 2, 0.1)]
)
def test_rpy_is_urdf_rz_ry_rx_and_the_rotation_vector_its_logarithm(rpy: tuple) -> None:
    roll, pitch, yaw = rpy
    expected = rodrigues(np.eye(3)[2], yaw) @ rodrigues(np.eye(3)[1], pitch)
    expected = expected @ rodrigues(np.eye(3)[0], roll)
    R = rpy_to_rotation(rpy)
    np.testing.assert_allclose(R, expected, atol=1e-12)
    v = rotation_vector(R)
    angle = float(np.linalg.norm(v))
    assert angle <= np.pi + 1e-12
    if angle > 1e-9:
        np.testing.assert_allclose(rodrigues(v, angle), R, atol=1e-9)
    # URDF: a yaw of 90° maps x to y, a roll of 90° maps y to z
    np.testing.assert_allclose(
        rpy_to_rotation((0.0, 0.0, np.pi / 2)) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )
    np.testing.assert_allclose(
        rpy_to_rotation((np.pi / 2, 0.0, 0.0)) @ [0, 1, 0], [0, 0, 1], atol=1e-15
    )


def test_check_rotation_matrix_refuses_mirrors_scales_and_garbage() -> None:
    np.testing.assert_array_equal(check_rotation_matrix(rot("z", 30.0)), rot("z", 30.0))
    for bad, error in (
        (np.diag([1.0, 1.0, -1.0]), ParameterError),  # a mirror: orthogonal, det −1
        (1.01 * np.eye(3), ParameterError),
        (np.eye(2), ParameterError),
        ("not a matrix", ParameterError),
        (np.full((3, 3), np.nan), NonFiniteInputError),
    ):
        with pytest.raises(error, match="R_x"):
            check_rotation_matrix(bad, name="R_x")


def _resident_bytes() -> int:
    with open("/proc/self/statm", encoding="ascii") as statm:
        return int(statm.read().split()[1]) * 4096


@pytest.mark.parametrize("calls", [300_000])
def test_the_periodic_quaternion_conversion_does_not_grow_memory(calls: int) -> None:
    """pinocchio 4.1's Quaternion(R) leaked ~80 B a call (24 MB here); the closed form
    keeps both the Python heap (tracemalloc) and the process (RSS) flat."""
    R = np.ascontiguousarray(rot("x", 20.0) @ rot("z", -50.0))
    for _ in range(10_000):
        quaternion_xyzw(R)
    gc.collect()
    rss_before = _resident_bytes()
    tracemalloc.start()
    heap_before = tracemalloc.get_traced_memory()[0]
    for _ in range(calls // 3):
        quaternion_xyzw(R)
    heap_after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    for _ in range(calls - calls // 3):
        quaternion_xyzw(R)
    gc.collect()
    growth = _resident_bytes() - rss_before
    assert heap_after - heap_before < 10_000  # bytes
    assert growth < 2_000_000, f"RSS grew {growth} B over {calls} conversions"
