"""wrench_filter.yaml, netft_rdt.yaml: the declared defaults; bad values name the parameter."""

from __future__ import annotations

import pytest
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import from_mapping
from ltsc_ftsensor_sim.netft.params import NetFtRdtParams
from ltsc_ftsensor_sim.wrench_filter_params import WrenchFilterNodeParams


def test_the_optional_nodes_are_known_with_their_descriptions() -> None:
    """ltsc params (dump, defaults) and tests/nodes/test_params_yaml.py cover them."""
    from ltsc_control.cli.launch import known_nodes

    from ltsc_ftsensor_sim import netft_rdt_node, wrench_filter_node

    names = {node.name: node for node in known_nodes()}
    assert names["wrench_filter"] is wrench_filter_node.DESCRIPTION
    assert names["netft_rdt"] is netft_rdt_node.DESCRIPTION
    assert wrench_filter_node.DESCRIPTION.executable == "wrench_filter_node"
    assert netft_rdt_node.DESCRIPTION.parameter_classes == (NetFtRdtParams,)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"address": ""}, "address: expected an IPv4 address or host name"),
        ({"address": "192.168.1.1 "}, "address: expected"),
        ({"port": 0}, "port: must be >= 1"),
        ({"port": 70000}, "port: must be <= 65535"),
        ({"counts_per_force": 0.0}, "counts_per_force: must be > 0"),
        ({"counts_per_torque": -1e6}, "counts_per_torque: must be > 0"),
        ({"publish_decimation": 0}, "publish_decimation: must be >= 1"),
        ({"stale_timeout": 0.0}, "stale_timeout: must be > 0"),
        ({"bias_on_start": 1}, "bias_on_start: expected true or false"),
        ({"ip": "x"}, "ip: unknown parameter"),
    ],
)
def test_bad_netft_values_are_refused_naming_the_parameter(values: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        from_mapping(NetFtRdtParams, values)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"poll_period": 0.0}, "poll_period: must be > 0"),
        ({"input_depth": 0}, "input_depth: must be >= 1"),
        ({"output_decimation": 0}, "output_decimation: must be >= 1"),
        ({"status_rate": 0.0}, "status_rate: must be >= 0.1"),
        ({"rate_tolerance": 0.0}, "rate_tolerance: must be > 0"),
    ],
)
def test_bad_filter_node_values_are_refused_naming_the_parameter(values: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        from_mapping(WrenchFilterNodeParams, values)


def test_the_calibration_becomes_the_counts_scale() -> None:
    params = NetFtRdtParams(counts_per_force=16.0, counts_per_torque=752.0)
    assert params.scale().to_wrench((16, 0, 0, 752, 0, 0)) == (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
