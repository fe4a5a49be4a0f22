"""The pose library: Eq. (1) overwrite, copies, the closest-record search and its index."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ltsc_control.core import record_library as library_module
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord, RecordThresholds, pose_dissimilarity
from ltsc_control.core.rotations import quaternion_to_rotation
from record_helpers import P0, R0, random_rotations, record, rot, shift


def test_record_10cm_apart_overwrites_pose_and_configuration() -> None:
    lib = RecordLibrary()
    first = lib.add(record(q_value=0.1, stamp=1))
    assert (first.index, first.overwritten, first.count) == (0, False, 1)
    new = record(shift(0.10, 0, 0), q_value=0.7, stamp=2)
    result = lib.add(new)
    assert (result.index, result.overwritten, result.count) == (0, True, 1)
    assert lib.records[0] == new
    np.testing.assert_array_equal(lib.records[0].q, np.full(7, 0.7))
    np.testing.assert_array_equal(lib.positions[0], shift(0.10, 0, 0))


@pytest.mark.parametrize(
    ("offset", "R"),
    [([0.20, 0.0, 0.0], R0), ([0.0, 0.0, 0.0], rot("y", 40.0)), ([0.0, 0.15, 0.0], R0)],
    ids=["20cm", "40deg", "exactly-15cm"],
)
def test_records_far_enough_apart_are_added(offset: list[float], R: np.ndarray) -> None:
    lib = RecordLibrary()
    lib.add(record())
    result = lib.add(record(P0 + np.asarray(offset), R, q_value=1.0))
    assert (result.index, result.overwritten, result.count) == (1, False, 2)


@pytest.mark.parametrize(("degrees", "overwrites"), [(29.0, True), (31.0, False)])
def test_the_30_degree_rotation_threshold_on_both_sides(degrees: float, overwrites: bool) -> None:
    # 0.73 = 2 sqrt(2) sin(theta / 2) at theta = 29.9 deg
    for axis in ("x", "y", "z"):
        lib = RecordLibrary()
        lib.add(record(R=rot("x", 15.0)))
        result = lib.add(record(R=rot("x", 15.0) @ rot(axis, degrees), q_value=1.0))
        assert result.overwritten is overwrites
        assert len(lib) == (1 if overwrites else 2)


def test_overwrite_replaces_the_closest_of_several_too_close_records() -> None:
    lib = RecordLibrary()
    lib.add(record(P0, q_value=0.0))
    lib.add(record(shift(0.16, 0, 0), q_value=1.0))  # 16 cm: a second record
    result = lib.add(record(shift(0.10, 0, 0), q_value=2.0))  # 10 cm from #0, 6 cm from #1
    assert (result.index, result.overwritten, result.count) == (1, True, 2)
    assert lib.records[1].q[0] == 2.0
    assert lib.records[0].q[0] == 0.0


def test_add_rejects_wrong_joint_count() -> None:
    lib = RecordLibrary()
    with pytest.raises(ParameterError, match="7 joint values"):
        lib.add(PoseRecord(P0, R0, np.zeros(6)))


def test_clear_and_copy_are_independent() -> None:
    lib = RecordLibrary()
    lib.add(record())
    snapshot = lib.copy()
    lib.add(record(shift(1.0, 0, 0)))
    assert len(snapshot) == 1 and len(lib) == 2
    lib.clear()
    assert len(lib) == 0 and lib.closest(P0, R0) is None
    assert len(snapshot) == 1 and snapshot.closest(P0, R0) == 0


# ------------------------------------------------------------------ closest


def brute_force_closest(lib: RecordLibrary, p: np.ndarray, R: np.ndarray) -> int:
    t = lib.thresholds
    scores = []
    for r in lib.records:
        d_pos, d_rot = pose_dissimilarity(r.position, r.rotation, p, R)
        scores.append(d_pos / t.position_threshold + d_rot / t.rotation_threshold)
    return int(np.argmin(scores))


@pytest.mark.parametrize("count", [1, 2, 17, 300, 2000])
def test_closest_matches_a_brute_force_loop(count: int) -> None:
    rng = np.random.default_rng(count)
    positions = rng.uniform(-0.8, 0.8, size=(count, 3))
    rotations = random_rotations(rng, count)
    lib = RecordLibrary.from_records(
        [PoseRecord(positions[i], rotations[i], np.zeros(7), i) for i in range(count)]
    )
    for p, R in zip(rng.uniform(-0.8, 0.8, size=(20, 3)), random_rotations(rng, 20), strict=True):
        assert lib.closest(p, R) == brute_force_closest(lib, p, R)
    d_pos, d_rot = lib.dissimilarities(p, R)
    expected = [pose_dissimilarity(r.position, r.rotation, p, R) for r in lib.records]
    np.testing.assert_allclose(d_pos, [e[0] for e in expected], atol=1e-9)
    np.testing.assert_allclose(d_rot, [e[1] for e in expected], atol=1e-7)


def test_closest_weighs_position_and_rotation_by_their_thresholds() -> None:
    lib = RecordLibrary.from_records(
        [record(shift(0.12, 0, 0)), record(P0, rot("z", 20.0))]  # scores 0.8 and 0.475
    )
    assert lib.closest(P0, R0) == 1
    assert lib.closest(P0, R0.reshape(9)) == 1  # a flattened rotation is the same query
    assert RecordLibrary().closest(P0, R0) is None


# ------------------------------------------------------------------ closest through the k-d tree


def rescored_closest(lib: RecordLibrary, p: np.ndarray, R: np.ndarray) -> int:
    """What closest documents it returns, re-implemented in Python floats: the lowest index
    among the records of minimal score, the score evaluated in a fixed order with each
    operation rounded once, as ``cycle_kernel._record_score`` (IEEE, no fused operations):
    bit-identical to closest on either path."""
    t = lib.thresholds
    wp, wr = 1.0 / t.position_threshold, 1.0 / t.rotation_threshold
    pv = np.asarray(p, dtype=float).reshape(3).tolist()
    rv = np.asarray(R, dtype=float).reshape(9).tolist()
    scores = []
    for rec in lib.records:
        a, b = rec.position.tolist(), rec.rotation.reshape(9).tolist()
        dx, dy, dz = a[0] - pv[0], a[1] - pv[1], a[2] - pv[2]
        trace = 0.0
        for j in range(9):
            trace += b[j] * rv[j]
        d_pos = math.sqrt(dx * dx + dy * dy + dz * dz)
        d_rot = math.sqrt(max(6.0 - 2.0 * trace, 0.0))
        scores.append(wp * d_pos + wr * d_rot)
    return scores.index(min(scores))


def true_scores(lib: RecordLibrary, p: np.ndarray, R: np.ndarray) -> np.ndarray:
    t = lib.thresholds
    return np.array(
        [
            d_pos / t.position_threshold + d_rot / t.rotation_threshold
            for d_pos, d_rot in (
                pose_dissimilarity(r.position, r.rotation, p, R) for r in lib.records
            )
        ]
    )


def indexed_copy(
    lib: RecordLibrary, *, neighbours: int = 8, ball_limit: float = 0.25
) -> RecordLibrary:
    """A copy of ``lib`` with a k-d tree whatever its size (the crossover patched to 1)."""
    indexed = lib.copy()
    with (
        mock.patch.object(library_module, "_INDEX_MIN_RECORDS", 1),
        mock.patch.object(library_module, "_INDEX_NEIGHBOURS", neighbours),
        mock.patch.object(library_module, "_INDEX_BALL_LIMIT", ball_limit),
    ):
        indexed.build_index()
    assert indexed.indexed
    return indexed


class CountingTree:
    """Wraps a cKDTree and counts which queries closest makes."""

    def __init__(self, tree: object) -> None:
        self.tree = tree
        self.calls: Counter[str] = Counter()

    def query(self, *args: object, **kwargs: object) -> object:
        self.calls["knn"] += 1
        return self.tree.query(*args, **kwargs)  # type: ignore[attr-defined]

    def query_ball_point(self, *args: object, **kwargs: object) -> object:
        self.calls["ball_count" if kwargs.get("return_length") else "ball"] += 1
        return self.tree.query_ball_point(*args, **kwargs)  # type: ignore[attr-defined]


def count_tree_calls(lib: RecordLibrary) -> CountingTree:
    index = lib._index
    assert index is not None
    counting = CountingTree(index.tree)
    lib._index = dataclasses.replace(index, tree=counting)
    return counting


# Poses on a coarse grid with a few rotations: duplicates, exact ties and equidistant
# queries are common, which is what the rescoring and the tie rule are for.
GRID = (-0.3, -0.15, 0.0, 0.15, 0.3)
GRID_ROTATIONS = (
    R0,
    rot("z", 90.0),
    rot("x", 180.0),
    rot("y", 30.0),
    quaternion_to_rotation([0.1, 0.2, 0.3, 0.9]),
)
grid_pose = st.tuples(
    st.tuples(*[st.sampled_from(GRID)] * 3), st.integers(0, len(GRID_ROTATIONS) - 1)
)
unit_floats = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def query_pose(draw: st.DrawFn, records: list[PoseRecord]) -> tuple[np.ndarray, np.ndarray]:
    kind = draw(st.sampled_from(["on_record", "grid", "midpoint", "random", "far"]))
    if kind == "on_record":
        r = records[draw(st.integers(0, len(records) - 1))]
        return r.position.copy(), r.rotation.copy()
    if kind in ("grid", "midpoint"):
        (x, y, z), k = draw(grid_pose)
        p = np.array([x, y, z]) + (0.075 if kind == "midpoint" else 0.0)
        return p, GRID_ROTATIONS[k]
    scale = 100.0 if kind == "far" else 1.0
    p = scale * np.array([draw(unit_floats) for _ in range(3)])
    quat = [draw(unit_floats) for _ in range(4)]
    if np.linalg.norm(quat) < 1e-3:
        quat = [0.0, 0.0, 0.0, 1.0]
    return p, quaternion_to_rotation(quat)


@settings(max_examples=300, deadline=None)
@given(
    poses=st.lists(grid_pose, min_size=1, max_size=40),
    neighbours=st.sampled_from([1, 2, 8]),
    ball_limit=st.sampled_from([0.0, 0.25, 1.0]),
    data=st.data(),
)
def test_indexed_closest_is_the_linear_scan_and_the_documented_rule(
    poses: list[tuple[tuple[float, float, float], int]],
    neighbours: int,
    ball_limit: float,
    data: st.DataObject,
) -> None:
    records = [
        PoseRecord(np.array(p), GRID_ROTATIONS[k], np.full(7, float(i)), i)
        for i, (p, k) in enumerate(poses)
    ]
    linear = RecordLibrary.from_records(records)
    indexed = indexed_copy(linear, neighbours=neighbours, ball_limit=ball_limit)
    for _ in range(5):
        p, R = data.draw(query_pose(records))
        expected = rescored_closest(linear, p, R)
        assert linear.closest(p, R) == expected
        assert indexed.closest(p, R) == expected
        # ... and that rule is the real-valued closest up to rounding:
        scores = true_scores(linear, p, R)
        assert scores[expected] <= scores.min() + 1e-9


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(2, 300), data=st.data())
def test_indexed_closest_on_random_libraries(seed: int, count: int, data: st.DataObject) -> None:
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-0.8, 0.8, size=(count, 3))
    rotations = random_rotations(rng, count)
    records = [PoseRecord(positions[i], rotations[i], np.zeros(7), i) for i in range(count)]
    duplicates = rng.integers(0, count, size=count // 5)  # some records copied further on
    for source, target in zip(
        duplicates, rng.integers(0, count, size=duplicates.size), strict=True
    ):
        records[target] = records[source]
    linear = RecordLibrary.from_records(records)
    indexed = indexed_copy(linear, neighbours=data.draw(st.sampled_from([1, 4, 8])))
    for _ in range(5):
        p, R = data.draw(query_pose(records))
        expected = rescored_closest(linear, p, R)
        assert indexed.closest(p, R) == linear.closest(p, R) == expected


def random_library(count: int, seed: int) -> tuple[RecordLibrary, np.random.Generator]:
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-0.8, 0.8, size=(count, 3))
    rotations = random_rotations(rng, count)
    records = [PoseRecord(positions[i], rotations[i], np.zeros(7), i) for i in range(count)]
    return RecordLibrary.from_records(records), rng


def test_above_the_crossover_closest_goes_through_the_tree_and_agrees() -> None:
    count = library_module._INDEX_MIN_RECORDS + 1000
    linear, rng = random_library(count, 11)
    indexed = linear.copy()
    indexed.build_index()
    assert indexed.indexed and not linear.indexed
    calls = count_tree_calls(indexed)
    queries = [(r.position, r.rotation) for r in linear.records[::97]]  # exactly on records
    queries += [
        (linear[i].position + rng.normal(0.0, 0.02, 3), linear[i].rotation)
        for i in rng.integers(0, count, 100)
    ]
    queries += list(zip(rng.uniform(-0.8, 0.8, (100, 3)), random_rotations(rng, 100), strict=True))
    queries += [(p * 30.0, R) for p, R in queries[-10:]]  # far from every record
    for p, R in queries:
        assert indexed.closest(p, R) == linear.closest(p, R)
    assert calls.calls["knn"] == len(queries)  # every query went through the tree
    assert calls.calls["ball"] > 0  # and some needed the ball query
    for p, R in queries[::25]:
        assert indexed.closest(p, R) == rescored_closest(linear, p, R)


def test_tree_path_stays_exact_when_the_neighbours_do_not_settle_it() -> None:
    # One neighbour only: the ball query decides almost every time.
    linear, rng = random_library(3000, 12)
    indexed = indexed_copy(linear, neighbours=1, ball_limit=1.0)
    calls = count_tree_calls(indexed)
    for p, R in zip(rng.uniform(-0.8, 0.8, (60, 3)), random_rotations(rng, 60), strict=True):
        assert indexed.closest(p, R) == linear.closest(p, R) == brute_force_closest(linear, p, R)
    assert calls.calls["ball"] > 40


def test_identical_poses_go_to_the_lowest_index_wherever_they_sit() -> None:
    # BLAS rounds the same row differently at different places in the array; the answer
    # must not depend on that.
    rng = np.random.default_rng(5)
    for count in [*range(2, 70), 500, 4097, 4100]:
        positions = rng.uniform(-0.8, 0.8, size=(count, 3))
        rotations = random_rotations(rng, count)
        source = int(rng.integers(0, count))
        copies = rng.integers(source, count, size=max(1, count // 3))
        for i in copies:
            positions[i], rotations[i] = positions[source], rotations[source]
        lib = RecordLibrary.from_records(
            [PoseRecord(positions[i], rotations[i], np.zeros(7)) for i in range(count)]
        )
        query = positions[source] + rng.normal(0.0, 1e-3, 3), rotations[source]
        assert lib.closest(*query) == source
        assert indexed_copy(lib).closest(*query) == source


def test_many_identical_poses_in_a_large_library() -> None:
    count = library_module._INDEX_MIN_RECORDS + 10
    records = [record(shift(0.1, 0, 0), stamp=i) for i in range(count - 10)]
    records += [record(shift(0.5 + 0.2 * i, 0, 0), stamp=i) for i in range(10)]
    lib = RecordLibrary.from_records(records[10:] + records[:10])  # two groups of copies
    lib.build_index()
    assert lib.indexed
    assert lib.closest(shift(0.1, 0, 0), R0) == 0
    assert lib.closest(shift(0.11, 0.01, 0), rot("z", 5.0)) == 0
    assert lib.closest(shift(0.52, 0, 0), R0) == count - 20  # first of the second group
    assert lib.closest(shift(50.0, 0, 0), R0) == count - 11  # the far end of the line


def test_build_index_below_the_crossover_does_nothing() -> None:
    lib, _ = random_library(library_module._INDEX_MIN_RECORDS - 1, 13)
    lib.build_index()
    assert not lib.indexed
    assert not RecordLibrary().indexed
    RecordLibrary().build_index()


def test_build_index_is_idempotent_and_changes_drop_it() -> None:
    lib, _ = random_library(library_module._INDEX_MIN_RECORDS, 14)
    lib.build_index()
    index = lib._index
    lib.build_index()
    assert lib._index is index  # not rebuilt
    far = PoseRecord(np.array([5.0, 5.0, 5.0]), R0, np.zeros(7))
    assert lib.add(far).overwritten is False
    assert not lib.indexed  # closest scans until the next build_index ...
    assert lib.closest(far.position, far.rotation) == len(lib) - 1  # ... and sees the new one
    lib.build_index()
    assert lib.indexed and lib.closest(far.position, far.rotation) == len(lib) - 1
    overwrite = PoseRecord(far.position + 0.01, R0, np.ones(7))
    assert lib.add(overwrite).overwritten is True
    assert not lib.indexed
    lib.build_index()
    lib.clear()
    assert not lib.indexed and lib.closest(P0, R0) is None


def test_copy_and_replace_with_share_a_current_index() -> None:
    lib, rng = random_library(library_module._INDEX_MIN_RECORDS, 15)
    lib.build_index()
    snapshot = lib.copy()
    assert snapshot.indexed and snapshot._index is lib._index  # shared, not rebuilt
    lib.add(PoseRecord(np.array([5.0, 5.0, 5.0]), R0, np.zeros(7)))
    assert not lib.indexed and snapshot.indexed  # the snapshot's records did not change
    other = RecordLibrary()
    other.replace_with(snapshot)
    assert other._index is snapshot._index
    loose = RecordLibrary(RecordThresholds(position_threshold=0.3))
    loose.replace_with(snapshot)
    assert not loose.indexed  # a tree scaled with other thresholds is not taken
    loose.build_index()
    for p, R in zip(rng.uniform(-0.8, 0.8, (20, 3)), random_rotations(rng, 20), strict=True):
        assert snapshot.closest(p, R) == brute_force_closest(snapshot, p, R)
        assert loose.closest(p, R) == brute_force_closest(loose, p, R)
    unindexed = RecordLibrary()
    unindexed.replace_with(lib)
    assert not unindexed.indexed


@pytest.mark.parametrize("indexed", [False, True])
@pytest.mark.parametrize(
    "p, R",
    [
        ([np.nan, 0.0, 0.0], R0),
        ([0.0, np.inf, 0.0], R0),
        (P0, np.array([[1.0, 0, 0], [0, np.nan, 0], [0, 0, 1]])),
        (P0, np.full((3, 3), -np.inf)),
    ],
)
def test_closest_rejects_a_non_finite_pose(indexed: bool, p: list[float], R: np.ndarray) -> None:
    lib = RecordLibrary.from_records([record(shift(0.2 * i, 0, 0)) for i in range(5)])
    if indexed:
        lib = indexed_copy(lib)
    with pytest.raises(NonFiniteInputError):
        lib.closest(np.array(p), R)
    assert RecordLibrary().closest(np.array(p), R) is None  # empty: nothing to compare


# ------------------------------------------------------------------ files
