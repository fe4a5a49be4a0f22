"""Issue 2: the workspace builds with colcon against the ROS wheels, as on a real install."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
EXECUTABLES = {
    "ltsc_control": ("controller_node", "state_node", "ltsc"),
    "ltsc_ftsensor_sim": (
        "ftsensor_sim_node",
        "wrench_filter_node",
        "netft_rdt_node",
        "netft_rdt_simulator",
    ),
    "ltsc_gui_bridge": ("gui_bridge_node",),
}


def test_colcon_build_of_the_whole_workspace(tmp_path: Path) -> None:
    colcon = VENV / "bin" / "colcon"
    assert colcon.exists(), "colcon-common-extensions is part of requirements.txt"
    # Build from a copy of the sources so the test never touches the checkout's build folders.
    src = tmp_path / "src"
    for package in ("ltsc_msgs", *EXECUTABLES):
        shutil.copytree(ROOT / package, src / package, ignore=shutil.ignore_patterns("*.egg-info"))
    install = tmp_path / "install"
    script = (
        f"source {ROOT / 'tools' / 'venv_env.sh'} {VENV} && "
        f"{colcon} --log-base {tmp_path / 'log'} build --base-paths {src} "
        f"--build-base {tmp_path / 'build'} --install-base {install} "
        f"--cmake-args -DPython3_EXECUTABLE={sys.executable} -DBUILD_TESTING=OFF"
    )
    result = subprocess.run(
        ["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    assert "4 packages finished" in result.stdout

    # `ros2 run <package> <executable>` looks in <prefix>/lib/<package>/.
    for package, executables in EXECUTABLES.items():
        for executable in executables:
            path = install / package / "lib" / package / executable
            assert path.is_file() and os.access(path, os.X_OK), path
        assert (install / package / "share" / package / "package.xml").is_file()
    assert list((install / "ltsc_control" / "share" / "ltsc_control" / "config").glob("*.yaml"))

    # Sourcing the install puts the built ltsc_msgs and packages first on the Python path.
    probe = (
        f"source {install / 'setup.bash'} && {sys.executable} -c "
        "'import ltsc_msgs.msg, ltsc_control; print(ltsc_msgs.msg.__file__); "
        "print(ltsc_control.__file__)'"
    )
    result = subprocess.run(["bash", "-c", probe], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    msgs_file, control_file = result.stdout.split()
    assert msgs_file.startswith(str(install)), msgs_file
    assert control_file.startswith(str(install)), control_file
