"""``ltsc study analyse`` and ``ltsc study template`` through the command's main()."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from ltsc_control.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "study_example.csv"


def test_study_analyse_prints_both_tests_and_writes_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "result.json"
    assert main(["study", "analyse", str(EXAMPLE), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "participants with N and L: 6 (group 1 (P-N-L): 3, group 2 (P-L-N): 3)" in text
    duration, tlx = text.split("\ntask duration (s)\n")[1].split("\nNASA-TLX (raw)")
    assert "W (= W+)            20  (W- = 1, S = W+ - W- = 19)" in duration
    assert "exact p             0.0312" in duration
    assert "approximate p       0.0296" in duration
    assert "decided by          exact p (n = 6 without ties or zeros)" in duration
    assert "r = W/(n(n+1)/2)    0.952  (rank-biserial 0.905)" in duration
    assert "H0 (naive <= learned) rejected at alpha = 0.05" in duration
    assert "W (= W+)            21" in tlx and "exact p             0.0156" in tlx
    result = json.loads(out.read_text())
    assert result["duration"]["w_plus"] == 20
    assert result["duration"]["exact_p"] == pytest.approx(2 / 64)
    assert result["tlx_score"]["decided_by"] == "exact"
    assert result["excluded"] == []

    assert main(["study", "analyse", str(EXAMPLE), "--alpha", "0.02", "--tlx", "weighted"]) == 0
    text = capsys.readouterr().out
    assert "NASA-TLX (weighted)" in text
    assert "not rejected at alpha = 0.02" in text  # duration: 0.031 > 0.02


def test_study_template_round_trips_and_bad_files_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for weights in ("none", "w", "pairs"):
        path = tmp_path / f"t_{weights}.csv"
        assert main(["study", "template", str(path), "--weights", weights]) == 0
        text = path.read_text()
        assert "EXAMPLE" in text
        # the examples are commented out: reading the template finds a header and no rows
        assert main(["study", "analyse", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("ltsc study analyse: error: ") and "no data rows after the" in err
        # without the prefix the example rows are valid rows, weights included
        path.write_text(text.replace("# EXAMPLE: ", ""))
        assert main(["study", "analyse", str(path)]) == 0
        text = capsys.readouterr().out
        assert "EXCLUDED (not in the test):\n  p02: no N and no L row" in text  # only a P row
        assert "exact p             0.5000" in text  # p01 alone: n = 1
    assert main(["study", "template", str(tmp_path / "t_w.csv")]) == 2
    assert "exists (use --force" in capsys.readouterr().err

    bad = tmp_path / "bad.csv"
    bad.write_text(EXAMPLE.read_text().replace("s03,1,N,305.0,70", "s03,1,N,305.0,72"))
    assert main(["study", "analyse", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "line 12, column 'tlx_mental': rating must be a multiple of 5, got 72" in err
