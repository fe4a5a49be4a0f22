"""Errors of the ``ltsc`` command: printed as one clear line, never as a traceback."""

from __future__ import annotations

from ltsc_control.core.errors import LtscError


class CliError(LtscError):
    """A user-facing error of an ``ltsc`` sub-command (bad argument, missing file, ...)."""


class ExecutableNotFoundError(CliError):
    """``ltsc run``: the package or the executable does not exist."""
