"""The force/torque nodes' facts (node name, executable, defaults file, parameter classes)
and their default parameter YAML, written from the dataclasses. No rclpy here.

``python -m ltsc_ftsensor_sim.params_yaml`` rewrites ``config/wrench_filter.yaml`` and
``config/netft_rdt.yaml`` (``--params-file`` format, key ``/**/<node>``: any namespace);
tests/sensor/test_ft_node_params.py keeps them equal to the declarations. The nodes take
their ``NODE_NAME`` and ``PARAMETER_CLASSES`` from here, so there is one list per node.
(``config/ftsensor_sim.yaml`` of the handle simulator is still written by hand.)
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from ltsc_control.nodes.params_yaml import render

from ltsc_ftsensor_sim.netft.params import NetFtRdtParams
from ltsc_ftsensor_sim.sensor.median_filter import MedianFilterParams
from ltsc_ftsensor_sim.sensor.wrench_filter import WrenchFilterParams
from ltsc_ftsensor_sim.wrench_filter_params import WrenchFilterNodeParams

PACKAGE = "ltsc_ftsensor_sim"
CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"


@dataclass(frozen=True)
class NodeFacts:
    """What the launcher, the YAML generator and ``ltsc params`` need to know of a node."""

    name: str  # ROS node name, and the YAML key /**/<name>
    executable: str
    params_file: str  # relative to the package's share folder
    classes: tuple[type, ...]  # parameter dataclasses, in declaration order


WRENCH_FILTER = NodeFacts(
    "wrench_filter",
    "wrench_filter_node",
    "config/wrench_filter.yaml",
    (WrenchFilterNodeParams, WrenchFilterParams, MedianFilterParams),
)
NETFT_RDT = NodeFacts("netft_rdt", "netft_rdt_node", "config/netft_rdt.yaml", (NetFtRdtParams,))
GENERATED = (WRENCH_FILTER, NETFT_RDT)


def render_defaults(node: NodeFacts) -> str:
    """The defaults file of ``node``: one commented key per parameter."""
    return render(node.name, node.classes, node.executable, package=PACKAGE)


def main(argv: list[str] | None = None) -> int:
    """Rewrite the defaults files of the generated nodes."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--output-dir", type=Path, default=CONFIG_DIR)
    args = parser.parse_args(argv)
    # By name: run as ``python -m`` this module is __main__, its classes are not the nodes'.
    from ltsc_ftsensor_sim import params_yaml

    for node in params_yaml.GENERATED:
        path = args.output_dir / Path(node.params_file).name
        path.write_text(params_yaml.render_defaults(node), encoding="utf-8")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
