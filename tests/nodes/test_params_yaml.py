"""Every node's defaults YAML holds exactly its description's dataclass defaults (no drift):
the committed file is what `ltsc params defaults` writes, and rcl-typed (floats as floats)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
import yaml
from ltsc_control.cli.launch import graph, known_nodes
from ltsc_control.cli.params_dump import defaults_path
from ltsc_control.core.params import describe, from_mapping, param, validate_fields
from ltsc_control.nodes.description import NodeDescription, parameter_names
from ltsc_control.nodes.params_yaml import defaults, render

NODES = {node.name: node for node in known_nodes()}


def _values(node: NodeDescription) -> dict:
    data = yaml.safe_load(defaults_path(node).read_text(encoding="utf-8"))
    assert list(data) == [f"/**/{node.name}"]
    assert list(data[f"/**/{node.name}"]) == ["ros__parameters"]
    values: dict = data[f"/**/{node.name}"]["ros__parameters"]
    return values


def test_the_graph_is_the_four_nodes_in_start_order() -> None:
    assert [node.name for node in graph()] == ["ftsensor_sim", "controller", "state", "gui_bridge"]
    assert list(NODES) == [node.name for node in graph()] + ["wrench_filter", "netft_rdt"]
    for node in NODES.values():
        assert node.defaults_file == f"config/{node.name}.yaml"


@pytest.mark.parametrize("name", sorted(NODES))
def test_yaml_equals_the_dataclass_defaults(name: str) -> None:
    node = NODES[name]
    values = _values(node)
    assert values == defaults(node.parameter_classes)
    assert list(values) == list(node.parameter_names)  # grouped by class, in order
    for cls in node.parameter_classes:  # every value is valid for its declaration
        names = {info.name for info in describe(cls)}
        assert from_mapping(cls, {k: v for k, v in values.items() if k in names}) == cls()


@pytest.mark.parametrize("name", sorted(NODES))
def test_yaml_is_what_the_generator_writes(name: str) -> None:
    node = NODES[name]
    assert defaults_path(node).read_text(encoding="utf-8") == render(node), (
        f"{node.defaults_file} of {node.package} is stale: run `ltsc params defaults`"
    )


@pytest.mark.parametrize("name", sorted(NODES))
def test_floats_are_written_as_floats(name: str) -> None:
    # A ROS double parameter refuses an integer: 1 instead of 1.0 would fail at start-up.
    node = NODES[name]
    values = _values(node)
    for info in node.parameters():
        if isinstance(info.default, float):
            assert isinstance(values[info.name], float), info.name
            assert math.isfinite(values[info.name]), info.name


@dataclass(frozen=True)
class _First:
    rate: float = param(2.0, unit="Hz", description="how often")
    shared: int = param(1, unit="", description="first declaration")

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class _Second:
    shared: int = param(7, unit="", description="second declaration")
    name: str = param("x", unit="", description="a word")

    def __post_init__(self) -> None:
        validate_fields(self)


def test_render_groups_by_class_declares_a_shared_name_once_and_marks_read_only() -> None:
    node = NodeDescription("demo", "pkg", "demo_node", (_First, _Second), read_only=("name",))
    text = render(node)
    data = yaml.safe_load(text)
    assert data == {"/**/demo": {"ros__parameters": {"rate": 2.0, "shared": 1, "name": "x"}}}
    assert text.index("# --- _First") < text.index("rate:") < text.index("# --- _Second")
    assert "a word (read-only: set at start-up)" in text
    assert "ros2 run pkg demo_node --ros-args --params-file demo.yaml" in text
    assert parameter_names(_First, _Second) == ("rate", "shared", "name")
    with pytest.raises(ValueError, match="read-only parameter 'nope'"):
        NodeDescription("demo", "pkg", "demo_node", (_First,), read_only=("nope",))
