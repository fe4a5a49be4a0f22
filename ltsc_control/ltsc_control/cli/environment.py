"""Executables of ROS packages and the environment their processes start in.

``ltsc run`` and ``ltsc launch`` resolve ``<package> <executable>`` the way ``ros2 run``
does on a real install: a ``console_scripts`` entry point of the package's Python
distribution (what ``setup.py`` declares), or else an executable file in
``<prefix>/lib/<package>/``.

Child processes get the environment the ``ros-wheels-bootstrapper`` would give them, so
that its ``.pth`` hook does not re-execute every child's interpreter a second time.
"""

from __future__ import annotations

import importlib.metadata
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ltsc_control.cli.errors import ExecutableNotFoundError

#: Guard variable of the ros-wheels-bootstrapper: set, its .pth hook does nothing.
BOOTSTRAP_GUARD = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"


def ros_wheels_library_dirs(prefix: str | os.PathLike[str] | None = None) -> list[str]:
    """The folders the bootstrapper puts on ``LD_LIBRARY_PATH``: ``<prefix>/lib`` and the
    wheels' ``site-packages/ros_*.libs`` (resolved), for the interpreter's prefix."""
    root = Path(prefix if prefix is not None else sys.prefix)
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    site_packages = root / "lib" / f"python{version}" / "site-packages"
    dirs = [str(root / "lib")]
    if site_packages.is_dir():
        dirs += sorted(
            str(libs.resolve()) for libs in site_packages.glob("ros_*.libs") if libs.is_dir()
        )
    return dirs


def ros_wheels_environment(
    base: Mapping[str, str] | None = None, *, prefix: str | os.PathLike[str] | None = None
) -> dict[str, str]:
    """``base`` (default: this process's environment) prepared as the bootstrapper would:
    its library folders on ``LD_LIBRARY_PATH`` (new ones first, existing entries kept, no
    duplicates) and the guard variable set, so a child interpreter starts only once."""
    env = dict(os.environ if base is None else base)
    existing = [part for part in env.get("LD_LIBRARY_PATH", "").split(os.pathsep) if part]
    parts: list[str] = []
    for part in [*ros_wheels_library_dirs(prefix), *existing]:
        if part not in parts:
            parts.append(part)
    env["LD_LIBRARY_PATH"] = os.pathsep.join(parts)
    env[BOOTSTRAP_GUARD] = "1"
    return env


@dataclass(frozen=True)
class Executable:
    """A resolved ``<package> <executable>``: an entry point (``module:function``) or a file."""

    package: str
    name: str
    entry_point: str | None = None
    path: Path | None = None

    def command(self, args: Sequence[str] = ()) -> list[str]:
        """The argument vector that starts it in a new process (this interpreter)."""
        if self.entry_point is not None:
            return [
                sys.executable,
                "-m",
                "ltsc_control.cli.main",
                "run",
                self.package,
                self.name,
                *args,
            ]
        assert self.path is not None
        return [str(self.path), *args]


def _distribution_scripts(package: str) -> dict[str, str] | None:
    """``{executable: "module:function"}`` of the package's console scripts; None if the
    package has no Python distribution here."""
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError:
        return None
    return {ep.name: ep.value for ep in dist.entry_points if ep.group == "console_scripts"}


def _prefixes() -> list[Path]:
    prefixes = [Path(sys.prefix)]
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry and Path(entry) not in prefixes:
            prefixes.append(Path(entry))
    return prefixes


def _lib_executables(package: str) -> dict[str, Path] | None:
    """``{name: path}`` of executable files in ``<prefix>/lib/<package>/``; None if no
    prefix has that folder."""
    found: dict[str, Path] | None = None
    for prefix in _prefixes():
        folder = prefix / "lib" / package
        if not folder.is_dir():
            continue
        found = found if found is not None else {}
        for path in sorted(folder.iterdir()):
            if path.is_file() and os.access(path, os.X_OK):
                found.setdefault(path.name, path)
    return found


def list_executables(package: str) -> list[str]:
    """The executables of ``package``; raises if the package is unknown."""
    scripts = _distribution_scripts(package)
    files = _lib_executables(package)
    if scripts is None and files is None:
        raise ExecutableNotFoundError(
            f"package {package!r} not found (no Python distribution of that name and no "
            f"lib/{package}/ folder under {', '.join(str(p) for p in _prefixes())})"
        )
    return sorted({*(scripts or {}), *(files or {})})


def find_executable(package: str, name: str) -> Executable:
    """Resolve ``<package> <executable>`` like ``ros2 run``; the error lists the executables."""
    scripts = _distribution_scripts(package)
    if scripts is not None and name in scripts:
        return Executable(package=package, name=name, entry_point=scripts[name])
    files = _lib_executables(package)
    if files is not None and name in files:
        return Executable(package=package, name=name, path=files[name])
    available = list_executables(package)  # raises for an unknown package
    listing = ", ".join(available) if available else "(none)"
    raise ExecutableNotFoundError(
        f"package {package!r} has no executable {name!r}; its executables: {listing}"
    )
