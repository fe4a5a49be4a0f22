"""The controller's three modes, their numbers and their names: declared once.

The numbers are those of the ltsc_msgs constants (``SetMode.NULL_SPACE`` …,
``ControllerStatus.mode``; a test keeps them equal). Each mode has a *key*, the word users
type and files hold (force profile events, ``ltsc`` options: ``null_space``, ``naive``,
``learned``), and a *label* for people (the GUI: ``null space``, ``naive``, ``learned``).
"""

from __future__ import annotations

from enum import IntEnum

from ltsc_control.core.errors import ParameterError


class Mode(IntEnum):
    """Control mode (see the module docstring); the red button toggles NULL_SPACE and the
    last task mode (NAIVE or LEARNED)."""

    NULL_SPACE = 0
    NAIVE = 1
    LEARNED = 2

    @property
    def key(self) -> str:
        """``null_space``, ``naive`` or ``learned``: the name in files and options."""
        return self.name.lower()

    @property
    def label(self) -> str:
        """``null space``, ``naive`` or ``learned``: the name people read."""
        return self.key.replace("_", " ")

    @property
    def control_label(self) -> str:
        """``null space control``, ``naive task space control``, ``learned task space control``."""
        space = "" if self is Mode.NULL_SPACE else " task space"
        return f"{self.label}{space} control"

    @property
    def is_task_space(self) -> bool:
        """True for the task space modes (NAIVE, LEARNED), as ``ControllerStatus.task_space``."""
        return self is not Mode.NULL_SPACE

    @classmethod
    def parse(cls, value: object) -> Mode:
        """The mode of a number (0, 1, 2), a key (``naive``) or a Mode.

        Raises ParameterError naming the modes for anything else.
        """
        if isinstance(value, str):
            for mode in cls:
                if value == mode.key:
                    return mode
        elif isinstance(value, int) and not isinstance(value, bool):
            try:
                return cls(value)
            except ValueError:
                pass
        known = ", ".join(f"{m.value} ({m.key})" for m in cls)
        raise ParameterError(f"mode: expected one of {known}, got {value!r}")


#: The keys in mode-number order: ``("null_space", "naive", "learned")``.
MODE_KEYS = tuple(mode.key for mode in Mode)
