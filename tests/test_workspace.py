"""Issue 2: the workspace, its interfaces and the robot model, from a fresh setup."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from ltsc_control.core import robot_model
from ltsc_control.core.errors import ModelError

PUBLISHED_LIMITS_DEG = (170, 120, 170, 120, 170, 120, 175)
PUBLISHED_VELOCITY_DEG_S = {
    "iiwa14_r820": (85, 85, 100, 75, 130, 135, 135),
    "iiwa7_r800": (98, 98, 100, 130, 140, 180, 180),
}
PUBLISHED_OFFSETS = {
    "iiwa14_r820": (0.360, 0.420, 0.400, 0.126),
    "iiwa7_r800": (0.340, 0.400, 0.400, 0.126),
}


def test_interfaces_import_with_their_contract() -> None:
    from ltsc_msgs.msg import ControllerStatus, RecordedPose, RecordedPoseArray
    from ltsc_msgs.srv import PosesFile, PressButton, RecordPose, SetMode

    assert (SetMode.Request.NULL_SPACE, SetMode.Request.NAIVE, SetMode.Request.LEARNED) == (0, 1, 2)
    assert (PressButton.Request.RED, PressButton.Request.GREEN) == (0, 1)
    response = RecordPose.Response()
    for field in ("success", "index", "overwritten", "count", "message"):
        assert hasattr(response, field)
    status = ControllerStatus()
    for field in (
        "mode",
        "joint_limit",
        "workspace_limit",
        "null_space_limit",
        "recorded_count",
        "target_reached",
        "in_collision",
        "input_stale",
        "loop_rate_hz",
        "period_p99_ms",
        "overruns",
    ):
        assert hasattr(status, field)
    assert (status.NULL_SPACE, status.NAIVE, status.LEARNED) == (0, 1, 2)
    record = RecordedPose(joint_names=["a"], joint_positions=[0.5])
    assert RecordedPoseArray(records=[record]).records[0].joint_positions[0] == 0.5
    assert hasattr(PosesFile.Request(), "path")


@pytest.mark.parametrize("variant", sorted(robot_model.VARIANTS))
def test_urdf_loads_in_pinocchio_with_published_data(variant: str) -> None:
    model = pin.buildModelFromXML(robot_model.build_urdf(variant))
    assert model.nq == 7
    assert tuple(model.names)[1:] == robot_model.JOINT_NAMES
    np.testing.assert_allclose(np.degrees(model.upperPositionLimit), PUBLISHED_LIMITS_DEG)
    np.testing.assert_allclose(
        np.degrees(model.lowerPositionLimit), [-x for x in PUBLISHED_LIMITS_DEG]
    )
    np.testing.assert_allclose(np.degrees(model.velocityLimit), PUBLISHED_VELOCITY_DEG_S[variant])
    assert robot_model.VARIANTS[variant].datasheet_offsets == pytest.approx(
        PUBLISHED_OFFSETS[variant]
    )


@pytest.mark.parametrize("variant", sorted(robot_model.VARIANTS))
def test_zero_configuration_puts_flange_and_tip_on_the_published_height(variant: str) -> None:
    model = pin.buildModelFromXML(robot_model.build_urdf(variant, endoscope_length=0.3))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(7))
    flange = data.oMf[model.getFrameId(robot_model.FLANGE_FRAME)]
    tip = data.oMf[model.getFrameId(robot_model.TIP_FRAME)]
    height = sum(PUBLISHED_OFFSETS[variant])  # 0.36 + 0.42 + 0.40 + 0.126 for the iiwa 14
    np.testing.assert_allclose(flange.translation, [0.0, 0.0, height], atol=1e-12)
    np.testing.assert_allclose(tip.translation, [0.0, 0.0, height + 0.3], atol=1e-12)
    np.testing.assert_allclose(tip.rotation, np.eye(3), atol=1e-12)


def test_joint_axes_follow_the_iiwa_convention() -> None:
    """A2 about +y tilts the upper arm towards +x; A4 about -y tilts back towards -x."""
    model = pin.buildModelFromXML(robot_model.build_urdf())
    data = model.createData()
    for joint, sign in ((2, 1.0), (4, -1.0)):
        q = np.zeros(7)
        q[joint - 1] = math.radians(30)
        pin.framesForwardKinematics(model, data, q)
        tip_x = data.oMf[model.getFrameId(robot_model.TIP_FRAME)].translation[0]
        assert sign * tip_x > 0.1


@pytest.mark.parametrize("variant", sorted(robot_model.VARIANTS))
def test_committed_urdf_files_match_the_generator(variant: str) -> None:
    path = robot_model.default_urdf_path(variant)
    assert path.read_text(encoding="utf-8") == robot_model.build_urdf(variant), (
        f"{path} is stale: regenerate with "
        f"python -m ltsc_control.core.robot_model --variant {variant} -o {path}"
    )


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"variant": "iiwa42"}, "robot_variant"), ({"endoscope_length": -0.1}, "endoscope_length")],
)
def test_bad_model_parameters_are_named(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ModelError, match=name):
        robot_model.build_urdf(**kwargs)  # type: ignore[arg-type]
