"""Exception hierarchy of the ltsc core: every error the core raises is an LtscError."""

from __future__ import annotations


class LtscError(Exception):
    """Root of all errors raised by ltsc."""


class ParameterError(LtscError, ValueError):
    """A parameter has a bad value; the message names the parameter."""


class ModelError(LtscError):
    """The robot model cannot be built or loaded."""


class LibraryFileError(LtscError):
    """A pose-library file cannot be read or written (corrupt, foreign, wrong version)."""


class ScenarioError(LtscError):
    """A scenario file is missing, malformed or inconsistent with the robot."""


class NonFiniteInputError(LtscError, ValueError):
    """An input (wrench, configuration) contains NaN or infinity."""
