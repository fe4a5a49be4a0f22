"""The offline closed loop: person → Mini45 → 100 ms moving median → controller → GUI → person.

No middleware: the control core is called directly, at its cycle time (1 kHz), in simulated
time. Every ``observation_period`` (10 ms, the controller node's ``status`` rate) the loop

1. evaluates the goal (tip within the target tolerance, arm collision-free: ``GoalCheck``) and
   feeds the task tracker (``core/task.py``), which measures the task as the system will;
2. shows the person what the GUI shows (:class:`~.model.Observation`: joints, tip, mode,
   cone colour, collision warning, record count), lets them decide (:meth:`update`) and
   applies their button presses (red: ``toggle_space``; green: ``make_record`` into the
   session's :class:`RecordLibrary`, the controller's records refreshed in learned mode);
3. takes the person's applied wrench for the next 10 samples, measures it with the Mini45
   model (one block), and runs the filter and one controller step per sample.

A task ends when the tracker reports it completed (task P: and the person has recorded), or
at ``time_limit`` as *not completed*. Time runs on across the tasks of a session; each task
starts from the scenario's initial configuration with an empty filter and a tared sensor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController, Mode
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.scenario import Scenario
from ltsc_control.core.task import GoalCheck, TaskEvent, TaskTracker, TaskTrackerParams

from ltsc_ftsensor_sim.operator.model import GREEN, RED, Observation, SimulatedOperator, TaskBrief
from ltsc_ftsensor_sim.sensor.median_filter import MedianFilterParams, MovingMedianFilter
from ltsc_ftsensor_sim.sensor.mini45 import Mini45Model, Mini45Params


@dataclass(frozen=True)
class ClosedLoopParams:
    """Timing of the offline loop."""

    observation_period: float = param(
        0.01,
        unit="s",
        description="period of the goal check and of what the person sees (the controller "
        "node's status at 100 Hz); a multiple of the controller's cycle time",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=0.1,
    )
    time_limit: float = param(
        180.0,
        unit="s",
        description="a task not completed after this long is stopped and recorded as not "
        "completed (its duration is the limit)",
        minimum=1.0,
        maximum=3600.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class PressRecord:
    """A button press: ``time_s`` from the task's start, the button, and the goal's two
    conditions and the clearance (m) at that moment (as the controller saw them)."""

    time_s: float
    button: str
    target_reached: bool
    collision_free: bool
    clearance: float


@dataclass(frozen=True, eq=False)
class TaskOutcome:
    """One task of one session, as measured by the task tracker and seen in the loop.

    Times in s from the task's start. duration_s: to the first moment of the held goal
    (None when not completed); duration_from_input_s: from the first handle input;
    first_input_s; first_reached_s: the cone first turned green (collision or not);
    completed_s: end of the hold; elapsed_s: how long the task ran.
    red_presses, green_presses: buttons; presses: each press with what the system showed
    then; null_space_s: time spent in null-space mode;
    record: the record made (task P); final_clearance (m), final_position_error (m),
    final_angle_error (rad): at the end; events: the tracker's events.
    """

    label: str
    mode: Mode
    completed: bool
    duration_s: float | None
    duration_from_input_s: float | None
    first_input_s: float | None
    first_reached_s: float | None
    completed_s: float | None
    elapsed_s: float
    red_presses: int
    green_presses: int
    presses: tuple[PressRecord, ...]
    null_space_s: float
    record: PoseRecord | None
    final_clearance: float
    final_position_error: float
    final_angle_error: float
    events: tuple[TaskEvent, ...]


class OfflineSession:
    """One participant's session against the control core (see the module docstring).

    scenario: the task; controller_params: the controller (``learned_gradient`` etc.);
    operator: the person; sensor_seed: the Mini45's noise and drift.
    """

    def __init__(
        self,
        scenario: Scenario,
        operator: SimulatedOperator,
        *,
        controller_params: ControllerParams | None = None,
        sensor_seed: int = 0,
        loop_params: ClosedLoopParams | None = None,
        tracker_params: TaskTrackerParams | None = None,
        sensor_params: Mini45Params | None = None,
        filter_params: MedianFilterParams | None = None,
        kinematics: RobotKinematics | None = None,
    ) -> None:
        self.scenario = scenario
        self.operator = operator
        self._params = controller_params or ControllerParams(
            robot_variant=scenario.robot_variant, endoscope_length=scenario.endoscope_length
        )
        self._loop = loop_params or ClosedLoopParams()
        if kinematics is None:
            kinematics = RobotKinematics.from_variant(
                self._params.robot_variant, endoscope_length=self._params.endoscope_length
            )
        self.controller = LearnedTaskSpaceController(
            kinematics, self._params, scenario.initial_configuration
        )
        self._ts = self._params.cycle_time
        self._tick = round(self._loop.observation_period / self._ts)
        if self._tick < 1 or abs(self._tick * self._ts - self._loop.observation_period) > 1e-9:
            from ltsc_control.core.errors import ParameterError

            raise ParameterError(
                f"observation_period: must be a multiple of cycle_time ({self._ts} s), got "
                f"{self._loop.observation_period} s"
            )
        self._goal = GoalCheck(scenario, ArmCollisionModel.from_kinematics(kinematics))
        self._tracker = TaskTracker(tracker_params)
        self._sensor = Mini45Model(sensor_params, seed=sensor_seed)
        rate = 1.0 / self._ts
        self._filter = MovingMedianFilter.for_rate(rate, filter_params)
        self.library = RecordLibrary(joint_names=kinematics.joint_names)
        self._step = 0  # cycles since the session started: the clock

    @property
    def time(self) -> float:
        """Session time, s."""
        return self._step * self._ts

    def _stamp_ns(self) -> int:
        return round(self._step * self._ts * 1e9)

    def run_task(self, brief: TaskBrief, mode: Mode) -> TaskOutcome:
        """One task from the scenario's initial configuration in task ``mode`` (NAIVE or
        LEARNED: with the session's records)."""
        controller = self.controller
        controller.set_mode(mode)
        controller.set_configuration(self.scenario.initial_configuration)
        controller.set_records(self.library if mode is Mode.LEARNED else None)
        self._filter.reset()
        self._sensor.tare()
        tracker = self._tracker
        start_step = self._step
        events: list[TaskEvent] = list(
            tracker.start(
                self._stamp_ns(), scenario=self.scenario.name, label=brief.label, mode=mode
            )
        )
        operator = self.operator
        operator.begin_task(brief, self.time)
        limit_steps = round(self._loop.time_limit / self._ts)
        ts, tick = self._ts, self._tick
        offsets = np.arange(tick) * ts
        red = green = 0
        press_log: list[PressRecord] = []
        null_space_steps = 0
        record: PoseRecord | None = None
        completed: TaskEvent | None = None
        first_reached: int | None = None  # cycle the cone first turned green
        while True:
            state = controller.state
            goal = self._goal.evaluate(state.q, state.tip_position, state.tip_rotation)
            stamp_ns = self._stamp_ns()
            event = tracker.update(
                stamp_ns,
                target_reached=goal.target_reached,
                collision_free=goal.collision_free,
                mode=controller.mode,
            )
            if goal.target_reached and first_reached is None:
                first_reached = self._step - start_step
            if event is not None:
                events.append(event)
                completed = event
            if completed is not None and (record is not None or not brief.record):
                break
            if self._step - start_step >= limit_steps:
                break
            now = self.time
            operator.observe(
                Observation(
                    stamp=now,
                    q=state.q,
                    tip_position=state.tip_position,
                    tip_rotation=state.tip_rotation,
                    mode=int(controller.mode),
                    target_reached=goal.target_reached,
                    in_collision=not goal.collision_free,
                    record_count=len(self.library),
                )
            )
            for press in operator.update(now):
                press_log.append(
                    PressRecord(
                        time_s=(self._step - start_step) * ts,
                        button=press.button,
                        target_reached=goal.target_reached,
                        collision_free=goal.collision_free,
                        clearance=goal.clearance,
                    )
                )
                input_event = tracker.note_input(stamp_ns, mode=controller.mode)
                if input_event is not None:
                    events.append(input_event)
                if press.button == RED:
                    red += 1
                    controller.toggle_space()
                elif press.button == GREEN:
                    green += 1
                    record = controller.make_record(stamp_ns)
                    self.library.add(record)
                    if controller.task_mode is Mode.LEARNED:
                        controller.set_records(self.library)
            measured, _ = self._sensor.measure_block(operator.forces(tick), now + offsets)
            in_null_space = controller.mode is Mode.NULL_SPACE
            for row in measured:
                wrench = self._filter.push(row)
                if tracker.first_input_ns is None:
                    input_event = tracker.note_wrench(
                        self._stamp_ns(), wrench, mode=controller.mode
                    )
                    if input_event is not None:
                        events.append(input_event)
                controller.step(wrench)
                self._step += 1
            if in_null_space:
                null_space_steps += tick
        if completed is None:  # stopped at the time limit: the tracker says so too
            abandoned = tracker.reset(self._stamp_ns(), mode=controller.mode)
            if abandoned is not None:
                events.append(abandoned)
        start_ns = round(start_step * ts * 1e9)
        first_input = tracker.first_input_ns
        position_error, angle_error = self._goal.errors(
            controller.state.tip_position, controller.state.tip_rotation
        )
        return TaskOutcome(
            label=brief.label,
            mode=mode,
            completed=completed is not None,
            duration_s=None if completed is None else completed.duration_s,
            duration_from_input_s=None if completed is None else completed.duration_from_input_s,
            first_input_s=None if first_input is None else (first_input - start_ns) * 1e-9,
            first_reached_s=None if first_reached is None else first_reached * ts,
            completed_s=None
            if completed is None or completed.completed_ns is None
            else (completed.completed_ns - start_ns) * 1e-9,
            elapsed_s=(self._step - start_step) * ts,
            red_presses=red,
            green_presses=green,
            presses=tuple(press_log),
            null_space_s=null_space_steps * ts,
            record=record,
            final_clearance=goal.clearance,
            final_position_error=position_error,
            final_angle_error=angle_error,
            events=tuple(events),
        )
