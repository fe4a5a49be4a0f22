"""The library of recorded poses: Eq. (1) overwrite and the closest-record search.

The learned law uses the record *closest* to the current pose, by the reading of
``docs/method.md``: smallest ``d_pos / 0.15 m + d_rot / 0.73`` (the Eq. (1) metrics, each over
its threshold).

For rotations, ``||I - R||_F = sqrt(2 (3 - trace R))`` and ``trace(R_a^T R_b)`` is the dot
product of the flattened matrices, so the library keeps positions and flattened rotations
in numpy arrays and answers :meth:`RecordLibrary.closest` with one compiled scan
(``cycle_kernel.closest_record``). For large libraries :meth:`RecordLibrary.build_index`
adds a k-d tree (scipy ``cKDTree``) that answers the same query exactly, with the same
index, in logarithmic time; building it takes milliseconds, so it is built off the control
thread (when the controller's snapshot is made) and any change to the library drops it.

Files: :mod:`~ltsc_control.core.library_file` (``save_library`` / ``load_library``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from ltsc_control.core import cycle_kernel as _kernel
from ltsc_control.core.errors import LibraryFileError, NonFiniteInputError, ParameterError
from ltsc_control.core.records import PoseRecord, RecordThresholds
from ltsc_control.core.robot_model import JOINT_NAMES

FloatArray = npt.NDArray[np.float64]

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

        position (3,) m; rotation (3, 3) or row-major flattened (9,). Closest = smallest score
        d_pos / position_threshold + d_rot / rotation_threshold (the reading of Eq. 3-5 in
        ``docs/method.md``); the record itself is ``library[index]``. Raises
        NonFiniteInputError for a NaN/inf pose. Never builds anything (safe on the control
        thread): with an index (:meth:`build_index`) it queries the k-d tree, else it scans
        every record.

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
        if not self._records:
            return None
        # The control loop's call, every cycle: a float64 (3,) and (9,) pass through as they are.
        p = np.ascontiguousarray(position, dtype=np.float64)
        r = np.ascontiguousarray(rotation, dtype=np.float64)
        if p.shape != (3,):
            p = p.reshape(3)
        if r.shape != (9,):
            r = r.reshape(9)  # a (3, 3) matrix, row-major
        index = self._index
        if index is None:
            best = self._closest_linear(p, r)  # the scan checks that the pose is finite
        else:
            pp, rr = float(p @ p), float(r @ r)
            best = self._closest_indexed(index, p, r, pp, rr) if math.isfinite(pp + rr) else -1
        if best < 0:  # NaN/inf in p or R (or |p| > 1e150: no score is finite)
            raise NonFiniteInputError(
                f"closest: the pose must be finite, got p = {p.tolist()}, R = {r.tolist()}"
            )
        return best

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
        ``library_file.load_library`` to reload a library in place.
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
