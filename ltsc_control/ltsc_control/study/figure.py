"""The paper's Fig. 5 from a study file and its analysis (``ltsc study analyse --plot``).

The paper (seed, Fig. 5): "Task duration (top-left) and task load (top-right): participants
are represented by different markers that are connected by a dashed line across the three
tasks. The two lower plots show the difference in the task duration (bottom-left) and task
load (bottom-right) for each participant between using naive and learned task space control.
The * indicates a significant reduction in the one-sided Wilcoxon signed-rank test."

So: top row, per participant, the value of each task P, N, L (x in that order, whatever the
participant's crossover order), one marker shape and colour per participant, joined by a
dashed line; bottom row, per participant, d = N − L with the same marker, a box of the
differences, the zero line, and ``*`` when the one-sided test rejects H0 (naive ≤ learned)
at the analysis's alpha (``n.s.`` otherwise), with W, the deciding p and r.

A study without NASA-TLX ratings (a simulated one) has no task-load panels: the figure is
the duration column only and says so. Drawn with matplotlib's object API on the Agg canvas
(no display, no pyplot state, the caller's backend untouched); matplotlib is imported only
here, so ``ltsc`` without ``--plot`` does not load it. The PNG is written atomically.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ltsc_control.study.analysis import SignedRankResult, StudyReport, TlxScore, tlx_score
from ltsc_control.study.data import GROUP_ORDERS, TASKS, StudyData
from ltsc_control.study.errors import StudyError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FIGURE_SIZE_IN: tuple[float, float] = (10.0, 8.0)
"""Width and height (inches) of the four-panel figure."""
DURATION_ONLY_SIZE_IN: tuple[float, float] = (5.5, 8.0)
"""Width and height (inches) of the two-panel (duration only) figure."""
DPI = 100
"""Pixels per inch of the PNG: 1000 × 800 px for four panels, 550 × 800 px for two."""

MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "h", "p", "*")
"""Marker shapes, one per participant in file order (repeating after 12; the colours, from
matplotlib's ``tab10`` and then the light half of ``tab20``, repeat after 20)."""

NO_TLX_NOTE = "NASA-TLX not rated (e.g. a simulated study): task load not shown"


class StudyFigureError(StudyError):
    """The figure cannot be drawn or written (e.g. the output path is not writable)."""


@dataclass(frozen=True)
class ParticipantSeries:
    """One participant's values per task (P, N, L; a task without a row is absent)."""

    participant: str
    group: int
    duration_s: Mapping[str, float]
    tlx: Mapping[str, float] | None  # None: no TLX ratings

    def label(self) -> str:
        return f"{self.participant} ({GROUP_ORDERS.get(self.group, '?')})"


@dataclass(frozen=True)
class Figure5Data:
    """What Fig. 5 shows: the participants in the test and the two tests' results."""

    source: str
    participants: tuple[ParticipantSeries, ...]
    duration: SignedRankResult
    workload: SignedRankResult | None  # None: the study has no TLX ratings
    tlx: TlxScore = "raw"

    @property
    def has_tlx(self) -> bool:
        return self.workload is not None

    @classmethod
    def from_study(cls, data: StudyData, report: StudyReport) -> Figure5Data:
        """The participants ``report`` tested (those with N and L), their P, N and L values
        from ``data``; task load only if every one of their rows has TLX ratings."""
        rows: dict[str, dict[str, Any]] = {}
        for row in data.rows:
            rows.setdefault(row.participant, {})[row.task] = row
        # A row without ratings (a simulated study leaves the TLX cells empty) has none.
        rated = all(
            getattr(row, "ratings", None) is not None
            for participant in report.participants
            for row in rows[participant].values()
        )
        series = []
        for participant in report.participants:
            tasks = rows[participant]
            series.append(
                ParticipantSeries(
                    participant=participant,
                    group=tasks["N"].group,
                    duration_s={t: tasks[t].duration_s for t in TASKS if t in tasks},
                    tlx=(
                        {t: tlx_score(tasks[t], report.tlx) for t in TASKS if t in tasks}
                        if rated
                        else None
                    ),
                )
            )
        return cls(
            source=report.source,
            participants=tuple(series),
            duration=report.duration,
            workload=report.workload if rated else None,
            tlx=report.tlx,
        )


def participant_style(index: int) -> tuple[str, tuple[float, float, float]]:
    """(marker, RGB colour) of the ``index``-th participant."""
    from matplotlib import colormaps

    tab10, tab20 = colormaps["tab10"], colormaps["tab20"]
    palette = [tab10(i) for i in range(10)] + [tab20(i) for i in range(1, 20, 2)]
    rgba = palette[index % len(palette)]
    return MARKERS[index % len(MARKERS)], (float(rgba[0]), float(rgba[1]), float(rgba[2]))


def build_figure5(data: Figure5Data) -> Figure:
    """The figure (matplotlib ``Figure`` on an Agg canvas, not yet written)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not data.participants:
        raise StudyFigureError(f"{data.source}: no participant with both N and L to draw")
    columns = 2 if data.has_tlx else 1
    figure = Figure(figsize=_size_in(data), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    grid = figure.subplots(2, columns, squeeze=False, height_ratios=(3, 2))
    _tasks_panel(grid[0][0], data.participants, "duration_s", "task duration (s)")
    _difference_panel(grid[1][0], data.participants, "duration_s", data.duration, "duration (s)")
    if data.has_tlx:
        assert data.workload is not None
        label = f"task load, NASA-TLX {data.tlx} (0-100)"
        _tasks_panel(grid[0][1], data.participants, "tlx", label)
        _difference_panel(grid[1][1], data.participants, "tlx", data.workload, "task load")
    handles, labels = grid[0][0].get_legend_handles_labels()
    figure.legend(
        handles,
        labels,
        loc="outside lower center",
        ncols=min(len(labels), 3 * columns),
        fontsize="small",
        title="participant (order)",
    )
    title = (
        f"Fig. 5 — {Path(data.source).name}: naive (N) vs learned (L), n = {len(data.participants)}"
    )
    if not data.has_tlx:
        title += f"\n{NO_TLX_NOTE}"
    figure.suptitle(title, fontsize="medium")
    return figure


def _size_in(data: Figure5Data) -> tuple[float, float]:
    return FIGURE_SIZE_IN if data.has_tlx else DURATION_ONLY_SIZE_IN


def _values(series: ParticipantSeries, metric: str) -> Mapping[str, float]:
    values = series.duration_s if metric == "duration_s" else series.tlx
    assert values is not None
    return values


def _tasks_panel(
    axes: Axes, participants: Sequence[ParticipantSeries], metric: str, ylabel: str
) -> None:
    for index, series in enumerate(participants):
        marker, colour = participant_style(index)
        values = _values(series, metric)
        tasks = [t for t in TASKS if t in values]
        axes.plot(
            [TASKS.index(t) for t in tasks],
            [values[t] for t in tasks],
            linestyle="--",
            marker=marker,
            color=colour,
            markersize=7,
            linewidth=1.2,
            label=series.label(),
        )
    axes.set_xticks(range(len(TASKS)), ["P (planning)", "N (naive)", "L (learned)"])
    axes.set_xlim(-0.4, len(TASKS) - 0.6)
    axes.set_ylabel(ylabel)
    axes.grid(axis="y", alpha=0.3)
    if metric == "tlx":
        axes.set_ylim(0, 100)
    else:
        axes.set_ylim(bottom=0)


def _difference_panel(
    axes: Axes,
    participants: Sequence[ParticipantSeries],
    metric: str,
    result: SignedRankResult,
    what: str,
) -> None:
    differences = [_values(s, metric)["N"] - _values(s, metric)["L"] for s in participants]
    axes.boxplot(
        [differences],
        positions=[0],
        widths=0.5,
        showfliers=False,
        medianprops={"color": "black"},
        boxprops={"color": "0.6"},
        whiskerprops={"color": "0.6"},
        capprops={"color": "0.6"},
    )
    count = len(participants)
    for index, difference in enumerate(differences):
        marker, colour = participant_style(index)
        offset = 0.0 if count == 1 else -0.18 + 0.36 * index / (count - 1)
        axes.plot(
            [offset], [difference], linestyle="none", marker=marker, color=colour, markersize=7
        )
    axes.axhline(0.0, color="black", linewidth=0.8)
    low, high = min(0.0, *differences), max(0.0, *differences)
    span = high - low if high > low else 1.0
    axes.set_ylim(low - 0.1 * span, high + 0.3 * span)
    star = "*" if result.rejected else "n.s."
    axes.text(
        0,
        high + 0.12 * span,
        star,
        ha="center",
        va="bottom",
        fontsize=18 if result.rejected else 11,
    )
    p_text = f"{result.decided_by} p " + ("< 0.001" if result.p < 0.001 else f"= {result.p:.3f}")
    axes.set_title(
        f"N − L: W = {result.w_plus:g}, {p_text}, r = {result.r:.2f} (α = {result.alpha:g})",
        fontsize="small",
    )
    axes.set_xticks([0], ["naive − learned"])
    axes.set_xlim(-0.6, 0.6)
    axes.set_ylabel(f"N − L {what}")
    axes.grid(axis="y", alpha=0.3)


def write_figure5(data: Figure5Data, path: str | os.PathLike[str]) -> Path:
    """Draw Fig. 5 and write it as a PNG to ``path`` (atomically: a temporary file in the
    same folder, then renamed; a failure leaves no partial file)."""
    target = Path(path)
    figure = build_figure5(data)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".png", dir=folder)
    except OSError as exc:
        raise StudyFigureError(f"{target}: cannot write: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(handle, "wb") as stream:
            figure.savefig(stream, format="png", dpi=DPI)
        os.chmod(temporary, _file_mode(target))  # mkstemp's 0600 is not what a user expects
        os.replace(temporary, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise StudyFigureError(f"{target}: cannot write: {exc.strerror or exc}") from exc
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
    return target


def _file_mode(target: Path) -> int:
    """The mode of the file replaced, or that of a new file under the current umask."""
    try:
        return target.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def figure_size_px(data: Figure5Data) -> tuple[int, int]:
    """(width, height) in pixels of the PNG :func:`write_figure5` writes for ``data``."""
    width, height = _size_in(data)
    return round(width * DPI), round(height * DPI)


__all__ = [
    "DPI",
    "DURATION_ONLY_SIZE_IN",
    "FIGURE_SIZE_IN",
    "MARKERS",
    "NO_TLX_NOTE",
    "Figure5Data",
    "ParticipantSeries",
    "StudyFigureError",
    "build_figure5",
    "figure_size_px",
    "participant_style",
    "write_figure5",
]
