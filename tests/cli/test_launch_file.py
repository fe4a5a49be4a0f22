"""ltsc_control/launch/ltsc.launch.py (for a real ROS install; launch_ros is not here): run
against stand-ins for launch / launch_ros, it starts the nodes ``ltsc launch`` starts, with
the same executables, defaults files and option overrides."""

from __future__ import annotations

import importlib.util
import py_compile
import sys
import types
from pathlib import Path
from typing import Any

import pytest
from ltsc_control.cli import launch as graph

ROOT = Path(__file__).resolve().parents[2]
LAUNCH_FILE = ROOT / "ltsc_control" / "launch" / "ltsc.launch.py"
SHARE = Path("/opt/ros/jazzy/share")  # what the stand-in ament index answers


class _Recorded:
    """A stand-in for a launch action: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: dict[str, str]) -> str:
        return context[self.name]


def _launch_file(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """The launch file imported with launch, launch_ros and the ament index stood in for."""
    modules = {
        "launch": {"LaunchContext": dict, "LaunchDescription": _Recorded},
        "launch.actions": {"DeclareLaunchArgument": _Recorded, "OpaqueFunction": _Recorded},
        "launch.substitutions": {"LaunchConfiguration": _LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": _Recorded},
        "ament_index_python": {},
        "ament_index_python.packages": {
            "get_package_share_directory": lambda package: str(SHARE / package)
        },
    }
    for name, attributes in modules.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("ltsc_launch_file", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _started(monkeypatch: pytest.MonkeyPatch, **arguments: str) -> list[dict[str, Any]]:
    """The Node actions the launch description makes for ``arguments`` (others: defaults)."""
    module = _launch_file(monkeypatch)
    (entities,) = module.generate_launch_description().args
    declared = {e.args[0]: e.kwargs["default_value"] for e in entities if e.args}
    assert set(arguments) <= set(declared)
    (opaque,) = [e for e in entities if "function" in e.kwargs]
    return [node.kwargs for node in opaque.kwargs["function"](declared | arguments)]


def _overrides(argv: list[str]) -> dict[str, str]:
    """The ``-p name:='value'`` pairs of ``ltsc launch``'s arguments of one node."""
    pairs = [argv[i + 1] for i, a in enumerate(argv) if a == "-p"]
    return {k: v.strip("'") for k, v in (p.split(":=", 1) for p in pairs)}


def test_launch_file_compiles(tmp_path: Path) -> None:
    py_compile.compile(str(LAUNCH_FILE), cfile=str(tmp_path / "launch.pyc"), doraise=True)


def test_launch_file_starts_the_graph_with_its_defaults_files(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    nodes = _started(monkeypatch)
    assert [(n["package"], n["executable"], n["name"]) for n in nodes] == [
        (d.package, d.executable, d.name) for d in graph.graph()
    ]
    for node, description in zip(nodes, graph.graph(), strict=True):
        assert node["namespace"] == graph.DEFAULT_NAMESPACE
        assert node["parameters"] == [str(SHARE / node["package"] / description.defaults_file)]
        assert (ROOT / node["package"] / description.defaults_file).is_file()


def test_launch_file_sets_the_options_where_ltsc_launch_does(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    scenario, profile = tmp_path / "scene.yaml", tmp_path / "push.yaml"
    for path in (scenario, profile):
        path.write_text("x: 1\n", encoding="utf-8")
    nodes = _started(
        monkeypatch,
        namespace="lab",
        scenario=str(scenario),
        input_source="profile",
        profile=str(profile),
        gui="false",
    )
    assert [n["name"] for n in nodes] == ["ftsensor_sim", "controller", "state"]
    config = graph.LaunchConfig.from_options(
        only=[n["name"] for n in nodes],
        namespace="lab",
        scenario=scenario,
        input_source="profile",
        profile=profile,
    )
    for node, description in zip(nodes, config.nodes, strict=True):
        assert node["namespace"] == "lab"
        overrides = node["parameters"][1] if len(node["parameters"]) > 1 else {}
        assert overrides == _overrides(graph.ros_arguments(description, config))
    by_name = {n["name"]: n["parameters"][1:] for n in nodes}
    assert by_name["controller"] == [{"scenario_file": str(scenario)}]
    assert by_name["ftsensor_sim"] == [{"input_source": "profile", "profile_file": str(profile)}]
    assert by_name["state"] == []


def test_setup_installs_the_launch_file() -> None:
    setup = (ROOT / "ltsc_control" / "setup.py").read_text(encoding="utf-8")
    assert 'glob("launch/*.launch.py")' in setup
