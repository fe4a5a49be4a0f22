"""The controller: parameters, modes, the three laws end to end, limits and robustness."""

from __future__ import annotations

import math
import re
from pathlib import Path

import law_reference as ref
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ltsc_control.core import laws
from ltsc_control.core.controller import (
    ControllerParams,
    LearnedTaskSpaceController,
    Mode,
    StepResult,
)
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.limits import LimitParams
from ltsc_control.core.params import describe, to_mapping
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.scenario import load_scenario
from ltsc_control.core.twist import TwistParams
from ltsc_control.resources import resource_path

ROOT = Path(__file__).resolve().parents[2]
Q0 = np.radians([10.0, 40.0, 0.0, -70.0, 10.0, 50.0, 0.0])
C_P = 1.4e-3  # m/(N·s)
C_O = math.radians(1.0)  # rad/(N·m·s)


@pytest.fixture(scope="module")
def kin() -> RobotKinematics:
    return RobotKinematics.from_variant("iiwa14_r820")


def make(
    kin: RobotKinematics, q: np.ndarray = Q0, mode: Mode = Mode.NAIVE, **values: object
) -> LearnedTaskSpaceController:
    return LearnedTaskSpaceController(kin, ControllerParams.from_mapping(values), q, mode=mode)


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    return float(np.linalg.norm(pin.log3(R_a.T @ R_b)))


def reference_naive_step(kin: RobotKinematics, q: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """Eq. (2) written out independently: gains, saturation, explicit damped inverse."""
    v = C_P * wrench[:3]
    w = C_O * wrench[3:]
    v *= min(1.0, 0.035 / np.linalg.norm(v)) if np.any(v) else 1.0
    w *= min(1.0, 0.026 / np.linalg.norm(w)) if np.any(w) else 1.0
    J = kin.compute(q).jacobian
    J_pinv = J.T @ np.linalg.inv(J @ J.T + 0.001**2 * np.eye(6))
    return q + 0.001 * J_pinv @ np.concatenate((v, w))


def null_space_record(kin: RobotKinematics, seconds: float) -> tuple[np.ndarray, PoseRecord]:
    """A record with the start pose but another arm shape: push the elbow in null space."""
    controller = make(kin, mode=Mode.NULL_SPACE)
    for _ in range(int(seconds / 0.001)):
        controller.step([0.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    record = controller.make_record(stamp_ns=123)
    return record.q.copy(), record


# ----------------------------------------------------------------------------- parameters


def test_defaults_are_the_method_numbers() -> None:
    params = ControllerParams()
    assert params.cycle_time == 0.001
    assert params.damping == 0.001
    assert params.learned_w1 == 0.07
    assert params.learned_w2 == 0.06
    assert params.qdot_max_deg_s == 30.0
    assert params.qdot_max == pytest.approx(math.radians(30.0))
    assert params.force_gain_mm_per_n_s == 1.4
    assert params.torque_gain_deg_per_n_m_s == 1.0
    assert params.max_linear_speed == 0.035
    assert params.max_angular_speed == 0.026
    assert params.robot_variant == "iiwa14_r820"
    assert params.endoscope_length == 0.3
    assert params.joint_limit_margin_deg == 2.0


def test_parameters_are_flat_and_documented() -> None:
    infos = describe(ControllerParams)
    names = [info.name for info in infos]
    assert len(names) == len(set(names))
    # Every TwistParams and LimitParams field is a ControllerParams field (declared once).
    assert {i.name for i in describe(TwistParams)} <= set(names)
    assert {i.name for i in describe(LimitParams)} <= set(names)
    for info in infos:
        assert info.description, info.name
        assert isinstance(info.default, (bool, int, float, str, tuple)), info.name
        if isinstance(info.default, float) and info.name not in ("velocity_limit_fraction",):
            assert info.unit, info.name
    params = ControllerParams.from_mapping({"learned_w1": 0.1, "handle_rotation_rpy": [0, 0, 1]})
    assert ControllerParams.from_mapping(to_mapping(params)) == params
    assert params.twist_params() == TwistParams(handle_rotation_rpy=(0.0, 0.0, 1.0))
    assert params.limit_params() == LimitParams()


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("cycle_time", 0.0),
        ("cycle_time", -0.001),
        ("damping", 0.0),
        ("damping", math.nan),
        ("learned_w1", -0.07),
        ("learned_w2", 0.0),
        ("qdot_max_deg_s", 0.0),
        ("qdot_max_deg_s", "30"),
        ("null_space_gain", -1.0),
        ("null_space_position_gain", 1000.0),
        ("null_space_orientation_gain", -2.0),
        ("force_gain_mm_per_n_s", math.inf),
        ("robot_variant", "iiwa99"),
        ("endoscope_length", 0.0),
        ("joint_limit_margin_deg", 90.0),
        ("workspace_box_min", [0.0, 0.0, 0.0, 0.0]),
        ("workspace_box_enabled", "yes"),
    ],
)
def test_bad_values_raise_parameter_error_naming_the_parameter(name: str, value: object) -> None:
    with pytest.raises(ParameterError, match=rf"^{name}"):
        ControllerParams.from_mapping({name: value})
    with pytest.raises(ParameterError, match=rf"^{name}"):
        ControllerParams(**{name: value})  # type: ignore[arg-type]


def test_cross_field_checks_name_the_parameter() -> None:
    with pytest.raises(ParameterError, match=r"^workspace_box_max"):
        ControllerParams.from_mapping({"workspace_box_max": [1.0, 1.0, 0.0]})
    with pytest.raises(ParameterError, match=r"^null_space_orientation_gain"):
        ControllerParams.from_mapping({"cycle_time": 0.1, "null_space_orientation_gain": 20.0})
    with pytest.raises(ParameterError, match=r"^controller.nope: unknown parameter"):
        ControllerParams.from_mapping({"nope": 1}, prefix="controller.")


def test_mode_numbers_match_the_messages() -> None:
    for path in ("ltsc_msgs/msg/ControllerStatus.msg", "ltsc_msgs/srv/SetMode.srv"):
        text = (ROOT / path).read_text(encoding="utf-8")
        constants = dict(re.findall(r"^uint8 (\w+)=(\d+)", text, flags=re.MULTILINE))
        assert {name: int(v) for name, v in constants.items()} == {m.name: m.value for m in Mode}


# ----------------------------------------------------------------------------- construction


def test_initial_configuration_is_validated(kin: RobotKinematics) -> None:
    with pytest.raises(NonFiniteInputError):
        make(kin, q=np.array([0, 0, math.nan, 0, 0, 0, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        make(kin, q=np.zeros(6))
    beyond = Q0.copy()
    beyond[3] = kin.q_max[3] + 0.01
    with pytest.raises(ParameterError, match="q_initial: joint iiwa_joint_4"):
        make(kin, q=beyond)
    controller = make(kin)
    with pytest.raises(ParameterError, match=r"^q: joint iiwa_joint_4"):
        controller.set_configuration(beyond)
    np.testing.assert_array_equal(controller.q, Q0)  # unchanged after the failure


def test_from_params_builds_the_variant() -> None:
    params = ControllerParams(robot_variant="iiwa7_r800", endoscope_length=0.25)
    controller = LearnedTaskSpaceController.from_params(params, np.zeros(7))
    np.testing.assert_allclose(controller.state.tip_position, [0, 0, 1.266 + 0.25], atol=1e-12)


# ----------------------------------------------------------------------------- modes


def test_red_button_toggles_between_null_space_and_the_last_task_mode(
    kin: RobotKinematics,
) -> None:
    controller = make(kin)
    assert (controller.mode, controller.task_mode) == (Mode.NAIVE, Mode.NAIVE)
    assert controller.toggle_space() is Mode.NULL_SPACE
    assert controller.task_mode is Mode.NAIVE
    assert controller.toggle_space() is Mode.NAIVE
    controller.set_mode(Mode.LEARNED)
    assert controller.toggle_space() is Mode.NULL_SPACE
    assert controller.toggle_space() is Mode.LEARNED
    controller.set_mode(2)  # message numbers are accepted
    assert controller.mode is Mode.LEARNED
    with pytest.raises(ParameterError, match=r"^mode"):
        controller.set_mode(7)
    start = make(kin, mode=Mode.NULL_SPACE)
    assert start.task_mode is Mode.NAIVE
    assert start.toggle_space() is Mode.NAIVE


def test_entering_null_space_captures_the_pose_to_hold(kin: RobotKinematics) -> None:
    controller = make(kin)
    for _ in range(200):
        controller.step([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    entered = controller.state
    controller.toggle_space()
    np.testing.assert_array_equal(controller.hold_pose[0], entered.tip_position)
    np.testing.assert_array_equal(controller.hold_pose[1], entered.tip_rotation)
    controller.set_mode(Mode.NULL_SPACE)  # already there: the held pose is kept
    np.testing.assert_array_equal(controller.hold_pose[0], entered.tip_position)
    moved = Q0 + 0.05
    controller.set_configuration(moved)  # a new configuration in null space: new hold
    np.testing.assert_allclose(controller.hold_pose[0], kin.compute(moved).tip_position)
    # In null space the wrench does not move the tip: the pose-hold keeps it.
    for _ in range(500):
        controller.step([10.0, 0.0, 0.0, 0.0, 0.0, 0.5])
    assert np.linalg.norm(controller.state.tip_position - kin.compute(moved).tip_position) < 1e-6


# ----------------------------------------------------------------------------- laws end to end


def test_naive_step_matches_an_independent_eq2(kin: RobotKinematics) -> None:
    params = {"workspace_box_enabled": False}
    rng = np.random.default_rng(1)
    band = (kin.q_max - kin.q_min) / 2 - math.radians(10)
    for _ in range(200):
        q = rng.uniform(-band, band)
        wrench = rng.normal(size=6) * np.array([10, 10, 10, 1, 1, 1])
        controller = make(kin, q=q, **params)
        result = controller.step(wrench)
        expected = reference_naive_step(kin, q, wrench)
        if result.joint_limit:  # near a singularity the velocity limit acts: not Eq. (2)
            continue
        np.testing.assert_allclose(result.q_cmd, expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(result.qdot, (expected - q) / 0.001, rtol=1e-6, atol=1e-8)
        np.testing.assert_array_equal(controller.q, result.q_cmd)  # ideal tracking
        assert result.mode is Mode.NAIVE
        assert not (result.workspace_limit or result.null_space_limit or result.input_rejected)


def test_learned_without_records_equals_naive(kin: RobotKinematics) -> None:
    naive, learned = make(kin), make(kin, mode=Mode.LEARNED)
    learned.set_records(RecordLibrary())  # empty
    wrench = np.array([3.0, -2.0, 1.0, 0.1, 0.2, 0.0])
    for _ in range(100):
        a, b = naive.step(wrench), learned.step(wrench)
        np.testing.assert_array_equal(a.q_cmd, b.q_cmd)
        assert b.record_index is None


@pytest.mark.parametrize(
    ("null_space_damping", "relative_bound"),
    [(1e-6, 1e-6), (0.001, 1e-3)],  # default projector; the literal N = I − J⁺J with λ = 0.001
)
def test_learned_step_keeps_the_primary_task(
    kin: RobotKinematics, null_space_damping: float, relative_bound: float
) -> None:
    """J q̇ of a learned step equals J q̇ of the naive step: the learned term is −N∇f and
    J N has the singular values λ_N²σ/(σ²+λ_N²), which bound its tip motion per unit of ∇f.

    With the default λ_N = 1e-6 the tip velocity differs from the naive law's by less than
    1e-6 of the commanded twist; with λ_N = λ = 0.001 (method.md's literal N) by up to 1e-3.
    """
    q_rec, record = null_space_record(kin, seconds=2.0)
    library = RecordLibrary()
    library.add(record)
    objective = {"q_range": kin.q_range, "w1": 0.07, "w2": 0.06, "qdot_max": math.radians(30)}
    rng = np.random.default_rng(2)
    significant = 0
    for _ in range(50):
        q = Q0 + rng.normal(size=7) * 0.2
        wrench = rng.normal(size=6) * np.array([5, 5, 5, 0.5, 0.5, 0.5])
        naive = make(kin, q=q).step(wrench)
        learned_controller = make(
            kin, q=q, mode=Mode.LEARNED, null_space_damping=null_space_damping
        )
        learned_controller.set_records(library)
        learned = learned_controller.step(wrench)
        assert learned.record_index == 0
        assert not (naive.joint_limit or learned.joint_limit or learned.null_space_limit)
        state = kin.compute(q)
        term = learned.qdot - naive.qdot
        significant += np.linalg.norm(term) > 1e-4  # rad/s: the learned term is really there
        gradient = ref.learned_descent(q, state.tip_position, q_rec, record.position, **objective)
        sigma = np.linalg.svd(state.jacobian, compute_uv=False)
        lam2 = null_space_damping**2
        leak = np.max(lam2 * sigma / (sigma**2 + lam2))
        tip_motion = np.linalg.norm(state.jacobian @ term)
        assert tip_motion <= leak * np.linalg.norm(gradient) * (1 + 1e-6) + 1e-14
        assert tip_motion <= relative_bound * np.linalg.norm(naive.twist)
    assert significant > 25


def test_the_controller_runs_the_laws_of_core_laws(
    kin: RobotKinematics, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A change to a law in ``core/laws.py`` changes the robot: with LearnedLaw.descent
    giving z = 0 the learned step is the naive one, with NullSpaceLaw.reshaping giving
    z = 0 the null-space step only holds the pose."""
    _, record = null_space_record(kin, seconds=1.0)
    library = RecordLibrary()
    library.add(record)
    wrench = np.array([4.0, -2.0, 1.0, 0.1, 0.0, 0.2])
    learned = make(kin, mode=Mode.LEARNED)
    learned.set_records(library)
    before = learned.step(wrench)
    naive = make(kin).step(wrench)
    assert np.linalg.norm(before.qdot - naive.qdot) > 1e-4  # the learned term acts
    monkeypatch.setattr(laws.LearnedLaw, "descent", lambda self, q, *_: np.zeros(q.size))
    learned.set_configuration(Q0)
    np.testing.assert_allclose(learned.step(wrench).qdot, naive.qdot, rtol=1e-12, atol=1e-15)
    null_space = make(kin, mode=Mode.NULL_SPACE)
    assert np.linalg.norm(null_space.step(wrench).qdot) > 1e-3  # the arm reshapes
    monkeypatch.setattr(laws.NullSpaceLaw, "reshaping", lambda self, state, _: np.zeros(7))
    null_space.set_configuration(Q0)  # the held pose is this one: nothing left to do
    assert np.linalg.norm(null_space.step(wrench).qdot) < 1e-9


def test_controller_steps_equal_the_law_functions(kin: RobotKinematics) -> None:
    """The controller's compiled step computes the laws as written out in plain numpy
    (``law_reference``: explicit inverse and N), away from every limit."""
    q_rec, record = null_space_record(kin, seconds=1.0)
    library = RecordLibrary()
    library.add(record)
    rng = np.random.default_rng(3)
    common = {"damping": 0.001, "null_space_damping": 1e-6, "qdot_max": math.radians(30)}
    for _ in range(20):
        q = Q0 + rng.normal(size=7) * 0.1
        wrench = rng.normal(size=6) * np.array([5, 5, 5, 0.5, 0.5, 0.5])
        state = kin.compute(q)
        learned = make(kin, q=q, mode=Mode.LEARNED)
        learned.set_records(library)
        result = learned.step(wrench)
        expected = ref.learned_joint_velocity(
            q,
            state.tip_position,
            state.jacobian,
            result.twist,
            record_q=q_rec,
            record_position=record.position,
            q_range=kin.q_range,
            w1=0.07,
            w2=0.06,
            **common,
        )
        np.testing.assert_allclose(result.qdot, expected, rtol=1e-12, atol=1e-15)
        null_space = make(kin, q=q, mode=Mode.NULL_SPACE)
        for _ in range(50):  # reshape a little: the tip drifts by a hair, the feedback acts
            null_space.step(wrench)
        state = null_space.state
        hold_position, hold_rotation = null_space.hold_pose
        result = null_space.step(wrench)
        expected = ref.null_space_joint_velocity(
            wrench[:3],
            state.tip_position,
            state.tip_rotation,
            J=state.jacobian,
            elbow_jacobian=state.elbow_jacobian,
            hold_position=hold_position,
            hold_rotation=hold_rotation,
            gain=0.05,
            position_gain=2.0,
            orientation_gain=2.0,
            max_linear_speed=0.035,
            max_angular_speed=0.026,
            **common,
        )
        np.testing.assert_allclose(result.qdot, expected, rtol=1e-12, atol=1e-15)
        assert 0.0 < np.linalg.norm(result.twist) < 1e-6


def _reshaped_return(
    kin: RobotKinematics, q_record: np.ndarray, gradient: str, horizon: float
) -> tuple[float | None, float, float, float, bool]:
    """Record at ``q_record``, reshape the arm along its self-motion (20 N along −x on the elbow for
    3 s in NULL_SPACE), then hold zero force in LEARNED at Ts = 1 ms.

    Returns (90 % return time s or None within ``horizon``, worst tip drift m, worst angle
    drift rad, peak joint speed rad/s, objective decreased monotonically)."""
    recorder = make(kin, q=q_record, mode=Mode.LEARNED)
    record = recorder.make_record(stamp_ns=1)
    library = RecordLibrary()
    library.add(record)
    shaper = make(kin, q=q_record, mode=Mode.NULL_SPACE)
    for _ in range(3000):
        shaper.step([-20.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    q_start = shaper.q
    error_start = np.linalg.norm(q_start - q_record)
    assert math.degrees(error_start) > 10.0  # a clearly different arm shape
    controller = make(kin, q=q_start, mode=Mode.LEARNED, learned_gradient=gradient)
    controller.set_records(library)
    objective = {"q_range": kin.q_range, "w1": 0.07, "w2": 0.06, "qdot_max": math.radians(30)}
    f_previous = math.inf
    monotonic = True
    worst_position = worst_angle = peak = 0.0
    for i in range(round(horizon / 0.001)):
        result = controller.step(np.zeros(6))
        assert result.record_index == 0
        state = controller.state
        worst_position = max(worst_position, np.linalg.norm(state.tip_position - record.position))
        worst_angle = max(worst_angle, rotation_angle(state.tip_rotation, record.rotation))
        peak = max(peak, float(np.max(np.abs(result.qdot))))
        if i % 500 == 0:
            f = ref.learned_objective(
                state.q, state.tip_position, record.q, record.position, **objective
            )
            monotonic &= f < f_previous
            f_previous = f
        if np.linalg.norm(state.q - record.q) <= 0.1 * error_start:
            return (i + 1) * 0.001, worst_position, worst_angle, peak, monotonic
    return None, worst_position, worst_angle, peak, monotonic


@pytest.mark.parametrize(
    ("gradient", "low", "high"),
    [("normalised", 8.0, 13.0), ("joint", 40.0, 70.0)],
)
def test_learned_mode_returns_to_the_record_with_the_tip_held(
    kin: RobotKinematics, gradient: str, low: float, high: float
) -> None:
    """Zero force in LEARNED: the arm moves along its self-motion back to the recorded shape.

    At the paper scenario's reference configuration, Ts = 1 ms, after 16° of null-space
    reshaping: measured 90 % return in 10.0 s with the normalised gradient (peak 2.3 °/s,
    tip drift 0.0012 mm / 0.0002°) and 51.6 s with the literal ∇_q f (method.md: ≈ 10–11 s
    against 50–67 s). The tip is
    checked every cycle; the learned law has no drift correction of its own.
    """
    scenario = load_scenario(resource_path("ltsc_control", "scenarios/paper.yaml"))
    assert scenario.reference_configuration is not None
    t90, position, angle, peak, monotonic = _reshaped_return(
        kin, scenario.reference_configuration, gradient, horizon=high
    )
    assert t90 is not None and low <= t90 <= high, t90
    assert monotonic  # Eq. (5) decreases along the way
    assert position < 0.5e-3
    assert math.degrees(angle) < 0.05
    assert peak <= math.radians(30.0) + 1e-12


def test_null_space_pushing_for_60_s_moves_the_elbow_and_holds_the_tip(
    kin: RobotKinematics,
) -> None:
    """60 s at 1 kHz (60 000 steps) of a 10 N sideways push in NULL_SPACE mode."""
    controller = make(kin, mode=Mode.NULL_SPACE)
    start = controller.state
    worst_position = worst_angle = 0.0
    wrench = np.array([0.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    for i in range(60000):
        result = controller.step(wrench)
        if i % 10 == 0:
            state = controller.state
            worst_position = max(
                worst_position, np.linalg.norm(state.tip_position - start.tip_position)
            )
            worst_angle = max(worst_angle, rotation_angle(state.tip_rotation, start.tip_rotation))
    assert result.mode is Mode.NULL_SPACE
    assert np.linalg.norm(result.twist) < 1e-3  # only the small pose-hold feedback
    elbow_motion = np.linalg.norm(controller.state.elbow_position - start.elbow_position)
    assert elbow_motion > 0.1  # m: measurably reshaped
    assert worst_position < 0.5e-3
    assert math.degrees(worst_angle) < 0.05
    # The pose-hold feedback does the holding: measured 0.0002 mm / 0.00002°, while the
    # open-loop law (feedback removed) drifts 0.019 mm / 0.0015° over the same push.
    assert worst_position < 0.005e-3
    assert math.degrees(worst_angle) < 0.0005


def test_null_space_reshaping_stops_at_a_joint_limit_and_keeps_the_pose(
    kin: RobotKinematics,
) -> None:
    q = np.radians([10.0, 40.0, 166.0, -70.0, 10.0, 50.0, 0.0])  # A3 2° from its band
    controller = make(kin, q=q, mode=Mode.NULL_SPACE)
    start = controller.state
    limited = 0
    for _ in range(8000):
        result = controller.step([0.0, 10.0, 0.0, 0.0, 0.0, 0.0])
        limited += result.null_space_limit
        assert controller.q[2] <= controller.joint_limits.upper[2]
    assert limited > 1000
    assert controller.q[2] == pytest.approx(controller.joint_limits.upper[2], abs=1e-6)
    assert np.linalg.norm(controller.state.tip_position - start.tip_position) < 1e-6
    assert rotation_angle(controller.state.tip_rotation, start.tip_rotation) < 1e-6
    # Pushing the other way reshapes again.
    result = controller.step([0.0, -10.0, 0.0, 0.0, 0.0, 0.0])
    assert not result.null_space_limit
    assert controller.q[2] < controller.joint_limits.upper[2] - 1e-6


# ----------------------------------------------------------------------------- limits


def test_workspace_wall_stops_the_tip_and_lets_it_slide(kin: RobotKinematics) -> None:
    tip = kin.compute(Q0).tip_position
    wall = float(tip[2]) + 0.002
    controller = make(kin, workspace_box_max=[1.0, 1.0, wall])
    flagged = 0
    for _ in range(3000):
        result = controller.step([10.0, 0.0, 20.0, 0.0, 0.0, 0.0])
        flagged += result.workspace_limit
        assert controller.state.tip_position[2] <= wall + 1e-6
        assert result.twist[2] <= (wall - 0.0) / 0.001  # never commanded through the wall
    assert flagged > 2000
    assert controller.state.tip_position[2] == pytest.approx(wall, abs=1e-6)
    assert controller.state.tip_position[0] > tip[0] + 0.02  # slid along the wall


@pytest.mark.parametrize("velocity_mode", ["uniform", "per_joint"])
def test_velocity_limit(kin: RobotKinematics, velocity_mode: str) -> None:
    """With 1 % of the URDF velocities every push is limited: uniform keeps the direction."""
    slow = make(kin, velocity_limit_fraction=0.01, velocity_limit_mode=velocity_mode)
    free = make(kin)
    wrench = np.array([10.0, -5.0, 8.0, 0.3, 0.0, -0.2])
    limited, unlimited = slow.step(wrench), free.step(wrench)
    assert limited.velocity_limit and limited.joint_limit
    assert not unlimited.velocity_limit
    velocity = slow.joint_limits.velocity
    assert np.all(np.abs(limited.qdot) <= velocity * (1 + 1e-12))
    if velocity_mode == "uniform":
        ratio = np.max(np.abs(unlimited.qdot) / velocity)
        np.testing.assert_allclose(limited.qdot, unlimited.qdot / ratio, rtol=1e-12)
    else:
        np.testing.assert_allclose(
            limited.qdot, np.clip(unlimited.qdot, -velocity, velocity), rtol=1e-12
        )


def test_joint_limits_hold_under_a_long_push(kin: RobotKinematics) -> None:
    q = np.radians([10.0, 110.0, 0.0, -70.0, 10.0, 50.0, 0.0])  # A2 8° from its band
    controller = make(kin, q=q, workspace_box_enabled=False)
    band = controller.joint_limits
    flagged = 0
    for _ in range(6000):
        result = controller.step([0.0, 0.0, -20.0, 0.0, 0.0, 0.0])
        flagged += result.joint_limit
        assert np.all(result.q_cmd >= band.lower) and np.all(result.q_cmd <= band.upper)
    assert flagged > 1000


def test_singularities_are_passed_damped(kin: RobotKinematics) -> None:
    """At the stretched-arm singularity J⁺ stays bounded (≤ 1/(2λ)); nothing blows up."""
    controller = make(kin, q=np.zeros(7), workspace_box_enabled=False)
    result = controller.step([0.0, 0.0, 20.0, 0.0, 0.0, 0.0])  # up: not reachable at all
    np.testing.assert_allclose(result.qdot, 0.0, atol=1e-12)
    near = np.zeros(7)
    near[3] = 1e-5  # rad: elbow almost straight
    for wrench in ([0.0, 0.0, -20.0, 0.0, 0.0, 0.0], [0.0, 0.0, 20.0, 0.0, 0.0, 0.0]):
        controller = make(kin, q=near, workspace_box_enabled=False)
        result = controller.step(wrench)
        bound = np.linalg.norm(result.twist) / (2 * 0.001)
        assert np.linalg.norm(result.qdot) <= bound
        assert np.all(np.abs(result.qdot) <= controller.joint_limits.velocity * (1 + 1e-12))
    # Pushing down from straight bends the arm and leaves the singularity.
    for _ in range(2000):
        controller.step([0.0, 0.0, -20.0, 0.0, 0.0, 0.0])
    J = controller.state.jacobian
    assert np.linalg.svd(J, compute_uv=False)[-1] > 1e-3


# ----------------------------------------------------------------------------- robustness


@pytest.mark.parametrize(
    "wrench",
    [
        [math.nan, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, math.inf],
        [-math.inf] * 6,
        [1.0] * 5,
        [[1.0] * 6],
        None,
        "wrench",
        [1.0, "a", 0, 0, 0, 0],
        object(),
    ],
)
@pytest.mark.parametrize("mode", list(Mode))
def test_bad_wrench_is_replaced_by_zero(kin: RobotKinematics, wrench: object, mode: Mode) -> None:
    reference = make(kin, mode=mode)
    controller = make(kin, mode=mode)
    expected = reference.step(np.zeros(6))
    result = controller.step(wrench)
    assert result.input_rejected
    np.testing.assert_array_equal(result.q_cmd, expected.q_cmd)
    np.testing.assert_array_equal(result.twist, expected.twist)
    assert not controller.step(np.zeros(6)).input_rejected


def test_results_are_owned_by_the_caller(kin: RobotKinematics) -> None:
    controller = make(kin)
    result = controller.step([1.0, 0, 0, 0, 0, 0])
    assert isinstance(result, StepResult)
    with pytest.raises(AttributeError):
        result.joint_limit = True  # type: ignore[misc]
    result.q_cmd[:] = 0.0
    result.qdot[:] = 0.0
    assert np.linalg.norm(controller.q) > 0.5


def test_records_are_a_snapshot_and_make_record_is_the_current_pair(
    kin: RobotKinematics,
) -> None:
    controller = make(kin, mode=Mode.LEARNED)
    record = controller.make_record(stamp_ns=42)
    assert record.stamp_ns == 42
    np.testing.assert_array_equal(record.q, controller.q)
    np.testing.assert_array_equal(record.position, controller.state.tip_position)
    np.testing.assert_array_equal(record.rotation, controller.state.tip_rotation)
    library = RecordLibrary()
    library.add(PoseRecord(record.position, record.rotation, Q0 + 0.1, 1))
    controller.set_records(library)
    library.clear()  # the controller keeps its snapshot
    assert controller.record_count == 1
    assert controller.step(np.zeros(6)).record_index == 0
    controller.set_records(None)
    assert controller.record_count == 0
    assert controller.step(np.zeros(6)).record_index is None
    with pytest.raises(ParameterError, match="records"):
        controller.set_records(_library_with_joints(tuple(f"j{i}" for i in range(7))))


def _library_with_joints(names: tuple[str, ...]) -> RecordLibrary:
    library = RecordLibrary(joint_names=names)
    library.add(PoseRecord(np.zeros(3), np.eye(3), np.zeros(7), 0))
    return library


# ----------------------------------------------------------------------------- properties

_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
_wrench = st.one_of(
    st.lists(_float, min_size=6, max_size=6),
    st.lists(st.floats(-200.0, 200.0), min_size=6, max_size=6),
    st.lists(
        st.sampled_from([0.0, 1e308, -1e308, 5.0, math.nan, math.inf]), min_size=6, max_size=6
    ),
)


@pytest.fixture(scope="module")
def property_library(kin: RobotKinematics) -> RecordLibrary:
    rng = np.random.default_rng(5)
    library = RecordLibrary()
    while len(library) < 8:
        q = rng.uniform(kin.q_min, kin.q_max)
        state = kin.compute(q)
        library.add(PoseRecord(state.tip_position, state.tip_rotation, q, 0))
    return library


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    fractions=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    mode=st.sampled_from(list(Mode)),
    wrenches=st.lists(_wrench, min_size=1, max_size=6),
    repeat=st.integers(1, 40),
    velocity_mode=st.sampled_from(["uniform", "per_joint"]),
)
def test_commands_stay_in_limits_and_finite_for_any_wrench(
    kin: RobotKinematics,
    property_library: RecordLibrary,
    fractions: list[float],
    mode: Mode,
    wrenches: list[list[float]],
    repeat: int,
    velocity_mode: str,
) -> None:
    q = kin.q_min + np.asarray(fractions) * kin.q_range  # anywhere, limits included
    controller = make(kin, q=q, mode=mode, velocity_limit_mode=velocity_mode)
    controller.set_records(property_library)
    limits = controller.joint_limits
    for wrench in wrenches:
        finite = bool(np.isfinite(np.asarray(wrench)).all())
        for _ in range(repeat):
            q_before = controller.q
            result = controller.step(wrench)
            assert result.input_rejected is (not finite)
            assert np.isfinite(result.q_cmd).all() and np.isfinite(result.qdot).all()
            assert np.isfinite(result.twist).all()
            assert np.all(result.q_cmd >= limits.hard_lower)
            assert np.all(result.q_cmd <= limits.hard_upper)
            # Inside the margin band, or not further out than before.
            assert np.all(result.q_cmd >= np.minimum(limits.lower, q_before))
            assert np.all(result.q_cmd <= np.maximum(limits.upper, q_before))
            assert np.all(np.abs(result.qdot) <= limits.velocity + 1e-9)
            assert np.all(np.abs(result.q_cmd - q_before) <= 0.001 * limits.velocity + 1e-12)
            assert np.linalg.norm(result.twist[:3]) <= 0.035 * (1 + 1e-12)
            assert np.linalg.norm(result.twist[3:]) <= 0.026 * (1 + 1e-12)
            np.testing.assert_array_equal(controller.q, result.q_cmd)


def test_learned_law_uses_the_libraries_k_d_tree_index(kin: RobotKinematics) -> None:
    from unittest import mock

    from ltsc_control.core import record_library as library_module

    rng = np.random.default_rng(5)
    q_records = Q0 + rng.normal(0.0, 0.4, (40, 7))
    records = [
        PoseRecord(s.tip_position, s.tip_rotation, s.q, i)
        for i, s in enumerate(kin.compute(q) for q in np.clip(q_records, kin.q_min, kin.q_max))
    ]
    with mock.patch.object(library_module, "_INDEX_MIN_RECORDS", 1):
        library = RecordLibrary.from_records(records)
        plain = make(kin, mode=Mode.LEARNED)
        plain.set_records(library)  # not indexed yet: the snapshot builds its own
        library.build_index()  # as the node does, off the control thread
        shared = make(kin, mode=Mode.LEARNED)
        shared.set_records(library)
    assert plain._library is not None and plain._library.indexed
    assert shared._library is not None and shared._library._index is library._index
    unindexed = RecordLibrary.from_records(records)  # the linear scan, as the reference
    reference = make(kin, mode=Mode.LEARNED)
    reference.set_records(unindexed)
    assert reference._library is not None and not reference._library.indexed
    starts = np.clip(Q0 + rng.normal(0.0, 0.4, (30, 7)), kin.q_min + 0.1, kin.q_max - 0.1)
    used = []
    for controller in (plain, shared, reference):
        indices = []
        for q in starts:
            controller.set_configuration(q)
            indices.append(controller.step([3.0, -2.0, 1.0, 0.0, 0.0, 0.0]).record_index)
        used.append(indices)
    assert used[0] == used[1] == used[2]
    assert len(set(used[2])) > 5  # many different records are the closest one
