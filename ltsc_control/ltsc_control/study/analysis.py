"""The paired comparison of naive and learned control (method.md, "User study").

For each metric (task duration in s, NASA-TLX) and each participant with both an N and an L
task, the difference d = naive − learned is formed. The one-sided Wilcoxon signed-rank
test (scipy.stats.wilcoxon, ``alternative="greater"``) tests H1 "naive greater than learned"
against H0 "naive ≤ learned" at level alpha (0.05 in the paper).

What is reported, and the conventions behind it:

- ``W`` = W⁺, the sum of the ranks of |d| over the positive differences (scipy's statistic
  for ``alternative="greater"``), and W⁻ for the negative ones; W⁺ + W⁻ = n(n+1)/2.
- Zero differences are dropped before ranking (Wilcoxon's method, ``zero_method="wilcox"``);
  ``n`` counts the non-zero differences. Tied |d| get mid-ranks. d is rounded to
  :data:`DIFFERENCE_DECIMALS` decimals first.
- exact p: P(W⁺ ≥ W) under the exact null distribution of W⁺ for n distinct ranks
  (``method="exact"``); not given when |d| has ties, where that distribution does not hold.
- approximate p: the normal approximation with continuity correction (and the tie
  correction of the variance), ``method="asymptotic", correction=True``.
- The decision uses the exact p when there are no ties, no zeros and n ≤ ``exact_max_n``
  (as scipy's ``method="auto"`` does), else the approximate p; the result says which and why.
- Effect size r = W⁺ / (n(n+1)/2), the reading of the paper's r (= .95 for W = 20, n = 6);
  the rank-biserial correlation (W⁺ − W⁻) / (n(n+1)/2) is given for comparison (0.905 there).
  S = W⁺ − W⁻ is the signed-rank sum the paper's "W_critical = 17" fits.

For six participants all faster with learned control W = 21 and the exact p = 1/64; with the
smallest difference reversed W = 20, exact p = 2/64 = 0.031, approximate p ≈ 0.030.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
from scipy import stats

from ltsc_control.core.params import param, validate_fields
from ltsc_control.study.data import GROUP_ORDERS, StudyData, StudyRow
from ltsc_control.study.errors import StudyAnalysisError

TlxScore = Literal["raw", "weighted"]

DIFFERENCE_DECIMALS = 9
"""Differences are rounded to 1e-9 (far below any rating or timing resolution), so that
floating-point noise (198.3 - 131.1 != 67.2) neither makes nor breaks a tie or a zero."""


@dataclass(frozen=True)
class SignedRankParams:
    """Parameters of the one-sided paired test."""

    alpha: float = param(
        0.05,
        unit="1",
        description="significance level of the one-sided Wilcoxon signed-rank test",
        equation="method.md, User study",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=0.5,
    )
    exact_max_n: int = param(
        50,
        unit="pairs",
        description="largest n (non-zero differences, no ties) decided with the exact p; "
        "above it the normal approximation decides (scipy's method='auto' limit)",
        minimum=1,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class SignedRankResult:
    """One metric's one-sided test, naive greater than learned."""

    metric: str
    unit: str
    n_pairs: int  # participants with both N and L
    n: int  # non-zero differences, the n of the test
    n_zero: int
    ties: bool
    median_naive: float
    median_learned: float
    w_plus: float  # W, the statistic
    w_minus: float
    exact_p: float | None
    approx_p: float
    decided_by: Literal["exact", "approximate"]
    decision_reason: str
    alpha: float
    rejected: bool  # H0 naive <= learned rejected at alpha
    r: float  # W+ / (n(n+1)/2)
    rank_biserial: float  # (W+ - W-) / (n(n+1)/2)

    @property
    def p(self) -> float:
        """The p that decides."""
        if self.decided_by == "exact":
            assert self.exact_p is not None
            return self.exact_p
        return self.approx_p

    @property
    def signed_rank_sum(self) -> float:
        """S = W⁺ − W⁻."""
        return self.w_plus - self.w_minus

    def verdict(self) -> str:
        if self.rejected:
            return (
                f"naive > learned: H0 (naive <= learned) rejected at alpha = {self.alpha:g} "
                f"({self.decided_by} p = {self.p:.4f})"
            )
        return (
            f"not significant: H0 (naive <= learned) not rejected at alpha = {self.alpha:g} "
            f"({self.decided_by} p = {self.p:.4f})"
        )

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["p"] = self.p
        out["signed_rank_sum"] = self.signed_rank_sum
        out["verdict"] = self.verdict()
        return out


def signed_rank_naive_greater(
    naive: Sequence[float],
    learned: Sequence[float],
    *,
    metric: str = "metric",
    unit: str = "",
    params: SignedRankParams | None = None,
) -> SignedRankResult:
    """One-sided Wilcoxon signed-rank test of H1 "naive greater than learned" on pairs."""
    params = params or SignedRankParams()
    x = np.asarray(naive, dtype=float)
    y = np.asarray(learned, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise StudyAnalysisError(
            f"{metric}: naive and learned must be paired 1-D sequences, got shapes "
            f"{x.shape} and {y.shape}"
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise StudyAnalysisError(f"{metric}: values must be finite")
    d = np.round(x - y, DIFFERENCE_DECIMALS)
    nonzero = d[d != 0]
    n = int(nonzero.size)
    n_zero = int(d.size - n)
    if n == 0:
        raise StudyAnalysisError(
            f"{metric}: no non-zero difference between naive and learned among "
            f"{d.size} pair(s): the signed-rank test is undefined"
        )
    ranks = stats.rankdata(np.abs(nonzero))
    ties = bool(np.unique(np.abs(nonzero)).size < n)
    w_plus = float(ranks[nonzero > 0].sum())
    w_minus = float(ranks[nonzero < 0].sum())
    total = n * (n + 1) / 2

    common: dict[str, Any] = {"zero_method": "wilcox", "alternative": "greater"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns about small n for the approximation
        approx = stats.wilcoxon(d, method="asymptotic", correction=True, **common)
        exact = None if ties else stats.wilcoxon(d, method="exact", **common)
    if not math.isclose(float(approx.statistic), w_plus):  # our W is scipy's statistic
        raise AssertionError(f"W+ {w_plus} != scipy's statistic {approx.statistic}")
    exact_p = None if exact is None else float(exact.pvalue)
    approx_p = float(approx.pvalue)

    if ties:
        decided_by: Literal["exact", "approximate"] = "approximate"
        reason = "tied |differences|: the exact distribution of W+ does not apply"
    elif n_zero:
        decided_by = "approximate"
        reason = f"{n_zero} zero difference(s), dropped (Wilcoxon's method)"
    elif n > params.exact_max_n:
        decided_by = "approximate"
        reason = f"n = {n} > {params.exact_max_n}"
    else:
        decided_by = "exact"
        reason = f"n = {n} without ties or zeros"
    p = exact_p if decided_by == "exact" and exact_p is not None else approx_p
    if decided_by == "approximate" and n < 10:
        reason += "; the normal approximation is rough for n < 10"
    return SignedRankResult(
        metric=metric,
        unit=unit,
        n_pairs=int(d.size),
        n=n,
        n_zero=n_zero,
        ties=ties,
        median_naive=float(np.median(x)),
        median_learned=float(np.median(y)),
        w_plus=w_plus,
        w_minus=w_minus,
        exact_p=exact_p,
        approx_p=approx_p,
        decided_by=decided_by,
        decision_reason=reason,
        alpha=params.alpha,
        rejected=p <= params.alpha,
        r=w_plus / total,
        rank_biserial=(w_plus - w_minus) / total,
    )


@dataclass(frozen=True)
class StudyReport:
    """Both metrics of a study, the participants used and those left out (with why)."""

    source: str
    tlx: TlxScore
    participants: tuple[str, ...]  # with both N and L, in file order
    excluded: tuple[tuple[str, str], ...]  # (participant, reason)
    notes: tuple[str, ...]
    groups: dict[int, int]  # group -> participants used
    duration: SignedRankResult
    workload: SignedRankResult | None  # None: no participant has TLX ratings for N and L
    values: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "tlx": self.tlx,
            "participants": list(self.participants),
            "excluded": [{"participant": p, "reason": r} for p, r in self.excluded],
            "notes": list(self.notes),
            "groups": {
                str(g): {"order": GROUP_ORDERS[g], "participants": c}
                for g, c in self.groups.items()
            },
            "duration": self.duration.as_dict(),
            "tlx_score": None if self.workload is None else self.workload.as_dict(),
            "values": {
                p: {k: {"naive": v[0], "learned": v[1]} for k, v in m.items()}
                for p, m in self.values.items()
            },
        }


def tlx_score(row: StudyRow, tlx: TlxScore) -> float:
    """A row's TLX score, raw or weighted (weighted needs the row's weights)."""
    if row.ratings is None:
        raise StudyAnalysisError(
            f"line {row.line}: participant {row.participant!r} task {row.task} has no "
            "NASA-TLX ratings"
        )
    if tlx == "raw":
        return row.ratings.raw()
    if row.weights is None:
        raise StudyAnalysisError(
            f"line {row.line}: weighted TLX asked for, but participant {row.participant!r} "
            f"task {row.task} has no weights (w_* or pair_* columns)"
        )
    return row.ratings.weighted(row.weights)


def analyse_study(
    data: StudyData, *, tlx: TlxScore = "raw", params: SignedRankParams | None = None
) -> StudyReport:
    """Pair each participant's N and L rows and test both metrics.

    A participant without an N or an L row is excluded and listed with the reason; one
    without a P row is kept and noted (P is not compared). Rows without TLX ratings (all six
    cells empty) take part in the duration test only, with a note; when no participant has
    ratings for both N and L the TLX test is not run (``workload`` is None). A task that was
    not completed (``completed`` = no) keeps its duration, the time limit, with a note.
    """
    if tlx not in ("raw", "weighted"):
        raise StudyAnalysisError(f"tlx must be 'raw' or 'weighted', got {tlx!r}")
    by_participant: dict[str, dict[str, StudyRow]] = {}
    for row in data.rows:
        by_participant.setdefault(row.participant, {})[row.task] = row
    used: list[str] = []
    excluded: list[tuple[str, str]] = []
    notes: list[str] = []
    groups: dict[int, int] = {}
    naive_duration: list[float] = []
    learned_duration: list[float] = []
    naive_tlx: list[float] = []
    learned_tlx: list[float] = []
    without_tlx: list[str] = []
    values: dict[str, dict[str, tuple[float, float]]] = {}
    for participant, tasks in by_participant.items():
        for task in ("P", "N", "L"):
            stopped = tasks.get(task)
            if stopped is not None and not stopped.completed:
                notes.append(
                    f"participant {participant!r} task {task} did not complete: its duration "
                    f"{stopped.duration_s:g} s is the time limit, a lower bound"
                )
        missing = [task for task in ("N", "L") if task not in tasks]
        if missing:
            excluded.append((participant, f"no {' and no '.join(missing)} row"))
            continue
        if "P" not in tasks:
            notes.append(f"participant {participant!r} has no P row (not needed for the test)")
        naive, learned = tasks["N"], tasks["L"]
        used.append(participant)
        groups[naive.group] = groups.get(naive.group, 0) + 1
        naive_duration.append(naive.duration_s)
        learned_duration.append(learned.duration_s)
        values[participant] = {"duration_s": (naive.duration_s, learned.duration_s)}
        if naive.ratings is None or learned.ratings is None:
            without_tlx.append(participant)
            continue
        naive_tlx.append(tlx_score(naive, tlx))
        learned_tlx.append(tlx_score(learned, tlx))
        values[participant]["tlx"] = (naive_tlx[-1], learned_tlx[-1])
    if not used:
        raise StudyAnalysisError(f"{data.source}: no participant has both an N and an L row")
    workload: SignedRankResult | None = None
    if naive_tlx:
        workload = signed_rank_naive_greater(
            naive_tlx, learned_tlx, metric=f"NASA-TLX ({tlx})", unit="0-100", params=params
        )
        if without_tlx:
            notes.append(
                "no NASA-TLX ratings for N and L (empty tlx_* cells): "
                f"{', '.join(without_tlx)}; left out of the NASA-TLX test only"
            )
    else:
        notes.append(
            "no NASA-TLX ratings in the file (the tlx_* cells are empty): durations only, "
            "the NASA-TLX test is not run"
        )
    return StudyReport(
        source=data.source,
        tlx=tlx,
        participants=tuple(used),
        excluded=tuple(excluded),
        notes=tuple(notes),
        groups=dict(sorted(groups.items())),
        duration=signed_rank_naive_greater(
            naive_duration, learned_duration, metric="task duration", unit="s", params=params
        ),
        workload=workload,
        values=values,
    )
