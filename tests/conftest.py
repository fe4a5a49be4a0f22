"""Shared test configuration: make the three Python packages importable from the source tree."""

from __future__ import annotations

import sys
from pathlib import Path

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
