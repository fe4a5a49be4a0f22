"""Message definitions for bags: the rosbags type store with this environment's own types.

rosbags knows the standard Jazzy types; any other type (``ltsc_msgs/msg/...``) is read from
its ``.msg`` file in ``<prefix>/share/<package>/msg/``, where ``rosidl`` installs it, for
every prefix of this interpreter and of ``AMENT_PREFIX_PATH``. Registered types give the
bag's connection its full ``ros2msg`` definition and RIHS01 hash, as ``ros2 bag`` writes.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ltsc_control.cli.errors import CliError


def interface_prefixes() -> list[Path]:
    """Where to look for ``share/<package>/msg``: this interpreter's prefix first."""
    prefixes = [Path(sys.prefix)]
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry and Path(entry) not in prefixes:
            prefixes.append(Path(entry))
    return prefixes


def find_msg_file(msgtype: str) -> Path | None:
    """The ``.msg`` file of ``pkg/msg/Name`` in an installed share folder, if any."""
    package, kind, name = _split(msgtype)
    for prefix in interface_prefixes():
        path = prefix / "share" / package / kind / f"{name}.msg"
        if path.is_file():
            return path
    return None


def _split(msgtype: str) -> tuple[str, str, str]:
    parts = msgtype.split("/")
    if len(parts) != 3 or not all(parts):
        raise CliError(f"message type {msgtype!r} is not of the form package/msg/Name")
    return parts[0], parts[1], parts[2]


def _referenced_types(typestore: Typestore, msgtype: str) -> set[str]:
    """Message types named in ``msgtype``'s fields (directly, also inside arrays)."""
    found: set[str] = set()
    _consts, fields = typestore.fielddefs[msgtype]
    for _name, (nodetype, detail) in fields:
        if nodetype == Nodetype.NAME:
            found.add(str(detail))
        elif nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            element: Any = detail[0]  # ((element nodetype, element type), length)
            if element[0] == Nodetype.NAME:
                found.add(str(element[1]))
    return found


def ensure_types(typestore: Typestore, msgtypes: list[str] | tuple[str, ...]) -> None:
    """Register ``msgtypes`` and everything they reference that the store does not know,
    from the installed ``.msg`` files; raises ``CliError`` naming a type with no definition."""
    pending = list(msgtypes)
    seen: set[str] = set()
    while pending:
        msgtype = pending.pop()
        if msgtype in seen:
            continue
        seen.add(msgtype)
        if msgtype not in typestore.fielddefs:
            path = find_msg_file(msgtype)
            if path is None:
                raise CliError(
                    f"no definition of message type {msgtype!r}: not a standard Jazzy type and "
                    f"no share/{'/'.join(_split(msgtype)[:2])}/{_split(msgtype)[2]}.msg under "
                    f"{', '.join(str(p) for p in interface_prefixes())}"
                )
            typestore.register(get_types_from_msg(path.read_text(encoding="utf-8"), msgtype))
        pending.extend(_referenced_types(typestore, msgtype) - seen)


def bag_typestore(msgtypes: list[str] | tuple[str, ...] = ()) -> Typestore:
    """A Jazzy type store that also knows ``msgtypes`` (and what they reference)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    ensure_types(typestore, msgtypes)
    return typestore
