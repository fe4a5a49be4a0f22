"""Task scenarios of the user study: initial configuration, target tip pose, obstacle spheres.

A scenario file (YAML, ``format: ltsc-scenario``, ``version: 1``)::

    name: paper
    description: free text
    robot_variant: iiwa14_r820          # a key of robot_model.VARIANTS
    endoscope_length: 0.3               # m, the robot the scenario was designed for
    initial_configuration_deg: [...]    # 7 values; or initial_configuration in rad
    target:
      position: [x, y, z]               # m, tip position in the base frame iiwa_link_0
      orientation: [x, y, z, w]         # unit quaternion (normalised on load)
      position_tolerance: 0.005         # m
      angle_tolerance_deg: 2.0          # deg
    obstacles:                          # spheres, m, base frame
      - {center: [x, y, z], radius: r}
    reference_configuration_deg: [...] # optional: a collision-free configuration at the target

Every error names the file and the field. Configurations must lie within the URDF joint
limits of the variant; a reference configuration must reach the target within the
tolerances and be collision-free (it is the scenario's proof of feasibility).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from ltsc_control.core.collision import ArmCollisionModel, Obstacle
from ltsc_control.core.errors import LtscError, ParameterError, ScenarioError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.robot_model import DEFAULT_ENDOSCOPE_LENGTH, DEFAULT_VARIANT, VARIANTS
from ltsc_control.core.rotations import quaternion_to_rotation, unit_quaternion

FloatArray = npt.NDArray[np.float64]

SCENARIO_FORMAT = "ltsc-scenario"
SCENARIO_VERSION = 1
#: The scenario the nodes load when not told otherwise: the paper's.
DEFAULT_SCENARIO_FILE = "package://ltsc_control/scenarios/paper.yaml"
DEFAULT_POSITION_TOLERANCE = 0.005  # m: the cone turns green within this distance
DEFAULT_ANGLE_TOLERANCE_DEG = 2.0  # deg: ... and within this angle
_MAX_POSITION_TOLERANCE = 0.1  # m: a larger "tolerance" is a typo, not a target
_MAX_ANGLE_TOLERANCE_DEG = 45.0
_MAX_REACH = 2.0  # m from the base: beyond any iiwa + endoscope
_MAX_OBSTACLE_RADIUS = 1.0  # m

_TOP_KEYS = {
    "format",
    "version",
    "name",
    "description",
    "robot_variant",
    "endoscope_length",
    "initial_configuration",
    "initial_configuration_deg",
    "target",
    "obstacles",
    "reference_configuration",
    "reference_configuration_deg",
}
_TARGET_KEYS = {"position", "orientation", "position_tolerance", "angle_tolerance_deg"}


@dataclass(frozen=True)
class ScenarioParams:
    """Which scenario a node loads: declared once, by the controller (target_reached,
    in_collision, the initial configuration) and the GUI bridge (what it draws);
    ``ltsc launch --scenario`` sets it in both."""

    scenario_file: str = param(
        DEFAULT_SCENARIO_FILE,
        unit="",
        description="scenario YAML: target pose, obstacles, initial configuration (the "
        "controller's target_reached / in_collision and start, the GUI's scene); "
        "package://<pkg>/<path> is looked up in the package; empty: none",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True, eq=False)
class Scenario:
    """One task: move the tip from ``initial_configuration`` to the target pose without collision.

    initial_configuration, reference_configuration: (7,) rad. target_position: (3,) m and
    target_orientation: unit quaternion (x, y, z, w), tip pose in the base frame.
    position_tolerance: m; angle_tolerance_deg: deg. obstacles: spheres in the base frame.
    endoscope_length: m. source: the file it was loaded from ("" if built in code).
    Arrays are read-only. Build with :func:`load_scenario` or :func:`scenario_from_dict`.
    """

    name: str
    description: str
    robot_variant: str
    initial_configuration: FloatArray
    target_position: FloatArray
    target_orientation: FloatArray
    position_tolerance: float = DEFAULT_POSITION_TOLERANCE
    angle_tolerance_deg: float = DEFAULT_ANGLE_TOLERANCE_DEG
    obstacles: tuple[Obstacle, ...] = ()
    reference_configuration: FloatArray | None = None
    endoscope_length: float = DEFAULT_ENDOSCOPE_LENGTH
    source: str = ""

    @property
    def target_rotation(self) -> FloatArray:
        """Target tip rotation (3, 3), base frame."""
        return quaternion_to_rotation(self.target_orientation)

    @property
    def angle_tolerance(self) -> float:
        """Angle tolerance in rad."""
        return math.radians(self.angle_tolerance_deg)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain data in the file layout (configurations in degrees)."""
        data: dict[str, Any] = {
            "format": SCENARIO_FORMAT,
            "version": SCENARIO_VERSION,
            "name": self.name,
            "description": self.description,
            "robot_variant": self.robot_variant,
            "endoscope_length": self.endoscope_length,
            "initial_configuration_deg": [math.degrees(v) for v in self.initial_configuration],
            "target": {
                "position": [float(v) for v in self.target_position],
                "orientation": [float(v) for v in self.target_orientation],
                "position_tolerance": self.position_tolerance,
                "angle_tolerance_deg": self.angle_tolerance_deg,
            },
            "obstacles": [o.to_mapping() for o in self.obstacles],
        }
        if self.reference_configuration is not None:
            data["reference_configuration_deg"] = [
                math.degrees(v) for v in self.reference_configuration
            ]
        return data


def target_error(
    tip_position: npt.ArrayLike, tip_rotation: npt.ArrayLike, scenario: Scenario
) -> tuple[float, float]:
    """Distance (m) and rotation angle (rad, in [0, pi]) from a tip pose to the target."""
    p = np.asarray(tip_position, dtype=np.float64).reshape(3)
    R = np.asarray(tip_rotation, dtype=np.float64).reshape(3, 3)
    position_error = float(np.linalg.norm(p - scenario.target_position))
    delta = scenario.target_rotation.T @ R
    # angle = atan2(|sin|, cos) from the skew and trace parts: accurate at 0 and near pi
    sin_part = 0.5 * math.sqrt(
        (delta[2, 1] - delta[1, 2]) ** 2
        + (delta[0, 2] - delta[2, 0]) ** 2
        + (delta[1, 0] - delta[0, 1]) ** 2
    )
    cos_part = 0.5 * (float(np.trace(delta)) - 1.0)
    return position_error, math.atan2(sin_part, cos_part)


def target_reached(
    tip_position: npt.ArrayLike, tip_rotation: npt.ArrayLike, scenario: Scenario
) -> bool:
    """True when the tip is within both tolerances of the target (the cone turns green)."""
    position_error, angle_error = target_error(tip_position, tip_rotation, scenario)
    return position_error <= scenario.position_tolerance and angle_error <= scenario.angle_tolerance


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file; raises ScenarioError naming the file and field."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{source}: cannot read scenario: {exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{source}: not valid YAML: {exc}") from exc
    return scenario_from_dict(data, source=source, default_name=Path(path).stem)


def scenario_from_dict(data: Any, *, source: str = "scenario", default_name: str = "") -> Scenario:
    """Validate plain data (the file layout in the module docstring) into a Scenario."""

    def fail(field: str, message: str) -> ScenarioError:
        return ScenarioError(f"{source}: {field}: {message}")

    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: expected a mapping of scenario fields, got {data!r}")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown field; known: {', '.join(sorted(_TOP_KEYS))}")
    if data.get("format", SCENARIO_FORMAT) != SCENARIO_FORMAT:
        raise fail("format", f"expected {SCENARIO_FORMAT!r}, got {data['format']!r}")
    version = data.get("version", SCENARIO_VERSION)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise fail("version", f"expected a positive integer, got {version!r}")
    if version > SCENARIO_VERSION:
        raise fail("version", f"{version} is newer than this ltsc reads ({SCENARIO_VERSION})")

    name = _string(data.get("name", default_name or "scenario"), "name", fail)
    if not name:
        raise fail("name", "must not be empty")
    description = _string(data.get("description", ""), "description", fail)
    variant = _string(data.get("robot_variant", DEFAULT_VARIANT), "robot_variant", fail)
    if variant not in VARIANTS:
        raise fail(
            "robot_variant", f"unknown variant {variant!r}; choose one of {sorted(VARIANTS)}"
        )
    endoscope_length = _number(
        data.get("endoscope_length", DEFAULT_ENDOSCOPE_LENGTH), "endoscope_length", fail, "m"
    )
    if not 0.0 < endoscope_length <= 1.0:
        raise fail("endoscope_length", f"must be in (0, 1] m, got {endoscope_length}")
    try:
        kinematics = RobotKinematics.from_variant(variant, endoscope_length=endoscope_length)
    except LtscError as exc:  # pragma: no cover - the variant and length were checked
        raise fail("robot_variant", str(exc)) from exc

    initial = _configuration(data, "initial_configuration", kinematics, fail, required=True)
    assert initial is not None
    reference = _configuration(data, "reference_configuration", kinematics, fail, required=False)

    target = data.get("target")
    if not isinstance(target, Mapping):
        raise fail("target", "expected a mapping with position and orientation")
    unknown = sorted(set(target) - _TARGET_KEYS)
    if unknown:
        raise fail(
            f"target.{unknown[0]}", f"unknown field; known: {', '.join(sorted(_TARGET_KEYS))}"
        )
    for key in ("position", "orientation"):
        if key not in target:
            raise fail(f"target.{key}", "missing")
    position = _vector(target["position"], 3, "target.position", fail, "m")
    if np.linalg.norm(position) > _MAX_REACH:
        raise fail(
            "target.position", f"is {np.linalg.norm(position):.2f} m from the base, out of reach"
        )
    quaternion = _vector(target["orientation"], 4, "target.orientation", fail, "quaternion x y z w")
    try:
        quaternion = unit_quaternion(quaternion, name="target.orientation")
    except ParameterError:
        raise fail("target.orientation", "zero quaternion has no orientation") from None
    position_tolerance = _number(
        target.get("position_tolerance", DEFAULT_POSITION_TOLERANCE),
        "target.position_tolerance",
        fail,
        "m",
    )
    if not 0.0 < position_tolerance <= _MAX_POSITION_TOLERANCE:
        raise fail(
            "target.position_tolerance",
            f"must be in (0, {_MAX_POSITION_TOLERANCE}] m, got {position_tolerance}",
        )
    angle_tolerance_deg = _number(
        target.get("angle_tolerance_deg", DEFAULT_ANGLE_TOLERANCE_DEG),
        "target.angle_tolerance_deg",
        fail,
        "deg",
    )
    if not 0.0 < angle_tolerance_deg <= _MAX_ANGLE_TOLERANCE_DEG:
        raise fail(
            "target.angle_tolerance_deg",
            f"must be in (0, {_MAX_ANGLE_TOLERANCE_DEG}] deg, got {angle_tolerance_deg}",
        )

    raw_obstacles = data.get("obstacles", [])
    if raw_obstacles is None:
        raw_obstacles = []
    if not isinstance(raw_obstacles, list):
        raise fail("obstacles", f"expected a list of {{center, radius}}, got {raw_obstacles!r}")
    obstacles = []
    for i, item in enumerate(raw_obstacles):
        field = f"obstacles[{i}]"
        if not isinstance(item, Mapping):
            raise fail(field, f"expected {{center: [x, y, z], radius: r}}, got {item!r}")
        try:
            obstacle = Obstacle.from_mapping(item)
        except LtscError as exc:
            raise fail(field, str(exc)) from exc
        if obstacle.radius > _MAX_OBSTACLE_RADIUS:
            raise fail(
                f"{field}.radius", f"must be <= {_MAX_OBSTACLE_RADIUS} m, got {obstacle.radius}"
            )
        obstacles.append(obstacle)

    scenario = Scenario(
        name=name,
        description=description,
        robot_variant=variant,
        initial_configuration=_frozen(initial),
        target_position=_frozen(position),
        target_orientation=_frozen(quaternion),
        position_tolerance=position_tolerance,
        angle_tolerance_deg=angle_tolerance_deg,
        obstacles=tuple(obstacles),
        reference_configuration=None if reference is None else _frozen(reference),
        endoscope_length=endoscope_length,
        source=source if source != "scenario" else "",
    )
    if reference is not None:
        _check_reference(scenario, reference, kinematics, fail)
    return scenario


def _check_reference(
    scenario: Scenario, reference: FloatArray, kinematics: RobotKinematics, fail: Any
) -> None:
    """The reference configuration must reach the target and be collision-free."""
    state = kinematics.compute(reference)
    position_error, angle_error = target_error(state.tip_position, state.tip_rotation, scenario)
    if position_error > scenario.position_tolerance or angle_error > scenario.angle_tolerance:
        raise fail(
            "reference_configuration",
            f"does not reach the target: {1000 * position_error:.1f} mm, "
            f"{math.degrees(angle_error):.2f} deg off (tolerances "
            f"{1000 * scenario.position_tolerance:.1f} mm, {scenario.angle_tolerance_deg} deg)",
        )
    collision = ArmCollisionModel.from_kinematics(kinematics)
    clearance = collision.clearance(reference, scenario.obstacles)
    if clearance < 0.0:
        links = ", ".join(collision.colliding_capsules(reference, scenario.obstacles))
        raise fail(
            "reference_configuration",
            f"collides with an obstacle ({links}, {1000 * -clearance:.1f} mm deep)",
        )


def _frozen(array: FloatArray) -> FloatArray:
    array.setflags(write=False)
    return array


def _string(value: Any, field: str, fail: Any) -> str:
    if not isinstance(value, str):
        raise fail(field, f"expected text, got {value!r}")
    return value


def _number(value: Any, field: str, fail: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(field, f"expected a number [{unit}], got {value!r}")
    if not math.isfinite(value):
        raise fail(field, f"must be finite [{unit}], got {value!r}")
    return float(value)


def _vector(value: Any, length: int, field: str, fail: Any, unit: str) -> FloatArray:
    if not isinstance(value, (list, tuple)):
        raise fail(field, f"expected a list of {length} numbers [{unit}], got {value!r}")
    if len(value) != length:
        raise fail(field, f"expected {length} numbers [{unit}], got {len(value)}")
    return np.array(
        [_number(v, f"{field}[{i}]", fail, unit) for i, v in enumerate(value)], dtype=np.float64
    )


def _configuration(
    data: Mapping[str, Any],
    key: str,
    kinematics: RobotKinematics,
    fail: Any,
    *,
    required: bool,
) -> FloatArray | None:
    """``key`` (rad) or ``key_deg`` (deg), exactly one; within the URDF limits."""
    in_rad, in_deg = key in data, f"{key}_deg" in data
    if in_rad and in_deg:
        raise fail(key, f"give either {key} (rad) or {key}_deg (deg), not both")
    if not (in_rad or in_deg):
        if required:
            raise fail(key, f"missing ({key} in rad or {key}_deg in deg)")
        return None
    field = key if in_rad else f"{key}_deg"
    unit = "rad" if in_rad else "deg"
    q = _vector(data[field], kinematics.nq, field, fail, unit)
    if in_deg:
        q = np.radians(q)
    for i, name in enumerate(kinematics.joint_names):
        low, high = float(kinematics.q_min[i]), float(kinematics.q_max[i])
        if not low <= q[i] <= high:
            raise fail(
                f"{field}[{i}]",
                f"{name} = {math.degrees(q[i]):.2f} deg is outside the joint limits "
                f"[{math.degrees(low):.1f}, {math.degrees(high):.1f}] deg",
            )
    return q
