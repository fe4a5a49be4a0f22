"""``ltsc demo``: the paper scenario with the scripted operator, bounded by --duration, narrates
the status (mode, tip distance to the target, records) and leaves the user's library alone."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from ltsc_cli import STARTUP, Commands

pytestmark = pytest.mark.ros

DURATION = 20.0  # s: the first, naive push of the profile (1 s to 16.5 s)


def test_demo_runs_the_scripted_operator_and_reports_progress(
    ros_graph: Any, tmp_path: Path
) -> None:
    state_home = tmp_path / "state"
    commands = Commands(dict(ros_graph.env, XDG_STATE_HOME=str(state_home)), tmp_path)
    try:
        demo = commands(
            "demo", "--duration", str(DURATION), "--no-gui", "--namespace", ros_graph.namespace
        )
        assert demo.wait(DURATION + STARTUP) == 0, demo.output()
        output = demo.output()
    finally:
        commands.close(failed=ros_graph.failed)
    assert "ltsc demo: scenario 'paper'" in output
    assert "operator paper_demo.yaml" in output
    assert "GUI at" not in output  # --no-gui
    assert f"duration of {DURATION:g} s reached: stopping all nodes" in output
    assert "started ftsensor_sim (pid" in output and "gui_bridge" not in output
    assert re.search(r"\] mode: NAIVE\n", output)
    distances = [float(d) for d in re.findall(r"tip to target ([0-9.]+) cm", output)]
    assert distances, output
    assert max(distances) <= 33.5  # the scenario starts 33.4 cm from the target
    assert distances[-1] < 25.0  # the operator pushed the tip towards the target
    assert distances == sorted(distances, reverse=True)  # straight at it
    assert "target reached in:" in output
    assert not (state_home / "ltsc").exists()  # the demo used a library file of its own
