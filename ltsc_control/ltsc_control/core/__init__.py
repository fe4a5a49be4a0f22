"""The algorithm layer of ltsc: plain Python, numpy and pinocchio; never imports rclpy.

One concept per module (``docs/architecture.md``)::

    errors, params, compiled        the error hierarchy, declared parameters, numba (compiled())
    robot_model, kinematics         the iiwa + endoscope URDF, RobotParams; FK and Jacobians
    rotations                       matrices, quaternions, rpy, rotation vectors
    twist, laws, limits, modes      force → twist; the three laws; joint/workspace limits; Mode
    controller                      LearnedTaskSpaceController: one step per cycle
    records, record_library,        Eq. (1) and PoseRecord; the library and its closest-record
    library_file                    search; the versioned library file
    collision, scenario             the arm's capsules and obstacle spheres; task scenarios

(``cycle_kernel`` holds the compiled inner loops: an implementation detail of ``laws``,
``limits``, ``controller`` and ``record_library``.) The names below can be imported from
``ltsc_control.core`` directly; each is loaded from its module on first use, so importing
one light module (``ltsc_control.core.errors``) does not load pinocchio or numba.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Each module and the public names it is the home of.
_HOMES: dict[str, tuple[str, ...]] = {
    "errors": (
        "LibraryFileError",
        "LtscError",
        "ModelError",
        "NonFiniteInputError",
        "ParameterError",
        "ScenarioError",
    ),
    "params": ("ParamInfo", "describe", "from_mapping", "param", "to_mapping", "validate_fields"),
    "robot_model": (
        "BASE_FRAME",
        "DEFAULT_ENDOSCOPE_LENGTH",
        "DEFAULT_VARIANT",
        "ELBOW_JOINT",
        "JOINT_NAMES",
        "TIP_FRAME",
        "VARIANTS",
        "RobotParams",
        "build_urdf",
    ),
    "kinematics": ("KinematicState", "RobotKinematics"),
    "rotations": (
        "check_rotation_matrix",
        "quaternion_to_rotation",
        "quaternion_xyzw",
        "rotation_to_quaternion",
        "rotation_to_wxyz",
        "rotation_vector",
        "rpy_to_rotation",
        "unit_quaternion",
        "wxyz_to_rotation",
    ),
    "twist": ("TwistParams", "saturate_norm", "wrench_to_twist"),
    "laws": (
        "LEARNED_GRADIENTS",
        "LearnedLaw",
        "NullSpaceLaw",
        "damped_pseudo_inverse",
        "joint_velocity",
        "pose_error",
        "pose_hold_twist",
        "project_null_space",
        "scale_to_max_abs",
    ),
    "limits": (
        "JointLimits",
        "LimitParams",
        "clamp_joint_positions",
        "inside_workspace",
        "limit_joint_velocity",
        "limit_workspace_velocity",
        "manipulability",
        "null_space_limit_scale",
    ),
    "modes": ("MODE_KEYS", "Mode"),
    "controller": ("ControllerParams", "LearnedTaskSpaceController", "StepResult"),
    "records": ("PoseRecord", "RecordThresholds", "pose_dissimilarity", "too_close"),
    "record_library": ("AddResult", "RecordLibrary"),
    "library_file": (
        "LIBRARY_FORMAT",
        "LIBRARY_VERSION",
        "library_from_dict",
        "library_to_dict",
        "load_library",
        "save_library",
    ),
    "collision": ("ArmCollisionModel", "Obstacle", "segment_sphere_distances"),
    "scenario": (
        "DEFAULT_SCENARIO_FILE",
        "Scenario",
        "ScenarioParams",
        "load_scenario",
        "scenario_from_dict",
        "target_error",
        "target_reached",
    ),
}
_MODULE_OF = {name: module for module, names in _HOMES.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    """``ltsc_control.core.<name>``: loaded from its home module on first use."""
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value  # next time without this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
