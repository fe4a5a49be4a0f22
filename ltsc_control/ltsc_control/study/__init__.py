"""User-study tools: NASA-TLX scores, the study data file, the naive-vs-learned paired test.

Pure Python (numpy, scipy; no rclpy). See docs/study.md.
"""

from __future__ import annotations

from ltsc_control.study.analysis import (
    SignedRankParams,
    SignedRankResult,
    StudyReport,
    analyse_study,
    signed_rank_naive_greater,
)
from ltsc_control.study.data import StudyData, StudyRow, load_study, parse_study
from ltsc_control.study.errors import StudyAnalysisError, StudyDataError, StudyError, TlxError
from ltsc_control.study.tlx import PAIRS, SUBSCALES, TlxRatings, TlxWeights

__all__ = [
    "PAIRS",
    "SUBSCALES",
    "SignedRankParams",
    "SignedRankResult",
    "StudyAnalysisError",
    "StudyData",
    "StudyDataError",
    "StudyError",
    "StudyReport",
    "StudyRow",
    "TlxError",
    "TlxRatings",
    "TlxWeights",
    "analyse_study",
    "load_study",
    "parse_study",
    "signed_rank_naive_greater",
]
