"""Scripted operator: the wrench on the handle over time, button presses and mode changes.

A profile is a list of keyframes ``(t, wrench)`` — time in s from the start, wrench
``[fx, fy, fz, tx, ty, tz]`` in N and N·m in the handle frame — interpolated linearly
(or held, ``interpolation: step``) between them, plus timed events: a press of the
``red`` or ``green`` button, or a switch of the task mode (``naive``, ``learned``,
``null_space``, as the controller's Mode names). Before the first keyframe and after the
last one the wrench of that keyframe holds; end with a zero keyframe to let go. Two
keyframes at the same time make a jump (the later one applies from that time on).

YAML::

    format: ltsc-force-profile      # optional
    version: 1                      # optional
    description: free text
    interpolation: linear           # or step
    keyframes:
      - {t: 0.0, wrench: [0, 0, 0, 0, 0, 0]}
      - {t: 1.0, force: [10, 0, 0]}          # force and/or torque: missing parts are 0
      - {t: 2.0, force: [10, 0, 0], torque: [0, 0, 0.5]}
    events:
      - {t: 3.0, button: red}
      - {t: 4.0, mode: learned}

CSV: a header ``t,fx,fy,fz,tx,ty,tz`` with optional ``button`` and ``mode`` columns (empty
cells allowed); lines starting with ``#`` are comments; one row per keyframe, and a row may
carry an event at its time. CSV profiles interpolate linearly unless loaded with
``interpolation="step"``.
"""

from __future__ import annotations

import bisect
import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from ltsc_control.core.errors import LtscError
from ltsc_control.core.modes import MODE_KEYS

FloatArray = npt.NDArray[np.float64]

PROFILE_FORMAT = "ltsc-force-profile"
PROFILE_VERSION = 1
BUTTONS = ("red", "green")
INTERPOLATIONS = ("linear", "step")
_WRENCH_COLUMNS = ("fx", "fy", "fz", "tx", "ty", "tz")
_MAX_DURATION = 24 * 3600.0  # s: longer is a unit mistake (ms?), not a session


class ForceProfileError(LtscError, ValueError):
    """A force profile file or definition is malformed; the message names file and field."""


@dataclass(frozen=True)
class ProfileEvent:
    """A timed event: ``kind`` is ``"button"`` (value red/green) or ``"mode"`` (value a mode)."""

    t: float
    kind: str
    value: str


class ForceProfile:
    """Piecewise-linear (or step) handle wrench over time with timed events.

    times: keyframe times (k,) in s, non-decreasing, >= 0; wrenches: (k, 6) N and N·m,
    handle frame. Build with :meth:`load` or :meth:`from_dict`, or directly.
    """

    def __init__(
        self,
        times: Sequence[float] | FloatArray,
        wrenches: Sequence[Sequence[float]] | FloatArray,
        *,
        interpolation: str = "linear",
        events: Sequence[ProfileEvent] = (),
        description: str = "",
        source: str = "profile",
    ) -> None:
        def fail(message: str) -> ForceProfileError:
            return ForceProfileError(f"{source}: {message}")

        t = np.array(times, dtype=np.float64).reshape(-1)
        w = np.array(wrenches, dtype=np.float64)
        if t.size == 0:
            raise fail("keyframes: at least one keyframe is needed")
        if w.shape != (t.size, 6):
            raise fail(f"keyframes: expected {t.size} wrenches of 6 values, got shape {w.shape}")
        if not np.isfinite(t).all() or not np.isfinite(w).all():
            raise fail("keyframes: times and wrenches must be finite")
        if t[0] < 0.0:
            raise fail(f"keyframes: times must be >= 0 s, got {t[0]}")
        if np.any(np.diff(t) < 0.0):
            k = int(np.argmax(np.diff(t) < 0.0)) + 1
            raise fail(f"keyframes[{k}]: time {t[k]} s is before the previous {t[k - 1]} s")
        if interpolation not in INTERPOLATIONS:
            raise fail(
                f"interpolation: must be one of {list(INTERPOLATIONS)}, got {interpolation!r}"
            )
        checked = []
        for i, event in enumerate(events):
            where = f"events[{i}]"
            if not (math.isfinite(event.t) and 0.0 <= event.t <= _MAX_DURATION):
                raise fail(f"{where}.t: must be a finite time >= 0 s, got {event.t!r}")
            allowed = {"button": BUTTONS, "mode": MODE_KEYS}.get(event.kind)
            if allowed is None:
                raise fail(f"{where}: kind must be 'button' or 'mode', got {event.kind!r}")
            if event.value not in allowed:
                raise fail(
                    f"{where}.{event.kind}: must be one of {list(allowed)}, got {event.value!r}"
                )
            checked.append(event)
        if t[-1] > _MAX_DURATION:
            raise fail(f"keyframes: {t[-1]} s is longer than a day (milliseconds given as s?)")
        t.setflags(write=False)
        w.setflags(write=False)
        self._times = t
        self._time_list = t.tolist()
        self._wrenches = w
        self._interpolation = interpolation
        self._events = tuple(sorted(checked, key=lambda e: e.t))  # stable: file order at ties
        self._event_times = [e.t for e in self._events]
        self.description = description
        self.source = source

    # -- queries -------------------------------------------------------------------------

    @property
    def times(self) -> FloatArray:
        """Keyframe times (k,), s (read-only)."""
        return self._times

    @property
    def wrenches(self) -> FloatArray:
        """Keyframe wrenches (k, 6), N and N·m, handle frame (read-only)."""
        return self._wrenches

    @property
    def interpolation(self) -> str:
        """``linear`` or ``step``."""
        return self._interpolation

    @property
    def events(self) -> tuple[ProfileEvent, ...]:
        """All events in time order."""
        return self._events

    @property
    def duration(self) -> float:
        """Time of the last keyframe or event, whichever is later (s)."""
        last_event = self._events[-1].t if self._events else 0.0
        return max(float(self._times[-1]), last_event)

    def wrench_at(self, t: float) -> FloatArray:
        """Wrench (6,) at time ``t`` (s): interpolated; the first/last keyframe holds outside."""
        times, wrenches = self._times, self._wrenches
        if not math.isfinite(t):
            raise ForceProfileError(f"{self.source}: t must be finite, got {t!r}")
        # index of the last keyframe at or before t (at a jump: the later keyframe)
        k = bisect.bisect_right(self._time_list, t) - 1
        if k < 0:
            return np.array(wrenches[0], dtype=np.float64)
        if k >= times.size - 1 or self._interpolation == "step":
            return np.array(wrenches[k], dtype=np.float64)
        t0, t1 = float(times[k]), float(times[k + 1])
        s = (t - t0) / (t1 - t0)  # t1 > t0: k is the last keyframe at or before t
        out: FloatArray = (1.0 - s) * wrenches[k] + s * wrenches[k + 1]
        return out

    def events_between(self, t0: float, t1: float) -> tuple[ProfileEvent, ...]:
        """Events with ``t0 <= t < t1`` (s): consecutive windows see each event exactly once."""
        lo = bisect.bisect_left(self._event_times, t0)
        hi = bisect.bisect_left(self._event_times, t1)
        return self._events[lo:hi]

    # -- files ---------------------------------------------------------------------------

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], *, interpolation: str | None = None
    ) -> ForceProfile:
        """Read a YAML (``.yaml``/``.yml``) or CSV (``.csv``) profile; ForceProfileError on errors.

        interpolation: overrides the file's (CSV files have none: linear).
        """
        source = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ForceProfileError(f"{source}: cannot read force profile: {exc}") from exc
        suffix = Path(path).suffix.lower()
        if suffix == ".csv":
            return cls._from_csv(text, source=source, interpolation=interpolation or "linear")
        if suffix not in (".yaml", ".yml"):
            raise ForceProfileError(f"{source}: unknown profile type {suffix!r} (.yaml or .csv)")
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ForceProfileError(f"{source}: not valid YAML: {exc}") from exc
        if interpolation is not None and isinstance(data, dict):
            data = {**data, "interpolation": interpolation}
        return cls.from_dict(data, source=source)

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "profile") -> ForceProfile:
        """Validate plain data in the YAML layout (see the module docstring)."""

        def fail(message: str) -> ForceProfileError:
            return ForceProfileError(f"{source}: {message}")

        if not isinstance(data, Mapping):
            raise fail(f"expected a mapping with keyframes, got {type(data).__name__}")
        known = {"format", "version", "description", "interpolation", "keyframes", "events"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise fail(f"{unknown[0]}: unknown field; known: {', '.join(sorted(known))}")
        if data.get("format", PROFILE_FORMAT) != PROFILE_FORMAT:
            raise fail(f"format: expected {PROFILE_FORMAT!r}, got {data.get('format')!r}")
        version = data.get("version", PROFILE_VERSION)
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise fail(f"version: expected a positive integer, got {version!r}")
        if version > PROFILE_VERSION:
            raise fail(f"version: {version} is newer than this ltsc reads ({PROFILE_VERSION})")
        description = data.get("description", "")
        if not isinstance(description, str):
            raise fail(f"description: expected text, got {description!r}")
        interpolation = data.get("interpolation", "linear")
        keyframes = data.get("keyframes")
        if not isinstance(keyframes, list) or not keyframes:
            raise fail("keyframes: expected a non-empty list of {t, wrench | force/torque}")
        times, wrenches = [], []
        for i, item in enumerate(keyframes):
            where = f"keyframes[{i}]"
            if not isinstance(item, Mapping):
                raise fail(f"{where}: expected a mapping, got {item!r}")
            extra = sorted(set(item) - {"t", "wrench", "force", "torque"})
            if extra:
                raise fail(f"{where}.{extra[0]}: unknown field (t, wrench, force, torque)")
            times.append(_number(item.get("t"), f"{where}.t", fail, "s"))
            if "wrench" in item:
                if "force" in item or "torque" in item:
                    raise fail(f"{where}: give wrench, or force and/or torque, not both")
                wrenches.append(_vector(item["wrench"], 6, f"{where}.wrench", fail, "N, N·m"))
            elif "force" in item or "torque" in item:
                force = _vector(item.get("force", [0, 0, 0]), 3, f"{where}.force", fail, "N")
                torque = _vector(item.get("torque", [0, 0, 0]), 3, f"{where}.torque", fail, "N·m")
                wrenches.append(force + torque)
            else:
                raise fail(f"{where}: needs wrench (6 values) or force/torque (3 values each)")
        raw_events = data.get("events") or []
        if not isinstance(raw_events, list):
            raise fail("events: expected a list of {t, button | mode}")
        events = []
        for i, item in enumerate(raw_events):
            where = f"events[{i}]"
            if not isinstance(item, Mapping):
                raise fail(f"{where}: expected a mapping, got {item!r}")
            extra = sorted(set(item) - {"t", "button", "mode"})
            if extra:
                raise fail(f"{where}.{extra[0]}: unknown field (t, button, mode)")
            kinds = [k for k in ("button", "mode") if k in item]
            if len(kinds) != 1:
                raise fail(f"{where}: needs exactly one of button or mode")
            value = item[kinds[0]]
            if not isinstance(value, str):
                raise fail(f"{where}.{kinds[0]}: expected a name, got {value!r}")
            events.append(
                ProfileEvent(_number(item.get("t"), f"{where}.t", fail, "s"), kinds[0], value)
            )
        return cls(
            times,
            wrenches,
            interpolation=interpolation if isinstance(interpolation, str) else repr(interpolation),
            events=events,
            description=description,
            source=source,
        )

    @classmethod
    def _from_csv(cls, text: str, *, source: str, interpolation: str) -> ForceProfile:
        def fail(message: str) -> ForceProfileError:
            return ForceProfileError(f"{source}: {message}")

        lines = [
            line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")
        ]
        if not lines:
            raise fail("empty CSV profile: expected a header t,fx,fy,fz,tx,ty,tz")
        reader = csv.reader(io.StringIO("\n".join(lines)))
        header = [h.strip().lower() for h in next(reader)]
        required = ["t", *_WRENCH_COLUMNS]
        missing = [c for c in required if c not in header]
        if missing:
            raise fail(f"CSV header: missing column {missing[0]!r} (need {','.join(required)})")
        unknown = [c for c in header if c not in (*required, "button", "mode")]
        if unknown:
            raise fail(f"CSV header: unknown column {unknown[0]!r}")
        column = {name: header.index(name) for name in header}
        times, wrenches, events = [], [], []
        for row_number, row in enumerate(reader, start=2):
            where = f"row {row_number}"
            if len(row) != len(header):
                raise fail(f"{where}: expected {len(header)} values, got {len(row)}")
            cells = [c.strip() for c in row]
            values = []
            for name in required:
                try:
                    values.append(float(cells[column[name]]))
                except ValueError:
                    raise fail(f"{where}.{name}: not a number: {cells[column[name]]!r}") from None
            if not all(math.isfinite(v) for v in values):
                raise fail(f"{where}: values must be finite")
            times.append(values[0])
            wrenches.append(values[1:])
            for kind in ("button", "mode"):
                if kind in column and cells[column[kind]]:
                    events.append(ProfileEvent(values[0], kind, cells[column[kind]].lower()))
        if not times:
            raise fail("CSV profile has a header but no rows")
        return cls(times, wrenches, interpolation=interpolation, events=events, source=source)


def _number(value: Any, field: str, fail: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(f"{field}: expected a number [{unit}], got {value!r}")
    if not math.isfinite(value):
        raise fail(f"{field}: must be finite [{unit}], got {value!r}")
    return float(value)


def _vector(value: Any, length: int, field: str, fail: Any, unit: str) -> list[float]:
    if not isinstance(value, list) or len(value) != length:
        raise fail(f"{field}: expected a list of {length} numbers [{unit}], got {value!r}")
    return [_number(v, f"{field}[{i}]", fail, unit) for i, v in enumerate(value)]
