"""``ltsc study``: analyse a user-study data file, or write a template for one.

    ltsc study analyse FILE [--alpha 0.05] [--tlx raw|weighted] [--json OUT] [--plot OUT.png]
    ltsc study template FILE [--weights none|w|pairs] [--force]
    ltsc study simulate --participants N --seed S --out DIR [--jobs N]
                        [--gradient normalised|joint] [--scenario FILE] [--time-limit S]

The file format is in :mod:`ltsc_control.study.data`; the test in
:mod:`ltsc_control.study.analysis`; the figure in :mod:`ltsc_control.study.figure`; all are
described in docs/study.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Literal, TextIO

from ltsc_control.cli.errors import CliError
from ltsc_control.core.errors import LtscError, ParameterError
from ltsc_control.study.analysis import (
    SignedRankParams,
    SignedRankResult,
    StudyReport,
    TlxScore,
    analyse_study,
)
from ltsc_control.study.data import (
    GROUP_ORDERS,
    PAIR_COLUMNS,
    REQUIRED_COLUMNS,
    WEIGHT_COLUMNS,
    StudyData,
    load_study,
)
from ltsc_control.study.errors import StudyError
from ltsc_control.study.tlx import PAIRS

WeightColumns = Literal["none", "w", "pairs"]
PAPER_SCENARIO = ("ltsc_control", "scenarios/paper.yaml")


def analyse(
    path: str | Path,
    *,
    alpha: float = 0.05,
    tlx: TlxScore = "raw",
    json_out: str | Path | None = None,
    plot: str | Path | None = None,
    out: TextIO | None = None,
) -> int:
    """Print both metrics' tests for a study file (and write them as JSON, and draw Fig. 5,
    if asked)."""
    out = out or sys.stdout
    try:
        params = SignedRankParams(alpha=alpha)
        data = load_study(path)
        report = analyse_study(data, tlx=tlx, params=params)
    except (StudyError, ParameterError) as exc:
        raise CliError(str(exc)) from exc
    out.write(format_report(report))
    if json_out is not None:
        try:
            Path(json_out).write_text(json.dumps(report.as_dict(), indent=2) + "\n")
        except OSError as exc:
            raise CliError(f"{json_out}: cannot write: {exc.strerror or exc}") from exc
        out.write(f"\nwritten: {json_out}\n")
    if plot is not None:
        write_plot(data, report, plot, out=out)
    return 0


def write_plot(data: StudyData, report: StudyReport, path: str | Path, *, out: TextIO) -> None:
    """``--plot``: the paper's Fig. 5 as a PNG (matplotlib is imported only here)."""
    from ltsc_control.study.figure import NO_TLX_NOTE, Figure5Data, write_figure5

    figure = Figure5Data.from_study(data, report)
    try:
        written = write_figure5(figure, path)
    except StudyError as exc:
        raise CliError(str(exc)) from exc
    panels = "duration and task load" if figure.has_tlx else f"duration only: {NO_TLX_NOTE}"
    out.write(f"\nfigure (Fig. 5, {panels}): {written}\n")


def format_report(report: StudyReport) -> str:
    """The text ``ltsc study analyse`` prints."""
    groups = ", ".join(
        f"group {g} ({GROUP_ORDERS[g]}): {count}" for g, count in report.groups.items()
    )
    lines = [
        f"study: {report.source}",
        f"participants with N and L: {len(report.participants)} ({groups})",
    ]
    if report.excluded:
        lines.append("EXCLUDED (not in the test):")
        lines += [f"  {participant}: {reason}" for participant, reason in report.excluded]
    lines += [f"note: {note}" for note in report.notes]
    lines.append(
        "test: one-sided Wilcoxon signed-rank, H1 naive > learned (d = naive - learned), "
        "zeros dropped"
    )
    for result in (report.duration, report.workload):
        lines.append("")
        if result is None:
            lines.append(f"NASA-TLX ({report.tlx}): not analysed, no ratings")
            continue
        lines += _format_result(result)
    return "\n".join(lines) + "\n"


def _format_result(res: SignedRankResult) -> list[str]:
    unit = f" ({res.unit})" if res.unit else ""
    exact = "n/a (ties)" if res.exact_p is None else f"{res.exact_p:.4f}"
    return [
        f"{res.metric}{unit}",
        f"  n                   {res.n}  (pairs {res.n_pairs}, zero differences {res.n_zero}, "
        f"ties {'yes' if res.ties else 'no'})",
        f"  median naive        {res.median_naive:.6g}",
        f"  median learned      {res.median_learned:.6g}",
        f"  W (= W+)            {res.w_plus:g}  (W- = {res.w_minus:g}, "
        f"S = W+ - W- = {res.signed_rank_sum:g})",
        f"  exact p             {exact}",
        f"  approximate p       {res.approx_p:.4f}  (normal, continuity correction)",
        f"  decided by          {res.decided_by} p ({res.decision_reason})",
        f"  r = W/(n(n+1)/2)    {res.r:.3f}  (rank-biserial {res.rank_biserial:.3f})",
        f"  verdict             {res.verdict()}",
    ]


def template_text(weights: WeightColumns = "none") -> str:
    """An example study CSV: the header and commented-out example rows."""
    header = list(REQUIRED_COLUMNS)
    if weights == "w":
        header += WEIGHT_COLUMNS
    elif weights == "pairs":
        header += PAIR_COLUMNS
    examples = [
        ["p01", "1", "P", "412.0", "55", "30", "40", "35", "60", "25"],
        ["p01", "1", "N", "251.5", "60", "45", "50", "40", "65", "45"],
        ["p01", "1", "L", "148.0", "35", "25", "30", "25", "35", "20"],
        ["p02", "2", "P", "389.5", "50", "35", "45", "30", "55", "30"],
    ]
    extra: list[str] = []
    if weights == "w":
        extra = ["4", "3", "2", "1", "5", "0"]
    elif weights == "pairs":  # the outcomes giving the weights above
        wins = {"mental": 4, "physical": 3, "temporal": 2, "performance": 1, "effort": 5}
        extra = [a if wins.get(a, 0) > wins.get(b, 0) else b for a, b in PAIRS]
    text = [
        "# ltsc user-study data (docs/study.md): one row per participant and task P, N, L.",
        "# group 1 does P-N-L, group 2 P-L-N; duration_s in seconds; tlx_* 0-100 in steps of 5.",
    ]
    if weights == "w":
        text.append("# w_*: wins of each subscale in the 15 pairwise comparisons (0-5, sum 15).")
    elif weights == "pairs":
        text.append("# pair_a_b: the subscale chosen in that comparison (a or b).")
    text += [
        "# The '# EXAMPLE:' lines below are EXAMPLES (commented out, not read):",
        "# replace them with your own rows, one per line, without the '# EXAMPLE: ' prefix.",
        ",".join(header),
    ]
    text += [f"# EXAMPLE: {','.join(row + extra)}" for row in examples]
    return "\n".join(text) + "\n"


def template(path: str | Path, *, weights: WeightColumns = "none", force: bool = False) -> int:
    """Write :func:`template_text` to ``path`` (an existing file only with ``force``)."""
    path = Path(path)
    if path.exists() and not force:
        raise CliError(f"{path}: exists (use --force to overwrite)")
    try:
        path.write_text(template_text(weights))
    except OSError as exc:
        raise CliError(f"{path}: cannot write: {exc.strerror or exc}") from exc
    print(f"written: {path} (header and commented-out example rows)")
    return 0


def simulate(
    *,
    participants: int,
    seed: int,
    out_dir: str | Path,
    jobs: int = 1,
    gradient: str = "normalised",
    scenario: str | Path | None = None,
    time_limit: float | None = None,
    out: TextIO | None = None,
) -> int:
    """Run the in-silico study (ltsc_ftsensor_sim.operator.study), write DIR/study.csv and
    DIR/participants.json, print the per-participant table and analyse the durations."""
    from ltsc_ftsensor_sim.operator import study as in_silico  # lazy: another package
    from ltsc_ftsensor_sim.operator.closed_loop import ClosedLoopParams

    from ltsc_control.core.params import from_mapping
    from ltsc_control.resources import resource_path

    out = out or sys.stdout
    try:
        scenario_file = Path(scenario) if scenario else resource_path(*PAPER_SCENARIO)
        loop = from_mapping(
            ClosedLoopParams, {} if time_limit is None else {"time_limit": time_limit}
        )
        config = in_silico.StudyConfig(
            scenario_file=str(scenario_file), learned_gradient=gradient, loop=loop
        )
        results = in_silico.simulate_study(config, participants=participants, seed=seed, jobs=jobs)
    except LtscError as exc:
        raise CliError(str(exc)) from exc
    try:
        csv_path, json_path = in_silico.write_results(
            results, Path(out_dir), config=config, seed=seed
        )
    except OSError as exc:
        raise CliError(f"{out_dir}: cannot write: {exc.strerror or exc}") from exc
    out.write(
        f"in-silico study: {participants} simulated participants, seed {seed}, scenario "
        f"{scenario_file}, learned gradient {gradient}, time limit {loop.time_limit:g} s\n\n"
    )
    out.write(in_silico.format_table(results))
    out.write(f"\nwritten: {csv_path}\nwritten: {json_path}\n\n")
    return analyse(csv_path, out=out)
