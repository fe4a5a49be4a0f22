"""The control loop's rules (nodes/control_cycle.py) without rclpy: the watchdog, the limit
latch, the output schedule and the status assembly."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController, StepResult
from ltsc_control.core.modes import Mode
from ltsc_control.core.scenario import load_scenario
from ltsc_control.nodes.control_cycle import (
    LimitLatch,
    RateSchedule,
    WrenchWatchdog,
    status_flags,
)
from ltsc_control.resources import resource_path

MS = 1_000_000  # ns
TIMEOUT = 50 * MS  # the default wrench_timeout


def test_the_rules_import_no_rclpy() -> None:
    code = "import sys, ltsc_control.nodes.control_cycle; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_watchdog_keeps_the_newest_sample_for_the_timeout_then_zero() -> None:
    dog = WrenchWatchdog(TIMEOUT)
    wrench, stale = dog.update(None, 0)
    assert stale and not wrench.any() and not wrench.flags.writeable
    assert dog.stale_message(0) == "input stale: no handle/wrench received yet"
    push = np.array([5.0, 0.0, -1.0, 0.0, 0.1, 0.0])
    t0 = 10 * MS
    assert dog.update(push, t0) == (push, False)
    assert dog.stale_message(t0) == ""
    for now in (t0 + MS, t0 + TIMEOUT):  # fresh up to the timeout itself, counted from t0
        wrench, stale = dog.update(None, now)
        assert wrench is push and not stale
    wrench, stale = dog.update(None, t0 + TIMEOUT + 1)
    assert stale and not wrench.any()
    assert dog.stale_message(t0 + 123 * MS) == "input stale: no fresh handle/wrench for 0.123 s"
    newer = np.ones(6)
    assert dog.update(newer, t0 + 200 * MS) == (newer, False)  # a new sample: fresh again
    dog.timeout_ns = 10 * MS  # wrench_timeout changed at run time
    assert dog.update(None, t0 + 211 * MS)[1]


def _result(joint: bool = False, workspace: bool = False, null_space: bool = False) -> StepResult:
    return StepResult(
        q_cmd=np.zeros(7),
        qdot=np.zeros(7),
        twist=np.zeros(6),
        joint_limit=joint,
        workspace_limit=workspace,
        null_space_limit=null_space,
        input_rejected=False,
    )


def test_limit_latch_reports_every_limit_since_the_last_take() -> None:
    latch = LimitLatch()
    assert latch.take() == (False, False, False)
    for result in (_result(joint=True), _result(), _result(null_space=True), _result()):
        latch.add(result)
    assert latch.take() == (True, False, True)
    assert latch.take() == (False, False, False)  # cleared by the take
    latch.add(_result(workspace=True))
    assert latch.take() == (False, True, False)


def test_rate_schedule_lands_on_every_nth_cycle_despite_jitter() -> None:
    period = MS  # 1 kHz loop
    rng = np.random.default_rng(1)
    schedule = RateSchedule()
    due = [
        i
        for i in range(1000)
        if schedule.due(10**9 + i * period + int(rng.integers(-200_000, 200_000)), 250.0, period)
    ]
    assert due[0] == 0
    assert np.diff(due).tolist() == [4] * (len(due) - 1)  # 250 Hz: every 4th cycle
    assert len(due) == 250
    fast = RateSchedule()
    assert all(fast.due(i * period, 10_000.0, period) for i in range(100))  # above the loop rate
    slow = RateSchedule()
    assert [i for i in range(300) if slow.due(i * period, 100.0, period)] == [0, 10, 20] + [
        i for i in range(30, 300, 10)
    ]


@dataclass
class _Counters:
    rejected: int = 0
    malformed: int = 0
    last_error: str = ""


@pytest.fixture(scope="module")
def paper():
    return load_scenario(resource_path("ltsc_control", "scenarios/paper.yaml"))


def test_status_flags_assemble_mode_scenario_input_and_limits(paper) -> None:
    params = ControllerParams()
    at_target = LearnedTaskSpaceController.from_params(
        params, paper.reference_configuration, mode=Mode.LEARNED
    )
    collision = ArmCollisionModel.from_kinematics(at_target.kinematics)
    dog = WrenchWatchdog(TIMEOUT)
    dog.update(np.zeros(6), 0)
    flags = status_flags(
        at_target,
        scenario=paper,
        collision=collision,
        watchdog=dog,
        stale=False,
        wrench_input=_Counters(rejected=3),
        limits=(True, False, True),
        now_ns=MS,
    )
    assert (flags.mode, flags.recorded_count, flags.scenario) == (Mode.LEARNED, 0, paper.name)
    assert flags.target_reached and not flags.in_collision  # the scenario's proof
    assert (flags.joint_limit, flags.workspace_limit, flags.null_space_limit) == (
        True,
        False,
        True,
    )
    assert not flags.input_stale and flags.rejected_wrenches == 3 and flags.message == ""
    at_start = LearnedTaskSpaceController.from_params(params, paper.initial_configuration)
    counters = _Counters(rejected=5, malformed=2, last_error="too short")
    flags = status_flags(
        at_start,
        scenario=paper,
        collision=collision,
        watchdog=dog,
        stale=True,
        wrench_input=counters,
        limits=(False, False, False),
        now_ns=TIMEOUT + 2 * MS,
    )
    assert not flags.target_reached and flags.input_stale and flags.mode == Mode.NAIVE
    assert flags.message == (
        "input stale: no fresh handle/wrench for 0.052 s; 2 malformed handle/wrench "
        "messages rejected (last: too short)"
    )
    flags = status_flags(
        at_start,
        scenario=None,
        collision=collision,
        watchdog=WrenchWatchdog(TIMEOUT),
        stale=True,
        wrench_input=_Counters(),
        limits=(False, False, False),
        now_ns=0,
    )
    assert (flags.target_reached, flags.in_collision, flags.scenario) == (False, False, "")
    assert flags.message == "input stale: no handle/wrench received yet"
