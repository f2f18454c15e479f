"""Baseline policies that need no model: uniform random, and a noisy ball tracker."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs.engine import BreakoutEngine

from schemalang.errors import UsageError

Policy = Callable[[BreakoutEngine, np.random.Generator], int]

TRACK_PROBABILITY = 0.8


def random_policy(engine: BreakoutEngine, rng: np.random.Generator) -> int:
    return int(rng.integers(3))


def track_policy(engine: BreakoutEngine, rng: np.random.Generator) -> int:
    """With probability 0.8 move the paddle centre toward the lowest descending ball, else random.

    The same rule as the conformance traces' ``tracking`` policy.
    """
    return _track(engine, rng, TRACK_PROBABILITY)


def mixed_policy(engine: BreakoutEngine, rng: np.random.Generator) -> int:
    """Track with probability 0.5, else random: balls are lost often enough to learn the penalty
    and bricks are hit from the paddle's bounces as well as from fresh serves."""
    return _track(engine, rng, 0.5)


def _track(engine: BreakoutEngine, rng: np.random.Generator, probability: float) -> int:
    if rng.random() >= probability or not engine.balls:
        return int(rng.integers(3))
    table = C.VELOCITIES[engine.radius]
    falling = [b for b in engine.balls if table[b.vidx][1] < 0] or engine.balls
    target = min(falling, key=lambda b: b.y).x
    centre = engine.paddle_x + engine.paddle_w // 2
    if target < centre:
        return C.LEFT
    if target > centre:
        return C.RIGHT
    return C.NOOP


POLICIES: dict[str, Policy] = {
    "random": random_policy,
    "track": track_policy,
    "mixed": mixed_policy,
}


def get_policy(name: str) -> Policy:
    try:
        return POLICIES[name]
    except KeyError:
        raise UsageError(f"unknown policy {name!r} (choose from: {', '.join(POLICIES)})") from None
