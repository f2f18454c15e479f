"""The reference planner: breadth-first search over actions on the true, deterministic engine.

It answers the planner's question — the earliest step at which a positive reward can happen
within a horizon, and one action sequence that gets it — by trying every action at every step,
merging games that reach the same engine state. A lost ball respawns at random, so a branch
that loses one ends there (no model can plan through a random draw either).
"""

from __future__ import annotations

from dataclasses import dataclass

from schemalang.envs.engine import BreakoutEngine

ACTIONS = (0, 1, 2)  # noop, left, right


@dataclass(frozen=True)
class OracleResult:
    step: int | None  # None: no positive reward within the horizon
    actions: tuple[int, ...]
    states_visited: int

    @property
    def reachable(self) -> bool:
        return self.step is not None


def earliest_reward(engine: BreakoutEngine, horizon: int) -> OracleResult:
    """The soonest positive reward from ``engine``'s state (which is not modified)."""
    if engine.rules.bounce_stochasticity or engine.rules.paddle_slip_probability:
        raise ValueError("the oracle needs a deterministic engine (make the env deterministic)")
    frontier = {engine.key(): (engine, ())}
    visited = 1
    for t in range(1, horizon + 1):
        following: dict[tuple, tuple[BreakoutEngine, tuple[int, ...]]] = {}
        for game, plan in frontier.values():
            for action in ACTIONS:
                nxt = game.clone()
                reward, done = nxt.step(action)
                if reward > 0:
                    return OracleResult(t, (*plan, action), visited)
                if done or nxt.report.rng:
                    continue
                key = nxt.key()
                if key not in following:
                    following[key] = (nxt, (*plan, action))
        visited += len(following)
        frontier = following
        if not frontier:
            break
    return OracleResult(None, (), visited)
