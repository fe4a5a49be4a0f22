"""The one-sided signed-rank test: the paper's figures, an independent exact enumeration,
the normal approximation by hand, ties and zeros, and the pairing of a study's rows."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from ltsc_control.study.analysis import (
    SignedRankParams,
    analyse_study,
    signed_rank_naive_greater,
)
from ltsc_control.study.data import load_study, parse_study
from ltsc_control.study.errors import StudyAnalysisError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "study_example.csv"

# six participants, learned faster for all (differences 10..60 s)
NAIVE = [110.0, 220.0, 330.0, 440.0, 550.0, 660.0]
LEARNED = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0]


def brute_force_p(d: list[float]) -> tuple[float, float]:
    """W+ and P(W+ >= observed) over all 2^n sign flips of the mid-ranks of |d| (zeros
    dropped): the exact conditional null distribution, by enumeration."""
    nz = [v for v in d if v != 0]
    magnitudes = sorted(abs(v) for v in nz)

    def midrank(a: float) -> float:
        positions = [i + 1 for i, m in enumerate(magnitudes) if m == a]
        return sum(positions) / len(positions)

    ranks = [midrank(abs(v)) for v in nz]
    observed = sum(r for r, v in zip(ranks, nz, strict=True) if v > 0)
    count = 0
    for signs in itertools.product((0, 1), repeat=len(nz)):
        w = sum(r for r, s in zip(ranks, signs, strict=True) if s)
        count += w >= observed - 1e-12
    return observed, count / 2 ** len(nz)


def normal_p(w: float, n: int) -> float:
    """Normal approximation with continuity correction, by hand (no ties)."""
    mean = n * (n + 1) / 4
    sd = math.sqrt(n * (n + 1) * (2 * n + 1) / 24)
    z = (w - mean - 0.5) / sd
    return 0.5 * math.erfc(z / math.sqrt(2))


def test_all_six_faster_with_learned_gives_the_papers_w_21() -> None:
    res = signed_rank_naive_greater(NAIVE, LEARNED, metric="duration", unit="s")
    assert (res.n, res.w_plus, res.w_minus) == (6, 21, 0)
    assert res.exact_p == pytest.approx(1 / 64)
    assert res.approx_p == pytest.approx(normal_p(21, 6))
    assert res.approx_p == pytest.approx(0.018, abs=0.0005)  # the paper's "p < .02"
    assert res.decided_by == "exact"
    assert res.p == res.exact_p
    assert res.rejected
    assert res.r == pytest.approx(1.0)
    assert res.rank_biserial == pytest.approx(1.0)
    assert res.median_naive == pytest.approx(385.0)
    assert res.median_learned == pytest.approx(350.0)


def test_one_reversed_smallest_difference_gives_the_papers_w_20() -> None:
    naive = [90.0, *NAIVE[1:]]  # participant 1 slower with learned, by the smallest margin
    res = signed_rank_naive_greater(naive, LEARNED)
    assert (res.w_plus, res.w_minus, res.signed_rank_sum) == (20, 1, 19)
    assert res.exact_p == pytest.approx(2 / 64)
    assert res.exact_p is not None and round(res.exact_p, 3) == 0.031
    assert res.approx_p == pytest.approx(normal_p(20, 6))
    assert res.approx_p == pytest.approx(0.030, abs=0.0005)  # the paper's "p < .03"
    assert res.r == pytest.approx(20 / 21)
    assert round(res.r, 2) == 0.95
    assert res.rank_biserial == pytest.approx(19 / 21)  # 0.905, not the paper's r
    assert res.rejected and res.decided_by == "exact"


def test_alpha_is_a_parameter() -> None:
    naive = [90.0, *NAIVE[1:]]
    res = signed_rank_naive_greater(naive, LEARNED, params=SignedRankParams(alpha=0.025))
    assert not res.rejected  # 2/64 = 0.031 > 0.025
    assert "not rejected at alpha = 0.025" in res.verdict()
    with pytest.raises(ValueError, match="alpha"):
        SignedRankParams(alpha=0.0)


@pytest.mark.parametrize("seed", range(12))
def test_exact_p_agrees_with_the_enumeration_of_sign_flips(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 11))
    learned = rng.uniform(100, 200, n)
    d = rng.permutation(rng.uniform(1, 50, n)) * rng.choice([-1, 1], n, p=[0.3, 0.7])
    naive = learned + d
    res = signed_rank_naive_greater(naive.tolist(), learned.tolist())
    w, p = brute_force_p(np.round(naive - learned, 9).tolist())
    assert res.w_plus == pytest.approx(w)
    assert res.exact_p == pytest.approx(p, rel=1e-12)
    assert res.w_plus + res.w_minus == n * (n + 1) / 2
    assert res.approx_p == pytest.approx(normal_p(w, n))


def test_ties_give_no_exact_p_and_the_approximation_decides() -> None:
    # |d| = 10, 10, 20, 30, 40, 50: a tie, mid-ranks 1.5 and 1.5
    naive = [110.0, 90.0, 120.0, 130.0, 140.0, 150.0]
    learned = [100.0] * 6
    res = signed_rank_naive_greater(naive, learned)
    assert res.ties and res.exact_p is None
    assert res.w_plus == pytest.approx(19.5)
    assert res.decided_by == "approximate"
    assert "tied" in res.decision_reason
    # tie-corrected variance by hand: (n(n+1)(2n+1) - sum(t^3 - t)/2) / 24
    var = (6 * 7 * 13 - (2**3 - 2) / 2) / 24
    z = (19.5 - 10.5 - 0.5) / math.sqrt(var)
    assert res.approx_p == pytest.approx(0.5 * math.erfc(z / math.sqrt(2)))


def test_zeros_are_dropped_and_said_so() -> None:
    naive = [100.0, 220.0, 330.0, 440.0, 550.0, 660.0, 770.0]
    learned = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0]
    res = signed_rank_naive_greater(naive, learned)
    assert (res.n_pairs, res.n, res.n_zero) == (7, 6, 1)
    assert res.w_plus == 21
    assert res.exact_p == pytest.approx(1 / 64)  # the exact p of the six non-zero pairs
    assert res.decided_by == "approximate"
    assert "zero difference" in res.decision_reason


def test_float_noise_does_not_break_a_tie() -> None:
    # 198.3 - 131.1 = 67.20000000000002 but 167.2 - 100.0 = 67.2: a true tie
    res = signed_rank_naive_greater([198.3, 167.2, 150.0], [131.1, 100.0, 100.0])
    assert res.ties


def test_no_non_zero_difference_is_an_error() -> None:
    with pytest.raises(StudyAnalysisError, match="no non-zero difference"):
        signed_rank_naive_greater([1.0, 2.0], [1.0, 2.0], metric="duration")
    with pytest.raises(StudyAnalysisError, match="paired"):
        signed_rank_naive_greater([1.0, 2.0], [1.0])


def test_example_study_reproduces_the_papers_figures() -> None:
    report = analyse_study(load_study(EXAMPLE))
    assert report.participants == ("s01", "s02", "s03", "s04", "s05", "s06")
    assert report.groups == {1: 3, 2: 3}
    assert report.excluded == ()
    assert report.duration.w_plus == 20
    assert report.duration.exact_p == pytest.approx(2 / 64)
    assert report.workload is not None and report.workload.w_plus == 21
    assert report.workload.exact_p == pytest.approx(1 / 64)
    weighted = analyse_study(load_study(EXAMPLE), tlx="weighted")
    assert weighted.workload is not None and weighted.workload.w_plus == 21
    assert weighted.values["s01"]["tlx"][0] == pytest.approx(
        (4 * 60 + 2 * 45 + 3 * 50 + 1 * 40 + 5 * 65 + 0 * 45) / 15
    )


HEADER = "participant,group,task,duration_s," + ",".join(
    f"tlx_{s}" for s in ("mental", "physical", "temporal", "performance", "effort", "frustration")
)


def _rows(*rows: str) -> list[str]:
    return [HEADER + "\n", *(row + "\n" for row in rows)]


def test_a_participant_without_n_or_l_is_excluded_and_reported() -> None:
    data = parse_study(
        _rows(
            "a,1,P,300,50,50,50,50,50,50",
            "a,1,N,200,50,50,50,50,50,50",
            "a,1,L,100,40,50,50,50,50,50",
            "b,2,N,210,50,50,50,50,50,50",
            "b,2,L,110,45,50,50,50,50,50",
            "c,1,P,300,50,50,50,50,50,50",
            "c,1,N,200,50,50,50,50,50,50",
        )
    )
    report = analyse_study(data)
    assert report.participants == ("a", "b")
    assert report.excluded == (("c", "no L row"),)
    assert report.notes == ("participant 'b' has no P row (not needed for the test)",)
    assert report.duration.n == 2


def test_weighted_tlx_needs_weights_on_every_row_used() -> None:
    data = parse_study(_rows("a,1,N,200,50,50,50,50,50,50", "a,1,L,100,40,50,50,50,50,50"))
    with pytest.raises(StudyAnalysisError, match=r"line 2: weighted TLX asked for.*'a' task N"):
        analyse_study(data, tlx="weighted")


def test_no_complete_participant_is_an_error() -> None:
    data = parse_study(_rows("a,1,N,200,50,50,50,50,50,50"))
    with pytest.raises(StudyAnalysisError, match="no participant has both an N and an L row"):
        analyse_study(data)


def test_a_file_without_ratings_is_analysed_on_durations_only() -> None:
    header = (
        "participant,group,task,duration_s,"
        + ",".join(
            f"tlx_{s}"
            for s in ("mental", "physical", "temporal", "performance", "effort", "frustration")
        )
        + ",completed"
    )
    rows = [header]
    for i, (naive, learned) in enumerate([(20.0, 14.0), (25.0, 15.5), (180.0, 16.0)]):
        group = 1 + i % 2
        rows += [
            f"s{i},{group},P,30,,,,,,,",
            f"s{i},{group},N,{naive},,,,,,,{'no' if naive == 180.0 else 'yes'}",
            f"s{i},{group},L,{learned},,,,,,,",
        ]
    report = analyse_study(parse_study([r + "\n" for r in rows], source="sim.csv"))
    assert report.workload is None
    assert report.duration.n == 3 and report.duration.w_plus == 6
    assert any("no NASA-TLX ratings in the file" in note for note in report.notes)
    assert any("s2" in note and "did not complete" in note for note in report.notes)
    assert report.as_dict()["tlx_score"] is None
