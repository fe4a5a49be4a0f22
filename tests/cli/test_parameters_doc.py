"""docs/parameters.md is generated from the parameter dataclasses and must not drift."""

from __future__ import annotations

from pathlib import Path

from ltsc_control.cli.params_dump import markdown, parameter_classes
from ltsc_control.core.params import describe

DOC = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def test_parameters_doc_is_up_to_date() -> None:
    assert DOC.read_text(encoding="utf-8") == markdown(), (
        "docs/parameters.md is stale: run `ltsc params dump --markdown > docs/parameters.md`"
    )


def test_every_declared_parameter_is_documented_with_its_unit() -> None:
    text = DOC.read_text(encoding="utf-8")
    for found in parameter_classes().values():
        for cls in found:
            for info in describe(cls):
                assert f"| `{info.name}` |" in text, info.name
