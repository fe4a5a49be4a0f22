"""Records and Eq. (1): the thresholds, the two metrics, too_close, PoseRecord."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.params import from_mapping
from ltsc_control.core.records import PoseRecord, RecordThresholds, pose_dissimilarity, too_close
from record_helpers import P0, R0, record, rot, shift

# ------------------------------------------------------------------ Eq. (1) metrics


def test_thresholds_are_the_paper_values_with_units() -> None:
    t = RecordThresholds()
    assert t.position_threshold == 0.15
    assert t.rotation_threshold == 0.73
    with pytest.raises(ParameterError, match="rotation_threshold"):
        from_mapping(RecordThresholds, {"rotation_threshold": 0.0})
    with pytest.raises(ParameterError, match="position_threshold"):
        RecordThresholds(position_threshold=float("nan"))


@pytest.mark.parametrize("degrees", [0.0, 10.0, 29.0, 30.0, 90.0, 179.0])
def test_frobenius_metric_is_2_sqrt2_sin_half_angle(degrees: float) -> None:
    _, d_rot = pose_dissimilarity(P0, R0, P0, rot("z", degrees) @ rot("x", 0.0))
    assert d_rot == pytest.approx(2 * math.sqrt(2) * math.sin(math.radians(degrees) / 2), abs=1e-12)


def test_dissimilarity_uses_the_relative_rotation() -> None:
    Ra = rot("x", 50.0) @ rot("z", 20.0)
    Rb = Ra @ rot("y", 25.0)
    d_pos, d_rot = pose_dissimilarity([0, 0, 0], Ra, [0.3, 0.4, 0], Rb)
    assert d_pos == pytest.approx(0.5)
    assert d_rot == pytest.approx(2 * math.sqrt(2) * math.sin(math.radians(25.0) / 2))


def test_too_close_needs_both_metrics_below_threshold() -> None:
    assert too_close(P0, R0, shift(0.10, 0, 0), R0)
    assert not too_close(P0, R0, shift(0.20, 0, 0), R0)
    assert not too_close(P0, R0, P0, rot("y", 40.0))
    assert too_close(P0, R0, shift(0.0, 0.14, 0), rot("x", 29.0))
    assert not too_close(P0, R0, shift(0.0, 0.16, 0), rot("x", 10.0))


# ------------------------------------------------------------------ add / overwrite


def test_pose_record_validation() -> None:
    with pytest.raises(NonFiniteInputError):
        PoseRecord(np.array([np.nan, 0, 0]), R0, np.zeros(7))
    with pytest.raises(NonFiniteInputError):
        PoseRecord(P0, R0, np.array([0, 0, 0, np.inf, 0, 0, 0]))
    with pytest.raises(ParameterError, match="rotation"):
        PoseRecord(P0, np.diag([1.0, 1.0, -1.0]), np.zeros(7))  # a mirror
    with pytest.raises(ParameterError, match="rotation"):
        PoseRecord(P0, 1.01 * R0, np.zeros(7))
    with pytest.raises(ParameterError, match="stamp_ns"):
        PoseRecord(P0, R0, np.zeros(7), -1)
    r = record()
    with pytest.raises(ValueError, match="read-only"):
        r.q[0] = 1.0
