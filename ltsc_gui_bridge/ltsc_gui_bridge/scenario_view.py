"""What the visualization draws of a scenario: its obstacle spheres and its target tip pose.

The scenario itself is ``ltsc_control.core.scenario`` (file format, validation); this only
reads it into the plain types of :mod:`ltsc_gui_bridge.markers`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from ltsc_control.core.scenario import Scenario, load_scenario

from ltsc_gui_bridge.markers import Obstacle, TargetPose


@dataclass(frozen=True)
class ScenarioView:
    """name; path: the file it came from; obstacles and target in the base frame."""

    name: str
    path: str
    obstacles: tuple[Obstacle, ...]
    target: TargetPose


def view_of(scenario: Scenario, path: str = "") -> ScenarioView:
    """The drawable part of a loaded scenario."""
    return ScenarioView(
        name=scenario.name,
        path=path or scenario.source,
        obstacles=tuple(
            Obstacle(center=(float(c[0]), float(c[1]), float(c[2])), radius=o.radius)
            for o in scenario.obstacles
            for c in (o.center,)
        ),
        target=TargetPose(
            position=np.array(scenario.target_position, dtype=np.float64),
            rotation=np.array(scenario.target_rotation, dtype=np.float64),
        ),
    )


def load_scenario_view(path: str | os.PathLike[str]) -> ScenarioView:
    """Load the scenario file ``path``; raises ScenarioError naming the file and the field."""
    return view_of(load_scenario(path), str(path))
