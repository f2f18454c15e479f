"""Baseline policies that need no model: uniform random, noisy ball trackers, and an explorer
that catches and misses the ball on purpose (data for learning)."""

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
    return following_action(engine)


def following_action(engine: BreakoutEngine) -> int:
    """The action that moves the paddle's centre toward the lowest descending ball (any ball
    if none descends; there must be one)."""
    table = C.VELOCITIES[engine.radius]
    falling = [b for b in engine.balls if table[b.vidx][1] < 0] or engine.balls
    target = min(falling, key=lambda b: b.y).x
    return _toward(engine.paddle_x + engine.paddle_w // 2, target)


class ExplorePolicy:
    """Each time a ball starts to fall, pick what to do with it: catch it on a random part of the
    paddle (every bounce zone gets seen), dodge it (the ball falls into the floor wherever it
    is, at whatever speed: the penalty and the flight through the floor rows), or move at random.

    The trackers rarely miss, and when they do it is mostly late in an episode at the higher
    speed, so a model learned from them has not seen a slow ball reach the floor. Episodes end
    sooner here, so the early, slow game is well represented too. Stateful: one per run.
    """

    MODES = ("catch", "dodge", "random")
    WEIGHTS = (0.5, 0.3, 0.2)
    NOISE = 0.1  # a random action now and then, whatever the mode

    def __init__(self) -> None:
        self._descent: tuple[int, int] | None = None  # (ball serial, descents of that ball)
        self._descents: dict[int, int] = {}
        self._falling: set[int] = set()
        self._mode, self._aim = "random", 0

    def __call__(self, engine: BreakoutEngine, rng: np.random.Generator) -> int:
        table = C.VELOCITIES[engine.radius]
        falling = [b for b in engine.balls if table[b.vidx][1] < 0]
        for ball in falling:
            if ball.serial not in self._falling:
                self._descents[ball.serial] = self._descents.get(ball.serial, 0) + 1
        self._falling = {b.serial for b in falling}
        if not falling:
            return int(rng.integers(3)) if rng.random() < 0.5 else C.NOOP
        ball = min(falling, key=lambda b: b.y)
        descent = (ball.serial, self._descents[ball.serial])
        if descent != self._descent:
            self._descent = descent
            self._mode = self.MODES[int(rng.choice(len(self.MODES), p=self.WEIGHTS))]
            self._aim = int(rng.integers(engine.paddle_w))
        if self._mode == "random" or rng.random() < self.NOISE:
            return int(rng.integers(3))
        if self._mode == "catch":
            return _toward(engine.paddle_x + self._aim, ball.x)
        centre = engine.paddle_x + engine.paddle_w // 2
        if abs(ball.x - centre) > engine.paddle_w // 2 + 4:
            return C.NOOP
        return C.LEFT if ball.x >= centre else C.RIGHT


def _toward(position: int, target: int) -> int:
    if target < position:
        return C.LEFT
    if target > position:
        return C.RIGHT
    return C.NOOP


POLICIES: dict[str, Callable[[], Policy]] = {
    "random": lambda: random_policy,
    "track": lambda: track_policy,
    "mixed": lambda: mixed_policy,
    "explore": ExplorePolicy,
}


def get_policy(name: str) -> Policy:
    """A fresh policy called ``name`` (a stateful one starts afresh)."""
    try:
        return POLICIES[name]()
    except KeyError:
        raise UsageError(f"unknown policy {name!r} (choose from: {', '.join(POLICIES)})") from None
