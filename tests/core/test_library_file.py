"""Pose library files: round trip, corrupt and hostile files, atomic writes."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from ltsc_control.core import library_file as file_module
from ltsc_control.core.errors import LibraryFileError
from ltsc_control.core.library_file import (
    LIBRARY_FORMAT,
    library_to_dict,
    load_library,
    save_library,
)
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.robot_model import JOINT_NAMES
from record_helpers import P0, R0, random_rotations, record, shift


def sample_library() -> RecordLibrary:
    rng = np.random.default_rng(7)
    lib = RecordLibrary(robot_variant="iiwa14_r820")
    for i, R in enumerate(random_rotations(rng, 5)):
        lib.add(PoseRecord(rng.uniform(-1, 1, 3), R, rng.uniform(-2, 2, 7), 1_000_000 * i + 3))
    return lib


def assert_same_records(a: RecordLibrary, b: RecordLibrary) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a.records, b.records, strict=True):
        np.testing.assert_array_equal(ra.position, rb.position)
        np.testing.assert_array_equal(ra.q, rb.q)
        np.testing.assert_allclose(ra.rotation, rb.rotation, atol=1e-14)
        assert ra.stamp_ns == rb.stamp_ns


def test_file_round_trip(tmp_path: Path) -> None:
    lib = sample_library()
    path = tmp_path / "poses.yaml"
    save_library(lib, path)
    text = path.read_text()
    assert text.startswith("# ltsc pose library")
    data = yaml.safe_load(text)
    assert data["format"] == LIBRARY_FORMAT and data["version"] == 1
    assert data["joint_names"] == list(JOINT_NAMES)
    assert data["robot_variant"] == "iiwa14_r820"
    assert data["record_count"] == 5
    assert set(data["records"][0]) == {"position", "quaternion_xyzw", "q", "stamp_ns"}
    loaded = load_library(path, robot_variant="iiwa14_r820")
    assert_same_records(lib, loaded)
    assert loaded.robot_variant == "iiwa14_r820"
    assert loaded.thresholds == lib.thresholds
    assert [p.name for p in tmp_path.iterdir()] == ["poses.yaml"]  # no temp file left


def test_empty_library_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "empty.yaml"
    save_library(RecordLibrary(), path)
    loaded = load_library(path)
    assert len(loaded) == 0 and loaded.robot_variant is None


def valid_document() -> dict:
    return library_to_dict(sample_library())


def corrupt_cases() -> dict[str, str]:
    good = yaml.safe_dump(valid_document(), sort_keys=False)
    lines = good.splitlines(keepends=True)
    first_record = next(i for i, line in enumerate(lines) if line.startswith("- position"))

    def doc(**changes: object) -> str:
        data = valid_document()
        data.update(changes)
        return yaml.safe_dump(data, sort_keys=False)

    bad_record = valid_document()
    bad_record["records"][2]["quaternion_xyzw"] = [0.0, 0.0, 0.0, 0.0]
    nan_q = valid_document()
    nan_q["records"][1]["q"][3] = float("nan")
    short_q = valid_document()
    short_q["records"][0]["q"] = short_q["records"][0]["q"][:6]
    return {
        "not yaml": "format: [ltsc-pose-library\n  version: {{1",
        "binary garbage": "\x00\x01\x02 not a library \x7f",
        "empty file": "",
        "a list": "- 1\n- 2\n",
        "truncated mid-value": good[: len(good) // 2].rsplit(",", 1)[0] + ",",
        "truncated at a record boundary": "".join(lines[: first_record + 4]),
        "truncated inside a record": "".join(lines[: first_record + 2]),
        "other format": doc(format="some-other-format"),
        "future version": doc(version=2),
        "version zero": doc(version=0),
        "version missing": doc(version=None),
        "other joint names": doc(joint_names=[f"joint_{i}" for i in range(7)]),
        "other joint count": doc(joint_names=list(JOINT_NAMES[:6])),
        "other robot variant": doc(robot_variant="iiwa7_r800"),
        "zero quaternion": yaml.safe_dump(bad_record, sort_keys=False),
        "non-finite q": yaml.safe_dump(nan_q, sort_keys=False),
        "short q": yaml.safe_dump(short_q, sort_keys=False),
        "bad thresholds": doc(thresholds={"position_threshold": -1.0}),
    }


@pytest.mark.parametrize("case", sorted(corrupt_cases()))
def test_bad_files_raise_and_leave_the_library_untouched(tmp_path: Path, case: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(corrupt_cases()[case], encoding="utf-8")
    lib = sample_library()
    before = library_to_dict(lib)
    with pytest.raises(LibraryFileError) as info:
        lib.replace_with(load_library(path, robot_variant="iiwa14_r820"))
    assert str(path) in str(info.value)
    assert library_to_dict(lib) == before


def test_error_messages_name_the_problem(tmp_path: Path) -> None:
    cases = corrupt_cases()
    expected = {
        "future version": "newer ltsc",
        "other format": "not a ltsc-pose-library file",
        "other joint count": "6 joints",
        "truncated at a record boundary": "truncated",
        "zero quaternion": "records[2].quaternion_xyzw",
        "other robot variant": "iiwa7_r800",
    }
    for case, fragment in expected.items():
        path = tmp_path / f"{case}.yaml"
        path.write_text(cases[case], encoding="utf-8")
        with pytest.raises(LibraryFileError, match=re.escape(fragment)):
            load_library(path, robot_variant="iiwa14_r820")


def test_missing_file_raises(tmp_path: Path) -> None:
    with pytest.raises(LibraryFileError, match="cannot read"):
        load_library(tmp_path / "nope.yaml")


def test_quaternions_in_files_are_normalised(tmp_path: Path) -> None:
    data = valid_document()
    data["records"][0]["quaternion_xyzw"] = [0.0, 0.0, 0.0, 5.0]
    path = tmp_path / "scaled.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    np.testing.assert_allclose(load_library(path).records[0].rotation, np.eye(3))


def test_replace_with_is_all_or_nothing() -> None:
    lib = sample_library()
    other = RecordLibrary(joint_names=[f"j{i}" for i in range(7)])
    before = library_to_dict(lib)
    with pytest.raises(LibraryFileError, match="joint names"):
        lib.replace_with(other)
    assert library_to_dict(lib) == before
    fresh = RecordLibrary.from_records([record()], robot_variant="iiwa14_r820")
    lib.replace_with(fresh)
    assert len(lib) == 1 and lib.closest(P0, R0) == 0
    fresh.add(record(shift(1, 0, 0)))
    assert len(lib) == 1  # arrays were copied


def test_atomic_save_keeps_the_old_file_when_writing_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "poses.yaml"
    save_library(sample_library(), path)
    old_text = path.read_text()

    def failing_replace(src: str, dst: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(file_module.os, "replace", failing_replace)
    bigger = sample_library()
    bigger.add(record(shift(3, 3, 3)))
    with pytest.raises(LibraryFileError, match="No space left"):
        save_library(bigger, path)
    assert path.read_text() == old_text
    assert [p.name for p in tmp_path.iterdir()] == ["poses.yaml"]


def test_atomic_save_cleans_up_after_a_failed_fsync(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def failing_fsync(fd: int) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(file_module.os, "fsync", failing_fsync)
    with pytest.raises(LibraryFileError, match="Input/output error"):
        save_library(sample_library(), tmp_path / "poses.yaml")
    assert list(tmp_path.iterdir()) == []


def test_save_into_a_missing_folder_raises(tmp_path: Path) -> None:
    with pytest.raises(LibraryFileError, match="cannot write"):
        save_library(sample_library(), tmp_path / "no" / "such" / "poses.yaml")


def test_saved_file_is_durable_and_replaces_atomically(tmp_path: Path) -> None:
    path = tmp_path / "poses.yaml"
    path.write_text("old contents")
    inode_before = os.stat(path).st_ino
    save_library(sample_library(), path)
    assert os.stat(path).st_ino != inode_before  # a new file renamed over the old one
    assert load_library(path).records[0].stamp_ns == 3
