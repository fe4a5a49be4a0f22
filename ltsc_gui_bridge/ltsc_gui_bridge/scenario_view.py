"""What the visualization draws of a scenario: its obstacle spheres and its target tip pose.

The scenario itself is ``ltsc_control.core.scenario`` (file format, validation); this only
reads it into the plain types of :mod:`ltsc_gui_bridge.markers`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from ltsc_control.core.errors import ScenarioError
from ltsc_control.core.scenario import Scenario, load_scenario
from ltsc_control.resources import ResourceNotFoundError, resource_path

from ltsc_gui_bridge.markers import Obstacle, TargetPose

DEFAULT_SCENARIO = "scenarios/paper.yaml"  # in ltsc_control's share folder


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


def load_scenario_view(path: str) -> ScenarioView:
    """Load ``path``, or the default scenario (``scenarios/paper.yaml``) for an empty path.

    Raises ScenarioError naming the file and the field.
    """
    file = Path(path).expanduser() if path else default_scenario_file()
    return view_of(load_scenario(file), str(file))


def default_scenario_file() -> Path:
    """``ltsc_control``'s paper scenario (checkout or share folder)."""
    try:
        return resource_path("ltsc_control", DEFAULT_SCENARIO)
    except ResourceNotFoundError as exc:
        raise ScenarioError(f"scenario_file: empty and no default scenario: {exc}") from exc
