"""Parameters declared once: a dataclass field carries default, unit, paper equation and bounds.

Every number of the method is a field of a frozen parameter dataclass built with
:func:`param`. :func:`from_mapping` validates a mapping of values (from a ROS node's
parameters or a YAML file) into an instance, raising :class:`ParameterError` that names
the parameter. :func:`describe` lists the declarations, for nodes (declare_parameter),
default YAML files and the README.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from ltsc_control.core.errors import ParameterError

T = TypeVar("T")


@dataclass(frozen=True)
class ParamInfo:
    """What a parameter means: unit, source equation, bounds, description."""

    name: str
    default: Any
    unit: str
    description: str
    equation: str
    minimum: float | None
    maximum: float | None
    exclusive_minimum: bool
    choices: tuple[Any, ...] | None
    length: int | None

    def bounds(self, *, with_unit: bool = False) -> str:
        """The constraints in words, e.g. ``> 0 s; <= 10 s`` or ``3 values``, ``one of a, b``
        (the unit after each bound if ``with_unit``); empty if there are none."""
        unit = f" {self.unit}" if with_unit and self.unit else ""
        parts = []
        if self.minimum is not None:
            parts.append(f"{'>' if self.exclusive_minimum else '>='} {self.minimum:g}{unit}")
        if self.maximum is not None:
            parts.append(f"<= {self.maximum:g}{unit}")
        if self.length is not None:
            parts.append(f"{self.length} values")
        if self.choices is not None:
            parts.append("one of " + ", ".join(str(c) for c in self.choices))
        return "; ".join(parts)


def param(
    default: Any,
    *,
    unit: str,
    description: str,
    equation: str = "",
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: bool = False,
    choices: Sequence[Any] | None = None,
    length: int | None = None,
) -> Any:
    """A dataclass field for a validated parameter.

    ``minimum``/``maximum`` bound a number or every element of a list; ``length`` fixes a
    list's length; ``choices`` restricts a value to a set. Lists are stored as tuples.
    """
    meta = {
        "unit": unit,
        "description": description,
        "equation": equation,
        "minimum": minimum,
        "maximum": maximum,
        "exclusive_minimum": exclusive_minimum,
        "choices": tuple(choices) if choices is not None else None,
        "length": length,
    }
    if isinstance(default, list):
        default = tuple(default)
    return dataclasses.field(default=default, metadata={"ltsc": meta})


def describe(cls: type) -> list[ParamInfo]:
    """The parameter declarations of a parameter dataclass, in field order."""
    infos = []
    for f in dataclasses.fields(cls):
        meta = f.metadata.get("ltsc")
        if meta is None:
            continue
        infos.append(ParamInfo(name=f.name, default=f.default, **meta))
    return infos


def _check_number(info: ParamInfo, value: Any, where: str) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where}: expected a number [{info.unit}], got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{where}: must be finite [{info.unit}], got {value!r}")
    if info.minimum is not None:
        if info.exclusive_minimum and not value > info.minimum:
            raise ParameterError(f"{where}: must be > {info.minimum} {info.unit}, got {value!r}")
        if not info.exclusive_minimum and value < info.minimum:
            raise ParameterError(f"{where}: must be >= {info.minimum} {info.unit}, got {value!r}")
    if info.maximum is not None and value > info.maximum:
        raise ParameterError(f"{where}: must be <= {info.maximum} {info.unit}, got {value!r}")
    return value


def validate_value(info: ParamInfo, value: Any, *, prefix: str = "") -> Any:
    """Check one value against its declaration and return it normalised (lists -> tuples)."""
    where = f"{prefix}{info.name}"
    default = info.default
    if info.choices is not None and value not in info.choices:
        raise ParameterError(f"{where}: must be one of {list(info.choices)}, got {value!r}")
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParameterError(f"{where}: expected true or false, got {value!r}")
        return value
    if isinstance(default, (int, float)):
        number = _check_number(info, value, where)
        return float(number) if isinstance(default, float) else number
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ParameterError(f"{where}: expected a string, got {value!r}")
        return value
    if isinstance(default, tuple):
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ParameterError(f"{where}: expected a list [{info.unit}], got {value!r}")
        items = tuple(value)
        if info.length is not None and len(items) != info.length:
            raise ParameterError(
                f"{where}: expected {info.length} values [{info.unit}], got {len(items)}"
            )
        if default and isinstance(default[0], str):
            if not all(isinstance(v, str) for v in items):
                raise ParameterError(f"{where}: expected a list of strings, got {value!r}")
            return items
        return tuple(float(_check_number(info, v, f"{where}[{i}]")) for i, v in enumerate(items))
    raise ParameterError(f"{where}: unsupported parameter type {type(default).__name__}")


def from_mapping(cls: type[T], values: Mapping[str, Any] | None = None, *, prefix: str = "") -> T:
    """Build ``cls`` from ``values`` (missing keys take defaults); unknown keys are an error."""
    values = dict(values or {})
    infos = {info.name: info for info in describe(cls)}
    unknown = sorted(set(values) - set(infos))
    if unknown:
        raise ParameterError(
            f"{prefix}{unknown[0]}: unknown parameter; known: {', '.join(sorted(infos))}"
        )
    checked = {
        name: validate_value(info, values[name], prefix=prefix)
        for name, info in infos.items()
        if name in values
    }
    try:
        return cls(**checked)
    except ParameterError:
        raise
    except (TypeError, ValueError) as exc:  # cross-field checks in __post_init__
        raise ParameterError(f"{prefix}{exc}") from exc


def to_mapping(instance: Any) -> dict[str, Any]:
    """The values of a parameter dataclass instance, lists as lists (for YAML / ROS)."""
    out: dict[str, Any] = {}
    for info in describe(type(instance)):
        value = getattr(instance, info.name)
        out[info.name] = list(value) if isinstance(value, tuple) else value
    return out


def validate_fields(instance: Any) -> None:
    """Check every declared field of a frozen parameter dataclass, normalising in place.

    Call it from ``__post_init__`` so that direct construction is validated exactly like
    :func:`from_mapping` (bounds, choices, lengths; lists become tuples).
    """
    for info in describe(type(instance)):
        value = validate_value(info, getattr(instance, info.name))
        object.__setattr__(instance, info.name, value)
