"""``ltsc study simulate``: the in-silico study writes a study CSV that ``ltsc study analyse``
reads; ``--jobs 2`` gives the same bytes as one process."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from ltsc_control.cli.main import main
from ltsc_control.study.data import load_study
from ltsc_ftsensor_sim.operator.study import assign_groups


@pytest.mark.slow  # two participants twice (serial, then two processes): ~17 s here
def test_simulate_two_participants_then_analyse_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    args = ["study", "simulate", "--participants", "2", "--seed", "3"]
    assert main([*args, "--out", str(serial)]) == 0
    text = capsys.readouterr().out
    assert "in-silico study: 2 simulated participants, seed 3" in text
    assert text.count("\ns01 ") == 1 and text.count("\ns02 ") == 1  # the table
    assert "note: no NASA-TLX ratings in the file" in text
    assert "task duration (s)" in text and "exact p" in text and "approximate p" in text
    csv_text = (serial / "study.csv").read_text()
    data = load_study(serial / "study.csv")
    assert [r.participant for r in data.rows] == ["s01"] * 3 + ["s02"] * 3
    assert {r.group for r in data.rows} == {1, 2}  # balanced: one in each group
    for row in data.rows:
        assert row.ratings is None and row.weights is None  # no invented ratings
        assert row.completed and 5.0 < row.duration_s < 180.0
    orders = {
        r.participant: "".join(x.task for x in data.rows if x.participant == r.participant)
        for r in data.rows
    }
    groups = {r.participant: r.group for r in data.rows}
    assert all(orders[p] == ("PNL" if groups[p] == 1 else "PLN") for p in orders)
    details = json.loads((serial / "participants.json").read_text())
    assert details["seed"] == 3 and len(details["participants"]) == 2
    assert details["participants"][0]["params"]["max_force"] >= 15.0

    assert main([*args, "--out", str(parallel), "--jobs", "2"]) == 0
    capsys.readouterr()
    assert (parallel / "study.csv").read_bytes() == csv_text.encode()
    assert (parallel / "participants.json").read_bytes() == (
        serial / "participants.json"
    ).read_bytes()

    assert main(["study", "analyse", str(serial / "study.csv")]) == 0
    analysed = capsys.readouterr().out
    assert "participants with N and L: 2" in analysed
    assert "NASA-TLX (raw): not analysed, no ratings" in analysed


def test_group_assignment_is_balanced_and_seeded() -> None:
    for n in (1, 2, 5, 12):
        groups = assign_groups(n, seed=11)
        assert len(groups) == n and abs(groups.count(1) - groups.count(2)) <= 1
        assert groups == assign_groups(n, seed=11)
    assert assign_groups(12, seed=1) != assign_groups(12, seed=2)


def test_bad_options_are_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["study", "simulate", "--participants", "0", "--seed", "1", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "--participants: must be >= 1" in capsys.readouterr().err
    missing = tmp_path / "missing.yaml"
    code = main(
        [
            "study",
            "simulate",
            "--participants",
            "1",
            "--seed",
            "1",
            "--out",
            str(tmp_path),
            "--scenario",
            str(missing),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("ltsc study simulate: error: ") and "missing.yaml" in err
