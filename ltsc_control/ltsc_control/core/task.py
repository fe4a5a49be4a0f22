"""Task completion as the paper measures it: start, first input, goal reached and held.

The study task (method.md, "User study"): move the endoscope tip from the scenario's initial
configuration to the target pose (the cone) **with** an arm configuration that does not
collide with the obstacles. :class:`TaskTracker` turns a stream of stamped observations into
the figures of one task:

- ``start``: the task begins (configuration set / scenario loaded), :meth:`TaskTracker.start`;
- ``first input``: the first handle activity, a wrench above the input thresholds
  (:meth:`TaskTracker.note_wrench`) or a button press (:meth:`TaskTracker.note_input`);
- ``reached``: the first moment of an interval in which, at every update, the tip is within
  the target tolerances (``scenario.target_reached``) **and** the arm is collision-free
  (``ArmCollisionModel.in_collision`` with the scenario's obstacles), when that interval is then
  held for ``settle_time``. An update where either fails ends the interval; the next success
  starts a new one (the reported moment is always the first moment of the interval that held);
- ``completed``: the first update at or after ``reached + settle_time`` (when it is known);
- ``duration``: ``reached − start`` (s), and ``reached − first input`` (s, when there was an
  input); the study tools choose which one they report.

A new :meth:`TaskTracker.start` (or :meth:`TaskTracker.reset`) ends the task in progress: an
unfinished task is reported as ``ABANDONED``, never dropped. After ``COMPLETED`` updates are
ignored until the next start.

Every method returns the :class:`TaskEvent` objects it produced; an event carries what a
message needs (kind, task id, label, scenario name, mode, stamps in ns, durations in s), so a
node can publish it as it is. Stamps are integer nanoseconds of one clock and must not go
back. Pure Python, deterministic: the same calls give the same events. :class:`GoalCheck`
evaluates the two conditions for a configuration (what the controller node's status does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import numpy.typing as npt

from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.errors import LtscError
from ltsc_control.core.params import param, validate_fields
from ltsc_control.core.scenario import Scenario, target_error, target_reached

FloatArray = npt.NDArray[np.float64]

NO_MODE = -1  # mode of an event when the caller gave none


class TaskTrackerError(LtscError, ValueError):
    """A task-tracker input is malformed (a stamp that is not an integer or goes back)."""


class TaskEventKind(IntEnum):
    """What happened; the numbers are for a message's constants."""

    STARTED = 0
    FIRST_INPUT = 1
    COMPLETED = 2
    ABANDONED = 3  # a new start or a reset before the task completed


@dataclass(frozen=True)
class TaskTrackerParams:
    """When a task counts as done, and what counts as handle input."""

    settle_time: float = param(
        0.5,
        unit="s",
        description="the goal (tip in the target tolerance and arm collision-free) must hold "
        "this long before the task counts as completed; the duration ends at the first moment "
        "of that held interval",
        equation="method.md, User study (task duration)",
        minimum=0.0,
        maximum=60.0,
    )
    input_force_threshold: float = param(
        1.0,
        unit="N",
        description="the first handle wrench with |f| at or above this is the task's first "
        "input (above the sensor's noise and zero drift)",
        minimum=0.0,
        exclusive_minimum=True,
    )
    input_torque_threshold: float = param(
        0.05,
        unit="N·m",
        description="... or with |τ| at or above this",
        minimum=0.0,
        exclusive_minimum=True,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class TaskEvent:
    """One event of one task; every field a ``TaskEvent`` message would carry.

    kind: what happened; task_id: counts the tracker's starts (1, 2, ...); label: the
    caller's name for the task (e.g. the study's ``P``/``N``/``L``, may be empty); scenario:
    scenario name; mode: the control mode (``core.controller.Mode`` value) at the event; for
    COMPLETED the mode at the first moment of the held interval. stamp_ns: when the event
    happened (COMPLETED: the end of the hold; ABANDONED: the new start or reset). start_ns,
    first_input_ns, reached_ns, completed_ns: the task's moments so far (ns, None: not yet);
    duration_s = reached − start, duration_from_input_s = reached − first input (s).
    """

    kind: TaskEventKind
    task_id: int
    label: str
    scenario: str
    mode: int
    stamp_ns: int
    start_ns: int
    first_input_ns: int | None = None
    reached_ns: int | None = None
    completed_ns: int | None = None
    duration_s: float | None = None
    duration_from_input_s: float | None = None


def _seconds(later_ns: int, earlier_ns: int) -> float:
    return (later_ns - earlier_ns) * 1e-9


class TaskTracker:
    """Start, first input, goal reached and held, duration of the current task.

    Feed it in stamp order: :meth:`start`, then any number of :meth:`note_wrench` /
    :meth:`note_input` / :meth:`update` calls. Not thread-safe.
    """

    def __init__(self, params: TaskTrackerParams | None = None) -> None:
        self._params = params if params is not None else TaskTrackerParams()
        self._settle_ns = round(self._params.settle_time * 1e9)
        self._force_threshold_sq = self._params.input_force_threshold**2
        self._torque_threshold_sq = self._params.input_torque_threshold**2
        self._task_id = 0
        self._active = False
        self._label = ""
        self._scenario = ""
        self._last_ns: int | None = None
        self._start_ns = 0
        self._first_input_ns: int | None = None
        self._hold_ns: int | None = None  # first moment of the current success interval
        self._hold_mode = NO_MODE
        self._result: TaskEvent | None = None

    # -- state -----------------------------------------------------------------------------

    @property
    def params(self) -> TaskTrackerParams:
        """The parameters."""
        return self._params

    @property
    def task_id(self) -> int:
        """Id of the current (or last) task: 1 for the first start, 0 before any."""
        return self._task_id

    @property
    def active(self) -> bool:
        """A task has started and has not completed (or been abandoned)."""
        return self._active

    @property
    def label(self) -> str:
        """The current task's label."""
        return self._label

    @property
    def start_ns(self) -> int | None:
        """Start of the current (or last) task, ns; None before any start."""
        return self._start_ns if self._task_id else None

    @property
    def first_input_ns(self) -> int | None:
        """First handle input of the current task, ns; None before it."""
        return self._first_input_ns

    @property
    def holding_since_ns(self) -> int | None:
        """First moment of the success interval being held now, ns (None: not holding)."""
        return self._hold_ns if self._active else None

    @property
    def result(self) -> TaskEvent | None:
        """The COMPLETED event of the current task once it completed, else None."""
        return self._result

    def elapsed_s(self, stamp_ns: int) -> float:
        """Seconds since the current task's start (0 before any start)."""
        return _seconds(stamp_ns, self._start_ns) if self._task_id else 0.0

    # -- inputs ----------------------------------------------------------------------------

    def start(
        self, stamp_ns: int, *, scenario: str = "", label: str = "", mode: int = NO_MODE
    ) -> list[TaskEvent]:
        """A new task starts now (configuration set / scenario loaded).

        Returns [ABANDONED of the task in progress (if any), STARTED].
        """
        self._check_stamp(stamp_ns)
        events: list[TaskEvent] = []
        abandoned = self.reset(stamp_ns, mode=mode)
        if abandoned is not None:
            events.append(abandoned)
        self._task_id += 1
        self._active = True
        self._label = str(label)
        self._scenario = str(scenario)
        self._start_ns = stamp_ns
        self._first_input_ns = None
        self._hold_ns = None
        self._hold_mode = NO_MODE
        self._result = None
        events.append(self._event(TaskEventKind.STARTED, stamp_ns, int(mode)))
        return events

    def reset(self, stamp_ns: int, *, mode: int = NO_MODE) -> TaskEvent | None:
        """End the task in progress without completion: its ABANDONED event, else None."""
        self._check_stamp(stamp_ns)
        if not self._active:
            return None
        self._active = False
        self._hold_ns = None
        return self._event(TaskEventKind.ABANDONED, stamp_ns, int(mode))

    def note_input(self, stamp_ns: int, *, mode: int = NO_MODE) -> TaskEvent | None:
        """Handle activity now (e.g. a button press): FIRST_INPUT the first time in a task."""
        self._check_stamp(stamp_ns)
        if not self._active or self._first_input_ns is not None:
            return None
        self._first_input_ns = stamp_ns
        return self._event(TaskEventKind.FIRST_INPUT, stamp_ns, int(mode))

    def note_wrench(
        self, stamp_ns: int, wrench: npt.ArrayLike, *, mode: int = NO_MODE
    ) -> TaskEvent | None:
        """A handle wrench [f (N); τ (N·m)]: input when |f| or |τ| reaches its threshold.

        A non-finite wrench is not input (the controller rejects it too).
        """
        if not self._active or self._first_input_ns is not None:
            self._check_stamp(stamp_ns)
            return None
        w = np.asarray(wrench, dtype=np.float64).reshape(6)
        force_sq = float(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        torque_sq = float(w[3] * w[3] + w[4] * w[4] + w[5] * w[5])
        if not (math.isfinite(force_sq) and math.isfinite(torque_sq)):
            self._check_stamp(stamp_ns)
            return None
        if force_sq >= self._force_threshold_sq or torque_sq >= self._torque_threshold_sq:
            return self.note_input(stamp_ns, mode=mode)
        self._check_stamp(stamp_ns)
        return None

    def update(
        self,
        stamp_ns: int,
        *,
        target_reached: bool,
        collision_free: bool,
        mode: int = NO_MODE,
    ) -> TaskEvent | None:
        """The goal's two conditions now; returns COMPLETED when the hold is complete."""
        self._check_stamp(stamp_ns)
        if not self._active:
            return None
        if not (target_reached and collision_free):
            self._hold_ns = None
            return None
        if self._hold_ns is None:
            self._hold_ns = stamp_ns
            self._hold_mode = int(mode)
        if stamp_ns - self._hold_ns < self._settle_ns:
            return None
        self._active = False
        reached = self._hold_ns
        self._result = self._event(
            TaskEventKind.COMPLETED,
            stamp_ns,
            self._hold_mode,
            reached_ns=reached,
            completed_ns=stamp_ns,
        )
        return self._result

    # -- helpers ---------------------------------------------------------------------------

    def _check_stamp(self, stamp_ns: int) -> None:
        if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, (int, np.integer)):
            raise TaskTrackerError(f"stamp_ns: expected an integer (ns), got {stamp_ns!r}")
        if self._last_ns is not None and stamp_ns < self._last_ns:
            raise TaskTrackerError(
                f"stamp_ns: went back from {self._last_ns} to {stamp_ns} ns (one clock, "
                "non-decreasing)"
            )
        self._last_ns = int(stamp_ns)

    def _event(
        self,
        kind: TaskEventKind,
        stamp_ns: int,
        mode: int,
        *,
        reached_ns: int | None = None,
        completed_ns: int | None = None,
    ) -> TaskEvent:
        duration = None if reached_ns is None else _seconds(reached_ns, self._start_ns)
        from_input = (
            None
            if reached_ns is None or self._first_input_ns is None
            else _seconds(reached_ns, self._first_input_ns)
        )
        return TaskEvent(
            kind=kind,
            task_id=self._task_id,
            label=self._label,
            scenario=self._scenario,
            mode=mode,
            stamp_ns=int(stamp_ns),
            start_ns=self._start_ns,
            first_input_ns=self._first_input_ns,
            reached_ns=reached_ns,
            completed_ns=completed_ns,
            duration_s=duration,
            duration_from_input_s=from_input,
        )


@dataclass(frozen=True)
class GoalState:
    """The task goal's conditions for one configuration.

    target_reached: the tip is within both tolerances (``scenario.target_reached``, the cone
    is green); clearance: smallest arm-obstacle signed distance, m (+inf without obstacles);
    collision_free: not ``ArmCollisionModel.in_collision`` (clearance >= 0).
    """

    target_reached: bool
    collision_free: bool
    clearance: float

    @property
    def success(self) -> bool:
        """Both conditions hold."""
        return self.target_reached and self.collision_free


class GoalCheck:
    """Evaluates the study goal of ``scenario`` with ``collision`` (its own pinocchio Data)."""

    def __init__(self, scenario: Scenario, collision: ArmCollisionModel) -> None:
        self.scenario = scenario
        self._collision = collision

    def evaluate(
        self, q: npt.ArrayLike, tip_position: npt.ArrayLike, tip_rotation: npt.ArrayLike
    ) -> GoalState:
        """The conditions at configuration ``q`` (rad) with its tip pose (m, rotation)."""
        scenario = self.scenario
        clearance = self._collision.clearance(q, scenario.obstacles)
        return GoalState(
            target_reached=target_reached(tip_position, tip_rotation, scenario),
            collision_free=not clearance < 0.0,  # ArmCollisionModel.in_collision: clearance < 0
            clearance=clearance,
        )

    def errors(
        self, tip_position: npt.ArrayLike, tip_rotation: npt.ArrayLike
    ) -> tuple[float, float]:
        """Distance (m) and angle (rad) from the tip pose to the target (``target_error``)."""
        return target_error(tip_position, tip_rotation, self.scenario)
