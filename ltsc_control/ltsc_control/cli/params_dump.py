"""``ltsc params``: every parameter of the graph's nodes, from their descriptions
(``NodeDescription``: the dataclasses that declare them).

- ``ltsc params dump [NODE…] [--markdown]``: name, default, unit, meaning, equation, bounds
  (``--markdown``: ``docs/parameters.md``).
- ``ltsc params defaults [--check]``: write each node's defaults YAML (``config/<node>.yaml``
  of its package, in this checkout) from the dataclasses; ``--check`` only compares.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path
from typing import TextIO

from ltsc_control.cli.errors import CliError
from ltsc_control.cli.launch import known_nodes
from ltsc_control.core.params import describe
from ltsc_control.nodes.description import NodeDescription


def parameter_classes() -> dict[str, list[type]]:
    """Node name -> the parameter dataclasses it declares, in declaration order."""
    return {node.name: list(node.parameter_classes) for node in known_nodes()}


def _node(name: str) -> NodeDescription:
    """The node called ``name`` (its node or executable name), of :func:`known_nodes`."""
    for node in known_nodes():
        if name in (node.name, node.executable):
            return node
    raise CliError(f"unknown node {name!r}; nodes: {', '.join(n.name for n in known_nodes())}")


def _value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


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
    for spec in known_nodes():
        lines += [
            f"## `{spec.name}` ({spec.package} / {spec.executable}, `{spec.defaults_file}`)",
            "",
            "| parameter | default | unit | meaning | equation | bounds |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for info in spec.parameters():
            meaning = info.description + (" (read-only)" if info.name in spec.read_only else "")
            cells = (
                f"`{info.name}`",
                f"`{_value(info.default)}`",
                info.unit,
                meaning,
                info.equation,
                info.bounds(),
            )
            lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        lines.append("")
    return "\n".join(lines)


def dump(nodes: list[str] | None = None, out: TextIO | None = None) -> int:
    """Print the parameters of ``nodes`` (default: every node)."""
    stream = out if out is not None else sys.stdout
    chosen = [_node(n) for n in nodes] if nodes else list(known_nodes())
    for spec in chosen:
        print(
            f"{spec.name}  ({spec.package} {spec.executable}, defaults in {spec.defaults_file})",
            file=stream,
        )
        seen: set[str] = set()
        for cls in spec.parameter_classes:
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
                bounds = info.bounds()
                if bounds:
                    details += f" ({bounds})"
                if info.name in spec.read_only:
                    details += " (read-only)"
                for line in textwrap.wrap(details, 90):
                    print(f"      {line}", file=stream)
        print(file=stream)
    return 0


def defaults_path(node: NodeDescription) -> Path:
    """Where ``node``'s defaults YAML lives in this checkout (its package's source folder)."""
    from ltsc_control.resources import ResourceNotFoundError, package_share

    try:
        root = package_share(node.package)
    except ResourceNotFoundError as exc:
        raise CliError(f"{node.name}: {exc}") from exc
    if not (root / "setup.py").is_file():
        raise CliError(
            f"{node.name}: {root} is an installed share folder, not a source checkout; "
            "run this in the repository's environment"
        )
    return root / node.defaults_file


def write_defaults(*, check: bool = False, out: TextIO | None = None) -> int:
    """Write (or with ``check`` compare) every node's defaults YAML. Returns 0, or 1 when
    ``check`` found a file that differs."""
    from ltsc_control.nodes.params_yaml import render

    stream = out if out is not None else sys.stdout
    stale = []
    for node in known_nodes():
        path = defaults_path(node)
        text = render(node)
        current = path.read_text(encoding="utf-8") if path.is_file() else None
        if check:
            if current != text:
                stale.append(path)
                print(f"stale: {path}", file=stream)
        elif current != text:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}", file=stream)
        else:
            print(f"unchanged {path}", file=stream)
    if stale:
        print("run `ltsc params defaults` to rewrite them", file=stream)
    return 1 if stale else 0
