"""ROS messages from YAML values and back, as ``ros2 topic pub`` / ``ros2 topic echo`` do it.

``ros2 topic pub`` fills a message from a YAML mapping (``"{wrench: {force: {x: 5.0}}}"``)
with ``rosidl_runtime_py.set_message_fields``; ``ros2 topic echo`` prints
``rosidl_runtime_py.message_to_yaml``. That package has no wheel here, so this module does the
same from the generated classes' own type information (``get_fields_and_field_types()`` and
``SLOT_TYPES``), and is stricter where the original converts silently:

- a field that does not exist is an error naming the field and listing the message's fields;
- numbers go to numeric fields only (an integer to a float field is fine, ``1.5`` to an
  integer field, ``"5"`` to a float field or ``1`` to a bool field are errors), every integer
  is checked against its type's range (``uint8``: 0..255), ``float32`` against its range;
  ``.nan`` / ``.inf`` are accepted (a tool must be able to send them to test a node);
- strings go to string fields only (``frame_id: 123`` is an error: quote it), bounded strings
  and sequences are checked against their bound, fixed-size arrays against their size;
- a ``byte`` field takes an integer 0..255 and is printed as one, so what ``echo`` prints can
  be published again as it is;
- like ``ros2 topic pub``: ``header: auto`` (an empty header whose stamp is set to the time of
  each publish) and ``stamp: now`` for a ``builtin_interfaces/Time`` field, if asked for.

The generated message setters of Jazzy check nothing unless ``ROS_PYTHON_CHECK_FIELDS`` is
set, so without these checks a wrong value would fail only at publish time, or be sent
wrapped around. Every error is a :class:`MessageValueError` whose text names the field by its
path (``wrench.force.x``, ``points[2].y``).
"""

from __future__ import annotations

import array
import functools
import importlib
import math
import sys
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import yaml
from rosidl_parser import definition as rosidl

from ltsc_control.cli.ros_errors import MessageValueError

TimeSetter = Callable[[Any], None]
"""Sets a ``builtin_interfaces/Time`` (the stamp of ``header: auto`` or a ``now`` field)."""

_INTEGER_RANGES: dict[str, tuple[int, int]] = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
    "short": (-(2**15), 2**15 - 1),
    "unsigned short": (0, 2**16 - 1),
    "long": (-(2**31), 2**31 - 1),
    "unsigned long": (0, 2**32 - 1),
    "long long": (-(2**63), 2**63 - 1),
    "unsigned long long": (0, 2**64 - 1),
}
_FLOAT32_MAX = 3.4028234663852886e38
# IDL type names as a .msg file spells them, for messages a user reads.
_MSG_NAMES = {
    "double": "float64",
    "float": "float32",
    "long double": "float64",
    "boolean": "bool",
    "octet": "byte",
    "short": "int16",
    "unsigned short": "uint16",
    "long": "int32",
    "unsigned long": "uint32",
    "long long": "int64",
    "unsigned long long": "uint64",
}


# --- YAML text -----------------------------------------------------------------------------


def parse_values(text: str | None) -> dict[str, Any]:
    """The YAML mapping of a ``values`` argument (``"{a: 1, b: {c: 2}}"``); empty means ``{}``.

    Bad YAML, or YAML that is not a mapping, is a one-line :class:`MessageValueError`.
    """
    if text is None or not text.strip():
        return {}
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = ""
        mark = getattr(exc, "problem_mark", None)
        if mark is not None:
            where = f" at line {mark.line + 1}, column {mark.column + 1}"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise MessageValueError(f"bad YAML{where}: {problem} (in {_clip(text)!r})") from None
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise MessageValueError(
            f'the values must be a YAML mapping of field names, e.g. "{{data: 1.0}}"; got '
            f"{type(values).__name__} {_clip(text)!r}"
        )
    return values


def _clip(text: str, limit: int = 80) -> str:
    one_line = " ".join(text.split())
    return one_line if len(one_line) <= limit else one_line[: limit - 3] + "..."


# --- type information ----------------------------------------------------------------------


def fields_of(cls_or_msg: Any) -> list[tuple[str, Any]]:
    """``[(field name, rosidl slot type)]`` of a message class or instance, in .msg order."""
    names = list(cls_or_msg.get_fields_and_field_types())
    return list(zip(names, cls_or_msg.SLOT_TYPES, strict=True))


def slot_type_name(slot: Any) -> str:
    """A slot type as a .msg file writes it: ``float64``, ``string<=10``, ``float64[9]``,
    ``geometry_msgs/msg/Point[]``, ``uint8[<=4]``."""
    if isinstance(slot, rosidl.BasicType):
        typename: str = slot.typename
        return _MSG_NAMES.get(typename, typename)
    if isinstance(slot, rosidl.AbstractGenericString):
        base = "wstring" if isinstance(slot, rosidl.AbstractWString) else "string"
        bound = getattr(slot, "maximum_size", None)
        return f"{base}<={bound}" if bound is not None else base
    if isinstance(slot, rosidl.NamespacedType):
        return "/".join([*slot.namespaces, slot.name])
    if isinstance(slot, rosidl.Array):
        return f"{slot_type_name(slot.value_type)}[{slot.size}]"
    if isinstance(slot, rosidl.BoundedSequence):
        return f"{slot_type_name(slot.value_type)}[<={slot.maximum_size}]"
    if isinstance(slot, rosidl.UnboundedSequence):
        return f"{slot_type_name(slot.value_type)}[]"
    return str(slot)


def _namespaced_class(slot: Any) -> Any:
    module = importlib.import_module(".".join(slot.namespaces))
    return getattr(module, slot.name)


def _is_type(slot: Any, package: str, name: str) -> bool:
    return (
        isinstance(slot, rosidl.NamespacedType)
        and slot.name == name
        and tuple(slot.namespaces) == (package, "msg")
    )


# --- values -> message ---------------------------------------------------------------------


def set_message_fields(
    msg: Any,
    values: Mapping[str, Any],
    *,
    expand_header_auto: bool = False,
    expand_time_now: bool = False,
) -> list[TimeSetter]:
    """Fill ``msg`` from ``values`` (a mapping, as :func:`parse_values` returns); fields not
    named keep their values. Returns the setters of the ``header: auto`` stamps and ``now``
    times (empty unless asked for and used), to call with the time of each publish."""
    setters: list[TimeSetter] = []
    _fill(msg, values, "", setters, expand_header_auto, expand_time_now)
    return setters


def _fill(
    msg: Any,
    values: Any,
    path: str,
    setters: list[TimeSetter],
    header_auto: bool,
    time_now: bool,
) -> None:
    type_label = _msg_type_label(msg)
    if not isinstance(values, Mapping):
        raise MessageValueError(
            f"{_where(path)}expected a mapping of the fields of {type_label}, got "
            f"{_describe(values)}"
        )
    slots = dict(fields_of(msg))
    for name, value in values.items():
        if not isinstance(name, str):
            raise MessageValueError(f"{_where(path)}field names must be text, got {name!r}")
        field_path = f"{path}.{name}" if path else name
        slot = slots.get(name)
        if slot is None:
            listing = ", ".join(slots) if slots else "none"
            raise MessageValueError(
                f"field {field_path!r} does not exist: {type_label} has the fields {listing}"
            )
        if header_auto and value == "auto" and _is_type(slot, "std_msgs", "Header"):
            header = _namespaced_class(slot)()
            setattr(msg, name, header)
            setters.append(functools.partial(setattr, header, "stamp"))
            continue
        if time_now and value == "now" and _is_type(slot, "builtin_interfaces", "Time"):
            setters.append(functools.partial(setattr, msg, name))
            continue
        current = getattr(msg, name)
        setattr(msg, name, _value(slot, value, field_path, current, setters, header_auto, time_now))


def _value(
    slot: Any,
    value: Any,
    path: str,
    current: Any,
    setters: list[TimeSetter],
    header_auto: bool,
    time_now: bool,
) -> Any:
    if isinstance(slot, rosidl.BasicType):
        return _basic(slot.typename, value, path)
    if isinstance(slot, rosidl.AbstractGenericString):
        if not isinstance(value, str):
            raise MessageValueError(
                f"field {path!r}: expected text ({slot_type_name(slot)}), got {_describe(value)}"
                + (" (quote it to send it as text)" if isinstance(value, int | float) else "")
            )
        bound = getattr(slot, "maximum_size", None)
        if bound is not None and len(value) > bound:
            raise MessageValueError(
                f"field {path!r}: at most {bound} characters ({slot_type_name(slot)}), "
                f"got {len(value)}"
            )
        return value
    if isinstance(slot, rosidl.NamespacedType):
        sub = _namespaced_class(slot)()
        _fill(sub, value, path, setters, header_auto, time_now)
        return sub
    if isinstance(slot, rosidl.AbstractNestedType):
        return _sequence(slot, value, path, current, setters, header_auto, time_now)
    raise MessageValueError(f"field {path!r}: unsupported field type {slot!r}")


def _sequence(
    slot: Any,
    value: Any,
    path: str,
    current: Any,
    setters: list[TimeSetter],
    header_auto: bool,
    time_now: bool,
) -> Any:
    label = slot_type_name(slot)
    if not isinstance(value, list | tuple):
        raise MessageValueError(
            f"field {path!r}: expected a list ({label}), got {_describe(value)}"
        )
    if isinstance(slot, rosidl.Array) and len(value) != slot.size:
        raise MessageValueError(
            f"field {path!r}: expected exactly {slot.size} elements ({label}), got {len(value)}"
        )
    if isinstance(slot, rosidl.BoundedSequence) and len(value) > slot.maximum_size:
        raise MessageValueError(
            f"field {path!r}: at most {slot.maximum_size} elements ({label}), got {len(value)}"
        )
    items = [
        _value(slot.value_type, item, f"{path}[{i}]", None, setters, header_auto, time_now)
        for i, item in enumerate(value)
    ]
    # The container the generated class keeps: numpy for fixed-size numeric arrays,
    # array.array for numeric sequences, a list otherwise.
    if isinstance(current, np.ndarray):
        return np.array(items, dtype=current.dtype)
    if isinstance(current, array.array):
        return array.array(current.typecode, items)
    return items


def _basic(typename: str, value: Any, path: str) -> Any:
    label = _MSG_NAMES.get(typename, typename)
    if typename == "boolean":
        if not isinstance(value, bool):
            raise MessageValueError(
                f"field {path!r}: expected true or false (bool), got {_describe(value)}"
            )
        return value
    if typename in _INTEGER_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            raise MessageValueError(
                f"field {path!r}: expected an integer ({label}), got {_describe(value)}"
            )
        low, high = _INTEGER_RANGES[typename]
        if not low <= value <= high:
            raise MessageValueError(
                f"field {path!r}: {value} is out of range for {label} ({low}..{high})"
            )
        return value
    if typename in ("float", "double", "long double"):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise MessageValueError(
                f"field {path!r}: expected a number ({label}), got {_describe(value)}"
            )
        number = float(value)
        if typename == "float" and math.isfinite(number) and abs(number) > _FLOAT32_MAX:
            raise MessageValueError(f"field {path!r}: {value} is out of range for float32")
        return number
    if typename == "octet":
        if isinstance(value, bytes) and len(value) == 1:
            return value
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 255:
            raise MessageValueError(
                f"field {path!r}: expected an integer 0..255 (byte), got {_describe(value)}"
            )
        return bytes([value])
    if typename in ("char", "wchar"):
        if not isinstance(value, str) or len(value) != 1:
            raise MessageValueError(
                f"field {path!r}: expected one character ({typename}), got {_describe(value)}"
            )
        return value
    raise MessageValueError(f"field {path!r}: unsupported basic type {typename!r}")


def _describe(value: Any) -> str:
    if value is None:
        return "no value (null)"
    kind = {
        bool: "bool",
        int: "integer",
        float: "number",
        str: "text",
        list: "list",
        dict: "mapping",
    }.get(type(value), type(value).__name__)
    return f"{kind} {_clip(repr(value), 60)}"


def _where(path: str) -> str:
    return f"field {path!r}: " if path else ""


def _msg_type_label(msg: Any) -> str:
    parts = type(msg).__module__.split(".")
    if len(parts) >= 2:
        return f"{parts[0]}/{parts[1]}/{type(msg).__name__}"
    return type(msg).__name__


# --- message -> YAML -----------------------------------------------------------------------


def message_to_dict(
    msg: Any,
    *,
    truncate_length: int | None = None,
    no_arr: bool = False,
    no_str: bool = False,
) -> dict[str, Any]:
    """The fields of ``msg`` as plain Python values (dicts, lists, numbers, text), in .msg
    order, as ``rosidl_runtime_py.message_to_ordereddict`` gives them, except that ``byte``
    fields are integers. ``truncate_length`` shortens strings and sequences (marked ``...``);
    ``no_arr`` / ``no_str`` replace sequences / strings by a short description."""
    return {
        name: _plain(getattr(msg, name), slot, truncate_length, no_arr, no_str)
        for name, slot in fields_of(msg)
    }


def _plain(value: Any, slot: Any, truncate: int | None, no_arr: bool, no_str: bool) -> Any:
    if isinstance(slot, rosidl.AbstractNestedType):
        if no_arr:
            if isinstance(slot, rosidl.Array):
                return f"<array type: {slot_type_name(slot)}>"
            return f"<sequence type: {slot_type_name(slot)}, length: {len(value)}>"
        items = list(value)
        cut = truncate is not None and len(items) > truncate
        if cut:
            items = items[:truncate]
        plain = [_plain(item, slot.value_type, truncate, no_arr, no_str) for item in items]
        return [*plain, "..."] if cut else plain
    if isinstance(slot, rosidl.NamespacedType):
        return message_to_dict(value, truncate_length=truncate, no_arr=no_arr, no_str=no_str)
    if isinstance(value, bytes):
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, str):
        if no_str:
            return f"<string length: {len(value)}>"
        if truncate is not None and len(value) > truncate:
            return value[:truncate] + "..."
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def message_to_yaml(
    msg: Any,
    *,
    truncate_length: int | None = None,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
) -> str:
    """``msg`` as a YAML document (block style unless ``flow_style``), fields in .msg order,
    as ``ros2 topic echo`` prints it (without the ``---`` that follows each message)."""
    data = message_to_dict(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return yaml_text(data, flow_style=flow_style)


def yaml_text(data: Any, *, flow_style: bool = False) -> str:
    """Plain data as YAML, keys in their order, one line per value however long."""
    text: str = yaml.dump(
        data,
        Dumper=yaml.SafeDumper,
        sort_keys=False,
        default_flow_style=flow_style,
        allow_unicode=True,
        width=sys.maxsize,
    )
    # A lone scalar is written as a document with an explicit end ("5.0\n...\n").
    return text.removesuffix("...\n")


def field_value(msg: Any, field: str) -> Any:
    """The value of a dotted field path (``wrench.force``) of ``msg``, as ``ros2 topic echo
    --field`` selects it; an unknown field is a :class:`MessageValueError`."""
    parts = [part for part in field.split(".") if part]
    if not parts:
        raise MessageValueError(f"invalid field {field!r}: expected e.g. 'wrench.force'")
    value = msg
    for depth, part in enumerate(parts):
        if not hasattr(value, "get_fields_and_field_types"):
            raise MessageValueError(
                f"invalid field {field!r}: {'.'.join(parts[:depth])} is not a message"
            )
        names = list(value.get_fields_and_field_types())
        if part not in names:
            where = ".".join(parts[:depth]) or _msg_type_label(msg)
            raise MessageValueError(
                f"invalid field {field!r}: {where} has no field {part!r} (its fields: "
                f"{', '.join(names) or 'none'})"
            )
        value = getattr(value, part)
    return value


def value_to_yaml(
    value: Any,
    slot: Any,
    *,
    truncate_length: int | None = None,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
) -> str:
    """A field value (from :func:`field_value`, its slot from :func:`field_slot`) as YAML."""
    if hasattr(value, "get_fields_and_field_types"):
        return message_to_yaml(
            value,
            truncate_length=truncate_length,
            no_arr=no_arr,
            no_str=no_str,
            flow_style=flow_style,
        )
    plain = _plain(value, slot, truncate_length, no_arr, no_str)
    return yaml_text(plain, flow_style=flow_style)


def field_slot(msg: Any, field: str) -> Any:
    """The rosidl slot type of a dotted field path of ``msg`` (validated by
    :func:`field_value` first)."""
    slot: Any = None
    value = msg
    for part in (p for p in field.split(".") if p):
        slot = dict(fields_of(value))[part]
        value = getattr(value, part)
    return slot
