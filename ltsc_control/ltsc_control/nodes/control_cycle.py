"""The rules of one control-loop cycle between reading the input and writing the outputs.

``ControllerNode._run_loop`` is read → rule → write (as ros2_controllers' admittance
controller's update): it takes the pending ``handle/wrench`` samples
(:class:`~ltsc_control.nodes.wrench_input.WrenchInput`), asks these rules what the law gets
and what the outputs say, steps the controller and publishes. Here, without rclpy (tested
directly, ``tests/nodes/test_control_cycle.py``):

- :class:`WrenchWatchdog`: the newest finite wrench until ``wrench_timeout`` has passed
  since the cycle that took it, then zero and ``input_stale``;
- :class:`LimitLatch`: any joint / workspace / null-space limit since the last status;
- :class:`RateSchedule`: when ``ee_pose`` and ``status`` are due at their rates;
- :func:`status_flags`: what ``ControllerStatus`` reports besides the loop timing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from ltsc_control.conversions import StatusFlags
from ltsc_control.core.scenario import Scenario, target_reached

if TYPE_CHECKING:
    from ltsc_control.core.collision import ArmCollisionModel
    from ltsc_control.core.controller import LearnedTaskSpaceController, StepResult

__all__ = ["InputCounters", "LimitLatch", "RateSchedule", "WrenchWatchdog", "status_flags"]

FloatArray = npt.NDArray[np.float64]


class WrenchWatchdog:
    """The wrench the law gets: the newest finite sample, or zero once it is stale.

    timeout_ns: a sample is fresh for this long (ns) after the cycle that took it
    (``wrench_timeout``; settable, e.g. after a parameter change). Before any sample the
    input is stale. Not thread-safe: the control loop's.
    """

    def __init__(self, timeout_ns: float) -> None:
        self.timeout_ns = timeout_ns
        self.latest: tuple[FloatArray, int] | None = None  # (wrench, cycle ns that took it)
        self._zero = np.zeros(6)
        self._zero.setflags(write=False)

    def update(self, taken: FloatArray | None, now_ns: int) -> tuple[FloatArray, bool]:
        """(wrench for the law, stale) in the cycle at ``now_ns``; ``taken``: the newest finite
        wrench taken in this cycle, or None."""
        if taken is not None:
            self.latest = (taken, now_ns)
        latest = self.latest
        if latest is None or now_ns - latest[1] > self.timeout_ns:
            return self._zero, True
        return latest[0], False

    def stale_message(self, now_ns: int) -> str:
        """Why the input is stale at ``now_ns``, or '' while it is fresh."""
        if self.latest is None:
            return "input stale: no handle/wrench received yet"
        age = now_ns - self.latest[1]
        if age > self.timeout_ns:
            return f"input stale: no fresh handle/wrench for {age * 1e-9:.3f} s"
        return ""


class LimitLatch:
    """Whether a joint, workspace or null-space limit acted in any cycle since the last
    :meth:`take` (a status at 100 Hz reports every limit of the 1 kHz cycles)."""

    __slots__ = ("joint", "null_space", "workspace")

    def __init__(self) -> None:
        self.joint = self.workspace = self.null_space = False

    def add(self, result: StepResult) -> None:
        """Latch the limits of one cycle's result."""
        self.joint |= result.joint_limit
        self.workspace |= result.workspace_limit
        self.null_space |= result.null_space_limit

    def take(self) -> tuple[bool, bool, bool]:
        """(joint, workspace, null space) since the last take; then all clear."""
        latched = (self.joint, self.workspace, self.null_space)
        self.joint = self.workspace = self.null_space = False
        return latched


class RateSchedule:
    """When a rate-limited output is due: at most ``rate_hz``, on loop cycles.

    The next one is due one rate period after the last, less half a loop period, so a
    rate that divides the loop rate lands on every n-th cycle despite jitter. The first
    call is always due. The rate may change between calls (a parameter).
    """

    __slots__ = ("_next_ns",)

    def __init__(self) -> None:
        self._next_ns = 0

    def due(self, now_ns: int, rate_hz: float, period_ns: int) -> bool:
        """True if the output is due in the cycle at ``now_ns`` (and schedules the next)."""
        if now_ns < self._next_ns:
            return False
        self._next_ns = now_ns + int(1e9 / rate_hz) - period_ns // 2
        return True


class InputCounters(Protocol):
    """What the status reports of the wrench input (:class:`WrenchInput` has these)."""

    rejected: int
    malformed: int
    last_error: str


def status_flags(
    controller: LearnedTaskSpaceController,
    *,
    scenario: Scenario | None,
    collision: ArmCollisionModel,
    watchdog: WrenchWatchdog,
    stale: bool,
    wrench_input: InputCounters,
    limits: tuple[bool, bool, bool],
    now_ns: int,
) -> StatusFlags:
    """Everything ``ControllerStatus`` says besides timing, for the cycle at ``now_ns``.

    scenario: target_reached and in_collision are its (False without one); limits: the
    latched (joint, workspace, null space); stale: the watchdog's verdict of this cycle.
    """
    state = controller.state
    reached = collision_now = False
    if scenario is not None:
        reached = target_reached(state.tip_position, state.tip_rotation, scenario)
        collision_now = collision.in_collision(state.q, scenario.obstacles)
    message = watchdog.stale_message(now_ns) if stale else ""
    if stale and wrench_input.malformed:
        message += (
            f"; {wrench_input.malformed} malformed handle/wrench messages rejected "
            f"(last: {wrench_input.last_error})"
        )
    joint, workspace, null_space = limits
    return StatusFlags(
        mode=int(controller.mode),
        joint_limit=joint,
        workspace_limit=workspace,
        null_space_limit=null_space,
        recorded_count=controller.record_count,
        target_reached=reached,
        in_collision=collision_now,
        input_stale=stale,
        rejected_wrenches=wrench_input.rejected,
        scenario=scenario.name if scenario else "",
        message=message,
    )
