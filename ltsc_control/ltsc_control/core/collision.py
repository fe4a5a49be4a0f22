"""Arm–obstacle distances: capsules along the arm's links against the scenario's spheres.

The arm is a chain of capsules, one per collision cylinder of the URDF (base→A1, A1→A2,
…, A7→flange, and the endoscope shaft flange→tip): the cylinder's axis segment with the
cylinder's radius. A capsule is the cylinder with hemispherical caps, so it is
conservative by at most one radius beyond the free ends (base bottom, endoscope tip).
Obstacles are spheres (the paper's red spheres). The signed distance of a capsule to a
sphere is exact: ``dist(segment, center) − r_capsule − r_sphere`` (negative = penetration).

All positions are in m in the base frame ``iiwa_link_0``. Frame placements come from
pinocchio forward kinematics on the URDF that also defines the capsules.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from ltsc_control.core.errors import ModelError, NonFiniteInputError, ParameterError
from ltsc_control.core.robot_model import DEFAULT_ENDOSCOPE_LENGTH, DEFAULT_VARIANT, build_urdf

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A spherical obstacle: ``center`` (3,) in m, base frame; ``radius`` in m (> 0)."""

    center: FloatArray
    radius: float

    def __post_init__(self) -> None:
        try:
            center = np.array(self.center, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(
                f"obstacle center: expected 3 numbers, got {self.center!r}"
            ) from None
        if center.shape != (3,):
            raise ParameterError(f"obstacle center: expected 3 numbers, got shape {center.shape}")
        if not np.isfinite(center).all():
            raise NonFiniteInputError(f"obstacle center: must be finite, got {center.tolist()}")
        radius = self.radius
        if isinstance(radius, bool) or not isinstance(radius, (int, float, np.floating)):
            raise ParameterError(f"obstacle radius: expected a number (m), got {radius!r}")
        if not (math.isfinite(radius) and radius > 0.0):
            raise ParameterError(f"obstacle radius: must be a finite number > 0 m, got {radius!r}")
        center.setflags(write=False)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", float(radius))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> Obstacle:
        """An obstacle from ``{"center": [x, y, z], "radius": r}`` (m, base frame)."""
        unknown = sorted(set(data) - {"center", "radius"})
        if unknown:
            raise ParameterError(f"obstacle: unknown field {unknown[0]!r} (center, radius)")
        if "center" not in data or "radius" not in data:
            raise ParameterError("obstacle: needs both center (m) and radius (m)")
        return cls(center=data["center"], radius=data["radius"])

    def to_mapping(self) -> dict[str, Any]:
        """``{"center": [x, y, z], "radius": r}`` (m)."""
        return {"center": [float(v) for v in self.center], "radius": self.radius}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Obstacle):
            return NotImplemented
        return self.radius == other.radius and np.array_equal(self.center, other.center)

    __hash__ = None  # type: ignore[assignment]  # holds an array: equal by value


def segment_sphere_distances(
    starts: npt.ArrayLike,
    ends: npt.ArrayLike,
    segment_radii: npt.ArrayLike,
    centers: npt.ArrayLike,
    sphere_radii: npt.ArrayLike,
) -> FloatArray:
    """Signed distances (n, m) between n capsules and m spheres (m; negative = overlap).

    starts, ends: capsule axis end points (n, 3); segment_radii (n,); centers (m, 3);
    sphere_radii (m,). Exact: the closest point of each segment to each center.
    """
    a = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(ends, dtype=np.float64).reshape(-1, 3)
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    axis = b - a  # (n, 3)
    length_sq = (axis * axis).sum(axis=1)[:, None]  # (n, 1)
    rel = c[None, :, :] - a[:, None, :]  # (n, m, 3): center relative to the segment start
    # The closest point is a + t axis, t = clip((c - a) . axis / |axis|^2, 0, 1); a point: t = 0.
    s = (rel * axis[:, None, :]).sum(axis=2)
    t = np.divide(s, length_sq, out=np.zeros_like(s), where=length_sq > 0.0)
    np.clip(t, 0.0, 1.0, out=t)
    rel -= t[:, :, None] * axis[:, None, :]
    distance: FloatArray = np.sqrt((rel * rel).sum(axis=2))
    distance -= np.asarray(segment_radii, dtype=np.float64)[:, None]
    distance -= np.asarray(sphere_radii, dtype=np.float64)[None, :]
    return distance


@dataclass(frozen=True)
class Capsule:
    """One capsule of the arm: ``name`` (URDF link), ``radius`` (m), parent joint index and
    axis end points ``start_local``/``end_local`` (m) in the parent joint's frame."""

    name: str
    radius: float
    joint_index: int
    start_local: tuple[float, float, float]
    end_local: tuple[float, float, float]


class ArmCollisionModel:
    """Capsules of the arm from a URDF's collision geometry, and their obstacle distances.

    Build with :meth:`from_urdf` or :meth:`from_variant`. Cylinders become capsules,
    spheres zero-length capsules; other geometry types raise ModelError.
    """

    def __init__(self, model: Any, capsules: Sequence[Capsule]) -> None:
        if not capsules:
            raise ModelError("collision model: the URDF has no collision geometry")
        self._model = model
        self._data = model.createData()
        self._capsules = tuple(capsules)
        self._radii = np.array([c.radius for c in self._capsules])
        self._joint_of = tuple(c.joint_index for c in self._capsules)
        self._starts_local = np.array([c.start_local for c in self._capsules])
        self._ends_local = np.array([c.end_local for c in self._capsules])

    @classmethod
    def from_urdf(cls, urdf_xml: str, *, exclude_links: Sequence[str] = ()) -> ArmCollisionModel:
        """Capsules from the ``<collision>`` cylinders of ``urdf_xml``.

        exclude_links: URDF link names whose geometry is left out (e.g. the fixed base).
        """
        try:
            model = pin.buildModelFromXML(urdf_xml)
            geometry = pin.buildGeomFromUrdfString(model, urdf_xml, pin.GeometryType.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"collision model: cannot parse the URDF: {exc}") from exc
        capsules = []
        for obj in geometry.geometryObjects:
            link = model.frames[obj.parentFrame].name
            if link in exclude_links:
                continue
            shape = obj.geometry
            kind = type(shape).__name__
            if kind in ("Cylinder", "Capsule"):
                half = float(shape.halfLength)  # the axis is the geometry's local z
            elif kind == "Sphere":
                half = 0.0
            else:
                raise ModelError(
                    f"collision model: link {link!r} has a {kind}; only cylinders, capsules "
                    "and spheres are supported"
                )
            start = obj.placement.act(np.array([0.0, 0.0, -half]))
            end = obj.placement.act(np.array([0.0, 0.0, half]))
            capsules.append(
                Capsule(
                    name=link,
                    radius=float(shape.radius),
                    joint_index=int(obj.parentJoint),
                    start_local=(float(start[0]), float(start[1]), float(start[2])),
                    end_local=(float(end[0]), float(end[1]), float(end[2])),
                )
            )
        return cls(model, capsules)

    @classmethod
    def from_variant(
        cls, variant: str = DEFAULT_VARIANT, *, endoscope_length: float = DEFAULT_ENDOSCOPE_LENGTH
    ) -> ArmCollisionModel:
        """Capsules of the generated iiwa + endoscope URDF (see ``robot_model.build_urdf``)."""
        return cls.from_urdf(build_urdf(variant, endoscope_length=endoscope_length))

    @classmethod
    def from_kinematics(cls, kinematics: Any) -> ArmCollisionModel:
        """Capsules of the URDF a ``RobotKinematics`` was built from (own pinocchio Data,
        so it can run in another thread than the controller)."""
        return cls.from_urdf(kinematics.urdf)

    # -- description ---------------------------------------------------------------------

    @property
    def capsules(self) -> tuple[Capsule, ...]:
        """The capsules, in URDF order (base first, endoscope last)."""
        return self._capsules

    @property
    def capsule_names(self) -> tuple[str, ...]:
        """URDF link name of each capsule."""
        return tuple(c.name for c in self._capsules)

    @property
    def radii(self) -> FloatArray:
        """Capsule radii (n,), m."""
        return self._radii.copy()

    @property
    def nq(self) -> int:
        """Number of joint values expected by :meth:`segments`."""
        return int(self._model.nq)

    # -- geometry ------------------------------------------------------------------------

    def segments(self, q: npt.ArrayLike) -> FloatArray:
        """Capsule axis end points (n, 2, 3) in m, base frame, at configuration q (rad)."""
        qv = np.asarray(q, dtype=np.float64)
        if qv.shape != (self.nq,):
            raise ParameterError(f"q: expected {self.nq} joint values (rad), got shape {qv.shape}")
        if not np.isfinite(qv).all():
            raise NonFiniteInputError(f"q: must be finite, got {qv.tolist()}")
        pin.forwardKinematics(self._model, self._data, qv)
        oMi = self._data.oMi
        placements = np.array([oMi[j].homogeneous for j in self._joint_of])  # (n, 4, 4)
        out = np.empty((len(self._capsules), 2, 3))
        out[:, 0] = (placements[:, :3, :3] @ self._starts_local[:, :, None])[:, :, 0]
        out[:, 1] = (placements[:, :3, :3] @ self._ends_local[:, :, None])[:, :, 0]
        out += placements[:, None, :3, 3]
        return out

    def distance_matrix(
        self, q_or_segments: npt.ArrayLike, obstacles: Sequence[Obstacle]
    ) -> FloatArray:
        """Signed distances (n_capsules, n_obstacles) in m; negative = penetration.

        q_or_segments: a configuration (nq,) in rad, or end points (n, 2, 3) from
        :meth:`segments` (to reuse one forward-kinematics pass).
        """
        segments = self._as_segments(q_or_segments)
        if not obstacles:
            return np.empty((len(self._capsules), 0))
        centers = np.array([o.center for o in obstacles])
        radii = np.array([o.radius for o in obstacles])
        return segment_sphere_distances(segments[:, 0], segments[:, 1], self._radii, centers, radii)

    def distances(self, q_or_segments: npt.ArrayLike, obstacles: Sequence[Obstacle]) -> FloatArray:
        """Per capsule, the smallest signed distance (m) to any obstacle; +inf if none."""
        matrix = self.distance_matrix(q_or_segments, obstacles)
        if matrix.shape[1] == 0:
            return np.full(len(self._capsules), np.inf)
        return np.asarray(matrix.min(axis=1), dtype=np.float64)

    def clearance(self, q_or_segments: npt.ArrayLike, obstacles: Sequence[Obstacle]) -> float:
        """Smallest signed distance (m) of the whole arm to any obstacle; +inf if none."""
        return float(self.distances(q_or_segments, obstacles).min())

    def in_collision(self, q_or_segments: npt.ArrayLike, obstacles: Sequence[Obstacle]) -> bool:
        """True when any capsule overlaps any obstacle (signed distance < 0)."""
        return self.clearance(q_or_segments, obstacles) < 0.0

    def colliding_capsules(
        self, q_or_segments: npt.ArrayLike, obstacles: Sequence[Obstacle]
    ) -> tuple[str, ...]:
        """Names of the capsules that overlap an obstacle (for status text and the GUI)."""
        d = self.distances(q_or_segments, obstacles)
        return tuple(name for name, value in zip(self.capsule_names, d, strict=True) if value < 0.0)

    def _as_segments(self, value: npt.ArrayLike) -> FloatArray:
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape == (len(self._capsules), 2, 3):
            if not np.isfinite(arr).all():
                raise NonFiniteInputError("segments: must be finite")
            return arr
        if arr.ndim == 1:
            return self.segments(arr)
        raise ParameterError(
            f"expected a configuration ({self.nq},) or segments ({len(self._capsules)}, 2, 3), "
            f"got shape {arr.shape}"
        )
