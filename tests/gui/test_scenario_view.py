"""The drawable part of a scenario: obstacle spheres and the target pose, default file."""

from __future__ import annotations

import numpy as np
import pytest
from ltsc_control.core.errors import ScenarioError
from ltsc_control.core.scenario import load_scenario
from ltsc_gui_bridge.scenario_view import default_scenario_file, load_scenario_view


def test_default_is_the_paper_scenario_with_its_spheres_and_target():
    view = load_scenario_view("")
    scenario = load_scenario(default_scenario_file())
    assert view.name == scenario.name == "paper"
    assert len(view.obstacles) == len(scenario.obstacles) > 0
    for drawn, obstacle in zip(view.obstacles, scenario.obstacles, strict=True):
        assert drawn.center == pytest.approx(tuple(obstacle.center))
        assert drawn.radius == obstacle.radius
    assert view.target.position == pytest.approx(scenario.target_position)
    assert view.target.rotation == pytest.approx(scenario.target_rotation)
    assert np.linalg.det(view.target.rotation) == pytest.approx(1.0)


def test_a_missing_file_names_it(tmp_path):
    with pytest.raises(ScenarioError, match=r"nope\.yaml"):
        load_scenario_view(str(tmp_path / "nope.yaml"))
