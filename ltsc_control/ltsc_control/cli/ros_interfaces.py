"""Interface type names, as ros2cli takes them, to the generated Python classes and back.

A message type is ``package/msg/Name`` or the short ``package/Name`` (``geometry_msgs/msg/
WrenchStamped``, ``geometry_msgs/WrenchStamped``); a service type ``package/srv/Name`` or
``package/Name``. The class is ``package.msg.Name`` (``package.srv.Name``) of the package's
generated Python module, as ``rosidl_runtime_py.utilities.get_message`` resolves it on a real
install. A name that resolves to nothing is an :class:`InterfaceTypeError` saying why (no such
package, no such interface, a service given where a message is expected), with the closest
names when there is a likely typo.
"""

from __future__ import annotations

import difflib
import importlib
import re
from typing import Any, Literal

from ltsc_control.cli.ros_errors import InterfaceTypeError

Kind = Literal["msg", "srv"]

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_KIND_WORD = {"msg": "message", "srv": "service"}


def split_type_name(name: str, kind: Kind) -> tuple[str, str, str]:
    """``(package, kind, Name)`` of ``package/kind/Name`` or ``package/Name``."""
    parts = name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or not all(_IDENTIFIER.match(part) for part in parts):
        raise InterfaceTypeError(
            f"{_KIND_WORD[kind]} type {name!r} is malformed: expected 'package/{kind}/Name' "
            f"or 'package/Name' (e.g. {_example(kind)})"
        )
    package, given_kind, interface = parts
    if given_kind not in ("msg", "srv", "action"):
        raise InterfaceTypeError(
            f"{_KIND_WORD[kind]} type {name!r}: the middle part must be 'msg' or 'srv', "
            f"got {given_kind!r}"
        )
    if given_kind != kind:
        raise InterfaceTypeError(
            f"{name!r} is a{'n' if given_kind == 'action' else ''} "
            f"{_KIND_WORD.get(given_kind, given_kind)} type; a {_KIND_WORD[kind]} type is "
            f"needed here (package/{kind}/Name)"
        )
    return package, kind, interface


def _example(kind: Kind) -> str:
    return "geometry_msgs/msg/WrenchStamped" if kind == "msg" else "std_srvs/srv/Trigger"


def _is_interface(obj: Any, kind: Kind) -> bool:
    if kind == "msg":
        return isinstance(obj, type) and hasattr(obj, "get_fields_and_field_types")
    return isinstance(obj, type) and hasattr(obj, "Request") and hasattr(obj, "Response")


def interface_class(name: str, kind: Kind) -> Any:
    """The generated class of a message (``kind="msg"``) or service (``"srv"``) type name."""
    package, _, interface = split_type_name(name, kind)
    full = f"{package}/{kind}/{interface}"
    try:
        module = importlib.import_module(f"{package}.{kind}")
    except ModuleNotFoundError as exc:
        missing = exc.name or ""
        if missing == f"{package}.{kind}":
            raise InterfaceTypeError(
                f"unknown {_KIND_WORD[kind]} type {full!r}: package {package!r} has no "
                f"{_KIND_WORD[kind]}s"
            ) from None
        if missing == package:
            raise InterfaceTypeError(
                f"unknown {_KIND_WORD[kind]} type {full!r}: no package {package!r} with "
                f"{_KIND_WORD[kind]}s is installed (is it built, and its environment sourced?)"
            ) from None
        raise InterfaceTypeError(f"{full}: cannot import {package}.{kind}: {exc}") from exc
    except ImportError as exc:  # a broken installation: say what failed
        raise InterfaceTypeError(f"{full}: cannot import {package}.{kind}: {exc}") from exc
    cls = getattr(module, interface, None)
    if not _is_interface(cls, kind):
        known = sorted(n for n in dir(module) if _is_interface(getattr(module, n), kind))
        close = difflib.get_close_matches(interface, known, n=3)
        names = ", ".join(f"{package}/{kind}/{c}" for c in close)
        hint = f"; did you mean {names}?" if close else ""
        raise InterfaceTypeError(
            f"unknown {_KIND_WORD[kind]} type {full!r}: package {package!r} has no "
            f"{_KIND_WORD[kind]} {interface!r}{hint}"
        )
    return cls


def message_class(name: str) -> Any:
    """The class of a message type name (``pkg/msg/Name`` or ``pkg/Name``)."""
    return interface_class(name, "msg")


def service_class(name: str) -> Any:
    """The class of a service type name (``pkg/srv/Name`` or ``pkg/Name``)."""
    return interface_class(name, "srv")


def type_name(cls: Any) -> str:
    """``package/msg/Name`` (or ``/srv/``) of a generated class, as the graph names it."""
    parts = cls.__module__.split(".")
    if len(parts) < 2 or parts[1] not in ("msg", "srv", "action"):
        raise InterfaceTypeError(f"{cls!r} is not a generated ROS interface class")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"
