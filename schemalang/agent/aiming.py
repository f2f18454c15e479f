"""Aiming past the planner's horizon: of the simple plays "one action k times, then idle",
the one that hits bricks fastest. The schema agent plays them forward with its network, the
oracle with the true engine; the candidates and the choice are the same."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from fractions import Fraction

import numpy as np

# the move counts tried: every one up to 8, then sparser (every count up to 33 scored the same
# on RandomTarget, docs/measurements.md)
AIM_MOVES = (1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16, 19, 22, 25, 29, 33)

Rate = tuple[Fraction, int]  # (rewarded steps per step, the first rewarded step)


def aim_candidates(
    noop: int, moves: Sequence[int], counts: Sequence[int] = AIM_MOVES
) -> list[tuple[int, int]]:
    """(action, times) of each candidate play, idling alone first."""
    return [(noop, 0), *((action, k) for action in moves for k in counts)]


def hit_rate(rewarded: np.ndarray) -> Rate | None:
    """The rate of a play's steps, ``rewarded`` per step (up to its first penalty or the aim);
    None if no step is rewarded."""
    hits = np.flatnonzero(rewarded)
    return (Fraction(hits.size, len(rewarded)), int(hits[0]) + 1) if hits.size else None


def fastest(
    candidates: Sequence[tuple[int, int]],
    rates: Sequence[Rate | None],
    robust: Callable[[int, int, int], bool],
    best: Fraction = Fraction(0),
) -> tuple[tuple[int, int], int] | None:
    """The candidate with the highest rate above ``best`` (the first of equals) that is
    ``robust(action, k, first rewarded step)``, and its first rewarded step; None if none."""
    chosen = None
    for candidate, rate in zip(candidates, rates, strict=True):
        if rate and rate[0] > best and robust(*candidate, rate[1]):
            best, chosen = rate[0], (candidate, rate[1])
    return chosen
