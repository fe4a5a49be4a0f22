"""Errors of the user-study tools: every one names the field (and row) that is wrong."""

from __future__ import annotations

from ltsc_control.core.errors import LtscError


class StudyError(LtscError):
    """Root of the user-study errors."""


class TlxError(StudyError, ValueError):
    """A NASA-TLX rating or weight is out of range, not a step of 5, or inconsistent."""


class StudyDataError(StudyError):
    """A study data file cannot be read: the message names the line and the column."""


class StudyAnalysisError(StudyError):
    """The paired test cannot be computed (e.g. no participant with both N and L)."""
