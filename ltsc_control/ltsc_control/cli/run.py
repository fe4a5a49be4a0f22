"""``ltsc run <package> <executable> [args…]``: start one executable, like ``ros2 run``.

An entry point runs in this process (exactly what its console script would do: ``argv[0]``
is the executable's name, the rest are its arguments, ROS arguments included); an
executable file replaces this process.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Sequence

from ltsc_control.cli.environment import find_executable, ros_wheels_environment
from ltsc_control.cli.errors import CliError


def run_executable(package: str, name: str, args: Sequence[str]) -> int:
    """Run ``<package> <name>`` with ``args``; returns its exit code (or does not return)."""
    executable = find_executable(package, name)
    if executable.entry_point is None:
        assert executable.path is not None
        argv = [str(executable.path), *args]
        os.execve(executable.path, argv, ros_wheels_environment())  # does not return
    module_name, _, attribute = executable.entry_point.partition(":")
    try:
        target: object = importlib.import_module(module_name.strip())
        for part in attribute.strip().split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError) as exc:
        raise CliError(
            f"{package} {name}: cannot load its entry point {executable.entry_point!r}: {exc}"
        ) from exc
    if not callable(target):
        raise CliError(f"{package} {name}: entry point {executable.entry_point!r} is not callable")
    sys.argv = [name, *args]
    result = target()
    if result is None:
        return 0
    if isinstance(result, int):
        return result
    print(result, file=sys.stderr)  # what sys.exit(<str>) does for a console script
    return 1
