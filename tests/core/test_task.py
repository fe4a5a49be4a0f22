"""The task tracker (core/task.py) against hand-built sequences of stamped observations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import Mode
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.params import from_mapping
from ltsc_control.core.scenario import load_scenario, target_reached
from ltsc_control.core.task import (
    GoalCheck,
    TaskEvent,
    TaskEventKind,
    TaskTracker,
    TaskTrackerError,
    TaskTrackerParams,
)

ROOT = Path(__file__).resolve().parents[2]
MS = 1_000_000  # ns


def feed(
    tracker: TaskTracker, sequence: list[tuple[int, bool, bool]], mode: int = Mode.NAIVE
) -> list[TaskEvent]:
    """(stamp ms, target reached, collision free) per update; the events produced."""
    events = []
    for stamp_ms, reached, free in sequence:
        event = tracker.update(
            stamp_ms * MS, target_reached=reached, collision_free=free, mode=mode
        )
        if event is not None:
            events.append(event)
    return events


def every_10ms(
    start_ms: int, end_ms: int, reached: bool, free: bool
) -> list[tuple[int, bool, bool]]:
    return [(t, reached, free) for t in range(start_ms, end_ms, 10)]


def test_a_held_success_completes_at_the_end_of_the_hold_with_its_first_moment() -> None:
    tracker = TaskTracker()
    (started,) = tracker.start(1000 * MS, scenario="paper", label="N", mode=Mode.NAIVE)
    assert started.kind is TaskEventKind.STARTED and started.task_id == 1
    assert started.start_ns == 1000 * MS and started.duration_s is None
    assert tracker.note_wrench(1100 * MS, [0.5, 0.0, 0.0, 0.0, 0.0, 0.01]) is None  # below
    first = tracker.note_wrench(1200 * MS, [0.0, 0.8, 0.8, 0.0, 0.0, 0.0])  # |f| = 1.13 N
    assert first is not None and first.kind is TaskEventKind.FIRST_INPUT
    assert first.first_input_ns == 1200 * MS
    assert tracker.note_wrench(1300 * MS, [30.0, 0, 0, 0, 0, 0]) is None  # only the first
    sequence = every_10ms(1300, 4000, False, True)  # travelling
    sequence += every_10ms(4000, 4500, True, False)  # at the target, elbow in the sphere
    sequence += every_10ms(4500, 5200, True, True)  # cleared at 4.5 s
    events = feed(tracker, sequence)
    assert len(events) == 1
    done = events[0]
    assert done.kind is TaskEventKind.COMPLETED and done.label == "N"
    assert done.scenario == "paper" and done.mode == Mode.NAIVE
    assert done.reached_ns == 4500 * MS  # first moment of the held interval
    assert done.completed_ns == done.stamp_ns == 5000 * MS  # 0.5 s later
    assert done.duration_s == pytest.approx(3.5)  # 4.5 s - 1.0 s
    assert done.duration_from_input_s == pytest.approx(3.3)  # 4.5 s - 1.2 s
    assert tracker.result == done and not tracker.active


@pytest.mark.parametrize(
    ("interruption", "why"),
    [((True, False), "a collision"), ((False, True), "leaving the cone")],
)
def test_an_interrupted_hold_restarts_and_reports_the_interval_that_held(
    interruption: tuple[bool, bool], why: str
) -> None:
    tracker = TaskTracker()
    tracker.start(0)
    sequence = every_10ms(2000, 2300, True, True)  # 0.3 s of success ...
    sequence += [(2300, *interruption)]  # ... broken by one update
    sequence += every_10ms(2310, 2700, True, True)  # 0.39 s: not enough yet
    sequence += [(2700, *interruption), (2750, *interruption)]
    sequence += every_10ms(2800, 3400, True, True)  # held from 2.8 s
    events = feed(tracker, sequence)
    assert [e.kind for e in events] == [TaskEventKind.COMPLETED], why
    assert events[0].reached_ns == 2800 * MS
    assert events[0].completed_ns == 3300 * MS
    assert events[0].duration_s == pytest.approx(2.8)
    assert events[0].duration_from_input_s is None  # no input was noted


def test_the_completion_is_the_first_update_at_or_after_the_settle_time() -> None:
    tracker = TaskTracker(TaskTrackerParams(settle_time=0.5))
    tracker.start(0)
    events = feed(tracker, [(100, True, True), (450, True, True), (599, True, True)])
    assert events == []
    (done,) = feed(tracker, [(600, True, True)])  # exactly 0.5 s after 100 ms
    assert done.completed_ns == 600 * MS and done.reached_ns == 100 * MS
    assert feed(tracker, [(700, True, True)]) == []  # ignored after completion
    assert tracker.note_input(800 * MS) is None


def test_zero_settle_time_completes_on_the_first_success() -> None:
    tracker = TaskTracker(from_mapping(TaskTrackerParams, {"settle_time": 0.0}))
    tracker.start(5 * MS)
    (done,) = feed(tracker, [(10, False, True), (20, True, True)])
    assert done.reached_ns == done.completed_ns == 20 * MS
    assert done.duration_s == pytest.approx(0.015)


def test_the_mode_of_the_completion_is_the_mode_at_the_first_moment_of_the_hold() -> None:
    tracker = TaskTracker()
    tracker.start(0, mode=Mode.LEARNED)
    tracker.update(1000 * MS, target_reached=True, collision_free=True, mode=Mode.NULL_SPACE)
    done = tracker.update(1600 * MS, target_reached=True, collision_free=True, mode=Mode.LEARNED)
    assert done is not None and done.mode == Mode.NULL_SPACE


def test_a_new_start_abandons_the_task_in_progress_and_resets_everything() -> None:
    tracker = TaskTracker()
    tracker.start(0, label="P")
    tracker.note_input(100 * MS)
    feed(tracker, every_10ms(1000, 1300, True, True))  # holding, not yet complete
    assert tracker.holding_since_ns == 1000 * MS
    events = tracker.start(1300 * MS, label="N", mode=Mode.NAIVE)
    assert [e.kind for e in events] == [TaskEventKind.ABANDONED, TaskEventKind.STARTED]
    abandoned, started = events
    assert abandoned.task_id == 1 and abandoned.label == "P" and abandoned.reached_ns is None
    assert abandoned.first_input_ns == 100 * MS and abandoned.stamp_ns == 1300 * MS
    assert started.task_id == 2 and started.label == "N" and started.first_input_ns is None
    assert tracker.holding_since_ns is None and tracker.first_input_ns is None
    (done,) = feed(tracker, every_10ms(1400, 2000, True, True))
    assert done.task_id == 2 and done.reached_ns == 1400 * MS
    assert done.duration_s == pytest.approx(0.1)
    # after a completed task a new start abandons nothing
    assert [e.kind for e in tracker.start(3000 * MS)] == [TaskEventKind.STARTED]
    assert tracker.reset(3100 * MS) is not None and tracker.reset(3200 * MS) is None


def test_updates_before_any_start_are_ignored() -> None:
    tracker = TaskTracker()
    assert feed(tracker, every_10ms(0, 1000, True, True)) == []
    assert (
        tracker.note_input(1000 * MS) is None and tracker.start_ns is None and tracker.task_id == 0
    )


def test_non_finite_wrenches_are_not_input() -> None:
    tracker = TaskTracker()
    tracker.start(0)
    assert tracker.note_wrench(MS, [np.nan, 50.0, 0.0, 0.0, 0.0, 0.0]) is None
    assert tracker.note_wrench(2 * MS, [0.0, 0.0, 0.0, 0.0, 0.0, np.inf]) is None
    event = tracker.note_wrench(3 * MS, [0.0, 0.0, 0.0, 0.0, 0.06, 0.0])  # torque 0.06 N·m
    assert event is not None and event.first_input_ns == 3 * MS


def test_stamps_must_be_integers_that_do_not_go_back() -> None:
    tracker = TaskTracker()
    tracker.start(10 * MS)
    with pytest.raises(TaskTrackerError, match="went back"):
        tracker.update(5 * MS, target_reached=True, collision_free=True)
    with pytest.raises(TaskTrackerError, match="integer"):
        tracker.update(1.5e7, target_reached=True, collision_free=True)  # type: ignore[arg-type]
    with pytest.raises(TaskTrackerError, match="went back"):
        tracker.start(0)


def test_parameters_are_validated_by_name() -> None:
    with pytest.raises(ParameterError, match="settle_time"):
        TaskTrackerParams(settle_time=-0.1)
    with pytest.raises(ParameterError, match="input_force_threshold"):
        from_mapping(TaskTrackerParams, {"input_force_threshold": 0.0})


def test_goal_check_agrees_with_target_reached_and_the_collision_model() -> None:
    scenario = load_scenario(ROOT / "ltsc_control" / "scenarios" / "paper.yaml")
    kinematics = RobotKinematics.from_variant(
        scenario.robot_variant, endoscope_length=scenario.endoscope_length
    )
    collision = ArmCollisionModel.from_kinematics(kinematics)
    check = GoalCheck(scenario, collision)
    assert scenario.reference_configuration is not None
    rng = np.random.default_rng(4)
    configurations = [scenario.initial_configuration, scenario.reference_configuration]
    configurations += [scenario.reference_configuration + rng.normal(0, 0.05, 7) for _ in range(20)]
    seen = set()
    for q in configurations:
        state = kinematics.compute(q)
        goal = check.evaluate(q, state.tip_position, state.tip_rotation)
        reached = target_reached(state.tip_position, state.tip_rotation, scenario)
        assert goal.target_reached is reached
        assert goal.collision_free is not collision.in_collision(q, scenario.obstacles)
        assert goal.clearance == pytest.approx(collision.clearance(q, scenario.obstacles))
        assert goal.success is (goal.target_reached and goal.collision_free)
        seen.add((goal.target_reached, goal.collision_free))
    initial = kinematics.compute(scenario.initial_configuration)
    start = check.evaluate(
        scenario.initial_configuration, initial.tip_position, initial.tip_rotation
    )
    assert not start.target_reached and start.collision_free
    assert check.errors(initial.tip_position, initial.tip_rotation)[0] == pytest.approx(
        0.334, abs=1e-3
    )
    assert (True, True) in seen and len(seen) >= 2
