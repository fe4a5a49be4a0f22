"""The handle simulator's parameters: unique names, bad values refused naming them (the
defaults YAML is checked with every node's in tests/nodes/test_params_yaml.py)."""

from __future__ import annotations

import pytest
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import describe, from_mapping
from ltsc_ftsensor_sim.ftsensor_sim_node import DESCRIPTION
from ltsc_ftsensor_sim.params import FtSensorSimParams

CLASSES = DESCRIPTION.parameter_classes


def test_parameter_names_are_unique_across_the_classes() -> None:
    names = [info.name for cls in CLASSES for info in describe(cls)]
    assert len(names) == len(set(names))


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
