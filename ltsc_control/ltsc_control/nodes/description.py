"""What is known of a node before it runs: one :class:`NodeDescription` per node module.

Each node module exports ``DESCRIPTION``: its ROS name, package, executable, the parameter
dataclasses it declares (in declaration order) and which of them are read-only. The node
itself is built from it, and so are everything else that needs these facts: ``ltsc
launch`` and the ROS 2 launch file (which node, which executable, which defaults file,
which nodes take ``--scenario`` and the handle options), the defaults YAML files
(:mod:`ltsc_control.nodes.params_yaml`) and ``ltsc params``. No rclpy here.
"""

from __future__ import annotations

from dataclasses import dataclass

from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import ParamInfo, describe

__all__ = ["NodeDescription", "parameter_names"]


def parameter_names(*classes: type) -> tuple[str, ...]:
    """The parameter names of ``classes``, in declaration order, each once."""
    return tuple(dict.fromkeys(info.name for cls in classes for info in describe(cls)))


@dataclass(frozen=True)
class NodeDescription:
    """One node of the ltsc graph (see the module docstring).

    name: the ROS node name, the key of its defaults YAML (``/**/<name>``) and its name in
    ``ltsc launch --only`` and ``ltsc params``. package / executable: what ``ros2 run``
    and ``ltsc run`` start. parameter_classes: the parameter dataclasses the node declares
    (a name shared by two classes is one parameter). read_only: parameters settable only
    at start-up.
    """

    name: str
    package: str
    executable: str
    parameter_classes: tuple[type, ...]
    read_only: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = sorted(set(self.read_only) - set(self.parameter_names))
        if unknown:
            raise ParameterError(f"{self.name}: read-only parameter {unknown[0]!r} not declared")

    @property
    def defaults_file(self) -> str:
        """The node's defaults YAML, relative to its package folder (share folder once
        installed): ``config/<name>.yaml``."""
        return f"config/{self.name}.yaml"

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every parameter the node declares, in declaration order."""
        return parameter_names(*self.parameter_classes)

    def parameters(self) -> tuple[ParamInfo, ...]:
        """The declarations of :attr:`parameter_names`, the first class's where shared."""
        seen: dict[str, ParamInfo] = {}
        for cls in self.parameter_classes:
            for info in describe(cls):
                seen.setdefault(info.name, info)
        return tuple(seen.values())

    def declares(self, parameter: str) -> bool:
        """True if the node has the parameter ``parameter``."""
        return parameter in self.parameter_names
