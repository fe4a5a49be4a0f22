"""Kinematics of the iiwa + endoscope with pinocchio: tip pose, tip and elbow Jacobians.

All quantities are expressed in the base frame ``iiwa_link_0``. The tip Jacobian is the
6×7 geometric Jacobian of ``endoscope_tip`` in pinocchio's LOCAL_WORLD_ALIGNED convention:
rows ``[v (3); ω (3)]``, the linear rows being the velocity of the tip point, both
expressed in base axes. The elbow is the origin of joint ``iiwa_joint_4``; its Jacobian
is the 3×7 linear part of that joint's Jacobian, also base-aligned.

One :class:`RobotKinematics` owns one pinocchio ``Data``: it is not thread-safe; give each
thread its own instance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ltsc_control.core.errors import ModelError, NonFiniteInputError
from ltsc_control.core.robot_model import (
    DEFAULT_ENDOSCOPE_LENGTH,
    DEFAULT_VARIANT,
    ELBOW_JOINT,
    TIP_FRAME,
    build_urdf,
)

FloatArray = npt.NDArray[np.float64]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_BUILT_BY_COMPUTE = object()  # only RobotKinematics.compute passes this token


def _frozen(array: FloatArray) -> FloatArray:
    """Mark ``array`` read-only so a frozen state cannot be changed through it."""
    array.setflags(write=False)
    return array


@dataclass(frozen=True, slots=True)
class KinematicState:
    """Kinematics of one configuration, all in the base frame; built only by ``compute``.

    q: joint configuration (rad), shape (7,).
    tip_position: tip point (m), shape (3,). tip_rotation: tip orientation, shape (3, 3)
    (columns are the tip axes in base coordinates).
    jacobian: tip Jacobian, shape (6, 7), rows [v (m/s per rad/s); ω (rad/s per rad/s)],
    base-aligned at the tip point (LOCAL_WORLD_ALIGNED).
    elbow_position: origin of joint 4 (m), shape (3,); elbow_jacobian: its linear
    Jacobian (m/s per rad/s), shape (3, 7), base-aligned.
    The arrays are read-only.
    """

    q: FloatArray
    tip_position: FloatArray
    tip_rotation: FloatArray
    jacobian: FloatArray
    elbow_position: FloatArray
    elbow_jacobian: FloatArray
    _token: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self._token is not _BUILT_BY_COMPUTE:
            raise TypeError("KinematicState is built only by RobotKinematics.compute()")

    @property
    def tip_flat(self) -> FloatArray:
        """tip_rotation flattened row-major, shape (9,) (a read-only view)."""
        return self.tip_rotation.reshape(9)


class RobotKinematics:
    """Forward kinematics and Jacobians of a serial revolute arm from its URDF.

    Attributes (all read-only arrays of shape (nq,)): ``q_min``, ``q_max`` (rad, URDF
    position limits), ``q_range`` (= q_max − q_min, rad), ``v_max`` (rad/s, URDF velocity
    limits). ``joint_names`` in model order, ``nq`` the number of joints, ``urdf`` the XML.
    """

    def __init__(self, model: Any, urdf: str, *, tip_frame: str, elbow_joint: str) -> None:
        """Wrap a pinocchio ``model`` (use :meth:`from_urdf` or :meth:`from_variant`)."""
        if model.nq != model.nv or model.nq == 0:
            raise ModelError(
                f"robot model: expected revolute joints only (nq == nv > 0), "
                f"got nq={model.nq}, nv={model.nv}"
            )
        if not model.existFrame(tip_frame):
            raise ModelError(f"tip_frame: the model has no frame named {tip_frame!r}")
        if not model.existJointName(elbow_joint):
            raise ModelError(f"elbow_joint: the model has no joint named {elbow_joint!r}")
        self.urdf = urdf
        self.tip_frame = tip_frame
        self.elbow_joint = elbow_joint
        self._model = model
        self._data = model.createData()
        self.nq: int = int(model.nq)
        self.joint_names: tuple[str, ...] = tuple(str(n) for n in model.names[1:])
        self.q_min: FloatArray = _frozen(np.array(model.lowerPositionLimit, dtype=np.float64))
        self.q_max: FloatArray = _frozen(np.array(model.upperPositionLimit, dtype=np.float64))
        self.q_range: FloatArray = _frozen(self.q_max - self.q_min)
        self.v_max: FloatArray = _frozen(np.array(model.velocityLimit, dtype=np.float64))
        if not (np.all(np.isfinite(self.q_range)) and np.all(self.q_range > 0.0)):
            raise ModelError("robot model: every joint needs finite position limits, min < max")
        if not (np.all(np.isfinite(self.v_max)) and np.all(self.v_max > 0.0)):
            raise ModelError("robot model: every joint needs a positive velocity limit")
        self._tip_id = int(model.getFrameId(tip_frame))
        self._elbow_id = int(model.getJointId(elbow_joint))
        # References into Data, refreshed in place by every pinocchio pass.
        self._tip_placement = self._data.oMf[self._tip_id]
        self._elbow_placement = self._data.oMi[self._elbow_id]
        self._frame_ids = {str(f.name): i for i, f in enumerate(model.frames)}

    @classmethod
    def from_urdf(
        cls, urdf_xml: str, *, tip_frame: str = TIP_FRAME, elbow_joint: str = ELBOW_JOINT
    ) -> RobotKinematics:
        """Build from URDF text; raises ModelError if it cannot be parsed or lacks the frames."""
        try:
            model = pin.buildModelFromXML(urdf_xml)
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"urdf: cannot build a pinocchio model: {exc}") from exc
        return cls(model, urdf_xml, tip_frame=tip_frame, elbow_joint=elbow_joint)

    @classmethod
    def from_variant(
        cls, variant: str = DEFAULT_VARIANT, *, endoscope_length: float = DEFAULT_ENDOSCOPE_LENGTH
    ) -> RobotKinematics:
        """Build the generated URDF of an iiwa ``variant`` with an endoscope (length in m)."""
        return cls.from_urdf(build_urdf(variant, endoscope_length=endoscope_length))

    def check_configuration(self, q: npt.ArrayLike, *, name: str = "q") -> FloatArray:
        """Return ``q`` as a new float array of shape (nq,); raise on bad shape or non-finite.

        Raises ValueError on a wrong shape and NonFiniteInputError on NaN/inf.
        """
        arr = np.array(q, dtype=np.float64)
        if arr.shape != (self.nq,):
            raise ValueError(f"{name}: expected shape ({self.nq},), got {arr.shape}")
        # A NaN or inf makes the sum non-finite; a finite sum can still overflow: then look.
        if not math.isfinite(sum(arr.tolist())) and not np.isfinite(arr).all():
            raise NonFiniteInputError(f"{name}: configuration is not finite: {arr.tolist()}")
        return arr

    def compute(self, q: npt.ArrayLike, *, check: bool = True) -> KinematicState:
        """Kinematics of configuration ``q`` (rad, (nq,)) in one pinocchio pass.

        ``computeJointJacobians`` runs the forward kinematics and all joint Jacobians; the
        tip frame placement is then updated and both Jacobians read base-aligned.
        check: ``q`` goes through :meth:`check_configuration` (raises on a wrong shape or
        NaN/inf) and the state holds its own copy. ``check=False`` is for a q already known
        to be a finite float64 array of shape (nq,), such as the controller's own command
        every cycle: it is taken over as ``KinematicState.q`` (made read-only), unchecked.
        """
        qa = self.check_configuration(q) if check else cast(FloatArray, q)
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, qa)
        pin.updateFramePlacement(model, data, self._tip_id)
        jacobian = pin.getFrameJacobian(model, data, self._tip_id, _LWA)
        elbow_jacobian = pin.getJointJacobian(model, data, self._elbow_id, _LWA)[:3]
        tip_position = self._tip_placement.translation.copy()
        tip_rotation = self._tip_placement.rotation.copy()
        elbow_position = self._elbow_placement.translation.copy()
        for array in (qa, tip_position, tip_rotation, jacobian, elbow_position, elbow_jacobian):
            array.setflags(write=False)
        return KinematicState(
            qa,
            tip_position,
            tip_rotation,
            jacobian,
            elbow_position,
            elbow_jacobian,
            _BUILT_BY_COMPUTE,
        )

    def _forward(self, q: npt.ArrayLike) -> None:
        qa = self.check_configuration(q)
        pin.framesForwardKinematics(self._model, self._data, qa)

    def _frame_id(self, frame: str) -> int:
        try:
            return self._frame_ids[frame]
        except KeyError:
            raise ModelError(f"frame: the model has no frame named {frame!r}") from None

    def frame_positions(self, q: npt.ArrayLike, frames: Sequence[str]) -> FloatArray:
        """Origins (m, base frame) of the named frames (links, joints) at ``q``, shape (k, 3)."""
        ids = [self._frame_id(f) for f in frames]
        self._forward(q)
        out = np.empty((len(ids), 3), dtype=np.float64)
        for row, frame_id in enumerate(ids):
            out[row] = self._data.oMf[frame_id].translation
        return out

    def frame_placements(self, q: npt.ArrayLike) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Placement (position (3,) m, rotation (3, 3)) of every model frame at ``q``, base frame.

        Keys are the frame names of the model (links, joints, fixed joints, ``universe``).
        """
        self._forward(q)
        return {
            name: (
                self._data.oMf[i].translation.copy(),
                self._data.oMf[i].rotation.copy(),
            )
            for name, i in self._frame_ids.items()
        }
