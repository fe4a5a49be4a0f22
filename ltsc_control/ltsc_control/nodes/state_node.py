"""State node: owns the pose library, applies Eq. (1), publishes and persists it.

Interface (all names relative; namespaced at launch, e.g. ``/ltsc/...``):

- publishes ``recorded_poses`` (ltsc_msgs/RecordedPoseArray, reliable, transient local,
  depth 1) on start and after every change, so a late subscriber gets the library;
- serves ``state/add_record`` (ltsc_msgs/AddRecord: the controller's green-button record;
  Eq. (1) decides append or overwrite), ``state/clear`` (std_srvs/Trigger),
  ``state/save`` and ``state/load`` (ltsc_msgs/PosesFile; empty path = ``library_file``;
  a failed load leaves the library untouched);
- persists the library atomically to ``library_file`` after every change and reloads it at
  start. A corrupt file is kept aside as ``<file>.corrupt-<time>`` and the node starts with
  an empty library (nothing is overwritten or lost).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from ltsc_control.conversions import library_to_msg, record_from_msg
from ltsc_control.core.errors import LibraryFileError, LtscError
from ltsc_control.core.library_file import load_library, save_library
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import RecordThresholds
from ltsc_control.core.robot_model import JOINT_NAMES, RobotParams
from ltsc_control.nodes.base import DataclassParameters, LtscNode, run_node
from ltsc_control.nodes.description import NodeDescription, parameter_names
from ltsc_msgs.msg import RecordedPoseArray
from ltsc_msgs.srv import AddRecord, PosesFile

# The library stream: every subscriber, also a late one, gets the current library.
LIBRARY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


@dataclass(frozen=True)
class StateNodeParams:
    """Parameters of the state node itself (the robot is RobotParams, the Eq. (1) thresholds
    RecordThresholds)."""

    library_file: str = param(
        "",
        unit="",
        description="pose library file (YAML), written after every change and read at start; "
        "empty: $XDG_STATE_HOME/ltsc/pose_library.yaml (~/.local/state/ltsc/...)",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


DESCRIPTION = NodeDescription(
    name="state",
    package="ltsc_control",
    executable="state_node",
    parameter_classes=(RobotParams, StateNodeParams, RecordThresholds),
    read_only=parameter_names(RobotParams),
)


def default_library_file() -> Path:
    """``$XDG_STATE_HOME/ltsc/pose_library.yaml``, or ``~/.local/state/ltsc/...``."""
    base = os.environ.get("XDG_STATE_HOME") or ""
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "state"
    return root / "ltsc" / "pose_library.yaml"


def resolve_library_file(value: str) -> Path:
    """The absolute library path of a parameter value (empty: :func:`default_library_file`)."""
    path = Path(value).expanduser() if value else default_library_file()
    return path.absolute()


def set_aside(path: Path) -> Path:
    """Rename an unreadable library file to ``<name>.corrupt-<UTC time>``; return the new path."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    target = path.with_name(f"{path.name}.corrupt-{stamp}")
    n = 1
    while target.exists():
        target = path.with_name(f"{path.name}.corrupt-{stamp}-{n}")
        n += 1
    path.rename(target)
    return target


class StateNode(LtscNode):
    """Owner of the pose library (see the module docstring)."""

    DESCRIPTION = DESCRIPTION

    def __init__(self) -> None:
        super().__init__(DESCRIPTION.name)
        self._settings = DataclassParameters.of(
            self, DESCRIPTION, on_change=self._on_parameters_changed
        )
        params = self._settings.get(StateNodeParams)
        self._library_file = resolve_library_file(params.library_file)
        self._persist = True  # False only when a bad file could not be set aside
        self._library = self._load_at_start()
        self._publisher = self.create_publisher(RecordedPoseArray, "recorded_poses", LIBRARY_QOS)
        self.create_service(AddRecord, "state/add_record", self._on_add_record)
        self.create_service(Trigger, "state/clear", self._on_clear)
        self.create_service(PosesFile, "state/save", self._on_save)
        self.create_service(PosesFile, "state/load", self._on_load)
        self._publish()
        self.get_logger().info(f"pose library {self._library_file}: {len(self._library)} record(s)")

    # -- library lifecycle ---------------------------------------------------------------

    def _new_library(self) -> RecordLibrary:
        return RecordLibrary(
            self._settings.get(RecordThresholds),
            JOINT_NAMES,
            robot_variant=self._settings.get(RobotParams).robot_variant,
        )

    def _read(self, path: Path) -> RecordLibrary:
        return load_library(
            path,
            joint_names=JOINT_NAMES,
            robot_variant=self._settings.get(RobotParams).robot_variant,
            thresholds=self._settings.get(RecordThresholds),
        )

    def _load_at_start(self) -> RecordLibrary:
        path = self._library_file
        if not path.exists():
            return self._new_library()
        try:
            return self._read(path)
        except LibraryFileError as exc:
            try:
                kept = set_aside(path)
            except OSError as rename_error:
                self._persist = False
                self.get_logger().error(
                    f"cannot read the pose library ({exc}) nor set it aside ({rename_error}); "
                    "starting empty and NOT saving, so the file is not overwritten"
                )
            else:
                self.get_logger().error(
                    f"cannot read the pose library ({exc}); kept it as {kept}, starting empty"
                )
            return self._new_library()

    def _changed(self) -> str:
        """Publish and persist after a change; returns a warning for the reply, or ''."""
        self._publish()
        if not self._persist:
            return f"not saved: {self._library_file} could not be set aside at start"
        try:
            self._save_to(self._library_file)
        except (LibraryFileError, OSError) as exc:
            self.get_logger().error(f"pose library kept in memory but not saved: {exc}")
            return f"kept in memory but not saved: {exc}"
        return ""

    def _save_to(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        save_library(self._library, path)

    def _publish(self) -> None:
        self._publisher.publish(library_to_msg(self._library, self.get_clock().now().to_msg()))

    def _on_parameters_changed(self, changed: set[type]) -> None:
        if RecordThresholds in changed:  # new Eq. (1) thresholds for the records to come
            records = self._library.records
            self._library = RecordLibrary.from_records(
                records,
                thresholds=self._settings.get(RecordThresholds),
                joint_names=JOINT_NAMES,
                robot_variant=self._library.robot_variant,
            )
        if StateNodeParams in changed:
            new_file = resolve_library_file(self._settings.get(StateNodeParams).library_file)
            if new_file != self._library_file:
                self._library_file, self._persist = new_file, True
                warning = self._changed()
                self.get_logger().info(f"pose library file is now {new_file} {warning}".strip())

    # -- services ------------------------------------------------------------------------

    def _on_add_record(
        self, request: AddRecord.Request, response: AddRecord.Response
    ) -> AddRecord.Response:
        try:
            record = record_from_msg(request.record, JOINT_NAMES)
            result = self._library.add(record)
        except LtscError as exc:
            response.success = False
            response.count = len(self._library)
            response.message = f"record refused: {exc}"
            return response
        warning = self._changed()
        response.success = True
        response.index = result.index
        response.overwritten = result.overwritten
        response.count = result.count
        what = "overwrote record" if result.overwritten else "added record"
        response.message = f"{what} {result.index} ({result.count} in library)"
        if warning:
            response.message += f"; {warning}"
        self.get_logger().info(response.message)
        return response

    def _on_clear(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        removed = len(self._library)
        self._library.clear()
        warning = self._changed()
        response.success = True
        response.message = f"cleared {removed} record(s)" + (f"; {warning}" if warning else "")
        self.get_logger().info(response.message)
        return response

    def _file_of(self, request_path: str) -> Path:
        return Path(request_path).expanduser().absolute() if request_path else self._library_file

    def _on_save(
        self, request: PosesFile.Request, response: PosesFile.Response
    ) -> PosesFile.Response:
        path = self._file_of(request.path)
        response.path = str(path)
        try:
            self._save_to(path)
        except (LibraryFileError, OSError) as exc:
            response.success = False
            response.message = f"not saved: {exc}"
            return response
        response.success = True
        response.count = len(self._library)
        response.message = f"saved {response.count} record(s) to {path}"
        return response

    def _on_load(
        self, request: PosesFile.Request, response: PosesFile.Response
    ) -> PosesFile.Response:
        path = self._file_of(request.path)
        response.path = str(path)
        try:
            loaded = self._read(path)
        except LibraryFileError as exc:  # the library stays as it was
            response.success = False
            response.count = len(self._library)
            response.message = f"not loaded, library unchanged: {exc}"
            return response
        self._library = loaded
        warning = "" if path == self._library_file else self._changed()
        if path == self._library_file:
            self._publish()
        response.success = True
        response.count = len(self._library)
        response.message = f"loaded {response.count} record(s) from {path}" + (
            f"; {warning}" if warning else ""
        )
        self.get_logger().info(response.message)
        return response


def main(args: list[str] | None = None) -> int:
    """Entry point of ``state_node``."""
    return run_node(StateNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
