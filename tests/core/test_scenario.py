"""Scenario files, target checks, and the claims the shipped paper scenario is designed for."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController, Mode
from ltsc_control.core.errors import ScenarioError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.rotations import quaternion_to_rotation, rotation_to_quaternion
from ltsc_control.core.scenario import (
    Scenario,
    load_scenario,
    scenario_from_dict,
    target_error,
    target_reached,
)

PAPER = Path(__file__).resolve().parents[2] / "ltsc_control" / "scenarios" / "paper.yaml"
TS = 0.001  # s, the paper's cycle time
LAMBDA = 0.001  # damping of the pseudo-inverse, Eq. (2)
MAX_SPEED = 0.035  # m/s
MAX_ANGULAR_SPEED = 0.026  # rad/s


@pytest.fixture(scope="module")
def paper() -> Scenario:
    return load_scenario(PAPER)


@pytest.fixture(scope="module")
def kinematics() -> RobotKinematics:
    return RobotKinematics.from_variant("iiwa14_r820", endoscope_length=0.3)


@pytest.fixture(scope="module")
def collision(kinematics: RobotKinematics) -> ArmCollisionModel:
    return ArmCollisionModel.from_kinematics(kinematics)


def rotation_error(R: np.ndarray, R_target: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, base frame) taking R to R_target."""
    delta = R_target @ R.T
    angle = math.acos(max(-1.0, min(1.0, (np.trace(delta) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.zeros(3)
    axis = np.array(
        [delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0], delta[1, 0] - delta[0, 1]]
    )
    return angle * axis / (2.0 * math.sin(angle))


def saturate(vector: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector if norm <= limit else vector * (limit / norm)


def naive_run(
    kinematics: RobotKinematics, scenario: Scenario, *, strategy: str, ts: float
) -> np.ndarray:
    """Eq. (2) with an operator who pushes straight at the target (speed limits of the paper).

    strategy: "together" (translate and rotate at once), "translate_first", "rotate_first".
    """
    q = scenario.initial_configuration.copy()
    R_target = scenario.target_rotation
    for _ in range(int(60.0 / ts)):
        state = kinematics.compute(q)
        position_error = scenario.target_position - state.tip_position
        angle_error = rotation_error(state.tip_rotation, R_target)
        translated = np.linalg.norm(position_error) < 2e-4
        rotated = np.linalg.norm(angle_error) < math.radians(0.05)
        if translated and rotated:
            return q
        v = saturate(3.0 * position_error, MAX_SPEED)
        w = saturate(3.0 * angle_error, MAX_ANGULAR_SPEED)
        if strategy == "translate_first" and not translated:
            w = np.zeros(3)
        if strategy == "rotate_first" and not rotated:
            v = np.zeros(3)
        J = state.jacobian
        J_pinv = J.T @ np.linalg.inv(J @ J.T + LAMBDA**2 * np.eye(6))
        q = q + ts * (J_pinv @ np.concatenate([v, w]))
    raise AssertionError("the operator model did not reach the target")


# ------------------------------------------------------------------ the paper scenario


def test_paper_scenario_loads_with_its_design_numbers(paper: Scenario) -> None:
    assert paper.name == "paper"
    assert paper.robot_variant == "iiwa14_r820"
    assert paper.position_tolerance == 0.005
    assert paper.angle_tolerance_deg == 2.0
    assert len(paper.obstacles) == 2
    assert paper.reference_configuration is not None
    np.testing.assert_allclose(
        paper.initial_configuration, np.radians([0, 30, 0, -90, 0, 60, 0]), atol=1e-15
    )


def test_paper_target_is_a_modest_move_from_the_start(
    paper: Scenario, kinematics: RobotKinematics, collision: ArmCollisionModel
) -> None:
    start = kinematics.compute(paper.initial_configuration)
    distance, angle = target_error(start.tip_position, start.tip_rotation, paper)
    assert 0.2 <= distance <= 0.4
    assert math.radians(5.0) <= angle <= math.radians(20.0)
    assert distance / MAX_SPEED < 30.0  # s
    assert collision.clearance(paper.initial_configuration, paper.obstacles) > 0.04


def test_paper_reference_configuration_reaches_the_target_without_collision(
    paper: Scenario, kinematics: RobotKinematics, collision: ArmCollisionModel
) -> None:
    assert paper.reference_configuration is not None
    state = kinematics.compute(paper.reference_configuration)
    assert target_reached(state.tip_position, state.tip_rotation, paper)
    assert collision.clearance(paper.reference_configuration, paper.obstacles) > 0.08


@pytest.mark.parametrize(
    ("strategy", "ts"),
    [("together", TS), ("translate_first", 0.005), ("rotate_first", 0.005)],
)
def test_naive_control_ends_with_the_elbow_inside_an_obstacle(
    paper: Scenario,
    kinematics: RobotKinematics,
    collision: ArmCollisionModel,
    strategy: str,
    ts: float,
) -> None:
    q = naive_run(kinematics, paper, strategy=strategy, ts=ts)
    state = kinematics.compute(q)
    assert target_reached(state.tip_position, state.tip_rotation, paper)
    sphere = paper.obstacles[0]
    depth = sphere.radius - float(np.linalg.norm(state.elbow_position - sphere.center))
    assert depth > 0.025  # m: the elbow point itself is well inside the sphere
    assert collision.in_collision(q, paper.obstacles)
    assert {"iiwa_link_3", "iiwa_link_4"} <= set(collision.colliding_capsules(q, paper.obstacles))


def self_motion(
    kinematics: RobotKinematics,
    scenario: Scenario,
    q: np.ndarray,
    *,
    towards: np.ndarray,
    steps: int,
):
    """Walk the 1-D null space of J, 0.1 deg of joint motion a step, holding the tip pose.

    Starts in the direction of ``towards`` (a configuration) and keeps the sign of the
    null-space vector continuous; yields every configuration with its kinematic state.
    """
    previous = None
    for _ in range(steps):
        state = kinematics.compute(q)
        yield q, state
        null = np.linalg.svd(state.jacobian)[2][-1]
        if previous is None:
            null = null * np.sign(null @ (towards - q))
        elif null @ previous < 0.0:
            null = -null
        previous = null
        position_error = scenario.target_position - state.tip_position
        angle_error = rotation_error(state.tip_rotation, scenario.target_rotation)
        correction = np.linalg.pinv(state.jacobian) @ np.concatenate([position_error, angle_error])
        q = q + math.radians(0.1) * null + correction


def test_a_self_motion_at_the_target_reaches_a_collision_free_configuration(
    paper: Scenario, kinematics: RobotKinematics, collision: ArmCollisionModel
) -> None:
    assert paper.reference_configuration is not None
    q_naive = naive_run(kinematics, paper, strategy="together", ts=0.005)
    assert collision.in_collision(q_naive, paper.obstacles)
    walk = self_motion(kinematics, paper, q_naive, towards=paper.reference_configuration, steps=900)
    for q, state in walk:
        assert target_reached(state.tip_position, state.tip_rotation, paper)  # pose held
        assert np.all(q > kinematics.q_min) and np.all(q < kinematics.q_max)
        if not collision.in_collision(q, paper.obstacles):
            break
    else:
        raise AssertionError("90 deg of self-motion did not clear the obstacles")
    assert np.max(np.abs(q - q_naive)) < math.radians(50.0)


def test_the_opposite_self_motion_is_blocked_by_the_second_sphere(
    paper: Scenario, kinematics: RobotKinematics, collision: ArmCollisionModel
) -> None:
    assert paper.reference_configuration is not None
    q_naive = naive_run(kinematics, paper, strategy="together", ts=0.005)
    away = 2 * q_naive - paper.reference_configuration
    walk = self_motion(kinematics, paper, q_naive, towards=away, steps=800)
    assert all(collision.in_collision(q, paper.obstacles) for q, _ in walk)  # 80 deg of it


def test_learned_control_from_the_start_ends_collision_free_at_the_target(
    paper: Scenario, kinematics: RobotKinematics, collision: ArmCollisionModel
) -> None:
    """Task L: the reference configuration recorded at the target, the same operator pushes."""
    assert paper.reference_configuration is not None
    cycle = 0.005  # s
    params = ControllerParams.from_mapping({"cycle_time": cycle})
    reference = kinematics.compute(paper.reference_configuration)
    library = RecordLibrary()
    library.add(PoseRecord(reference.tip_position, reference.tip_rotation, reference.q))
    controller = LearnedTaskSpaceController(
        kinematics, params, paper.initial_configuration, mode=Mode.LEARNED
    )
    controller.set_records(library)
    force_gain = params.force_gain_mm_per_n_s / 1000.0  # m/(N s)
    torque_gain = math.radians(params.torque_gain_deg_per_n_m_s)  # rad/(N m s)
    arrived = None
    for k in range(round(60.0 / cycle)):
        state = controller.state
        # push as the naive operator does: towards the target, saturated at the speed limits
        v = saturate(3.0 * (paper.target_position - state.tip_position), MAX_SPEED)
        w = saturate(
            3.0 * rotation_error(state.tip_rotation, paper.target_rotation), MAX_ANGULAR_SPEED
        )
        controller.step(np.concatenate([v / force_gain, w / torque_gain]))
        if arrived is None and target_reached(state.tip_position, state.tip_rotation, paper):
            arrived = k * cycle
        if (
            arrived is not None
            and k % 10 == 0
            and not collision.in_collision(controller.q, paper.obstacles)
        ):
            break
    else:
        raise AssertionError("learned control did not clear the obstacles within 60 s")
    assert arrived is not None and arrived < 15.0  # s
    assert k * cycle < 45.0  # s: the study's ~30 s task
    state = controller.state
    assert target_reached(state.tip_position, state.tip_rotation, paper)


# ------------------------------------------------------------------ target checks


def simple_scenario(**target: object) -> Scenario:
    data = {
        "name": "t",
        "initial_configuration": [0.0] * 7,
        "target": {"position": [0.5, 0.0, 0.5], "orientation": [0.0, 0.0, 0.0, 1.0], **target},
    }
    return scenario_from_dict(data)


def rot_z(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("degrees", [0.0, 1e-6, 1.0, 45.0, 179.0, 180.0])
def test_target_error_angle(degrees: float) -> None:
    s = simple_scenario()
    pos_err, ang_err = target_error([0.5, 0.0, 0.5], rot_z(degrees), s)
    assert pos_err == 0.0
    assert ang_err == pytest.approx(math.radians(degrees), abs=1e-12)


def test_target_reached_at_the_tolerances() -> None:
    s = simple_scenario(position_tolerance=0.01, angle_tolerance_deg=3.0)
    R = quaternion_to_rotation(s.target_orientation)
    assert target_reached([0.509, 0.0, 0.5], R, s)
    assert not target_reached([0.511, 0.0, 0.5], R, s)
    assert target_reached([0.5, 0.0, 0.5], rot_z(2.9), s)
    assert not target_reached([0.5, 0.0, 0.5], rot_z(3.1), s)
    assert s.angle_tolerance == pytest.approx(math.radians(3.0))


def test_target_orientation_is_normalised() -> None:
    s = simple_scenario(orientation=[0.0, 0.0, 0.0, 3.0])
    np.testing.assert_allclose(s.target_orientation, [0.0, 0.0, 0.0, 1.0])


def test_round_trip_through_to_dict(paper: Scenario) -> None:
    again = scenario_from_dict(paper.to_dict(), source="copy")
    np.testing.assert_allclose(again.initial_configuration, paper.initial_configuration)
    np.testing.assert_allclose(again.target_position, paper.target_position)
    np.testing.assert_allclose(again.target_orientation, paper.target_orientation)
    assert again.obstacles == paper.obstacles
    assert again.reference_configuration is not None and paper.reference_configuration is not None
    np.testing.assert_allclose(again.reference_configuration, paper.reference_configuration)
    np.testing.assert_allclose(
        rotation_to_quaternion(again.target_rotation), paper.target_orientation, atol=1e-12
    )


# ------------------------------------------------------------------ file errors


def paper_data() -> dict:
    return yaml.safe_load(PAPER.read_text())


def with_change(path: tuple[str, ...], value: object) -> dict:
    data = paper_data()
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


BAD = {
    "unknown top-level key": (("colour",), "red", "colour: unknown field"),
    "future version": (("version",), 2, "version: 2 is newer"),
    "other format": (("format",), "ltsc-pose-library", "format: expected 'ltsc-scenario'"),
    "unknown variant": (("robot_variant",), "iiwa5", "robot_variant: unknown variant"),
    "missing initial": (("initial_configuration_deg",), KeyError, "initial_configuration: missing"),
    "six joints": (("initial_configuration_deg",), [0.0] * 6, "expected 7 numbers"),
    "beyond a joint limit": (
        ("initial_configuration_deg",),
        [0.0, 30.0, 0.0, -125.0, 0.0, 60.0, 0.0],
        "initial_configuration_deg[3]: iiwa_joint_4 = -125.00 deg is outside",
    ),
    "text in a configuration": (
        ("initial_configuration_deg",),
        [0.0, "x", 0.0, 0.0, 0.0, 0.0, 0.0],
        "initial_configuration_deg[1]: expected a number",
    ),
    "non-finite": (
        ("initial_configuration_deg",),
        [0.0, float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0],
        "initial_configuration_deg[1]: must be finite",
    ),
    "missing target": (("target",), KeyError, "target: expected a mapping"),
    "missing orientation": (("target", "orientation"), KeyError, "target.orientation: missing"),
    "zero quaternion": (("target", "orientation"), [0, 0, 0, 0], "target.orientation: zero"),
    "three-value quaternion": (("target", "orientation"), [0, 0, 1], "expected 4 numbers"),
    "target out of reach": (("target", "position"), [3.0, 0.0, 0.0], "out of reach"),
    "negative tolerance": (("target", "position_tolerance"), -0.01, "target.position_tolerance"),
    "huge angle tolerance": (("target", "angle_tolerance_deg"), 90.0, "angle_tolerance_deg"),
    "unknown target key": (("target", "size"), 1.0, "target.size: unknown field"),
    "obstacle without radius": (
        ("obstacles",),
        [{"center": [0, 0, 1]}],
        "obstacles[0]: obstacle: needs both",
    ),
    "negative radius": (
        ("obstacles",),
        [{"center": [0, 0, 1], "radius": -0.1}],
        "obstacles[0]: obstacle radius",
    ),
    "obstacles not a list": (("obstacles",), {"center": [0, 0, 1]}, "obstacles: expected a list"),
    "reference misses the target": (
        ("reference_configuration_deg",),
        [0.0, 30.0, 0.0, -90.0, 0.0, 60.0, 0.0],
        "reference_configuration: does not reach the target",
    ),
    "reference collides": (
        ("obstacles",),
        [{"center": [0.358, -0.036, 0.577], "radius": 0.05}],
        "reference_configuration: collides",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenarios_raise_naming_the_field(tmp_path: Path, case: str) -> None:
    path_in_doc, value, message = BAD[case]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(with_change(path_in_doc, value)))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert message in str(info.value)
    assert str(path) in str(info.value)


def test_rad_and_deg_together_is_an_error(tmp_path: Path) -> None:
    data = paper_data()
    data["initial_configuration"] = [0.0] * 7
    path = tmp_path / "both.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match="either initial_configuration"):
        load_scenario(path)


def test_unreadable_and_non_yaml_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("target: {position: [0, 0")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(broken)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        load_scenario(listing)


def test_configuration_in_radians_and_defaults(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "initial_configuration": [0.1, 0.2, 0.3, -1.0, 0.0, 0.5, 0.0],
                "target": {"position": [0.5, 0.0, 0.4], "orientation": [1, 0, 0, 0]},
            }
        )
    )
    s = load_scenario(path)
    assert s.name == "mine" and s.description == "" and s.obstacles == ()
    assert s.robot_variant == "iiwa14_r820" and s.reference_configuration is None
    np.testing.assert_allclose(s.initial_configuration, [0.1, 0.2, 0.3, -1.0, 0.0, 0.5, 0.0])
    assert s.position_tolerance == 0.005 and s.angle_tolerance_deg == 2.0
    with pytest.raises(ValueError, match="read-only"):
        s.initial_configuration[0] = 1.0
