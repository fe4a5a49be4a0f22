"""The user-study data file: one CSV row per participant and task.

Format (UTF-8, comma-separated, read with the standard ``csv`` module); the header is one
line, wrapped here::

    participant,group,task,duration_s,tlx_mental,tlx_physical,tlx_temporal,
        tlx_performance,tlx_effort,tlx_frustration
    p01,1,P,412.0,55,30,40,35,60,25
    p01,1,N,251.5,60,45,50,40,65,45
    p01,1,L,148.0,35,25,30,25,35,20

- ``participant``: any non-empty identifier.
- ``group``: crossover group, ``1`` (order P-N-L) or ``2`` (order P-L-N); the same for all
  rows of a participant.
- ``task``: ``P`` (planning: record the final configuration), ``N`` (naive task space
  control) or ``L`` (learned task space control); each at most once per participant.
- ``duration_s``: task duration in seconds, finite and > 0.
- ``tlx_<subscale>``: the six NASA-TLX ratings (mental, physical, temporal, performance,
  effort, frustration), 0–100 in steps of 5; all six may be left empty (no questionnaire for
  that task, e.g. a simulated participant): the row then has no TLX score.
- Optional ``completed``: ``yes`` (or empty) when the task was completed, ``no`` when it was
  stopped at a time limit without completing; ``duration_s`` is then that limit (a lower
  bound of the duration), and the analysis says so.
- Optional, for the weighted TLX, either six weight columns ``w_<subscale>`` (integers 0–5
  summing to 15) or the 15 pairwise comparisons ``pair_<a>_<b>`` (``a`` before ``b`` in the
  order above, e.g. ``pair_mental_physical``), each holding the name of the subscale chosen.
  In a row they are all filled or all empty (an empty set means no weights for that row).
  If the weights were collected once per participant, repeat them on each row.

Blank lines and lines whose first cell starts with ``#`` are comments. Every other line is
read: a bad cell, an unknown or duplicate column, a duplicate (participant, task) or a
participant whose group changes is a :class:`StudyDataError` naming the line and column.
Nothing is dropped here; a participant without an N or an L row is reported by the analysis
(:func:`ltsc_control.study.analysis.analyse_study`), not skipped silently.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from ltsc_control.study.errors import StudyDataError, TlxError
from ltsc_control.study.tlx import PAIRS, SUBSCALES, TlxRatings, TlxWeights, check_rating

TASKS: tuple[str, ...] = ("P", "N", "L")
GROUP_ORDERS: dict[int, str] = {1: "P-N-L", 2: "P-L-N"}

BASE_COLUMNS: tuple[str, ...] = ("participant", "group", "task", "duration_s")
COMPLETED_COLUMN = "completed"
COMPLETED_VALUES: dict[str, bool] = {"": True, "yes": True, "no": False}
RATING_COLUMNS: tuple[str, ...] = tuple(f"tlx_{name}" for name in SUBSCALES)
WEIGHT_COLUMNS: tuple[str, ...] = tuple(f"w_{name}" for name in SUBSCALES)
PAIR_COLUMNS: tuple[str, ...] = tuple(f"pair_{a}_{b}" for a, b in PAIRS)
REQUIRED_COLUMNS: tuple[str, ...] = BASE_COLUMNS + RATING_COLUMNS


@dataclass(frozen=True)
class StudyRow:
    """One participant's one task."""

    participant: str
    group: int
    task: str
    duration_s: float
    ratings: TlxRatings | None  # None: the six tlx_* cells were empty
    weights: TlxWeights | None
    line: int  # line number in the file, for messages
    completed: bool = True  # False: stopped at a time limit; duration_s is that limit


@dataclass(frozen=True)
class StudyData:
    """The rows of a study file, in file order."""

    rows: tuple[StudyRow, ...]
    source: str = "<data>"

    def participants(self) -> list[str]:
        """Participant identifiers in order of first appearance."""
        return list(dict.fromkeys(row.participant for row in self.rows))


def load_study(path: str | Path) -> StudyData:
    """Read a study CSV file (see the module docstring for the format)."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            return parse_study(stream, source=str(path))
    except OSError as exc:
        raise StudyDataError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise StudyDataError(f"{path}: not a UTF-8 text file ({exc.reason})") from exc


def parse_study(lines: Iterable[str], *, source: str = "<data>") -> StudyData:
    """Parse study CSV text given as lines (e.g. an open file)."""
    reader = csv.reader(lines)
    header: list[str] | None = None
    header_line = 0
    rows: list[StudyRow] = []
    try:
        for cells in reader:
            line = reader.line_num
            if not cells or all(not cell.strip() for cell in cells):
                continue
            if cells[0].strip().startswith("#"):
                continue
            if header is None:
                header = _check_header([cell.strip() for cell in cells], source, line)
                header_line = line
                continue
            rows.append(_parse_row(header, cells, source, line))
    except csv.Error as exc:
        raise StudyDataError(f"{source}, line {reader.line_num}: bad CSV: {exc}") from exc
    if header is None:
        raise StudyDataError(f"{source}: no header line (expected {','.join(REQUIRED_COLUMNS)})")
    if not rows:
        raise StudyDataError(f"{source}: no data rows after the header on line {header_line}")
    _check_consistency(rows, source)
    return StudyData(rows=tuple(rows), source=source)


def _check_header(header: list[str], source: str, line: int) -> list[str]:
    where = f"{source}, line {line} (header)"
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise StudyDataError(f"{where}: column {name!r} appears twice")
        seen.add(name)
    missing = [name for name in REQUIRED_COLUMNS if name not in seen]
    if missing:
        raise StudyDataError(f"{where}: missing column(s): {', '.join(missing)}")
    known = set(REQUIRED_COLUMNS) | set(WEIGHT_COLUMNS) | set(PAIR_COLUMNS) | {COMPLETED_COLUMN}
    unknown = [name for name in header if name not in known]
    if unknown:
        raise StudyDataError(
            f"{where}: unknown column(s): {', '.join(repr(n) for n in unknown)} "
            "(see docs/study.md for the columns)"
        )
    has_weights = [name for name in WEIGHT_COLUMNS if name in seen]
    has_pairs = [name for name in PAIR_COLUMNS if name in seen]
    if has_weights and has_pairs:
        raise StudyDataError(f"{where}: give either the w_* weight columns or the pair_* columns")
    for group, present in ((WEIGHT_COLUMNS, has_weights), (PAIR_COLUMNS, has_pairs)):
        if present and len(present) != len(group):
            absent = [name for name in group if name not in seen]
            raise StudyDataError(f"{where}: incomplete weight columns, missing {', '.join(absent)}")
    return header


def _parse_row(header: Sequence[str], cells: list[str], source: str, line: int) -> StudyRow:
    if len(cells) != len(header):
        raise StudyDataError(
            f"{source}, line {line}: {len(cells)} cells, the header has {len(header)} columns"
        )
    values = {name: cell.strip() for name, cell in zip(header, cells, strict=True)}

    def fail(column: str, message: str) -> StudyDataError:
        return StudyDataError(f"{source}, line {line}, column {column!r}: {message}")

    participant = values["participant"]
    if not participant:
        raise fail("participant", "empty")
    group_text = values["group"]
    if group_text not in ("1", "2"):
        raise fail("group", f"must be 1 (P-N-L) or 2 (P-L-N), got {group_text!r}")
    task = values["task"].upper()
    if task not in TASKS:
        raise fail("task", f"must be one of P, N, L, got {values['task']!r}")
    duration = _number(values["duration_s"], partial(fail, "duration_s"))
    if not duration > 0:
        raise fail("duration_s", f"must be > 0 s, got {values['duration_s']}")

    completed_text = values.get(COMPLETED_COLUMN, "").lower()
    if completed_text not in COMPLETED_VALUES:
        raise fail(COMPLETED_COLUMN, f"must be yes, no or empty, got {values[COMPLETED_COLUMN]!r}")

    tlx: TlxRatings | None = None
    filled_ratings = [column for column in RATING_COLUMNS if values[column]]
    if filled_ratings and len(filled_ratings) != len(RATING_COLUMNS):
        empty = [column for column in RATING_COLUMNS if not values[column]]
        raise fail(
            empty[0],
            f"empty while other ratings are filled ({filled_ratings[0]}); fill all "
            "six or leave all six empty",
        )
    if filled_ratings:
        ratings: dict[str, float] = {}
        for name, column in zip(SUBSCALES, RATING_COLUMNS, strict=True):
            rating = _number(values[column], partial(fail, column))
            try:
                ratings[name] = check_rating(name, rating)
            except TlxError as exc:
                raise fail(column, str(exc).split(": ", 1)[-1]) from exc
        tlx = TlxRatings.from_mapping(ratings)

    weights: TlxWeights | None = None
    columns = [c for c in WEIGHT_COLUMNS + PAIR_COLUMNS if c in values]
    if columns:
        filled = [c for c in columns if values[c]]
        if filled and len(filled) != len(columns):
            empty = [c for c in columns if not values[c]]
            raise fail(empty[0], f"empty while other weight columns are filled ({filled[0]})")
        if filled:
            weights = _parse_weights(values, columns, fail)
    return StudyRow(
        participant=participant,
        group=int(group_text),
        task=task,
        duration_s=duration,
        ratings=tlx,
        weights=weights,
        line=line,
        completed=COMPLETED_VALUES[completed_text],
    )


def _parse_weights(
    values: dict[str, str], columns: list[str], fail: Callable[[str, str], StudyDataError]
) -> TlxWeights:
    if columns[0].startswith("w_"):
        counts: dict[str, int] = {}
        for name, column in zip(SUBSCALES, WEIGHT_COLUMNS, strict=True):
            text = values[column]
            try:
                counts[name] = int(text)
            except ValueError:
                raise fail(column, f"weight must be an integer 0..5, got {text!r}") from None
            if not 0 <= counts[name] <= len(SUBSCALES) - 1:
                raise fail(column, f"weight must be in 0..5, got {counts[name]}")
        try:
            return TlxWeights.from_mapping(counts)
        except TlxError as exc:
            raise fail("w_*", str(exc)) from exc
    winners: dict[tuple[str, str], str] = {}
    for pair, column in zip(PAIRS, PAIR_COLUMNS, strict=True):
        winner = values[column].lower()
        if winner not in pair:
            raise fail(column, f"must name {pair[0]!r} or {pair[1]!r}, got {values[column]!r}")
        winners[pair] = winner
    return TlxWeights.from_comparisons(winners)


def _number(text: str, fail: Callable[[str], StudyDataError]) -> float:
    try:
        value = float(text)
    except ValueError:
        if not text:
            raise fail("empty, a number is required") from None
        raise fail(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise fail(f"must be finite, got {text!r}")
    return value


def _check_consistency(rows: Sequence[StudyRow], source: str) -> None:
    first: dict[tuple[str, str], StudyRow] = {}
    groups: dict[str, StudyRow] = {}
    for row in rows:
        key = (row.participant, row.task)
        if key in first:
            raise StudyDataError(
                f"{source}, line {row.line}, column 'task': participant {row.participant!r} "
                f"has task {row.task} twice (also on line {first[key].line})"
            )
        first[key] = row
        seen = groups.setdefault(row.participant, row)
        if seen.group != row.group:
            raise StudyDataError(
                f"{source}, line {row.line}, column 'group': participant {row.participant!r} "
                f"is in group {row.group} here but in group {seen.group} on line {seen.line}"
            )
