"""``ltsc params dump [NODE…]``: every parameter of the graph's nodes, from the dataclasses
that declare them: name, default, unit, meaning, equation, bounds."""

from __future__ import annotations

import sys
import textwrap
from typing import TextIO

from ltsc_control.cli.errors import CliError
from ltsc_control.cli.launch import GRAPH, GraphNode
from ltsc_control.core.params import ParamInfo, describe


def _optional_nodes() -> dict[GraphNode, list[type]]:
    """Nodes ``ltsc launch`` does not start but whose parameters ``ltsc params`` lists: the
    force/torque path to a real sensor (their package describes them)."""
    from ltsc_ftsensor_sim.params_yaml import GENERATED

    return {
        GraphNode(facts.name, "ltsc_ftsensor_sim", facts.executable, facts.params_file): list(
            facts.classes
        )
        for facts in GENERATED
    }


def _spec(node: str) -> GraphNode:
    return next(g for g in (*GRAPH, *_optional_nodes()) if g.name == node)


def parameter_classes() -> dict[str, list[type]]:
    """Node name -> the parameter dataclasses it declares, in declaration order."""
    from ltsc_ftsensor_sim.ftsensor_sim_node import PARAMETER_CLASSES
    from ltsc_gui_bridge.params import GuiBridgeParams

    from ltsc_control.nodes.params_yaml import node_parameter_classes

    classes = {node: list(found) for node, (_file, found) in node_parameter_classes().items()}
    classes["ftsensor_sim"] = list(PARAMETER_CLASSES)
    classes["gui_bridge"] = [GuiBridgeParams]
    graph = {node.name: classes[node.name] for node in GRAPH}
    return graph | {node.name: found for node, found in _optional_nodes().items()}


def _value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _bounds(info: ParamInfo) -> str:
    if info.choices is not None:
        return "one of " + ", ".join(_value(c) for c in info.choices)
    parts = []
    if info.minimum is not None:
        parts.append(f"{'>' if info.exclusive_minimum else '>='} {info.minimum:g}")
    if info.maximum is not None:
        parts.append(f"<= {info.maximum:g}")
    if info.length is not None:
        parts.append(f"{info.length} values")
    return ", ".join(parts)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown() -> str:
    """Every node's parameters as Markdown tables (``docs/parameters.md``)."""
    lines = [
        "# Parameters of the ltsc nodes",
        "",
        "Generated from the parameter dataclasses by `ltsc params dump --markdown`",
        "(`tests/cli/test_parameters_doc.py` keeps this file equal to them). Units are SI",
        "unless the name says otherwise; the defaults are also in each node's YAML file.",
        "",
    ]
    for node, found in parameter_classes().items():
        spec = _spec(node)
        lines += [
            f"## `{node}` ({spec.package} / {spec.executable}, `{spec.params_file}`)",
            "",
            "| parameter | default | unit | meaning | equation | bounds |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        seen: set[str] = set()
        for cls in found:
            for info in describe(cls):
                if info.name in seen:
                    continue
                seen.add(info.name)
                cells = (
                    f"`{info.name}`",
                    f"`{_value(info.default)}`",
                    info.unit,
                    info.description,
                    info.equation,
                    _bounds(info),
                )
                lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        lines.append("")
    return "\n".join(lines)


def dump(nodes: list[str] | None = None, out: TextIO | None = None) -> int:
    """Print the parameters of ``nodes`` (default: every node)."""
    stream = out if out is not None else sys.stdout
    classes = parameter_classes()
    chosen = nodes or list(classes)
    unknown = [n for n in chosen if n not in classes]
    if unknown:
        raise CliError(f"unknown node {unknown[0]!r}; nodes: {', '.join(classes)}")
    for node in chosen:
        spec = _spec(node)
        print(
            f"{node}  ({spec.package} {spec.executable}, defaults in {spec.params_file})",
            file=stream,
        )
        seen: set[str] = set()
        for cls in classes[node]:
            print(f"  # {cls.__name__} ({cls.__module__})", file=stream)
            for info in describe(cls):
                if info.name in seen:
                    continue
                seen.add(info.name)
                unit = f" {info.unit}" if info.unit else ""
                print(f"  {info.name} = {_value(info.default)}{unit}", file=stream)
                details = info.description
                if info.equation:
                    details += f"; {info.equation}"
                bounds = _bounds(info)
                if bounds:
                    details += f" ({bounds})"
                for line in textwrap.wrap(details, 90):
                    print(f"      {line}", file=stream)
        print(file=stream)
    return 0
