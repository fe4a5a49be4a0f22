"""ltsc_control/launch/ltsc.launch.py (for a real ROS install; launch_ros is not here):
it compiles, and names the same nodes, executables and YAML files as ``ltsc launch``."""

from __future__ import annotations

import ast
import py_compile
from pathlib import Path

from ltsc_control.cli import launch as graph
from ltsc_control.cli.environment import find_executable

ROOT = Path(__file__).resolve().parents[2]
LAUNCH_FILE = ROOT / "ltsc_control" / "launch" / "ltsc.launch.py"


def _module_constant(name: str) -> object:
    tree = ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise AssertionError(f"{name} not defined in {LAUNCH_FILE.name}")


def test_launch_file_compiles(tmp_path: Path) -> None:
    py_compile.compile(str(LAUNCH_FILE), cfile=str(tmp_path / "launch.pyc"), doraise=True)


def test_launch_file_names_existing_executables_and_yaml_files() -> None:
    entries = _module_constant("GRAPH")
    assert isinstance(entries, tuple)
    for package, executable, _name, params_file in entries:
        assert find_executable(package, executable).entry_point, (package, executable)
        assert (ROOT / package / params_file).is_file(), params_file
    assert [(e[0], e[1], e[2], e[3]) for e in entries] == [
        (n.package, n.executable, n.name, n.params_file) for n in graph.GRAPH
    ]


def test_launch_file_overrides_the_same_parameters_as_ltsc_launch() -> None:
    assert set(_module_constant("SCENARIO_NODES")) == {  # type: ignore[call-overload]
        n.name for n in graph.GRAPH if n.scenario_parameter == "scenario_file"
    }
    assert _module_constant("HANDLE_NODE") == next(n.name for n in graph.GRAPH if n.is_handle)
    text = LAUNCH_FILE.read_text(encoding="utf-8")
    for parameter in ("scenario_file", "input_source", "profile_file"):
        assert f'"{parameter}"' in text


def test_setup_installs_the_launch_file() -> None:
    setup = (ROOT / "ltsc_control" / "setup.py").read_text(encoding="utf-8")
    assert 'glob("launch/*.launch.py")' in setup
