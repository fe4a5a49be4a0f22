"""The drawable part of a scenario: obstacle spheres and the target pose."""

from __future__ import annotations

import numpy as np
import pytest
from ltsc_control.core.errors import ScenarioError
from ltsc_control.core.scenario import load_scenario
from ltsc_control.resources import resource_path
from ltsc_gui_bridge.scenario_view import load_scenario_view


def test_paper_scenario_gives_its_spheres_and_target():
    path = resource_path("ltsc_control", "scenarios/paper.yaml")
    view = load_scenario_view(path)
    scenario = load_scenario(path)
    assert view.name == scenario.name == "paper" and view.path == str(path)
    assert len(view.obstacles) == len(scenario.obstacles) > 0
    for drawn, obstacle in zip(view.obstacles, scenario.obstacles, strict=True):
        assert drawn.center == pytest.approx(tuple(obstacle.center))
        assert drawn.radius == obstacle.radius
    assert view.target.position == pytest.approx(scenario.target_position)
    assert view.target.rotation == pytest.approx(scenario.target_rotation)
    assert np.linalg.det(view.target.rotation) == pytest.approx(1.0)


def test_a_missing_file_names_it(tmp_path):
    with pytest.raises(ScenarioError, match=r"nope\.yaml"):
        load_scenario_view(tmp_path / "nope.yaml")
