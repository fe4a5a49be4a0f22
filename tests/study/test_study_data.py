"""The study CSV: parsing, weights columns, and errors that name the line and column."""

from __future__ import annotations

from pathlib import Path

import pytest
from ltsc_control.study.data import (
    PAIR_COLUMNS,
    WEIGHT_COLUMNS,
    StudyData,
    load_study,
    parse_study,
)
from ltsc_control.study.errors import StudyDataError
from ltsc_control.study.tlx import PAIRS, TlxWeights

SUBS = ("mental", "physical", "temporal", "performance", "effort", "frustration")
HEADER = "participant,group,task,duration_s," + ",".join(f"tlx_{s}" for s in SUBS)
GOOD = "p1,1,N,251.5,60,45,50,40,65,45"


def parse(*lines: str) -> StudyData:
    return parse_study([line + "\n" for line in lines], source="s.csv")


def test_rows_comments_and_blank_lines() -> None:
    data = parse_study(
        [
            "# a comment before the header\n",
            HEADER + "\n",
            "\n",
            "# EXAMPLE: x,1,N,1,0,0,0,0,0,0\n",
            GOOD + "\n",
            "p1,1,l,148,35,25,30,25,35,20\n",
        ],
        source="s.csv",
    )
    assert [row.task for row in data.rows] == ["N", "L"]  # task case-insensitive
    first = data.rows[0]
    assert (first.participant, first.group, first.duration_s, first.line) == ("p1", 1, 251.5, 5)
    assert first.ratings is not None and first.ratings.raw() == pytest.approx(305 / 6)
    assert first.weights is None
    assert data.participants() == ["p1"]


def test_weight_columns_and_pair_columns_give_the_same_weights() -> None:
    weights = ("4", "2", "3", "1", "5", "0")
    data = parse(HEADER + "," + ",".join(WEIGHT_COLUMNS), GOOD + "," + ",".join(weights))
    expected = TlxWeights(4, 2, 3, 1, 5, 0)
    assert data.rows[0].weights == expected
    score = dict(zip(SUBS, (4, 2, 3, 1, 5, 0), strict=True))
    winners = [a if score[a] > score[b] else b for a, b in PAIRS]
    data = parse(HEADER + "," + ",".join(PAIR_COLUMNS), GOOD + "," + ",".join(winners))
    assert data.rows[0].weights == expected
    empty = parse(HEADER + "," + ",".join(WEIGHT_COLUMNS), GOOD + ",,,,,,")
    assert empty.rows[0].weights is None


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ((HEADER,), "s.csv: no data rows after the header on line 1"),
        (("# only a comment",), "s.csv: no header line"),
        (
            (HEADER.replace(",tlx_effort", ""), GOOD),
            r"line 1 \(header\): missing column\(s\): tlx_effort",
        ),
        ((HEADER + ",comment", GOOD + ",x"), "unknown column.*'comment'"),
        ((HEADER + ",task", GOOD + ",N"), "column 'task' appears twice"),
        ((HEADER + ",w_mental", GOOD + ",3"), "incomplete weight columns, missing w_physical"),
        (
            (HEADER + "," + ",".join(WEIGHT_COLUMNS) + ",pair_mental_physical", GOOD),
            "either the w_\\* weight columns or the pair_\\* columns",
        ),
        ((HEADER, "p1,1,N,251.5,60,45"), "line 2: 6 cells, the header has 10 columns"),
        ((HEADER, ",1,N,251.5,60,45,50,40,65,45"), "line 2, column 'participant': empty"),
        ((HEADER, GOOD.replace(",1,", ",3,")), "line 2, column 'group': must be 1 .* or 2"),
        ((HEADER, GOOD.replace(",N,", ",X,")), "line 2, column 'task': must be one of P, N, L"),
        ((HEADER, GOOD.replace("251.5", "4:11")), "column 'duration_s': not a number: '4:11'"),
        ((HEADER, GOOD.replace("251.5", "")), "column 'duration_s': empty, a number"),
        ((HEADER, GOOD.replace("251.5", "-3")), "column 'duration_s': must be > 0 s"),
        ((HEADER, GOOD.replace("251.5", "inf")), "column 'duration_s': must be finite"),
        ((HEADER, GOOD.replace(",40,", ",42,")), "column 'tlx_performance': rating must be a mul"),
        ((HEADER, GOOD.replace(",65,", ",105,")), "column 'tlx_effort': rating must be in 0..100"),
        ((HEADER, GOOD, GOOD), "line 3, column 'task': participant 'p1' has task N twice .*line 2"),
        (
            (HEADER, GOOD, "p1,2,L,148,35,25,30,25,35,20"),
            "line 3, column 'group': participant 'p1' is in group 2 here but in group 1 on line 2",
        ),
        (
            (HEADER + "," + ",".join(WEIGHT_COLUMNS), GOOD + ",4,2,3,1,5,"),
            "line 2, column 'w_frustration': empty while other weight columns are filled",
        ),
        (
            (HEADER + "," + ",".join(WEIGHT_COLUMNS), GOOD + ",4,2,3,1,5,x"),
            "line 2, column 'w_frustration': weight must be an integer",
        ),
        (
            (HEADER + "," + ",".join(WEIGHT_COLUMNS), GOOD + ",4,2,3,1,5,1"),
            r"line 2, column 'w_\*': weights must sum to 15",
        ),
        (
            (HEADER + "," + ",".join(PAIR_COLUMNS), GOOD + "," + ",".join(["effort"] * 15)),
            "line 2, column 'pair_mental_physical': must name 'mental' or 'physical'",
        ),
    ],
)
def test_bad_files_name_the_line_and_column(lines: tuple[str, ...], message: str) -> None:
    with pytest.raises(StudyDataError, match=message):
        parse(*lines)


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(StudyDataError, match="cannot read"):
        load_study(tmp_path / "missing.csv")
    binary = tmp_path / "b.csv"
    binary.write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(StudyDataError, match="not a UTF-8 text file"):
        load_study(binary)
    bom = tmp_path / "bom.csv"  # Excel writes a byte-order mark
    bom.write_text("\ufeff" + HEADER + "\n" + GOOD + "\n", encoding="utf-8")
    assert load_study(bom).rows[0].participant == "p1"


def test_empty_ratings_and_the_completed_column() -> None:
    data = parse(
        HEADER + ",completed",
        "s01,1,P,30.5,,,,,,,yes",
        "s01,1,N,180,,,,,,,no",
        "s01,1,L,20.25,,,,,,,",
        GOOD + ",yes",
    )
    assert [row.ratings is None for row in data.rows] == [True, True, True, False]
    assert [row.completed for row in data.rows] == [True, False, True, True]
    without_column = parse(HEADER, "s01,1,N,12.0,,,,,,")
    assert without_column.rows[0].completed and without_column.rows[0].ratings is None


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("s01,1,N,12.0,50,,,,,,", "column 'tlx_physical': empty while other ratings are filled"),
        ("s01,1,N,12.0,,,,,,,maybe", "column 'completed': must be yes, no or empty"),
    ],
)
def test_partial_ratings_and_bad_completed_values_are_errors(row: str, message: str) -> None:
    with pytest.raises(StudyDataError, match=message):
        parse(HEADER + ",completed", row)
