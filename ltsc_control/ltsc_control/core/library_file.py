"""Pose library files: YAML, human readable, versioned, written atomically.

    save_library(library, path)      load_library(path, *, joint_names, robot_variant, thresholds)
    library_to_dict(library)         library_from_dict(data, *, joint_names, robot_variant, ...)

Layout (``format: ltsc-pose-library``, ``version: 1``): ``joint_names``, ``robot_variant``
(or null), ``thresholds`` (Eq. 1: m, Frobenius), ``record_count`` (detects truncation) and
``records``: each with ``position`` [m, base frame], ``quaternion_xyzw``, ``q`` [rad, in
joint_names order] and ``stamp_ns``. A newer version, another format, other joint
names/count, another robot variant, a bad or zero quaternion, a non-finite or short q raise
LibraryFileError naming the file and the field; a failed load changes nothing. Records are
stored as saved, never re-merged by Eq. (1) on loading.

Writing is atomic: a temporary file in the same folder, fsync, ``os.replace``, fsync of the
folder; on any failure the previous file is untouched and no temporary file is left.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ltsc_control.core.errors import LibraryFileError, NonFiniteInputError, ParameterError
from ltsc_control.core.params import from_mapping
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord, RecordThresholds
from ltsc_control.core.robot_model import JOINT_NAMES
from ltsc_control.core.rotations import unit_quaternion

LIBRARY_FORMAT = "ltsc-pose-library"
LIBRARY_VERSION = 1

try:  # libyaml is ~10x faster for large libraries; the pure-Python fallback is identical
    _YamlLoader: Any = yaml.CSafeLoader
    _YamlDumper: Any = yaml.CSafeDumper
except AttributeError:  # pragma: no cover - depends on how PyYAML was built
    _YamlLoader = yaml.SafeLoader
    _YamlDumper = yaml.SafeDumper


def library_to_dict(library: RecordLibrary) -> dict[str, Any]:
    """The library as plain data (the file layout, version 1).

    ``format``, ``version``, ``joint_names``, ``robot_variant`` (or null), ``thresholds``
    (m, Frobenius), ``record_count`` and ``records``: each with ``position`` [m, base
    frame], ``quaternion_xyzw``, ``q`` [rad, in joint_names order] and ``stamp_ns``.
    """
    return {
        "format": LIBRARY_FORMAT,
        "version": LIBRARY_VERSION,
        "joint_names": list(library.joint_names),
        "robot_variant": library.robot_variant,
        "thresholds": {
            "position_threshold": library.thresholds.position_threshold,
            "rotation_threshold": library.thresholds.rotation_threshold,
        },
        "record_count": len(library),
        "records": [
            {
                "position": [float(v) for v in r.position],
                "quaternion_xyzw": [float(v) for v in r.quaternion],
                "q": [float(v) for v in r.q],
                "stamp_ns": r.stamp_ns,
            }
            for r in library.records
        ],
    }


def library_from_dict(
    data: Any,
    *,
    joint_names: Sequence[str] = JOINT_NAMES,
    robot_variant: str | None = None,
    thresholds: RecordThresholds | None = None,
    source: str = "library",
) -> RecordLibrary:
    """Validate plain data (see :func:`library_to_dict`) into a new library.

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
        raise fail(f"robot_variant: file is for {file_variant!r}, this robot is {robot_variant!r}")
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
    return RecordLibrary.from_records(
        parsed,
        thresholds=thresholds,
        joint_names=expected_names,
        robot_variant=file_variant or robot_variant,
    )


def save_library(library: RecordLibrary, path: str | os.PathLike[str]) -> None:
    """Write ``library`` to ``path`` atomically (temp file in the same folder, fsync, rename).

    On any failure the previous file (if any) is untouched and no temp file is left;
    raises LibraryFileError.
    """
    target = Path(path)
    text = (
        "# ltsc pose library: tip poses in the base frame (position m, quaternion x y z w),\n"
        "# joint configurations q in rad in joint_names order, stamp_ns in ns.\n"
    ) + yaml.dump(
        library_to_dict(library), Dumper=_YamlDumper, sort_keys=False, default_flow_style=None
    )
    _atomic_write(target, text)


def load_library(
    path: str | os.PathLike[str],
    *,
    joint_names: Sequence[str] = JOINT_NAMES,
    robot_variant: str | None = None,
    thresholds: RecordThresholds | None = None,
) -> RecordLibrary:
    """Read a library file into a *new* library (see :meth:`from_dict` for the checks).

    Raises LibraryFileError for missing, unreadable, corrupt, truncated, foreign or
    future-version files. To reload in place: ``lib.replace_with(load_library(p))``.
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
    return library_from_dict(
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
        unit = unit_quaternion(item["quaternion_xyzw"], name=f"{where}.quaternion_xyzw")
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
