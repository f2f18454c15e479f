"""The reference planner: breadth-first search over actions on the true, deterministic engine.

It answers the planner's question — the earliest step at which a positive reward can happen
within a horizon, and one action sequence that gets it — by trying every action at every step,
merging games that reach the same engine state. A lost ball respawns at random, so a branch
that loses one ends there (no model can plan through a random draw either). With nothing in
reach, the oracle agent aims past the horizon as the schema agent does (:mod:`.aiming`),
playing the candidates on the engine.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from schemalang.agent.aiming import aim_candidates, fastest, hit_rate
from schemalang.envs.engine import BreakoutEngine
from schemalang.envs.policies import following_action

ACTIONS = (0, 1, 2)  # noop, left, right
NOOP, MOVES = ACTIONS[0], ACTIONS[1:]


@dataclass(frozen=True)
class OracleResult:
    step: int | None  # None: no positive reward within the horizon
    actions: tuple[int, ...]
    states_visited: int
    # with no reward in reach: a plan that loses the fewest balls within the horizon, the
    # first of them as late as can be, and the steps it loses them at
    survivor: tuple[int, ...] = ()
    losses: tuple[int, ...] = ()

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
    # A node is (game, paddle x, plan, the steps it lost a ball at); its key is the game's
    # with that paddle x. Where a lost ball is not drawn again (Juggling), its branch goes on.
    Node = tuple[BreakoutEngine, int, tuple[int, ...], tuple[int, ...]]
    frontier: dict[tuple, Node] = {engine.key(): (engine, engine.paddle_x, (), ())}
    visited = 1
    for t in range(1, horizon + 1):
        following: dict[tuple, Node] = {}
        for game, paddle_x, plan, losses in frontier.values():
            stepped = game.clone()
            stepped.paddle_x = paddle_x
            reward, done = stepped.step(ACTIONS[0])  # noop: the paddle stays at paddle_x
            if reward > 0:
                return OracleResult(t, (*plan, ACTIONS[0]), visited)
            if done or stepped.report.rng:
                continue
            if reward < 0:
                losses = (*losses, t)
            _, *rest = stepped.key()  # the paddle's x first
            for action in ACTIONS:
                x = stepped.paddle_x_after(action)
                key = (x, *rest)
                if key not in following:
                    following[key] = (stepped, x, (*plan, action), losses)
        visited += len(following)
        if not following:  # every branch loses a ball (or the game) at step t
            frontier = {k: (*node[:3], (*node[3], t)) for k, node in frontier.items()}
            break
        frontier = following
    # of the plans that keep the balls best, one that starts toward the lowest falling ball:
    # the first found idles as long as it can, and the real paddle's slips make its late
    # moves too late
    toward = following_action(engine) if engine.balls else ACTIONS[0]
    _, _, survivor, losses = min(
        frontier.values(), key=lambda node: (_loss_rank(node[3]), node[2][:1] != (toward,))
    )
    return OracleResult(None, (), visited, survivor, losses)


def _loss_rank(losses: tuple[int, ...]) -> tuple[int, list[int]]:
    """Lower is better: the fewest balls lost, the first of them as late as can be."""
    return len(losses), [-step for step in losses]


def following_losses(engine: BreakoutEngine, horizon: int) -> tuple[int, ...]:
    """The steps at which following the ball (:func:`following_action`) on a copy of
    ``engine`` loses one within ``horizon`` steps (up to a random draw or the end)."""
    game, losses = engine.clone(), []
    for t in range(1, horizon + 1):
        reward, done = game.step(following_action(game) if game.balls else ACTIONS[0])
        if reward < 0:
            losses.append(t)
        if done or game.report.rng:
            break
    return tuple(losses)


def played_rewards(
    engine: BreakoutEngine, actions: list[int], limit: int, first_event: bool = False
) -> list[int]:
    """The rewards per step of ``actions`` then idling on a copy of ``engine``, up to ``limit``
    steps, the first penalty (a lost ball, a random draw) or, with ``first_event``, the first
    reward of either sign."""
    game, rewards = engine.clone(), []
    for t in range(limit):
        reward, done = game.step(actions[t] if t < len(actions) else NOOP)
        rewards.append(reward)
        if reward < 0 or done or game.report.rng or (first_event and reward > 0):
            break
    return rewards


def aim_plan(engine: BreakoutEngine, aim: int) -> list[int] | None:
    """The schema agent's aim on the true engine: of the candidate plays, the one that hits
    bricks fastest over ``aim`` steps or up to its first penalty, provided moving once less
    or once more takes no penalty before its first hit; as a plan up to that hit. None if
    none hits a brick."""

    def robust(action: int, k: int, step: int) -> bool:
        near = [[action] * (k - 1), [action] * (k + 1)] if k else [[a] for a in MOVES]
        return all(played_rewards(engine, n, step, first_event=True)[-1] >= 0 for n in near)

    candidates = aim_candidates(NOOP, MOVES)
    rates = [hit_rate(np.array(played_rewards(engine, [a] * k, aim)) > 0) for a, k in candidates]
    found = fastest(candidates, rates, robust)
    if found is None:
        return None
    (action, k), first = found
    return ([action] * k + [NOOP] * first)[:first]


class OracleAgent:
    """The upper-bound baseline: plans on the true engine (made deterministic) with the same
    horizon as the schema agent, executes, and replans when the game departs from the plan or
    the plan runs out. With no reward in reach it aims up to ``aim`` steps as the schema agent
    does (0: not at all), else follows the ball, or, where that would lose more balls within
    the horizon, plays the first half of the plan that loses the fewest."""

    RETRY = 5  # frames of ball-following before searching again when nothing was in reach

    def __init__(self, horizon: int, aim: int = 0):
        self.horizon = horizon
        self.aim = aim
        self.plan: list[int] = []
        self.expected: tuple | None = None
        self.wait = 0

    def reset(self) -> None:
        self.plan, self.expected, self.wait = [], None, 0

    def act(self, engine: BreakoutEngine) -> int:
        if self.wait == 0 and (not self.plan or engine.key() != self.expected):
            self.plan = self._decide(deterministic_copy(engine))
            self.wait = 0 if self.plan else self.RETRY
        if not self.plan:
            self.expected = None
            self.wait = max(0, self.wait - 1)
            return following_action(engine) if engine.balls else ACTIONS[0]
        action = self.plan.pop(0)
        following = deterministic_copy(engine)
        following.step(action)
        self.expected = following.key()
        return action

    def _decide(self, game: BreakoutEngine) -> list[int]:
        """The plan from ``game`` (a deterministic copy); empty: follow the ball."""
        found = earliest_reward(game, self.horizon)
        if found.reachable:
            return list(found.actions)
        aimed = aim_plan(game, self.aim) if self.aim else None
        if aimed:
            return aimed
        # With bricks to hit, where a ball is caught decides where it goes next, and the
        # plan that keeps the balls while idling as long as it can varies it: following
        # the ball catches it on the paddle's centre and sends it straight back, which on
        # MiddleWall loops under the wall for the rest of the game (3 games: 0, 0, 0 against
        # 53, 38, 50). With none, following is as good where it loses no more balls, and
        # robust to the paddle's slips (Juggling: −2, −1, −1 against −8, −9, −8).
        if not game.positive_bricks_left and _loss_rank(
            following_losses(game, self.horizon)
        ) <= _loss_rank(found.losses):
            return []
        # looked at again halfway: the next catch may need the paddle elsewhere
        return list(found.survivor[: max(1, len(found.survivor) // 2)])
