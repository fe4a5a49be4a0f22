"""Poses and records the tests of records, record_library and library_file share."""

from __future__ import annotations

import math

import numpy as np
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.rotations import quaternion_to_rotation

R0 = np.eye(3)
P0 = np.array([0.5, 0.0, 0.3])


def shift(dx: float, dy: float, dz: float) -> np.ndarray:
    return P0 + np.array([dx, dy, dz], dtype=float)


def rot(axis: str, degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def random_rotations(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    quats = rng.normal(size=(n, 4))
    return [quaternion_to_rotation(q) for q in quats]


def record(p=P0, R=R0, q_value: float = 0.0, stamp: int = 0) -> PoseRecord:
    return PoseRecord(np.asarray(p, dtype=float), R, np.full(7, q_value), stamp)
