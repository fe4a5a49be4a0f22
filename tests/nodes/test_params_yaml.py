"""The nodes' default YAML files hold exactly the parameter dataclass defaults (no drift)."""

from __future__ import annotations

import math

import pytest
import yaml
from ltsc_control.core.params import describe, from_mapping
from ltsc_control.nodes.params_yaml import config_dir, defaults, node_parameter_classes, render


@pytest.mark.parametrize("node", sorted(node_parameter_classes()))
def test_yaml_equals_dataclass_defaults(node: str) -> None:
    file_name, classes = node_parameter_classes()[node]
    data = yaml.safe_load((config_dir() / file_name).read_text(encoding="utf-8"))
    assert list(data) == [f"/**/{node}"]
    values = data[f"/**/{node}"]["ros__parameters"]
    assert values == defaults(classes)
    for cls in classes:  # every value is valid for its declaration
        names = {info.name for info in describe(cls)}
        from_mapping(cls, {k: v for k, v in values.items() if k in names})


@pytest.mark.parametrize("node", sorted(node_parameter_classes()))
def test_yaml_is_what_the_generator_writes(node: str) -> None:
    file_name, classes = node_parameter_classes()[node]
    executable = f"{node}_node"
    text = (config_dir() / file_name).read_text(encoding="utf-8")
    assert text == render(node, classes, executable), (
        f"{file_name} is stale: run python -m ltsc_control.nodes.params_yaml"
    )


def test_floats_are_written_as_floats() -> None:
    # A ROS double parameter refuses an integer: 1 instead of 1.0 would fail at start-up.
    for node, (file_name, classes) in node_parameter_classes().items():
        values = yaml.safe_load((config_dir() / file_name).read_text())[f"/**/{node}"]
        for cls in classes:
            for info in describe(cls):
                value = values["ros__parameters"][info.name]
                if isinstance(info.default, float):
                    assert isinstance(value, float) and math.isfinite(value), info.name
