"""The virtual handle: a spring from a rest pose to a dragged pose gives a force and a torque.

A person drags a gizmo in the browser; its displacement from rest, expressed in the handle
frame, becomes the wrench a hand would apply to the real handle on the F/T sensor:

    f = k_f · R_restᵀ (p − p_rest)        (N; k_f in N/m)
    τ = k_τ · log(R_restᵀ R)              (N·m; k_τ in N·m/rad, rotation vector in the handle frame)

Each is norm-capped (direction kept) so the simulated sensor stays within its range.
No ROS here: the node publishes the result on ``handle/applied_wrench``.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from ltsc_control.core.rotations import (
    rotation_to_wxyz,
    rotation_vector,
    rpy_to_rotation,
    wxyz_to_rotation,
)

FloatArray = npt.NDArray[np.float64]


def _cap_norm(vector: FloatArray, limit: float) -> FloatArray:
    norm = float(np.linalg.norm(vector))
    return vector * (limit / norm) if norm > limit else vector


@dataclass(frozen=True)
class HandleSpring:
    """Spring constants and caps of the virtual handle, and its rest pose (base frame).

    stiffness: N/m; torque_stiffness: N·m/rad; max_force: N; max_torque: N·m.
    rest_position (3,) m and rest_rotation (3, 3): the handle frame at rest, in the base frame.
    """

    stiffness: float
    torque_stiffness: float
    max_force: float
    max_torque: float
    rest_position: FloatArray
    rest_rotation: FloatArray

    @classmethod
    def create(
        cls,
        *,
        stiffness: float,
        torque_stiffness: float,
        max_force: float,
        max_torque: float,
        rest_position: Sequence[float],
        rest_rpy: Sequence[float],
    ) -> HandleSpring:
        return cls(
            stiffness=float(stiffness),
            torque_stiffness=float(torque_stiffness),
            max_force=float(max_force),
            max_torque=float(max_torque),
            rest_position=np.asarray(rest_position, dtype=np.float64).reshape(3),
            rest_rotation=rpy_to_rotation(rest_rpy),
        )

    @property
    def rest_wxyz(self) -> FloatArray:
        """Rest orientation as viser's (w, x, y, z) quaternion."""
        return rotation_to_wxyz(self.rest_rotation)

    def wrench(self, position: npt.ArrayLike, rotation: npt.ArrayLike) -> FloatArray:
        """[f (3) N; τ (3) N·m] in the handle frame for the dragged pose (base frame).

        A non-finite pose gives a zero wrench (never pushes the robot with garbage).
        """
        p = np.asarray(position, dtype=np.float64).reshape(3)
        R = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
            return np.zeros(6)
        force = self.stiffness * (self.rest_rotation.T @ (p - self.rest_position))
        torque = self.torque_stiffness * rotation_vector(self.rest_rotation.T @ R)
        return np.concatenate(
            [_cap_norm(force, self.max_force), _cap_norm(torque, self.max_torque)]
        )

    def wrench_from_wxyz(self, position: npt.ArrayLike, wxyz: npt.ArrayLike) -> FloatArray:
        """:meth:`wrench` for a viser gizmo pose (position, (w, x, y, z) quaternion)."""
        q = np.asarray(wxyz, dtype=np.float64)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
            return np.zeros(6)
        return self.wrench(position, wxyz_to_rotation(q))


@dataclass(frozen=True)
class GripSnapshot:
    """The gizmo as the publisher sees it: held or not, the latest pose, a release to report.

    position (3,) m and wxyz (w, x, y, z): the dragged handle frame in the base frame.
    released: the handle was let go since the last snapshot (publish one zero wrench).
    """

    held: bool
    position: FloatArray
    wxyz: FloatArray
    released: bool


class HandleGrip:
    """Thread-safe state of the virtual handle between the browser and the wrench publisher.

    The GUI thread calls :meth:`grab`, :meth:`move` and :meth:`release`; the node's timer
    calls :meth:`snapshot`. A grab remembers the client, so a browser that disconnects while
    dragging lets go of the handle (:meth:`release_client`).
    """

    def __init__(self, rest_position: npt.ArrayLike, rest_wxyz: npt.ArrayLike) -> None:
        self._lock = threading.Lock()
        self._rest_position = np.asarray(rest_position, dtype=np.float64).reshape(3).copy()
        self._rest_wxyz = np.asarray(rest_wxyz, dtype=np.float64).reshape(4).copy()
        self._position = self._rest_position.copy()
        self._wxyz = self._rest_wxyz.copy()
        self._holder: int | None = None
        self._held = False
        self._released = False

    def grab(self, position: npt.ArrayLike, wxyz: npt.ArrayLike, client_id: int | None) -> None:
        with self._lock:
            self._held = True
            self._holder = client_id
            self._set_pose(position, wxyz)

    def move(self, position: npt.ArrayLike, wxyz: npt.ArrayLike) -> None:
        with self._lock:
            if self._held:
                self._set_pose(position, wxyz)

    def release(self) -> None:
        """Let go: the pose returns to rest and one zero wrench is due."""
        with self._lock:
            self._held = False
            self._holder = None
            self._position = self._rest_position.copy()
            self._wxyz = self._rest_wxyz.copy()
            self._released = True

    def release_client(self, client_id: int) -> bool:
        """Release if ``client_id`` holds the handle; returns whether it did."""
        with self._lock:
            holding = self._held and self._holder == client_id
        if holding:
            self.release()
        return holding

    @property
    def held(self) -> bool:
        with self._lock:
            return self._held

    def snapshot(self) -> GripSnapshot:
        with self._lock:
            released, self._released = self._released, False
            return GripSnapshot(
                held=self._held,
                position=self._position.copy(),
                wxyz=self._wxyz.copy(),
                released=released,
            )

    def _set_pose(self, position: npt.ArrayLike, wxyz: npt.ArrayLike) -> None:
        self._position = np.asarray(position, dtype=np.float64).reshape(3).copy()
        self._wxyz = np.asarray(wxyz, dtype=np.float64).reshape(4).copy()
