"""Shared test configuration: make the three Python packages importable from the source tree."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
for package_dir in ("ltsc_control", "ltsc_ftsensor_sim", "ltsc_gui_bridge"):
    path = str(ROOT / package_dir)
    if path not in sys.path:
        sys.path.insert(0, path)


def pytest_sessionstart(session: object) -> None:
    """Compile (first run after a checkout, ~10 s) or load the numba-compiled control cycle
    once, before any test starts a controller node that would otherwise compile it while a
    test waits for it to come up."""
    from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController

    LearnedTaskSpaceController.from_params(ControllerParams(), [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])


_exit_status: list[int] = []


def pytest_sessionfinish(session: object, exitstatus: int) -> None:
    _exit_status.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: object) -> None:
    """Leave without interpreter finalization once pytest is done, keeping its exit status,
    when this process used rclpy: every test module closes its executors and contexts (see
    tests/ros/ros_graph.py), yet a CI run once ended "854 passed" and then aborted in a C++
    destructor at exit ("terminate called without an active exception", the rclpy
    EventsExecutor's, as the controller node had; it leaves the same way)."""
    if "rclpy" in sys.modules and _exit_status:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit_status[-1])
