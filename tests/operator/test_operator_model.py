"""The simulated person (ltsc_ftsensor_sim.operator): population, determinism, saturation,
tremor band, reaction delay and muscle lag, and the null-space push along the self-motion."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController, Mode
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.params import describe
from ltsc_control.core.scenario import Scenario, load_scenario, target_reached
from ltsc_ftsensor_sim.operator import (
    DEFAULT_POPULATION,
    Distribution,
    Observation,
    OperatorParams,
    OperatorPopulation,
    SimulatedOperator,
    TaskBrief,
    self_motion_direction,
)
from scipy import signal

ROOT = Path(__file__).resolve().parents[2]
QUIET = {
    "tremor_amplitude": 0.0,
    "force_noise": 0.0,
    "force_noise_fraction": 0.0,
    "overshoot_probability": 0.0,
    "task_variability": 0.0,
}


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(ROOT / "ltsc_control" / "scenarios" / "paper.yaml")


@pytest.fixture(scope="module")
def kinematics(scenario: Scenario) -> RobotKinematics:
    return RobotKinematics.from_variant(
        scenario.robot_variant, endoscope_length=scenario.endoscope_length
    )


@pytest.fixture(scope="module")
def collision(kinematics: RobotKinematics) -> ArmCollisionModel:
    return ArmCollisionModel.from_kinematics(kinematics)


def person(
    kinematics: RobotKinematics,
    collision: ArmCollisionModel,
    params: OperatorParams | None = None,
    seed: int = 1,
    **values: float,
) -> SimulatedOperator:
    params = dataclasses.replace(params or OperatorParams(), **values)
    return SimulatedOperator(params, kinematics=kinematics, collision=collision, seed=seed)


def seen(
    kinematics: RobotKinematics,
    collision: ArmCollisionModel,
    scenario: Scenario,
    q: np.ndarray,
    stamp: float,
    mode: Mode = Mode.NAIVE,
) -> Observation:
    """What the GUI shows for configuration q (computed as the controller's status does)."""
    state = kinematics.compute(q)
    return Observation(
        stamp=stamp,
        q=state.q,
        tip_position=state.tip_position,
        tip_rotation=state.tip_rotation,
        mode=int(mode),
        target_reached=target_reached(state.tip_position, state.tip_rotation, scenario),
        in_collision=collision.in_collision(q, scenario.obstacles),
        record_count=0,
    )


def run(
    operator: SimulatedOperator, observations: list[Observation], *, per_update: int = 10
) -> tuple[np.ndarray, list[float]]:
    """Feed each observation, update at its stamp, take per_update samples; (forces, presses)."""
    forces, presses = [], []
    for obs in observations:
        operator.observe(obs)
        presses += [p.stamp for p in operator.update(obs.stamp)]
        forces.append(operator.forces(per_update))
    return np.concatenate(forces), presses


def test_a_seed_draws_one_reproducible_participant_within_the_population() -> None:
    a, b, c = DEFAULT_POPULATION.draw(5), DEFAULT_POPULATION.draw(5), DEFAULT_POPULATION.draw(6)
    assert a == b and a != c
    for seed in range(30):
        drawn = DEFAULT_POPULATION.draw(seed)
        for info in describe(OperatorParams):
            value = getattr(drawn, info.name)
            distribution = DEFAULT_POPULATION.distributions[info.name]
            if distribution.kind == "uniform":
                assert distribution.a <= value <= distribution.b, info.name
            assert info.unit or info.name.endswith(("probability", "fraction")), info.name
    assert 15.0 <= a.max_force <= 25.0 and 0.15 <= a.reaction_delay <= 0.30
    assert 8.0 <= a.tremor_frequency <= 12.0 and a.tremor_amplitude < 1.0
    table = DEFAULT_POPULATION.table()
    assert all(f"`{info.name}`" in table for info in describe(OperatorParams))
    rng = np.random.default_rng(0)
    normal = [Distribution("normal", 0.2, 0.05, 0.1, 0.3).draw(rng) for _ in range(4000)]
    assert min(normal) >= 0.1 and max(normal) <= 0.3
    assert np.mean(normal) == pytest.approx(0.2, abs=0.005)
    assert np.std(normal) == pytest.approx(0.05, rel=0.1)
    assert Distribution("fixed", 2.0).draw(rng) == 2.0
    with pytest.raises(ParameterError, match="a <= b"):
        Distribution("uniform", 2.0, 1.0)
    with pytest.raises(ParameterError, match="no distribution for"):
        OperatorPopulation({"max_force": Distribution("fixed", 20.0)})
    with pytest.raises(ParameterError, match="max_force"):
        OperatorParams.from_mapping({"max_force": -1.0})


def test_a_person_varies_from_task_to_task_in_the_varying_figures_only() -> None:
    from ltsc_ftsensor_sim.operator.params import TASK_VARYING

    person_ = DEFAULT_POPULATION.draw(8)
    rng = np.random.default_rng(1)
    tasks = [person_.for_task(rng) for _ in range(200)]
    for info in describe(OperatorParams):
        values = np.array([getattr(t, info.name) for t in tasks])
        nominal = getattr(person_, info.name)
        if info.name not in TASK_VARYING:
            assert np.all(values == nominal), info.name
            continue
        spread = np.std(np.log(values / nominal))
        assert spread == pytest.approx(person_.task_variability, rel=0.2), info.name
    assert all(t.null_space_force_fraction <= 1.0 for t in tasks)  # clipped to its bounds
    steady = dataclasses.replace(person_, task_variability=0.0)
    assert steady.for_task(rng) == steady


def test_the_same_seed_gives_the_same_hand_and_another_seed_another(
    kinematics: RobotKinematics, collision: ArmCollisionModel, scenario: Scenario
) -> None:
    far = scenario.initial_configuration
    observations = [seen(kinematics, collision, scenario, far, 0.01 * k) for k in range(200)]
    results = []
    for seed in (3, 3, 4):
        operator = person(kinematics, collision, seed=seed)
        operator.begin_task(TaskBrief("N", scenario), 0.0)
        results.append(run(operator, observations)[0])
    np.testing.assert_array_equal(results[0], results[1])
    assert not np.array_equal(results[0], results[2])


def test_the_push_saturates_at_the_persons_force_and_torque(
    kinematics: RobotKinematics, collision: ArmCollisionModel, scenario: Scenario
) -> None:
    far = scenario.initial_configuration  # 0.33 m and 15 deg from the target
    observations = [seen(kinematics, collision, scenario, far, 0.01 * k) for k in range(300)]
    quiet = person(kinematics, collision, max_force=18.0, max_torque=1.2, **QUIET)
    quiet.begin_task(TaskBrief("N", scenario), 0.0)
    forces, _ = run(quiet, observations)
    force, torque = np.linalg.norm(forces[:, :3], axis=1), np.linalg.norm(forces[:, 3:], axis=1)
    assert force.max() <= 18.0 + 1e-9 and torque.max() <= 1.2 + 1e-9
    assert force[-1] == pytest.approx(18.0, rel=1e-6) and torque[-1] == pytest.approx(1.2, rel=1e-6)
    state = kinematics.compute(far)
    toward = (scenario.target_position - state.tip_position) / np.linalg.norm(
        scenario.target_position - state.tip_position
    )
    assert forces[-1, :3] @ toward == pytest.approx(18.0, rel=1e-6)  # straight at the target
    noisy = person(kinematics, collision, max_force=18.0, max_torque=1.2)  # varies by task
    noisy.begin_task(TaskBrief("N", scenario), 0.0)
    limit = noisy.task_params.max_force  # this task's push limit
    assert limit != 18.0 and abs(math.log(limit / 18.0)) < 4 * noisy.params.task_variability
    forces, _ = run(noisy, observations)
    held = np.linalg.norm(forces[1500:, :3], axis=1)  # after the delay and the lag
    p = noisy.params
    motor = p.force_noise_fraction * limit
    spread = math.sqrt(p.tremor_amplitude**2 + p.force_noise**2 + motor**2)
    assert abs(held.mean() - limit) < 0.5 and held.max() < limit + 6 * spread


def test_the_tremor_is_in_the_8_to_12_hz_band_at_the_drawn_frequency(
    kinematics: RobotKinematics, collision: ArmCollisionModel, scenario: Scenario
) -> None:
    assert scenario.reference_configuration is not None
    at_target = scenario.reference_configuration  # in the cone, collision-free: hands rest
    for seed in (2, 9):
        params = DEFAULT_POPULATION.draw(seed)
        operator = person(kinematics, collision, params, seed=seed)
        operator.begin_task(TaskBrief("N", scenario), 0.0)
        observation = seen(kinematics, collision, scenario, at_target, 0.0)
        forces, presses = run(
            operator, [dataclasses.replace(observation, stamp=0.01 * k) for k in range(3000)]
        )
        assert presses == [] and operator.phase == "done"
        x = forces[1000:, 0] - forces[1000:, 0].mean()  # 20 s at 1 kHz
        frequency, spectrum = signal.welch(x, fs=1000.0, nperseg=4096)  # 0.24 Hz bins
        band = (frequency >= 5.0) & (frequency <= 40.0)  # above the slow noises
        peak = frequency[band][np.argmax(spectrum[band])]
        assert 8.0 <= peak <= 12.0 and abs(peak - params.tremor_frequency) < 0.75
        tremor = spectrum[(frequency >= 8) & (frequency <= 12)].sum()
        above = spectrum[(frequency >= 15) & (frequency <= 40)].sum()
        assert tremor > 20 * above
        assert 0.05 < x.std() < 1.0  # a fraction of a newton


def test_the_person_acts_on_what_they_saw_a_reaction_delay_ago_through_the_muscle_lag(
    kinematics: RobotKinematics, collision: ArmCollisionModel, scenario: Scenario
) -> None:
    assert scenario.reference_configuration is not None
    params = DEFAULT_POPULATION.draw(4)
    operator = person(kinematics, collision, params, **QUIET)
    delay, lag = operator.params.reaction_delay, operator.params.muscle_time_constant
    operator.begin_task(TaskBrief("N", scenario), 0.0)
    at_target = seen(kinematics, collision, scenario, scenario.reference_configuration, 0.0)
    far = seen(kinematics, collision, scenario, scenario.initial_configuration, 0.0)
    step = 1.0  # s: the tip is shown far from the target from here on
    observations = [
        dataclasses.replace(at_target if k < 1000 else far, stamp=0.001 * k) for k in range(3000)
    ]
    forces, _ = run(operator, observations, per_update=1)  # update every 1 ms
    force = np.linalg.norm(forces[:, :3], axis=1)
    onset = int(np.argmax(force > 0.0))  # sample k applies over [k ms, (k+1) ms)
    assert onset * 1e-3 == pytest.approx(step + delay, abs=1.5e-3)
    target = params.max_force  # saturated push far away
    after_lag = force[onset + round(lag / 1e-3) - 1]
    assert after_lag == pytest.approx(target * (1 - math.exp(-1.0)), rel=0.03)


def test_in_null_space_the_push_is_along_the_elbow_self_motion_which_alone_moves_the_arm(
    kinematics: RobotKinematics, collision: ArmCollisionModel, scenario: Scenario
) -> None:
    """At the paper's initial configuration the self-motion moves the elbow along y only: a
    push along x or z moves nothing, the person's push does, and the way it clears."""
    q0 = scenario.initial_configuration
    null_vector, elbow = self_motion_direction(kinematics, q0)
    s_hat = elbow / np.linalg.norm(elbow)
    assert abs(s_hat[1]) > 0.999  # ±y
    controller = LearnedTaskSpaceController(
        kinematics, ControllerParams(), q0, mode=Mode.NULL_SPACE
    )
    for push in ([18.0, 0, 0], [0, 0, 18.0]):
        controller.set_configuration(q0)
        assert np.abs(controller.step(np.r_[push, 0.0, 0.0, 0.0]).qdot).max() < 1e-9
    clearance0 = collision.clearance(q0, scenario.obstacles)  # 5.6 cm: wants 10 cm
    for aim in (0.0, 25.0):
        operator = person(
            kinematics, collision, clearance_margin=0.1, null_space_aim_error_deg=aim, **QUIET
        )
        operator.begin_task(TaskBrief("N", scenario), 0.0)
        controller.set_configuration(q0)
        t = 0.0
        for _ in range(300):  # 3 s: the person sees the arm as it moves
            operator.observe(
                seen(kinematics, collision, scenario, controller.q, t, mode=Mode.NULL_SPACE)
            )
            operator.update(t)
            for sample in operator.forces(10):
                controller.step(sample)
            t += 0.01
        intent = operator.intent
        assert operator.phase == "reshaping"
        force = operator.task_params.null_space_force
        assert np.linalg.norm(intent[:3]) == pytest.approx(force)
        _, elbow_now = self_motion_direction(kinematics, controller.q)
        along = abs(intent[:3] @ elbow_now / np.linalg.norm(elbow_now))
        assert along == pytest.approx(force * math.cos(math.radians(aim)), rel=1e-3)
        assert collision.clearance(controller.q, scenario.obstacles) > clearance0 + 0.01
        state = controller.state
        assert np.linalg.norm(state.tip_position - kinematics.compute(q0).tip_position) < 2e-4
    assert null_vector.shape == (7,)


def test_docs_list_the_population_as_the_code_declares_it() -> None:
    text = (ROOT / "docs" / "study.md").read_text(encoding="utf-8")
    assert DEFAULT_POPULATION.table() in text  # regenerate with OperatorPopulation.table()
