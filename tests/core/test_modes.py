"""The one Mode: numbers, keys, labels, parsing."""

from __future__ import annotations

import pytest
from ltsc_control.core import controller
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.modes import MODE_KEYS, Mode


def test_numbers_keys_and_labels() -> None:
    assert [(int(m), m.key, m.label) for m in Mode] == [
        (0, "null_space", "null space"),
        (1, "naive", "naive"),
        (2, "learned", "learned"),
    ]
    assert MODE_KEYS == ("null_space", "naive", "learned")
    assert [m.control_label for m in Mode] == [
        "null space control",
        "naive task space control",
        "learned task space control",
    ]
    assert [m.is_task_space for m in Mode] == [False, True, True]
    assert controller.Mode is Mode  # the controller's Mode is this one, not a copy


@pytest.mark.parametrize(("value", "mode"), [(0, Mode.NULL_SPACE), ("learned", Mode.LEARNED)])
def test_parse_takes_numbers_keys_and_modes(value: object, mode: Mode) -> None:
    assert Mode.parse(value) is mode
    assert Mode.parse(mode) is mode


@pytest.mark.parametrize("value", [7, -1, "LEARNED", "null space", True, 1.0, None])
def test_parse_refuses_anything_else_naming_the_modes(value: object) -> None:
    expected = r"mode: expected one of 0 \(null_space\), 1 \(naive\), 2 \(learned\), got"
    with pytest.raises(ParameterError, match=expected):
        Mode.parse(value)
