"""ftsensor_sim.yaml lists exactly the declared defaults of the handle simulator's parameters."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import describe, from_mapping, to_mapping
from ltsc_ftsensor_sim.params import FtSensorSimParams
from ltsc_ftsensor_sim.sensor.median_filter import MedianFilterParams
from ltsc_ftsensor_sim.sensor.mini45 import Mini45Params

YAML = Path(__file__).resolve().parents[2] / "ltsc_ftsensor_sim" / "config" / "ftsensor_sim.yaml"
NODE_KEY = "/**/ftsensor_sim"
CLASSES = (FtSensorSimParams, Mini45Params, MedianFilterParams)  # as the node declares them


def _file_values() -> dict:
    data = yaml.safe_load(YAML.read_text(encoding="utf-8"))
    assert list(data) == [NODE_KEY]
    assert list(data[NODE_KEY]) == ["ros__parameters"]
    return data[NODE_KEY]["ros__parameters"]


def test_node_declares_these_classes() -> None:
    from ltsc_ftsensor_sim.ftsensor_sim_node import PARAMETER_CLASSES

    assert PARAMETER_CLASSES == CLASSES


def test_parameter_names_are_unique_across_the_classes() -> None:
    names = [info.name for cls in CLASSES for info in describe(cls)]
    assert len(names) == len(set(names))


def test_yaml_equals_the_declared_defaults() -> None:
    expected: dict = {}
    for cls in CLASSES:
        expected.update(to_mapping(cls()))
    assert _file_values() == expected
    assert list(_file_values()) == list(expected)  # same order: grouped by class


def test_yaml_values_validate() -> None:
    values = _file_values()
    for cls in CLASSES:
        names = {info.name for info in describe(cls)}
        assert from_mapping(cls, {k: v for k, v in values.items() if k in names}) == cls()


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"input_source": "keyboard"}, "input_source: must be one of"),
        ({"input_source": "profile"}, "profile_file: input_source 'profile' needs"),
        ({"applied_wrench_timeout": 0.0}, "applied_wrench_timeout"),
        ({"service_timeout": -1.0}, "service_timeout"),
        ({"max_catch_up": -1}, "max_catch_up"),
        ({"frame": "x"}, "frame: unknown parameter"),
    ],
)
def test_bad_values_are_refused_naming_the_parameter(values: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        from_mapping(FtSensorSimParams, values)


def test_profile_input_with_a_file_is_accepted() -> None:
    params = from_mapping(FtSensorSimParams, {"input_source": "profile", "profile_file": "a.yaml"})
    assert (params.input_source, params.profile_file) == ("profile", "a.yaml")
