"""NASA-TLX: raw and weighted scores against hand calculations; validation names the field."""

from __future__ import annotations

import itertools

import pytest
from ltsc_control.study.tlx import PAIRS, SUBSCALES, TlxRatings, TlxWeights

RATINGS = TlxRatings(mental=60, physical=45, temporal=50, performance=40, effort=65, frustration=45)


def test_raw_tlx_is_the_mean_of_the_six_ratings() -> None:
    assert RATINGS.raw() == pytest.approx((60 + 45 + 50 + 40 + 65 + 45) / 6)  # 50.833...
    assert TlxRatings(0, 0, 0, 0, 0, 0).raw() == 0
    assert TlxRatings(100, 100, 100, 100, 100, 100).raw() == 100


def test_weighted_tlx_by_hand() -> None:
    weights = TlxWeights(mental=4, physical=2, temporal=3, performance=1, effort=5, frustration=0)
    # (4*60 + 2*45 + 3*50 + 1*40 + 5*65 + 0*45) / 15 = 845 / 15
    assert RATINGS.weighted(weights) == pytest.approx(845 / 15)
    uniform = TlxWeights(3, 3, 3, 2, 2, 2)
    assert RATINGS.weighted(uniform) == pytest.approx((3 * 155 + 2 * 150) / 15)


def test_weights_from_the_15_comparisons_count_the_wins() -> None:
    assert len(PAIRS) == 15
    assert set(itertools.chain.from_iterable(PAIRS)) == set(SUBSCALES)
    rank = {"effort": 0, "mental": 1, "temporal": 2, "physical": 3, "performance": 4}
    winners = {(a, b): min((a, b), key=lambda s: rank.get(s, 9)) for a, b in PAIRS}
    weights = TlxWeights.from_comparisons(winners)
    assert weights == TlxWeights(
        mental=4, physical=2, temporal=3, performance=1, effort=5, frustration=0
    )
    # the key may be given in either order
    flipped = {(b, a): w for (a, b), w in winners.items()}
    assert TlxWeights.from_comparisons(flipped) == weights


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (101, "mental: rating must be in 0..100, got 101"),
        (-5, "mental: rating must be in 0..100"),
        (37, "mental: rating must be a multiple of 5, got 37"),
        (float("nan"), "mental: rating must be a finite number"),
        ("50", "mental: rating must be a finite number"),
        (True, "mental: rating must be a finite number"),
    ],
)
def test_ratings_are_validated_naming_the_subscale(value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TlxRatings(value, 0, 0, 0, 0, 0)  # type: ignore[arg-type]


def test_ratings_mapping_missing_and_unknown() -> None:
    full = dict.fromkeys(SUBSCALES, 50)
    assert TlxRatings.from_mapping(full).raw() == 50
    with pytest.raises(ValueError, match=r"missing subscale.*frustration"):
        TlxRatings.from_mapping({k: v for k, v in full.items() if k != "frustration"})
    with pytest.raises(ValueError, match=r"unknown subscale.*joy"):
        TlxRatings.from_mapping({**full, "joy": 5})


@pytest.mark.parametrize(
    ("weights", "message"),
    [
        ((6, 3, 3, 2, 1, 0), "weight mental: must be in 0..5, got 6"),
        ((3, 3, 3, 2, 2, 1), "must sum to 15.*got 14"),
        ((5, 5, 5, 0, 0, 0), "cannot come from 15 pairwise comparisons: the 2 lowest"),
        ((5, 5, 2, 2, 1, 0), "cannot come from 15 pairwise comparisons"),
        ((2.5, 3, 3, 2, 2, 2.5), "weight mental: must be an integer"),
    ],
)
def test_weights_are_validated(weights: tuple[float, ...], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TlxWeights(*weights)  # type: ignore[arg-type]


def test_every_tournament_gives_valid_weights_and_only_those_pass() -> None:
    """Landau's condition against brute force: the weight vectors that pass validation are
    exactly the win counts of some outcome of the 15 comparisons (all 2^15 enumerated)."""
    reachable: set[tuple[int, ...]] = set()
    for outcome in range(2**15):
        wins = dict.fromkeys(SUBSCALES, 0)
        for bit, (a, b) in enumerate(PAIRS):
            wins[a if outcome >> bit & 1 else b] += 1
        reachable.add(tuple(wins[s] for s in SUBSCALES))
    accepted: set[tuple[int, ...]] = set()
    for candidate in itertools.product(range(6), repeat=6):
        if sum(candidate) != 15:
            continue
        try:
            TlxWeights(*candidate)
        except ValueError:
            continue
        accepted.add(candidate)
    assert accepted == reachable


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({("mental", "physical"): "effort"}, "comparison mental/physical: winner must be"),
        ({("mental", "mental"): "mental"}, "not a pair of two different subscales"),
    ],
)
def test_comparisons_are_validated(change: dict[tuple[str, str], str], message: str) -> None:
    winners = {(a, b): a for a, b in PAIRS}
    winners.pop(("mental", "physical"))
    winners.update(change)
    with pytest.raises(ValueError, match=message):
        TlxWeights.from_comparisons(winners)


def test_comparisons_missing_or_twice() -> None:
    winners = {(a, b): a for a, b in PAIRS}
    partial = dict(winners)
    partial.pop(("effort", "frustration"))
    with pytest.raises(ValueError, match=r"missing comparison.*effort/frustration"):
        TlxWeights.from_comparisons(partial)
    twice = {**winners, ("physical", "mental"): "mental"}
    with pytest.raises(ValueError, match="comparison mental/physical: given twice"):
        TlxWeights.from_comparisons(twice)
