"""Where the packages' data files are: the source tree (editable install) or the ROS share folder.

On a colcon / apt install, data files live in ``<prefix>/share/<package>/``; in this
repository's own environment the packages are installed editable and the files are read
from the checkout, so an edit takes effect without reinstalling.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from ltsc_control.core.errors import ScenarioError


class ResourceNotFoundError(FileNotFoundError):
    """A package or one of its data files cannot be found."""


def package_share(package: str) -> Path:
    """The folder holding ``package``'s data files (config/, launch/, urdf/, scenarios/)."""
    spec = importlib.util.find_spec(package)
    # A regular package has <root>/<package>/__init__.py; run from the repository root,
    # the package folder itself may be picked up as a namespace package: accept both.
    for location in (spec.submodule_search_locations or []) if spec is not None else []:
        for root in (Path(location).resolve().parent, Path(location).resolve()):
            if (root / "package.xml").is_file() and root.name == package:
                return root
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError as exc:  # not in a ROS environment at all
        raise ResourceNotFoundError(f"cannot locate the share folder of {package!r}") from exc
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError) as exc:  # OSError: AMENT_PREFIX_PATH unset
        raise ResourceNotFoundError(
            f"package {package!r} is not installed (not in AMENT_PREFIX_PATH)"
        ) from exc


def resource_path(package: str, relative: str) -> Path:
    """Path of ``relative`` inside ``package``'s share folder; raises if it does not exist."""
    path = package_share(package) / relative
    if not path.exists():
        raise ResourceNotFoundError(f"{relative!r} not found in package {package!r} ({path})")
    return path


PACKAGE_PREFIX = "package://"


def resolve_scenario_file(value: str) -> Path | None:
    """The scenario path of a parameter value: None for empty, ``package://<pkg>/<path>``
    looked up in that package's share folder (ScenarioError if absent), else a file path."""
    if not value:
        return None
    if value.startswith(PACKAGE_PREFIX):
        package, _, relative = value[len(PACKAGE_PREFIX) :].partition("/")
        try:
            return resource_path(package, relative)
        except ResourceNotFoundError as exc:
            raise ScenarioError(f"{value}: {exc}") from exc
    return Path(value).expanduser().absolute()
