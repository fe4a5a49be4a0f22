"""Default parameter YAML of a node, written from its parameter dataclasses.

``python -m ltsc_control.nodes.params_yaml`` rewrites ``ltsc_control/config/controller.yaml``
and ``state.yaml`` (``ros2 run ... --ros-args --params-file`` format; the key
``/**/<node>`` matches the node in any namespace, e.g. ``/ltsc``). tests/nodes checks that
the files hold exactly the dataclass defaults, so they cannot drift.
"""

from __future__ import annotations

import argparse
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from ltsc_control.conversions import parameter_default
from ltsc_control.core.params import describe


def node_parameter_classes() -> dict[str, tuple[str, list[type]]]:
    """Node name -> (config file name, parameter dataclasses), as the nodes declare them."""
    from ltsc_control.core.controller import ControllerParams
    from ltsc_control.core.records import RecordThresholds
    from ltsc_control.nodes.controller_node import NODE_NAME as CONTROLLER
    from ltsc_control.nodes.controller_node import ControllerNodeParams
    from ltsc_control.nodes.state_node import NODE_NAME as STATE
    from ltsc_control.nodes.state_node import StateNodeParams

    return {
        CONTROLLER: (
            "controller.yaml",
            [ControllerParams, RecordThresholds, ControllerNodeParams],
        ),
        STATE: ("state.yaml", [StateNodeParams, RecordThresholds]),
    }


def defaults(classes: Sequence[type]) -> dict[str, Any]:
    """Every parameter of ``classes`` with its default, as a ROS parameter value."""
    out: dict[str, Any] = {}
    for cls in classes:
        for info in describe(cls):
            out.setdefault(info.name, parameter_default(info))
    return out


def _scalar(value: Any) -> str:
    text: str = yaml.safe_dump(value, default_flow_style=True, width=1000).strip()
    return text.removesuffix("...").strip()


def render(
    node: str, classes: Sequence[type], executable: str, *, package: str = "ltsc_control"
) -> str:
    """The YAML text: one commented key per parameter, grouped by dataclass.

    Used by every ltsc node's defaults file (the GUI bridge's too); a test per package
    checks the committed file equals it.
    """
    lines = [
        f"# {executable}: every parameter with its default (declared once in the dataclasses",
        "# named below; a test checks that the file and the declarations agree).",
        f"#   ros2 run {package} {executable} --ros-args --params-file {node}.yaml",
        f"# '/**/{node}' matches the node in any namespace (ltsc launch uses /ltsc).",
        f"/**/{node}:",
        "  ros__parameters:",
    ]
    seen: set[str] = set()
    for cls in classes:
        lines.append(f"    # --- {cls.__name__} ({cls.__module__})")
        for info in describe(cls):
            if info.name in seen:
                continue
            seen.add(info.name)
            text = info.description + (f" [{info.unit}]" if info.unit else "")
            if info.equation:
                text += f"; {info.equation}"
            lines.extend(
                textwrap.wrap(text, 92, initial_indent="    # ", subsequent_indent="    # ")
            )
            lines.append(f"    {info.name}: {_scalar(parameter_default(info))}")
    return "\n".join(lines) + "\n"


def config_dir() -> Path:
    """``ltsc_control/config`` of this checkout."""
    return Path(__file__).resolve().parents[2] / "config"


def main(argv: list[str] | None = None) -> int:
    """Write the default YAML files of the controller and state nodes."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=config_dir())
    args = parser.parse_args(argv)
    executables = {"controller": "controller_node", "state": "state_node"}
    for node, (file_name, classes) in node_parameter_classes().items():
        path = args.output_dir / file_name
        path.write_text(render(node, classes, executables[node]), encoding="utf-8")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
