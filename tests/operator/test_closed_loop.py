"""The offline closed loop: a simulated participant does the paper's tasks against the core
(person → Mini45 → 100 ms median → controller at 1 kHz → what the GUI shows → person)."""

from __future__ import annotations

from pathlib import Path

import pytest
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, Mode
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.params import from_mapping
from ltsc_control.core.scenario import Scenario, load_scenario, target_reached
from ltsc_control.core.task import TaskEventKind
from ltsc_ftsensor_sim.operator import DEFAULT_POPULATION, SimulatedOperator, TaskBrief
from ltsc_ftsensor_sim.operator.closed_loop import ClosedLoopParams, OfflineSession, TaskOutcome

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(ROOT / "ltsc_control" / "scenarios" / "paper.yaml")


def session(scenario: Scenario, *, seed: int = 7, **loop: float) -> OfflineSession:
    kinematics = RobotKinematics.from_variant(
        scenario.robot_variant, endoscope_length=scenario.endoscope_length
    )
    operator = SimulatedOperator(
        DEFAULT_POPULATION.draw(seed),
        kinematics=kinematics,
        collision=ArmCollisionModel.from_kinematics(kinematics),
        seed=seed,
    )
    return OfflineSession(
        scenario,
        operator,
        controller_params=ControllerParams(),
        sensor_seed=seed,
        loop_params=from_mapping(ClosedLoopParams, loop),
    )


@pytest.fixture(scope="module")
def planned(scenario: Scenario) -> tuple[OfflineSession, TaskOutcome]:
    run = session(scenario)
    return run, run.run_task(TaskBrief("P", scenario, record=True), Mode.NAIVE)


def test_task_p_reaches_the_target_collision_free_and_records(
    scenario: Scenario, planned: tuple[OfflineSession, TaskOutcome]
) -> None:
    run, outcome = planned
    assert outcome.completed and outcome.label == "P"
    assert outcome.green_presses == 1 and len(run.library) == 1
    record = outcome.record
    assert record is not None and record is run.library.records[0]
    assert target_reached(record.position, record.rotation, scenario)
    collision = ArmCollisionModel.from_variant(scenario.robot_variant)
    assert collision.clearance(record.q, scenario.obstacles) >= 0.0
    # naive control reached the cone with the elbow in the sphere; the person pressed red,
    # reshaped in null space until clear, then recorded
    red = [press for press in outcome.presses if press.button == "red"]
    assert red and red[0].target_reached and not red[0].collision_free
    green = [press for press in outcome.presses if press.button == "green"]
    assert green[0].target_reached and green[0].collision_free
    assert outcome.null_space_s > 1.0 and outcome.final_clearance >= 0.0
    # the tracker measured it: start, first input after the reaction delay, completion
    kinds = [event.kind for event in outcome.events]
    assert kinds == [TaskEventKind.STARTED, TaskEventKind.FIRST_INPUT, TaskEventKind.COMPLETED]
    done = outcome.events[-1]
    assert done.reached_ns is not None and done.completed_ns is not None
    assert (done.completed_ns - done.reached_ns) * 1e-9 == pytest.approx(0.5, abs=0.011)
    assert outcome.duration_s == pytest.approx((done.reached_ns - done.start_ns) * 1e-9)
    delay = run.operator.params.reaction_delay
    assert outcome.first_input_s is not None and delay < outcome.first_input_s < delay + 0.2
    assert 10.0 < outcome.duration_s < 60.0  # 0.33 m at <= 35 mm/s, then the reshaping


def test_tasks_n_and_l_from_the_initial_configuration(
    scenario: Scenario, planned: tuple[OfflineSession, TaskOutcome]
) -> None:
    run, _ = planned
    naive = run.run_task(TaskBrief("N", scenario), Mode.NAIVE)
    assert naive.completed and naive.green_presses == 0 and len(run.library) == 1
    red = [press for press in naive.presses if press.button == "red"]
    assert red[0].target_reached and not red[0].collision_free  # cleared by hand
    assert naive.null_space_s > 1.0
    learned = run.run_task(TaskBrief("L", scenario), Mode.LEARNED)
    assert learned.completed and learned.mode is Mode.LEARNED
    assert learned.final_clearance >= 0.0 and learned.final_position_error <= 0.005
    assert learned.events[0].kind is TaskEventKind.STARTED


def test_a_task_not_completed_in_the_time_limit_is_reported_as_such(scenario: Scenario) -> None:
    run = session(scenario, time_limit=2.0)
    outcome = run.run_task(TaskBrief("N", scenario), Mode.NAIVE)
    assert not outcome.completed and outcome.duration_s is None
    assert outcome.elapsed_s == pytest.approx(2.0, abs=0.011)
    assert outcome.events[-1].kind is TaskEventKind.ABANDONED
