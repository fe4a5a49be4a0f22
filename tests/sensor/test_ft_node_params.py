"""wrench_filter.yaml, netft_rdt.yaml: the declared defaults; bad values name the parameter."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import describe, from_mapping, to_mapping
from ltsc_ftsensor_sim.netft.params import NetFtRdtParams
from ltsc_ftsensor_sim.params_yaml import (
    GENERATED,
    NETFT_RDT,
    WRENCH_FILTER,
    NodeFacts,
    render_defaults,
)
from ltsc_ftsensor_sim.wrench_filter_params import WrenchFilterNodeParams

CONFIG = Path(__file__).resolve().parents[2] / "ltsc_ftsensor_sim" / "config"


@pytest.mark.parametrize("node", GENERATED, ids=lambda n: n.name)
def test_committed_yaml_is_the_rendered_defaults(node: NodeFacts) -> None:
    path = CONFIG / Path(node.params_file).name
    assert path.read_text(encoding="utf-8") == render_defaults(node), (
        f"{path.name} is stale: run `python -m ltsc_ftsensor_sim.params_yaml`"
    )


@pytest.mark.parametrize("node", GENERATED, ids=lambda n: n.name)
def test_yaml_values_are_the_defaults_and_validate(node: NodeFacts) -> None:
    facts = node
    path = CONFIG / Path(facts.params_file).name
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    values = data[f"/**/{facts.name}"]["ros__parameters"]
    expected: dict = {}
    for cls in facts.classes:
        expected.update(to_mapping(cls()))
        names = {info.name for info in describe(cls)}
        assert from_mapping(cls, {k: v for k, v in values.items() if k in names}) == cls()
    assert values == expected
    names = [info.name for cls in facts.classes for info in describe(cls)]
    assert len(names) == len(set(names)), "a name declared twice in one node"


def test_the_nodes_declare_their_facts() -> None:
    from ltsc_ftsensor_sim import netft_rdt_node, wrench_filter_node

    declared = {
        node.NODE_NAME: node.PARAMETER_CLASSES for node in (wrench_filter_node, netft_rdt_node)
    }
    assert declared == {
        WRENCH_FILTER.name: WRENCH_FILTER.classes,
        NETFT_RDT.name: NETFT_RDT.classes,
    }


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
