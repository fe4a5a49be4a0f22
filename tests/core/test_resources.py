"""ltsc_control.resources: package share files and scenario parameter values."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from ltsc_control.core.errors import ScenarioError
from ltsc_control.resources import resolve_scenario_file

ROOT = Path(__file__).resolve().parents[2]


def test_scenario_values_empty_package_and_file() -> None:
    assert resolve_scenario_file("") is None
    packaged = resolve_scenario_file("package://ltsc_control/scenarios/paper.yaml")
    assert packaged is not None
    assert packaged.read_bytes() == (ROOT / "ltsc_control/scenarios/paper.yaml").read_bytes()
    plain = resolve_scenario_file("some/dir/s.yaml")
    assert plain == Path.cwd() / "some/dir/s.yaml"
    assert resolve_scenario_file("~/s.yaml") == Path.home() / "s.yaml"


def test_a_missing_packaged_scenario_is_a_scenario_error_naming_the_value() -> None:
    with pytest.raises(
        ScenarioError, match=re.escape("package://ltsc_control/scenarios/nope.yaml")
    ):
        resolve_scenario_file("package://ltsc_control/scenarios/nope.yaml")
    with pytest.raises(ScenarioError, match="no_such_package"):
        resolve_scenario_file("package://no_such_package/x.yaml")
