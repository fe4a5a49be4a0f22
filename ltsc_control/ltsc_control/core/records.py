"""Recorded poses (x_rec, q_rec) of learned task space control, Eq. (1), and library files.

A record pairs an end-effector pose (tip position in m and rotation matrix, both in the
base frame ``iiwa_link_0``) with the joint configuration (rad) that reached it. Two poses
are *too close* (Eq. 1) when both hold::

    ||p_a - p_b||_2 < 0.15 m (position_threshold)
    ||I - R_a^T R_b||_F < 0.73 (rotation_threshold, about 30 deg)

Recording a pose too close to an existing record overwrites that record (pose and
configuration). The learned law uses the record *closest* to the current pose, by the
reading of ``shared/method.md``: smallest ``d_pos / 0.15 m + d_rot / 0.73``.

For rotations, ``||I - R||_F = sqrt(2 (3 - trace R))`` and ``trace(R_a^T R_b)`` is the dot
product of the flattened matrices, so the library keeps positions and flattened rotations
in numpy arrays and answers :meth:`RecordLibrary.closest` with one matrix product (a
linear scan). For large libraries :meth:`RecordLibrary.build_index` adds a k-d tree
(scipy ``cKDTree``) that answers the same query exactly, with the same index, in
logarithmic time; building it takes milliseconds, so it is built off the control thread
(when the controller's snapshot is made) and any change to the library drops it.

Library files are YAML, human readable and versioned (``format: ltsc-pose-library``,
``version: 1``), written atomically; see :meth:`RecordLibrary.to_dict` for the layout.
"""

from __future__ import annotations

import contextlib
import math
import operator
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from scipy.spatial import cKDTree

from ltsc_control.core import cycle_kernel as _kernel
from ltsc_control.core.errors import LibraryFileError, NonFiniteInputError, ParameterError
from ltsc_control.core.params import from_mapping, param, validate_fields
from ltsc_control.core.robot_model import JOINT_NAMES

FloatArray = npt.NDArray[np.float64]

LIBRARY_FORMAT = "ltsc-pose-library"
LIBRARY_VERSION = 1
_ROTATION_TOLERANCE = 1e-6  # max |R^T R - I| and |det R - 1| accepted as a rotation matrix
_MIN_QUATERNION_NORM = 1e-9  # below this a quaternion has no direction: rejected
_IDENTITY = np.eye(3)
_BLOCK_ROWS = 4096  # rows per matrix-vector product in RecordLibrary.dissimilarities
# RecordLibrary.closest through the k-d tree (see _KdTreeIndex). Neither number changes a
# result, only the time: the tree answers exactly what the linear scan answers.
_INDEX_MIN_RECORDS = 8000  # build_index builds a tree from this many records on: the
#   crossover measured side by side (FK poses, 20 queries near the start pose): compiled
#   linear scan 22 / 43 / 101 us at 5000 / 10 000 / 20 000 records against the tree's
#   36 / 33 / 50 us (its fixed cost: scipy's query overhead, ~20 us)
_INDEX_NEIGHBOURS = 8  # nearest tree neighbours scored before deciding whether a ball query
#   is needed (16 needs it less often but costs more per query than it saves)
_INDEX_BALL_LIMIT = 0.25  # a ball query holding more than this fraction of the records (a pose
#   far from all of them) is abandoned for the linear scan, which is cheaper then
_ROUNDING_BOUND = 1e-6  # closest's tolerance, x the magnitudes in a score; the rounding
#   errors it must cover add up to ~1.2e-7 x the same (see RecordLibrary._tolerance)

try:  # libyaml is ~10x faster for large libraries; the pure-Python fallback is identical
    _YamlLoader: Any = yaml.CSafeLoader
    _YamlDumper: Any = yaml.CSafeDumper
except AttributeError:  # pragma: no cover - depends on how PyYAML was built
    _YamlLoader = yaml.SafeLoader
    _YamlDumper = yaml.SafeDumper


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


# ----------------------------------------------------------------------------- rotations


def quaternion_to_rotation(quaternion_xyzw: npt.ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w); normalised first.

    Raises NonFiniteInputError for NaN/inf and ParameterError for a zero quaternion.
    """
    x, y, z, w = _unit_quaternion(quaternion_xyzw, "quaternion")
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ],
        dtype=np.float64,
    )


def rotation_to_quaternion(rotation: npt.ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix (Shepperd's method)."""
    R = np.asarray(rotation, dtype=np.float64)
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    # Pick the largest of 4w^2, 4x^2, 4y^2, 4z^2 to divide by: no cancellation near 180 deg.
    candidates = (trace, R[0, 0], R[1, 1], R[2, 2])
    k = int(np.argmax(candidates))
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + R[0, 0] - R[1, 1] - R[2, 2], 0.0))
        q = [s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 + R[1, 1] - R[0, 0] - R[2, 2], 0.0))
        q = [(R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 + R[2, 2] - R[0, 0] - R[1, 1], 0.0))
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s]
    out = np.array(q, dtype=np.float64)
    out /= np.linalg.norm(out)
    return out if out[3] >= 0.0 else -out


def _unit_quaternion(value: npt.ArrayLike, where: str) -> FloatArray:
    quat = _finite_vector(value, 4, where)
    norm = float(np.linalg.norm(quat))
    if norm < _MIN_QUATERNION_NORM:
        raise ParameterError(f"{where}: zero quaternion has no orientation, got {quat.tolist()}")
    return quat / norm


def _finite_vector(value: Any, length: int, where: str) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: expected {length} numbers, got {value!r}") from None
    if arr.shape != (length,):
        raise ParameterError(f"{where}: expected {length} numbers, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(f"{where}: must be finite, got {arr.tolist()}")
    return arr


def _rotation_matrix(value: Any, where: str) -> FloatArray:
    try:
        R = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: expected a 3x3 rotation matrix, got {value!r}") from None
    if R.shape != (3, 3):
        raise ParameterError(f"{where}: expected a 3x3 rotation matrix, got shape {R.shape}")
    if not np.isfinite(R).all():
        raise NonFiniteInputError(f"{where}: must be finite")
    orthogonality = float(np.abs(R.T @ R - _IDENTITY).max())
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)  # rules out mirrors
    if orthogonality > _ROTATION_TOLERANCE or abs(det - 1.0) > _ROTATION_TOLERANCE:
        raise ParameterError(f"{where}: not a rotation matrix (|R^T R - I| = {orthogonality:.3g})")
    return R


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
        rotation = _rotation_matrix(self.rotation, "PoseRecord.rotation")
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


@dataclass(frozen=True)
class AddResult:
    """Outcome of :meth:`RecordLibrary.add`.

    index: position of the new record in the library; overwritten: True when it replaced a
    too-close record (Eq. 1) at that index; count: number of records after the call.
    """

    index: int
    overwritten: bool
    count: int


@dataclass(frozen=True, eq=False)
class _KdTreeIndex:
    """The k-d tree of :meth:`RecordLibrary.build_index`; immutable, shared by copies.

    tree: ``cKDTree`` of z_i = [p_i / position_threshold, flat(R_i) / rotation_threshold]
    (its own copy of the data). neighbours: how many nearest records are scored first.
    max_ball: above this many records in the ball query the linear scan is cheaper (a pose
    far from every record); thresholds: those the tree was scaled with.
    """

    tree: Any
    neighbours: int
    max_ball: int
    thresholds: RecordThresholds


class RecordLibrary:
    """The recorded pairs (x_rec, q_rec), with Eq. (1) overwrite and the closest-record query.

    Positions, flattened rotations and configurations are kept in numpy arrays, in sync with
    the tuple of :class:`PoseRecord`, so :meth:`closest` is one vectorised pass, or a k-d
    tree query once :meth:`build_index` has run (large libraries). Not thread-safe: give the
    controller a :meth:`copy` (snapshot) rather than sharing one.
    """

    def __init__(
        self,
        thresholds: RecordThresholds | None = None,
        joint_names: Sequence[str] = JOINT_NAMES,
        *,
        robot_variant: str | None = None,
    ) -> None:
        names = tuple(joint_names)
        if not names or not all(isinstance(n, str) and n for n in names):
            raise ParameterError(f"joint_names: expected non-empty names, got {joint_names!r}")
        if len(set(names)) != len(names):
            raise ParameterError(f"joint_names: duplicate names in {list(names)}")
        self._thresholds = thresholds if thresholds is not None else RecordThresholds()
        # closest(): score = d_pos / position_threshold + d_rot / rotation_threshold
        self._weights = np.array(
            [1.0 / self._thresholds.position_threshold, 1.0 / self._thresholds.rotation_threshold]
        )
        self._position_weight, self._rotation_weight = (float(w) for w in self._weights)
        self._joint_names = names
        self._robot_variant = robot_variant
        self._records: list[PoseRecord] = []
        self._index: _KdTreeIndex | None = None  # set by build_index, dropped by any change
        self._reset_bounds()
        self._allocate(0)

    def _reset_bounds(self) -> None:
        # Upper bounds over every record stored since the last clear (for closest's tolerance):
        self._max_position_norm = 0.0  # max |p_i| (m)
        self._max_rotation_defect = 0.0  # max | |flat(R_i)|^2 - 3 | (~1e-16 for exact rotations)

    # -- storage -------------------------------------------------------------------------

    def _allocate(self, capacity: int) -> None:
        nq = len(self._joint_names)
        self._positions = np.zeros((capacity, 3))
        self._rotations = np.zeros((capacity, 9))  # row-major flattened R
        self._q = np.zeros((capacity, nq))
        self._squared_norms = np.zeros(capacity)  # |p|^2, for |p - x|^2 = |p|^2 - 2 p.x + |x|^2

    def _ensure_capacity(self, needed: int) -> None:
        capacity = self._positions.shape[0]
        if needed <= capacity:
            return
        new_capacity = max(needed, 2 * capacity, 16)  # doubling: amortised O(1) add
        n = len(self._records)
        old = (self._positions, self._rotations, self._q, self._squared_norms)
        self._allocate(new_capacity)
        self._positions[:n] = old[0][:n]
        self._rotations[:n] = old[1][:n]
        self._q[:n] = old[2][:n]
        self._squared_norms[:n] = old[3][:n]

    def _store(self, index: int, record: PoseRecord) -> None:
        flat = record.rotation.reshape(9)
        squared_norm = float(record.position @ record.position)
        self._positions[index] = record.position
        self._rotations[index] = flat
        self._q[index] = record.q
        self._squared_norms[index] = squared_norm
        self._max_position_norm = max(self._max_position_norm, math.sqrt(squared_norm))
        self._max_rotation_defect = max(self._max_rotation_defect, abs(float(flat @ flat) - 3.0))
        self._index = None  # the records changed: the tree no longer describes them

    # -- properties ----------------------------------------------------------------------

    @property
    def thresholds(self) -> RecordThresholds:
        """Eq. (1) thresholds used by :meth:`add` and :meth:`closest`."""
        return self._thresholds

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the joints of every record's q, in order."""
        return self._joint_names

    @property
    def robot_variant(self) -> str | None:
        """Robot variant the records were made on (e.g. ``iiwa14_r820``), if known."""
        return self._robot_variant

    @property
    def records(self) -> tuple[PoseRecord, ...]:
        """All records, in index order."""
        return tuple(self._records)

    @property
    def positions(self) -> FloatArray:
        """Tip positions of the records (n, 3), m, base frame (read-only copy)."""
        out = self._positions[: len(self._records)].copy()
        out.setflags(write=False)
        return out

    @property
    def configurations(self) -> FloatArray:
        """Joint configurations of the records (n, nq), rad (read-only copy)."""
        out = self._q[: len(self._records)].copy()
        out.setflags(write=False)
        return out

    def __len__(self) -> int:
        return len(self._records)

    def __getitem__(self, index: int) -> PoseRecord:
        return self._records[index]

    def __repr__(self) -> str:
        return (
            f"RecordLibrary({len(self)} records, joints={len(self._joint_names)}, "
            f"variant={self._robot_variant!r})"
        )

    # -- queries -------------------------------------------------------------------------

    def dissimilarities(
        self, position: npt.ArrayLike, rotation: npt.ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Eq. (1) metrics of a pose to every record: (d_pos (n,) m, d_rot (n,) Frobenius)."""
        metrics = self._metrics(position, rotation)
        return metrics[0], metrics[1]

    def _metrics(self, position: npt.ArrayLike, rotation: npt.ArrayLike) -> FloatArray:
        """Rows d_pos (m) and d_rot (Frobenius) of a pose to every record, shape (2, n)."""
        p = np.asarray(position, dtype=np.float64).reshape(3)
        r = np.asarray(rotation, dtype=np.float64).reshape(9)
        n = len(self._records)
        positions, rotations = self._positions[:n], self._rotations[:n]
        out = np.empty((2, n))
        # |p_i - p|^2 = |p_i|^2 - 2 p_i.p + |p|^2 ;
        # ||I - R_i^T R||_F^2 = 2 (3 - trace(R_i^T R)) with trace(R_i^T R) = flat(R_i) . flat(R)
        # Blocks keep OpenBLAS's gemv single-threaded: threaded, it was 10x slower on a busy CPU.
        for start in range(0, n, _BLOCK_ROWS):
            stop = min(start + _BLOCK_ROWS, n)
            np.matmul(positions[start:stop], p, out=out[0, start:stop])
            np.matmul(rotations[start:stop], r, out=out[1, start:stop])
        out *= -2.0
        out[0] += self._squared_norms[:n]
        out[0] += float(p @ p)
        out[1] += 6.0
        np.maximum(out, 0.0, out=out)  # rounding can make a tiny square negative
        return np.sqrt(out, out=out)

    def closest(self, position: npt.ArrayLike, rotation: npt.ArrayLike) -> int | None:
        """Index of the record closest to a tip pose (base frame), or None if empty.

        Closest = smallest score d_pos / position_threshold + d_rot / rotation_threshold
        (the reading of Eq. 3-5 in ``shared/method.md``). Raises NonFiniteInputError for a
        NaN/inf pose. Never builds anything (safe on the control thread): with an index
        (:meth:`build_index`) it queries the k-d tree, else it scans every record.

        **What is returned, exactly.** Every score is computed by the same compiled
        operations in the same order (``cycle_kernel._record_score``: differences, not the
        |p_i|² − 2 p_i·p + |p|² expansion), so identical poses score the same bit for bit
        wherever they sit, and the answer is *the lowest index among the records of minimal
        computed score*, on either path (linear scan or tree). It is the real-valued
        score's minimiser unless two scores differ by less than rounding (~1e-15 of the
        terms' size).

        **Why the tree is exact.** With z_i = [p_i / position_threshold, flat(R_i) /
        rotation_threshold] and ``||R_i - R||_F = ||I - R_i^T R||_F`` (R_i orthogonal),
        ``||z_i - z|| = sqrt(a^2 + b^2) <= a + b = score_i`` (a, b: the two scaled
        metrics). The ``_INDEX_NEIGHBOURS`` nearest records in z are scored; with the
        smallest score s, any record that could win has ``||z_i - z|| <= s + tol`` (``tol``,
        :meth:`_tolerance`, covers the rounding of the scores and of the tree's distances
        and rotations orthogonal only to 1e-6). If the farthest of those neighbours is beyond
        s + tol, every possible winner is among them; otherwise one ball query of radius
        s + tol collects them all (or, when that ball holds more than ``_INDEX_BALL_LIMIT``
        of the library, the linear scan is cheaper and is used). The candidates are then
        scored by the same compiled operations as the scan: the same index, bit for bit.
        """
        n = len(self._records)
        if not n:
            return None
        p = np.ascontiguousarray(position, dtype=np.float64).reshape(3)
        r = np.ascontiguousarray(rotation, dtype=np.float64).reshape(9)
        x, y, z = p.tolist()
        pp = x * x + y * y + z * z  # Python floats: cheaper than numpy for 3 and 9 values
        values = r.tolist()
        rr = sum(map(operator.mul, values, values))
        if not (math.isfinite(pp) and math.isfinite(rr)):  # NaN/inf in p or R (or |p| > 1e150)
            raise NonFiniteInputError(
                f"closest: the pose must be finite, got p = {p.tolist()}, R = {r.tolist()}"
            )
        index = self._index
        if index is not None:
            return self._closest_indexed(index, p, r, pp, rr)
        return self._closest_linear(p, r)

    def closest_trusted(self, position: FloatArray, flat_rotation: FloatArray) -> int | None:
        """:meth:`closest` for a finite float64 position (3,) and row-major flattened
        rotation (9,), both C-contiguous (e.g. the controller's own state), without the
        conversions and checks: the control loop's call."""
        if not self._records:
            return None
        index = self._index
        if index is None:
            return self._closest_linear(position, flat_rotation)
        pp = float(position @ position)
        rr = float(flat_rotation @ flat_rotation)
        return self._closest_indexed(index, position, flat_rotation, pp, rr)

    def _tolerance(self, pp: float, rr: float) -> float:
        """Score margin of :meth:`closest` for a query with |p|^2 = pp and |flat(R)|^2 = rr.

        closest needs it to exceed the error of a computed score against the real value (for
        the best candidate and for any possible winner: 2 errors, bounded below with room
        for 4, as for the expanded form, which rounds worse than the differences the scorer
        uses), plus the tree's rounding. A computed d_pos^2 = |p_i|^2 - 2 p_i.p + |p|^2 (a
        3-term dot product and two additions) is off by < 4e-16 (|p_i| + |p|)^2, d_rot^2 = 6
        - 2 flat(R_i).flat(R) (9 terms) by < 7.5e-15 ~ 6e-16 (|R_i| + |R|)^2; after the
        square root (1/2-Holder: an error e of the square moves the root by <= sqrt(e), also
        near zero) < 2.5e-8 (|p_i| + |p|) and 2.5e-8 (|R_i| + |R|). So four errors stay
        below 1e-7 M, M = (|p_i| + |p|) / position_threshold + (|R_i| + |R|) /
        rotation_threshold, and the tree's (~1e-15 M) too: _ROUNDING_BOUND M, with the
        library's largest |p_i| and |R_i|, leaves a factor 10. The last term bounds the gap
        between 6 - 2 flat(R_i).flat(R) and ||R_i - R||_F^2 = |R_i|^2 + |R|^2 - 2
        flat(R_i).flat(R) (the tree's metric), nonzero for matrices orthogonal only to the
        accepted 1e-6.
        """
        wp, wr = self._position_weight, self._rotation_weight
        defect = self._max_rotation_defect
        magnitudes = (self._max_position_norm + math.sqrt(pp)) * wp + (
            math.sqrt(3.0 + defect) + math.sqrt(rr)
        ) * wr
        return _ROUNDING_BOUND * magnitudes + 2.0 * math.sqrt(defect + abs(rr - 3.0)) * wr

    def _closest_linear(self, p: FloatArray, r: FloatArray) -> int:
        """closest() by scoring every record (compiled scan, ``cycle_kernel.closest_record``)."""
        best, _ = _kernel.closest_record(
            self._positions,
            self._rotations,
            len(self._records),
            p,
            r,
            self._position_weight,
            self._rotation_weight,
        )
        return int(best)

    def _closest_indexed(
        self, index: _KdTreeIndex, p: FloatArray, r: FloatArray, pp: float, rr: float
    ) -> int:
        """closest() through the k-d tree; the same index as _closest_linear (see closest)."""
        tree = index.tree
        wp, wr = self._position_weight, self._rotation_weight
        z = np.concatenate((p * wp, r * wr))
        distances, rows = tree.query(z, k=index.neighbours)
        rows = np.atleast_1d(rows).astype(np.int64, copy=False)
        best, score = _kernel.closest_among(self._positions, self._rotations, rows, p, r, wp, wr)
        radius = float(score) + self._tolerance(pp, rr)
        if float(np.atleast_1d(distances)[-1]) <= radius:  # a winner may lie farther out
            if tree.query_ball_point(z, radius, return_length=True) > index.max_ball:
                return self._closest_linear(p, r)
            rows = np.asarray(tree.query_ball_point(z, radius), dtype=np.int64)
            best, _ = _kernel.closest_among(self._positions, self._rotations, rows, p, r, wp, wr)
        return int(best)

    # -- index ---------------------------------------------------------------------------

    def build_index(self) -> None:
        """Build the k-d tree :meth:`closest` then uses, if the library is large enough.

        Idempotent: nothing happens if a current index exists or the library has fewer than
        ``_INDEX_MIN_RECORDS`` records (the linear scan is faster there). Takes a few ms at
        10 000 records, tens of ms at 100 000: call it off the control thread. :meth:`add`
        and :meth:`clear` drop the index (closest scans again until the next call);
        :meth:`copy` and :meth:`replace_with` share the other library's (it is immutable).
        Results never depend on whether an index exists (see :meth:`closest`).
        """
        n = len(self._records)
        if self._index is not None or n < _INDEX_MIN_RECORDS:
            return
        z = np.hstack(
            (
                self._positions[:n] * self._position_weight,
                self._rotations[:n] * self._rotation_weight,
            )
        )
        self._index = _KdTreeIndex(
            tree=cKDTree(z),
            neighbours=min(_INDEX_NEIGHBOURS, n),
            max_ball=max(int(_INDEX_BALL_LIMIT * n), _INDEX_NEIGHBOURS),
            thresholds=self._thresholds,
        )

    @property
    def indexed(self) -> bool:
        """True when :meth:`closest` answers through a current k-d tree (:meth:`build_index`)."""
        return self._index is not None

    def closest_record(self, position: npt.ArrayLike, rotation: npt.ArrayLike) -> PoseRecord | None:
        """The record at :meth:`closest`, or None if the library is empty."""
        index = self.closest(position, rotation)
        return None if index is None else self._records[index]

    # -- changes -------------------------------------------------------------------------

    def add(self, record: PoseRecord) -> AddResult:
        """Add a record, or overwrite the closest too-close one (Eq. 1): pose and q replaced.

        Only one record is replaced even if the new pose is too close to several (the paper
        overwrites "the previous pose"); the replaced one is the closest by :meth:`closest`.
        """
        if not isinstance(record, PoseRecord):
            raise ParameterError(f"record: expected a PoseRecord, got {type(record).__name__}")
        if record.q.shape != (len(self._joint_names),):
            raise ParameterError(
                f"record.q: expected {len(self._joint_names)} joint values "
                f"({', '.join(self._joint_names)}), got {record.q.shape[0]}"
            )
        n = len(self._records)
        if n:
            metrics = self._metrics(record.position, record.rotation)
            close = (metrics[0] < self._thresholds.position_threshold) & (
                metrics[1] < self._thresholds.rotation_threshold
            )
            if np.any(close):
                score = self._weights @ metrics
                index = int(np.argmin(np.where(close, score, np.inf)))
                self._records[index] = record
                self._store(index, record)
                return AddResult(index=index, overwritten=True, count=n)
        self._ensure_capacity(n + 1)
        self._records.append(record)
        self._store(n, record)
        return AddResult(index=n, overwritten=False, count=n + 1)

    def clear(self) -> None:
        """Remove every record (and the index)."""
        self._records = []
        self._index = None
        self._reset_bounds()
        self._allocate(0)

    def copy(self) -> RecordLibrary:
        """An independent copy (records and a current index are immutable and shared)."""
        other = RecordLibrary(
            self._thresholds, self._joint_names, robot_variant=self._robot_variant
        )
        other.replace_with(self)
        return other

    def replace_with(self, other: RecordLibrary) -> None:
        """Take all records of ``other`` (all or nothing); joint names must match.

        Thresholds stay those of this library; the robot variant is taken from ``other``
        when it names one. A current index of ``other`` is shared when its thresholds are
        this library's (else this library has none until :meth:`build_index`). Use with
        :meth:`load` to reload a library in place.
        """
        if other.joint_names != self._joint_names:
            raise LibraryFileError(
                f"joint names differ: this library has {list(self._joint_names)}, "
                f"the other {list(other.joint_names)}"
            )
        if (
            self._robot_variant is not None
            and other.robot_variant is not None
            and other.robot_variant != self._robot_variant
        ):
            raise LibraryFileError(
                f"robot variant differs: this library is for {self._robot_variant!r}, "
                f"the other for {other.robot_variant!r}"
            )
        n = len(other)
        # Build the new arrays first, then swap in: nothing changes if anything fails.
        records = list(other._records)
        arrays = (
            other._positions[:n].copy(),
            other._rotations[:n].copy(),
            other._q[:n].copy(),
            other._squared_norms[:n].copy(),
        )
        self._records = records
        self._positions, self._rotations, self._q, self._squared_norms = arrays
        self._max_position_norm = other._max_position_norm
        self._max_rotation_defect = other._max_rotation_defect
        index = other._index
        self._index = index if index is not None and index.thresholds == self._thresholds else None
        if other.robot_variant is not None:
            self._robot_variant = other.robot_variant

    # -- files ---------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The library as plain data (the file layout, version 1).

        ``format``, ``version``, ``joint_names``, ``robot_variant`` (or null), ``thresholds``
        (m, Frobenius), ``record_count`` and ``records``: each with ``position`` [m, base
        frame], ``quaternion_xyzw``, ``q`` [rad, in joint_names order] and ``stamp_ns``.
        """
        return {
            "format": LIBRARY_FORMAT,
            "version": LIBRARY_VERSION,
            "joint_names": list(self._joint_names),
            "robot_variant": self._robot_variant,
            "thresholds": {
                "position_threshold": self._thresholds.position_threshold,
                "rotation_threshold": self._thresholds.rotation_threshold,
            },
            "record_count": len(self._records),
            "records": [
                {
                    "position": [float(v) for v in r.position],
                    "quaternion_xyzw": [float(v) for v in r.quaternion],
                    "q": [float(v) for v in r.q],
                    "stamp_ns": r.stamp_ns,
                }
                for r in self._records
            ],
        }

    @classmethod
    def from_dict(
        cls,
        data: Any,
        *,
        joint_names: Sequence[str] = JOINT_NAMES,
        robot_variant: str | None = None,
        thresholds: RecordThresholds | None = None,
        source: str = "library",
    ) -> RecordLibrary:
        """Validate plain data (see :meth:`to_dict`) into a new library.

        joint_names: the joints the caller's robot has; the data must name the same.
        robot_variant: if given, the data must be for this variant (or name none).
        thresholds: Eq. (1) thresholds of the new library; default: those in the data.
        Raises LibraryFileError naming ``source`` and the offending field.
        """
        expected_names = tuple(joint_names)

        def fail(message: str) -> LibraryFileError:
            return LibraryFileError(f"{source}: {message}")

        if not isinstance(data, Mapping):
            raise fail(f"not a {LIBRARY_FORMAT} file (top level is {type(data).__name__})")
        file_format = data.get("format")
        if file_format != LIBRARY_FORMAT:
            raise fail(f"not a {LIBRARY_FORMAT} file (format: {file_format!r})")
        version = data.get("version")
        if isinstance(version, bool) or not isinstance(version, int):
            raise fail(f"version: expected an integer, got {version!r}")
        if version > LIBRARY_VERSION:
            raise fail(
                f"version {version} was written by a newer ltsc; this one reads up to "
                f"version {LIBRARY_VERSION}"
            )
        if version < 1:
            raise fail(f"version: must be >= 1, got {version}")
        names = data.get("joint_names")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise fail(f"joint_names: expected a list of names, got {names!r}")
        if len(names) != len(expected_names):
            raise fail(
                f"joint_names: file has {len(names)} joints, this robot has "
                f"{len(expected_names)} ({', '.join(expected_names)})"
            )
        if tuple(names) != expected_names:
            raise fail(f"joint_names: file has {names}, this robot has {list(expected_names)}")
        file_variant = data.get("robot_variant")
        if file_variant is not None and not isinstance(file_variant, str):
            raise fail(f"robot_variant: expected a name or null, got {file_variant!r}")
        if robot_variant is not None and file_variant is not None and file_variant != robot_variant:
            raise fail(
                f"robot_variant: file is for {file_variant!r}, this robot is {robot_variant!r}"
            )
        if thresholds is None:
            thresholds = _thresholds_from(data.get("thresholds"), fail)
        records = data.get("records")
        if not isinstance(records, list):
            raise fail(f"records: expected a list, got {type(records).__name__}")
        count = data.get("record_count")
        if count is not None and (isinstance(count, bool) or count != len(records)):
            raise fail(f"record_count is {count!r} but {len(records)} records follow (truncated?)")
        nq = len(expected_names)
        parsed = [_record_from(item, nq, f"records[{i}]", fail) for i, item in enumerate(records)]
        # Stored as saved, not re-added: merging records saved with other thresholds would
        # silently drop data.
        return cls.from_records(
            parsed,
            thresholds=thresholds,
            joint_names=expected_names,
            robot_variant=file_variant or robot_variant,
        )

    @classmethod
    def from_records(
        cls,
        records: Sequence[PoseRecord],
        *,
        thresholds: RecordThresholds | None = None,
        joint_names: Sequence[str] = JOINT_NAMES,
        robot_variant: str | None = None,
    ) -> RecordLibrary:
        """A library holding ``records`` as given, in order: no Eq. (1) overwrite (as loading)."""
        library = cls(thresholds, joint_names, robot_variant=robot_variant)
        nq = len(library.joint_names)
        for i, record in enumerate(records):
            if not isinstance(record, PoseRecord) or record.q.shape != (nq,):
                raise ParameterError(f"records[{i}]: expected a PoseRecord with {nq} joint values")
        library._ensure_capacity(len(records))
        for i, record in enumerate(records):
            library._records.append(record)
            library._store(i, record)
        return library

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the library to ``path`` atomically (temp file in the same folder, fsync, rename).

        On any failure the previous file (if any) is untouched and no temp file is left;
        raises LibraryFileError.
        """
        target = Path(path)
        text = (
            "# ltsc pose library: tip poses in the base frame (position m, quaternion x y z w),\n"
            "# joint configurations q in rad in joint_names order, stamp_ns in ns.\n"
        ) + yaml.dump(self.to_dict(), Dumper=_YamlDumper, sort_keys=False, default_flow_style=None)
        _atomic_write(target, text)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        joint_names: Sequence[str] = JOINT_NAMES,
        robot_variant: str | None = None,
        thresholds: RecordThresholds | None = None,
    ) -> RecordLibrary:
        """Read a library file into a *new* library (see :meth:`from_dict` for the checks).

        Raises LibraryFileError for missing, unreadable, corrupt, truncated, foreign or
        future-version files. To reload in place: ``lib.replace_with(RecordLibrary.load(p))``.
        """
        source = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise LibraryFileError(f"{source}: cannot read pose library: {exc}") from exc
        try:
            data = yaml.load(text, Loader=_YamlLoader)  # a safe loader (CSafeLoader/SafeLoader)
        except yaml.YAMLError as exc:
            raise LibraryFileError(
                f"{source}: not valid YAML (corrupt or truncated file): {exc}"
            ) from exc
        return cls.from_dict(
            data,
            joint_names=joint_names,
            robot_variant=robot_variant,
            thresholds=thresholds,
            source=source,
        )


def _thresholds_from(value: Any, fail: Any) -> RecordThresholds:
    if value is None:
        return RecordThresholds()
    if not isinstance(value, Mapping):
        raise fail(f"thresholds: expected a mapping, got {value!r}")
    try:
        return from_mapping(RecordThresholds, value, prefix="thresholds.")
    except ParameterError as exc:
        raise fail(str(exc)) from exc


def _record_from(item: Any, nq: int, where: str, fail: Any) -> PoseRecord:
    if not isinstance(item, Mapping):
        raise fail(f"{where}: expected a mapping, got {item!r}")
    missing = [k for k in ("position", "quaternion_xyzw", "q", "stamp_ns") if k not in item]
    if missing:
        raise fail(f"{where}: missing {', '.join(missing)} (truncated file?)")
    unknown = sorted(set(item) - {"position", "quaternion_xyzw", "q", "stamp_ns"})
    if unknown:
        raise fail(f"{where}: unknown field {unknown[0]!r}")
    for key, length in (("position", 3), ("quaternion_xyzw", 4), ("q", nq)):
        value = item[key]
        if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise fail(f"{where}.{key}: expected a list of {length} numbers, got {value!r}")
        if len(value) != length:
            raise fail(f"{where}.{key}: expected {length} numbers, got {len(value)}")
    try:
        unit = _unit_quaternion(item["quaternion_xyzw"], f"{where}.quaternion_xyzw")
        return PoseRecord.from_quaternion(item["position"], unit, item["q"], item["stamp_ns"])
    except (ParameterError, NonFiniteInputError) as exc:
        raise fail(str(exc).replace("PoseRecord.", f"{where}.")) from exc


def _atomic_write(target: Path, text: str) -> None:
    directory = target.parent if str(target.parent) else Path(".")
    tmp_name: str | None = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())  # data on disk before the rename makes it visible
        os.replace(tmp_name, target)
        tmp_name = None
        _fsync_directory(directory)
    except OSError as exc:
        raise LibraryFileError(f"{target}: cannot write pose library: {exc}") from exc
    finally:
        if tmp_name is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp_name)


def _fsync_directory(directory: Path) -> None:
    """Make the rename durable; not possible on every platform/file system."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
