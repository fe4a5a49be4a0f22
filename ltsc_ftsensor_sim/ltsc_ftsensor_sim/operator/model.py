"""The simulated person at the handle: sees the GUI (with a delay), decides, pushes, presses.

What the person does (the same behaviour in every task; only what they see differs):

- **reach** (task mode, cone pink): push toward the target pose, force ``K_p e_p`` and torque
  ``K_o log3(R* Rᵀ)`` in the base frame, each saturated at the person's limit (direction
  kept). Once per approach, on coming within ``overshoot_radius``, a lapse may freeze the
  intended wrench for ``overshoot_lapse`` (the person pushes on too long, overshoots, corrects).
- **at the target** (cone green) the person lets go. Collision-free: done (in task P: press
  green to record first). In collision: press red and reshape the arm by hand, except in
  learned mode, where the person expects the arm to reshape itself: they watch it for
  ``watch_time``, and wait as long as the visible rate of clearance says it will be clear
  within what is left of ``patience``; otherwise they press red.
- **reshape** (null space, arm not clear by ``clearance_margin``): push along the elbow's
  self-motion direction ŝ = J_elbow n̂ (n̂ spans the null space of the tip Jacobian), the way
  that increases the clearance, as someone watching the elbow learns in practice. The
  controller maps the handle force to the elbow (q̇ = c_ns N J_elbowᵀ f), so only the
  component along ŝ moves the arm (at the paper's initial configuration a push along x or z
  moves nothing); the person aims ``null_space_aim_error_deg`` off. If the clearance shrinks
  after ``direction_check_time`` they push the other way. Clear: let go; in task P press green
  (record), in N and L press red (back to task mode).

Buttons are pressed ``decision_time`` after the situation was seen; while a press is pending
the hand rests, and a button is not pressed again before its effect could be seen. The
applied wrench is the intended one through a first-order muscle lag, plus physiological
tremor (band-limited around ``tremor_frequency``), a slow additive noise and a slow
signal-dependent noise (see :mod:`.signals`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import Mode
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.scenario import Scenario

from ltsc_ftsensor_sim.operator.params import OperatorParams
from ltsc_ftsensor_sim.operator.signals import NoiseStream

FloatArray = npt.NDArray[np.float64]

RED = "red"  # toggle null space (handle/press "red")
GREEN = "green"  # record the pose (handle/press "green")
_TREMOR_HALF_BAND = 0.5  # Hz: the tremor band is f ± 0.5 Hz
_DIRECTION_STEP = 0.01  # rad along n̂ to see which way the clearance grows
_SHRINK_TOLERANCE = 0.002  # m: a clearance shrinking by more than this is "the wrong way"
_PRESS_GUARD = 0.25  # s beyond the reaction delay before the same button is pressed again


@dataclass(frozen=True, eq=False)
class Observation:
    """What the GUI shows at ``stamp`` (s): the robot, the tip, the status line.

    q: joint configuration (rad, (7,)) — the robot drawn (``joint_states``); tip_position (m)
    and tip_rotation (3, 3) in the base frame (``ee_pose``); mode: ``Mode`` value, target_reached
    (the cone is green), in_collision (the collision warning), record_count (recorded poses):
    ``status``. The target and the obstacles come with the :class:`TaskBrief`.
    """

    stamp: float
    q: FloatArray
    tip_position: FloatArray
    tip_rotation: FloatArray
    mode: int
    target_reached: bool
    in_collision: bool
    record_count: int


@dataclass(frozen=True, eq=False)
class TaskBrief:
    """The instruction for one task: its label (``P``, ``N``, ``L``), the scenario (target
    pose and tolerances, obstacles) and whether to record the final configuration (task P)."""

    label: str
    scenario: Scenario
    record: bool = False


@dataclass(frozen=True)
class ButtonPress:
    """A button pressed at ``stamp`` (s): ``red`` (toggle null space) or ``green`` (record)."""

    stamp: float
    button: str


def self_motion_direction(
    kinematics: RobotKinematics, q: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The unit null-space vector n̂ of the tip Jacobian at ``q`` and the elbow's velocity
    J_elbow n̂ along it (m/rad, base frame); the sign of n̂ is arbitrary."""
    state = kinematics.compute(q)
    null_vector = np.linalg.svd(state.jacobian)[2][-1]
    return null_vector, state.elbow_jacobian @ null_vector


def _saturate(vector: FloatArray, limit: float) -> FloatArray:
    norm = float(np.linalg.norm(vector))
    if norm > limit > 0.0:
        return vector * (limit / norm)
    return vector


class SimulatedOperator:
    """A person at the handle (see the module docstring).

    params: the person; kinematics / collision: the person's picture of the robot (their own
    instances: they see it in the GUI); seed: their tremor, noise and lapses; sample_rate: Hz
    of :meth:`forces`; handle_rotation: handle frame → base frame (3, 3), the mapping the
    person has learned (the controller's ``handle_rotation_rpy``). Not thread-safe.
    """

    def __init__(
        self,
        params: OperatorParams,
        *,
        kinematics: RobotKinematics,
        collision: ArmCollisionModel,
        seed: int | np.random.SeedSequence,
        sample_rate: float = 1000.0,
        handle_rotation: npt.ArrayLike | None = None,
    ) -> None:
        if not (math.isfinite(sample_rate) and sample_rate > 0.0):
            raise ParameterError(f"sample_rate: must be > 0 Hz, got {sample_rate!r}")
        self.params = params
        self._kinematics = kinematics
        self._collision = collision
        self._dt = 1.0 / sample_rate
        rotation = np.eye(3) if handle_rotation is None else np.asarray(handle_rotation, float)
        if rotation.shape != (3, 3):
            raise ParameterError(f"handle_rotation: expected a 3x3 rotation, got {rotation.shape}")
        self._base_to_handle = rotation.T.copy()
        sequence = (
            seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        )
        tremor_seed, floor_seed, motor_seed, choice_seed, task_seed = sequence.spawn(5)
        p = params
        band = (p.tremor_frequency - _TREMOR_HALF_BAND, p.tremor_frequency + _TREMOR_HALF_BAND)
        slow = (0.0, p.noise_bandwidth)
        lever = np.array([1.0, 1.0, 1.0, p.grip_radius, p.grip_radius, p.grip_radius])
        self._tremor = NoiseStream(
            np.random.default_rng(tremor_seed),
            channels=6,
            sample_rate=sample_rate,
            rms=p.tremor_amplitude,
            band=band,
        )
        self._floor = NoiseStream(
            np.random.default_rng(floor_seed),
            channels=6,
            sample_rate=sample_rate,
            rms=p.force_noise,
            band=slow,
        )
        self._motor = NoiseStream(
            np.random.default_rng(motor_seed),
            channels=6,
            sample_rate=sample_rate,
            rms=p.force_noise_fraction,
            band=slow,
        )
        self._lever = lever
        self._rng = np.random.default_rng(choice_seed)  # lapses, aim errors
        self._task_rng = np.random.default_rng(task_seed)  # the person's state per task
        self._task = params
        self._lag = math.exp(-self._dt / p.muscle_time_constant)  # exact first-order step
        self._lag_powers: dict[int, FloatArray] = {}
        self._muscle = np.zeros(6)  # applied wrench without noise, base frame
        self._intent = np.zeros(6)
        self._brief: TaskBrief | None = None
        self._observations: deque[Observation] = deque()
        self._pending: list[ButtonPress] = []
        self._presses: list[ButtonPress] = []
        self._last_press: dict[str, float] = {}
        self._phase = "idle"
        self._reset_task_state()

    def _reset_task_state(self) -> None:
        self._records_at_start: int | None = None
        self._outside_radius = True
        self._lapse_until: float | None = None
        self._arrived: float | None = None
        self._watch: deque[tuple[float, float]] = deque()
        self._push_direction: FloatArray | None = None
        self._push_check: tuple[float, float] | None = None
        self._aim_axis: FloatArray | None = None

    # -- what the person has done -------------------------------------------------------

    @property
    def phase(self) -> str:
        """What the person is doing: idle, reaching, lapse, watching, reshaping, pressing, done."""
        return self._phase

    @property
    def task_params(self) -> OperatorParams:
        """The person in the current task (``params`` with its task-to-task variation)."""
        return self._task

    @property
    def intent(self) -> FloatArray:
        """The intended wrench [f (N); τ (N·m)], base frame (a copy)."""
        return self._intent.copy()

    @property
    def presses(self) -> tuple[ButtonPress, ...]:
        """Every button press so far (all tasks)."""
        return tuple(self._presses)

    # -- the interface ------------------------------------------------------------------

    def begin_task(self, brief: TaskBrief, t: float) -> None:
        """A new task starts at ``t`` (s): forget the last scene, rest the hand."""
        del t  # the person acts on what they see from now on, with their delay
        self._brief = brief
        self._task = self.params.for_task(self._task_rng)
        self._observations.clear()
        self._pending.clear()
        self._last_press.clear()
        self._intent = np.zeros(6)
        self._muscle = np.zeros(6)
        self._phase = "idle"
        self._reset_task_state()

    def observe(self, observation: Observation) -> None:
        """What the GUI showed at ``observation.stamp`` (stamps non-decreasing)."""
        if self._observations and observation.stamp < self._observations[-1].stamp:
            raise ParameterError(
                f"observation stamp went back ({observation.stamp} s < "
                f"{self._observations[-1].stamp} s)"
            )
        self._observations.append(observation)

    def update(self, t: float) -> list[ButtonPress]:
        """Decide at ``t`` (s) from what was shown ``reaction_delay`` ago; the buttons pressed
        now (call it at least every 10 ms, then :meth:`forces` for the samples until the next
        call)."""
        due = [press for press in self._pending if press.stamp <= t]
        if due:
            self._pending = [press for press in self._pending if press.stamp > t]
            for press in due:
                self._last_press[press.button] = press.stamp
            self._presses.extend(due)
        seen = self._perceive(t)
        if seen is None or self._brief is None:
            self._intent[:] = 0.0
            return due
        self._decide(t, seen)
        return due

    def forces(self, n: int) -> FloatArray:
        """The next ``n`` applied wrench samples (n, 6) [f N; τ N·m] in the handle frame."""
        powers = self._lag_powers.get(n)
        if powers is None:
            powers = self._lag ** np.arange(1, n + 1, dtype=np.float64)
            self._lag_powers[n] = powers
        intent = self._intent
        muscle = intent + (self._muscle - intent) * powers[:, None]  # exact lag, intent held
        self._muscle = muscle[-1].copy()
        force = np.linalg.norm(muscle[:, :3], axis=1)
        torque = np.linalg.norm(muscle[:, 3:], axis=1)
        magnitude = np.column_stack([force, force, force, torque, torque, torque])
        wrench = muscle + self._lever * (self._tremor.take(n) + self._floor.take(n))
        wrench += magnitude * self._motor.take(n)
        out = np.empty_like(wrench)
        out[:, :3] = wrench[:, :3] @ self._base_to_handle.T
        out[:, 3:] = wrench[:, 3:] @ self._base_to_handle.T
        return out

    # -- perception and decisions -------------------------------------------------------

    def _perceive(self, t: float) -> Observation | None:
        """The newest observation at least ``reaction_delay`` old."""
        horizon = t - self._task.reaction_delay + 1e-9
        obs = self._observations
        while len(obs) > 1 and obs[1].stamp <= horizon:
            obs.popleft()
        if obs and obs[0].stamp <= horizon:
            return obs[0]
        return None

    def _press(self, t: float, button: str) -> None:
        if any(press.button == button for press in self._pending):
            return
        last = self._last_press.get(button)
        if last is not None and t - last < self._task.reaction_delay + _PRESS_GUARD:
            return  # its effect cannot have been seen yet
        self._pending.append(ButtonPress(t + self._task.decision_time, button))

    def _decide(self, t: float, seen: Observation) -> None:
        brief = self._brief
        assert brief is not None
        if self._records_at_start is None:
            self._records_at_start = seen.record_count
        if self._pending:
            self._intent[:] = 0.0  # the thumb is on a button
            self._phase = "pressing"
            return
        recorded = seen.record_count > self._records_at_start
        if seen.mode == Mode.NULL_SPACE:
            clearance = self._collision.clearance(seen.q, brief.scenario.obstacles)
            if seen.in_collision or clearance < self._task.clearance_margin:
                self._reshape(seen, clearance)
                return
            self._intent[:] = 0.0
            self._push_direction = None
            if brief.record and recorded:
                self._phase = "done"
            elif brief.record and seen.target_reached:
                self._press(t, GREEN)
                self._phase = "pressing"
            else:
                self._press(t, RED)  # back to task mode (to finish, or to reach the cone)
                self._phase = "done" if seen.target_reached else "pressing"
            return
        if not seen.target_reached:
            self._arrived = None
            self._watch.clear()
            self._reach(t, seen)
            return
        self._intent[:] = 0.0
        self._outside_radius = False  # a correction near the target is not a new approach
        if seen.in_collision:
            if self._should_wait(seen):
                self._phase = "watching"
                return
            self._press(t, RED)
            self._phase = "pressing"
            return
        if brief.record and not recorded:
            self._press(t, GREEN)
            self._phase = "pressing"
            return
        self._phase = "done"

    def _reach(self, t: float, seen: Observation) -> None:
        p = self._task
        assert self._brief is not None
        scenario = self._brief.scenario
        if self._lapse_until is not None:
            if t < self._lapse_until:
                self._phase = "lapse"
                return  # intent frozen
            self._lapse_until = None
        position_error = scenario.target_position - seen.tip_position
        distance = float(np.linalg.norm(position_error))
        if distance >= p.overshoot_radius:
            self._outside_radius = True
        elif self._outside_radius:
            self._outside_radius = False  # entered the radius: one chance of a lapse
            if self._rng.random() < p.overshoot_probability and np.any(self._intent):
                self._lapse_until = t + p.overshoot_lapse
                self._phase = "lapse"
                return
        rotation_error = pin.log3(scenario.target_rotation @ seen.tip_rotation.T)
        self._intent[:3] = _saturate(p.position_gain * position_error, p.max_force)
        self._intent[3:] = _saturate(p.orientation_gain * rotation_error, p.max_torque)
        self._phase = "reaching"

    def _should_wait(self, seen: Observation) -> bool:
        """Learned mode, at the target, in collision: watch the arm reshape itself?"""
        if seen.mode != Mode.LEARNED:
            return False  # in naive mode the arm does not move by itself
        brief = self._brief
        assert brief is not None
        clearance = self._collision.clearance(seen.q, brief.scenario.obstacles)
        if self._arrived is None:
            self._arrived = seen.stamp
        watch = self._watch
        watch.append((seen.stamp, clearance))
        p = self._task
        while len(watch) > 1 and watch[1][0] <= seen.stamp - p.watch_time:
            watch.popleft()
        waited = seen.stamp - self._arrived
        if waited < p.watch_time:
            return True  # still looking
        remaining = p.patience - waited
        if remaining <= 0.0:
            return False
        (t0, c0), (t1, c1) = watch[0], watch[-1]
        rate = (c1 - c0) / (t1 - t0) if t1 > t0 else 0.0
        return rate > 0.0 and -clearance / rate <= remaining

    def _reshape(self, seen: Observation, clearance: float) -> None:
        """Null space: push along the elbow's self-motion, the way the clearance grows."""
        p = self._task
        brief = self._brief
        assert brief is not None
        null_vector, elbow_motion = self_motion_direction(self._kinematics, seen.q)
        norm = float(np.linalg.norm(elbow_motion))
        if norm < 1e-9:  # singular: nothing to push along
            self._intent[:] = 0.0
            return
        direction = elbow_motion / norm
        if self._push_direction is None:
            obstacles = brief.scenario.obstacles
            ahead = self._collision.clearance(seen.q + _DIRECTION_STEP * null_vector, obstacles)
            back = self._collision.clearance(seen.q - _DIRECTION_STEP * null_vector, obstacles)
            if back > ahead:
                direction = -direction
            self._push_check = (seen.stamp, clearance)
            axis = self._rng.standard_normal(3)
            self._aim_axis = axis
        elif float(direction @ self._push_direction) < 0.0:
            direction = -direction  # n̂ has no sign of its own: keep going the same way
        check = self._push_check
        if check is not None and seen.stamp - check[0] >= p.direction_check_time:
            if clearance < check[1] - _SHRINK_TOLERANCE:
                direction = -direction  # the elbow goes deeper: the other way
            self._push_check = (seen.stamp, clearance)
        self._push_direction = direction
        aim = self._aim_axis if self._aim_axis is not None else np.array([1.0, 0.0, 0.0])
        across = aim - (aim @ direction) * direction
        across_norm = float(np.linalg.norm(across))
        push = math.cos(p.null_space_aim_error) * direction
        if across_norm > 1e-9:
            push = push + math.sin(p.null_space_aim_error) * across / across_norm
        self._intent[:3] = p.null_space_force * push
        self._intent[3:] = 0.0
        self._phase = "reshaping"
