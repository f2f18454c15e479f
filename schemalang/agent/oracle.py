"""The reference planner: breadth-first search over actions on the true, deterministic engine.

It answers the planner's question — the earliest step at which a positive reward can happen
within a horizon, and one action sequence that gets it — by trying every action at every step,
merging games that reach the same engine state. A lost ball respawns at random, so a branch
that loses one ends there (no model can plan through a random draw either).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from schemalang.envs.engine import BreakoutEngine
from schemalang.envs.policies import track_policy

ACTIONS = (0, 1, 2)  # noop, left, right


@dataclass(frozen=True)
class OracleResult:
    step: int | None  # None: no positive reward within the horizon
    actions: tuple[int, ...]
    states_visited: int

    @property
    def reachable(self) -> bool:
        return self.step is not None


def deterministic_copy(engine: BreakoutEngine) -> BreakoutEngine:
    """A copy of ``engine`` with the slip and the bounce resampling switched off."""
    copy = engine.clone()
    copy.rules = replace(engine.rules, bounce_stochasticity=0.0, paddle_slip_probability=0.0)
    copy.rng = np.random.default_rng(0)  # a respawn in the search must not draw from the game's
    return copy


def earliest_reward(engine: BreakoutEngine, horizon: int) -> OracleResult:
    """The soonest positive reward from ``engine``'s state (which is not modified)."""
    if engine.rules.bounce_stochasticity or engine.rules.paddle_slip_probability:
        raise ValueError("the oracle needs a deterministic engine (see deterministic_copy)")
    # The balls move against the paddle of the previous step and the action moves the paddle
    # last, so the three actions of a game share their step and differ only in where the
    # paddle ends: a game is stepped once, and its children are (that step, a paddle x).
    # A node is (game, paddle x, plan); its key is the game's with that paddle x.
    frontier = {engine.key(): (engine, engine.paddle_x, ())}
    visited = 1
    for t in range(1, horizon + 1):
        following: dict[tuple, tuple[BreakoutEngine, int, tuple[int, ...]]] = {}
        for game, paddle_x, plan in frontier.values():
            stepped = game.clone()
            stepped.paddle_x = paddle_x
            reward, done = stepped.step(ACTIONS[0])  # noop: the paddle stays at paddle_x
            if reward > 0:
                return OracleResult(t, (*plan, ACTIONS[0]), visited)
            if done or stepped.report.rng:
                continue
            _, *rest = stepped.key()  # the paddle's x first
            for action in ACTIONS:
                x = stepped.paddle_x_after(action)
                key = (x, *rest)
                if key not in following:
                    following[key] = (stepped, x, (*plan, action))
        visited += len(following)
        frontier = following
        if not frontier:
            break
    return OracleResult(None, (), visited)


class OracleAgent:
    """The upper-bound baseline: plans on the true engine (made deterministic) with the same
    horizon as the schema agent, executes, and replans when the game departs from the plan or
    the plan runs out; with no reward in reach it follows the ball."""

    RETRY = 5  # frames of ball-following before searching again when nothing was in reach

    def __init__(self, horizon: int, seed: int = 0):
        self.horizon = horizon
        self.rng = np.random.default_rng(seed)
        self.plan: list[int] = []
        self.expected: tuple | None = None
        self.wait = 0

    def reset(self) -> None:
        self.plan, self.expected, self.wait = [], None, 0

    def act(self, engine: BreakoutEngine) -> int:
        if self.wait == 0 and (not self.plan or engine.key() != self.expected):
            found = earliest_reward(deterministic_copy(engine), self.horizon)
            self.plan = list(found.actions)
            self.wait = 0 if found.reachable else self.RETRY
        if not self.plan:
            self.expected = None
            self.wait = max(0, self.wait - 1)
            return track_policy(engine, self.rng)
        action = self.plan.pop(0)
        following = deterministic_copy(engine)
        following.step(action)
        self.expected = following.key()
        return action
