"""NASA-TLX workload scores (method.md, "NASA-TLX").

Six subscales — mental, physical and temporal demand, performance, effort, frustration —
each rated 0–100 in steps of 5. The paper does not say which score it used, so both are
supported:

- raw TLX: the mean of the six ratings;
- weighted TLX: sum(w_i * rating_i) / 15, the weights w_i (0–5, summing to 15) being how
  often subscale i was chosen in the 15 pairwise comparisons of the six subscales.

Weights can be given directly or as the 15 comparison outcomes; given directly they must be
the outcome of *some* 15 comparisons (Landau's condition on tournament scores), so e.g.
(5, 5, 5, 0, 0, 0) is refused: three subscales cannot each win all five of their comparisons.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ltsc_control.study.errors import TlxError

SUBSCALES: tuple[str, ...] = (
    "mental",
    "physical",
    "temporal",
    "performance",
    "effort",
    "frustration",
)
"""The six subscales, in the NASA-TLX order."""

PAIRS: tuple[tuple[str, str], ...] = tuple(itertools.combinations(SUBSCALES, 2))
"""The 15 pairwise comparisons, each (a, b) with a before b in :data:`SUBSCALES`."""

RATING_MIN = 0
RATING_MAX = 100
RATING_STEP = 5
N_COMPARISONS = len(PAIRS)  # 15
WEIGHT_MAX = len(SUBSCALES) - 1  # 5: a subscale takes part in five comparisons


def check_rating(name: str, value: float) -> float:
    """``value`` as a float if it is a valid rating (0–100, a multiple of 5), else TlxError."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise TlxError(f"{name}: rating must be a finite number, got {value!r}")
    if not RATING_MIN <= value <= RATING_MAX:
        raise TlxError(f"{name}: rating must be in {RATING_MIN}..{RATING_MAX}, got {value:g}")
    if value % RATING_STEP != 0:
        raise TlxError(f"{name}: rating must be a multiple of {RATING_STEP}, got {value:g}")
    return float(value)


@dataclass(frozen=True)
class TlxRatings:
    """One NASA-TLX questionnaire: the six ratings, each 0–100 in steps of 5."""

    mental: float
    physical: float
    temporal: float
    performance: float
    effort: float
    frustration: float

    def __post_init__(self) -> None:
        for name in SUBSCALES:
            object.__setattr__(self, name, check_rating(name, getattr(self, name)))

    @classmethod
    def from_mapping(cls, values: Mapping[str, float]) -> TlxRatings:
        """From ``{subscale: rating}``; a missing or unknown subscale is an error."""
        return cls(**_by_subscale(values, "subscale"))

    def as_tuple(self) -> tuple[float, ...]:
        return tuple(getattr(self, name) for name in SUBSCALES)

    def raw(self) -> float:
        """Raw TLX: the mean of the six ratings (0–100)."""
        return sum(self.as_tuple()) / len(SUBSCALES)

    def weighted(self, weights: TlxWeights) -> float:
        """Weighted TLX: sum(w_i * rating_i) / 15 (0–100)."""
        return (
            sum(w * r for w, r in zip(weights.as_tuple(), self.as_tuple(), strict=True))
            / N_COMPARISONS
        )


@dataclass(frozen=True)
class TlxWeights:
    """Subscale weights: wins in the 15 pairwise comparisons (each 0–5, summing to 15)."""

    mental: int
    physical: int
    temporal: int
    performance: int
    effort: int
    frustration: int

    def __post_init__(self) -> None:
        for name in SUBSCALES:
            value = getattr(self, name)
            if isinstance(value, float) and value.is_integer():
                value = int(value)
                object.__setattr__(self, name, value)
            if isinstance(value, bool) or not isinstance(value, int):
                raise TlxError(f"weight {name}: must be an integer 0..{WEIGHT_MAX}, got {value!r}")
            if not 0 <= value <= WEIGHT_MAX:
                raise TlxError(f"weight {name}: must be in 0..{WEIGHT_MAX}, got {value}")
        weights = self.as_tuple()
        if sum(weights) != N_COMPARISONS:
            raise TlxError(
                f"weights must sum to {N_COMPARISONS} (one per pairwise comparison), "
                f"got {sum(weights)}"
            )
        # Landau: the k smallest scores of a tournament share at least the C(k, 2) games
        # played among themselves.
        ascending = sorted(weights)
        for k in range(1, len(ascending) + 1):
            if sum(ascending[:k]) < k * (k - 1) // 2:
                raise TlxError(
                    f"weights {weights} cannot come from 15 pairwise comparisons: the {k} "
                    f"lowest sum to {sum(ascending[:k])} < {k * (k - 1) // 2}, the comparisons "
                    "among themselves"
                )

    @classmethod
    def from_mapping(cls, values: Mapping[str, int]) -> TlxWeights:
        """From ``{subscale: weight}``; a missing or unknown subscale is an error."""
        return cls(**_by_subscale(values, "weight"))

    @classmethod
    def from_comparisons(cls, winners: Mapping[tuple[str, str], str]) -> TlxWeights:
        """From the 15 comparisons: ``{(a, b): winner}`` for every pair of :data:`PAIRS`
        (the key may be given in either order), the winner being ``a`` or ``b``."""
        normalised: dict[tuple[str, str], str] = {}
        for key, winner in winners.items():
            pair = key if key in PAIRS else (key[1], key[0])
            if pair not in PAIRS:
                raise TlxError(f"comparison {key}: not a pair of two different subscales")
            if pair in normalised:
                raise TlxError(f"comparison {pair[0]}/{pair[1]}: given twice")
            if winner not in pair:
                raise TlxError(
                    f"comparison {pair[0]}/{pair[1]}: winner must be {pair[0]!r} or "
                    f"{pair[1]!r}, got {winner!r}"
                )
            normalised[pair] = winner
        missing = [f"{a}/{b}" for a, b in PAIRS if (a, b) not in normalised]
        if missing:
            raise TlxError(f"missing comparison(s): {', '.join(missing)}")
        counts = dict.fromkeys(SUBSCALES, 0)
        for winner in normalised.values():
            counts[winner] += 1
        return cls(**counts)

    def as_tuple(self) -> tuple[int, ...]:
        return tuple(getattr(self, name) for name in SUBSCALES)


def _by_subscale(values: Mapping[str, Any], what: str) -> dict[str, Any]:
    """``values`` keyed by exactly the six subscales, in order; else TlxError naming them."""
    missing = [name for name in SUBSCALES if name not in values]
    unknown = sorted(set(values) - set(SUBSCALES))
    if missing:
        raise TlxError(f"missing {what}(s): {', '.join(missing)}")
    if unknown:
        raise TlxError(f"unknown {what}(s): {', '.join(unknown)}")
    return {name: values[name] for name in SUBSCALES}
