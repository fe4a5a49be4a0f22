"""Closed-loop simulated operators: a model of a person at the handle (pure Python, no rclpy).

The person looks at what the GUI shows, with a reaction delay, and pushes the handle and
presses its two buttons; they are not a script of fixed forces. Modules:

- :mod:`.params`: :class:`OperatorParams` (one person; every field a ``param(...)`` with its
  unit) and :class:`OperatorPopulation` (a distribution per field; ``draw(seed)`` is one
  reproducible participant; ``DEFAULT_POPULATION``).
- :mod:`.model`: :class:`SimulatedOperator`, the behaviour (reach, let go at the cone, watch,
  reshape in null space along the elbow's self-motion, press buttons) and the hand (muscle
  lag, tremor, noise); :class:`Observation`, :class:`TaskBrief`, :class:`ButtonPress`.
- :mod:`.signals`: the seeded band-limited noise streams (tremor 8–12 Hz, slow noises).
- :mod:`.closed_loop`: :class:`OfflineSession`, the loop person → Mini45 → 100 ms median →
  ``LearnedTaskSpaceController`` at 1 kHz → observation → person, with the task tracker of
  ``ltsc_control.core.task``.
- :mod:`.study`: the in-silico study (``ltsc study simulate``): the paper's protocol per
  simulated participant, the study CSV, the per-participant table.

The interface (the same code offline and, later, in the node graph)
--------------------------------------------------------------------
Construction: ``SimulatedOperator(params, kinematics=..., collision=..., seed=...,
sample_rate=1000.0, handle_rotation=R_handle_to_base)``; the person's own
``RobotKinematics`` / ``ArmCollisionModel`` (what they see drawn: the arm's shape from the
joints, the obstacles).

Per task: ``begin_task(TaskBrief(label, scenario, record), t)``; the brief carries what the
person is told and sees all along: the target cone (pose, tolerances) and the obstacles of
the scenario, and whether to record (task P).

Inputs, as often as they come (stamps in s, non-decreasing): ``observe(Observation(stamp, q,
tip_position, tip_rotation, mode, target_reached, in_collision, record_count))``. In the
graph these are the newest ``joint_states`` (q), ``ee_pose`` (tip) and ``status`` (mode,
target_reached, in_collision, recorded_count), stamped with their header stamps; the
scenario is the one the GUI draws. Offline the loop builds them from the controller's state
every 10 ms.

Decisions: ``update(t) -> list[ButtonPress]`` at least every 10 ms; it acts on the newest
observation at least ``reaction_delay`` old and returns the buttons pressed at ``t``
(``"red"``: toggle null space, ``"green"``: record). In the graph each press becomes a
``handle/press`` request (the handle simulator forwards it as the physical buttons are);
offline the loop calls ``toggle_space`` / ``make_record``.

Output: ``forces(n) -> (n, 6)``: the applied wrench [f N; τ N·m] in the handle frame for the
next ``n`` samples at ``sample_rate``, the input the handle simulator measures with its Mini45
model (1 kHz, ``handle/wrench_raw``, then the median filter). Offline ``n`` is the number of
controller cycles until the next ``update``; in the node it is the samples of one wake-up.

Nothing here blocks, sleeps or reads a clock: time is what the caller passes, so the same
code runs in simulated time (fast) and in real time.
"""

from __future__ import annotations

from ltsc_ftsensor_sim.operator.model import (
    GREEN,
    RED,
    ButtonPress,
    Observation,
    SimulatedOperator,
    TaskBrief,
    self_motion_direction,
)
from ltsc_ftsensor_sim.operator.params import (
    DEFAULT_POPULATION,
    Distribution,
    OperatorParams,
    OperatorPopulation,
)

__all__ = [
    "DEFAULT_POPULATION",
    "GREEN",
    "RED",
    "ButtonPress",
    "Distribution",
    "Observation",
    "OperatorParams",
    "OperatorPopulation",
    "SimulatedOperator",
    "TaskBrief",
    "self_motion_direction",
]
