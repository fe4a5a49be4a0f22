"""A node's defaults YAML, written from its description (``NodeDescription``).

One commented key per parameter, grouped by dataclass, under ``/**/<node>`` (matches the
node in any namespace, e.g. ``/ltsc``), in the ``--params-file`` format. ``ltsc params
defaults`` writes every node's ``config/<node>.yaml`` with :func:`render`; a test keeps the
committed files equal to it, so they cannot drift from the dataclasses.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

import yaml

from ltsc_control.conversions import parameter_default
from ltsc_control.core.params import describe
from ltsc_control.nodes.description import NodeDescription

__all__ = ["defaults", "render"]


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


def render(node: NodeDescription) -> str:
    """The YAML text of ``node``'s defaults file."""
    name, package, executable = node.name, node.package, node.executable
    lines = [
        f"# {executable}: every parameter with its default (declared once in the dataclasses",
        "# named below; `ltsc params defaults` writes this file, a test checks it).",
        f"#   ros2 run {package} {executable} --ros-args --params-file {name}.yaml",
        f"# '/**/{name}' matches the node in any namespace (ltsc launch uses /ltsc).",
        f"/**/{name}:",
        "  ros__parameters:",
    ]
    seen: set[str] = set()
    for cls in node.parameter_classes:
        lines.append(f"    # --- {cls.__name__} ({cls.__module__})")
        for info in describe(cls):
            if info.name in seen:
                continue
            seen.add(info.name)
            text = info.description + (f" [{info.unit}]" if info.unit else "")
            if info.equation:
                text += f"; {info.equation}"
            if info.name in node.read_only:
                text += " (read-only: set at start-up)"
            lines.extend(
                textwrap.wrap(text, 92, initial_indent="    # ", subsequent_indent="    # ")
            )
            lines.append(f"    {info.name}: {_scalar(parameter_default(info))}")
    return "\n".join(lines) + "\n"
