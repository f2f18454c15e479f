"""The oracle's search on the true engine, and the engine copies it is made of."""

import pytest
from schemalang.envs import make

from schemalang.agent.evaluation import baseline_episode
from schemalang.agent.observe import observe_env
from schemalang.agent.oracle import (
    ACTIONS,
    aim_plan,
    deterministic_copy,
    earliest_reward,
    played_rewards,
)


def every_action_search(engine, horizon: int):
    """(step, actions) of the soonest reward: every action of every game stepped on its own
    copy, games with equal keys merged, in the same order as the oracle's search."""
    frontier = {engine.key(): (engine, ())}
    for t in range(1, horizon + 1):
        following = {}
        for game, plan in frontier.values():
            for action in ACTIONS:
                nxt = game.clone()
                reward, done = nxt.step(action)
                if reward > 0:
                    return t, (*plan, action)
                if not (done or nxt.report.rng):
                    following.setdefault(nxt.key(), (nxt, (*plan, action)))
        frontier = following
    return None, ()


@pytest.mark.parametrize("variant", ["standard", "middle-wall", "random-target", "juggling"])
def test_the_oracle_finds_what_searching_every_action_finds(variant):
    """Stepping a game once for its three actions (they differ only in the paddle, which moves
    last) finds the same soonest reward and the same plan, and the plan gets it."""
    found = 0
    for scene in range(6):
        env, _ = observe_env(variant, seed=scene, steps=20 + 37 * scene)
        engine = deterministic_copy(env.unwrapped.engine)
        result = earliest_reward(engine, 24)
        assert (result.step, result.actions) == every_action_search(engine, 24)
        if result.reachable:
            game = deterministic_copy(engine)
            rewards = [game.step(a)[0] for a in result.actions]
            assert rewards[-1] > 0 and not any(r > 0 for r in rewards[:-1])
            found += 1
    assert found or variant == "juggling"  # no bricks there: nothing to find


def test_a_clone_and_its_original_lose_bricks_independently():
    env = make("standard")
    env.reset(seed=0)
    original = env.unwrapped.engine
    pixels, first = original.occ[:], original.bricks[0]
    clone = original.clone()
    clone.remove_brick(0)
    assert original.bricks[0] is first and original.occ == pixels
    assert clone.bricks[0] is None and clone.occ != pixels
    grandchild = clone.clone()
    original.remove_brick(1)
    assert clone.bricks[1] is not None and grandchild.bricks[1] is not None
    assert original.bricks[0] is first and original.key() != clone.key()
    assert grandchild.key() == clone.key()


def fewest_losses(engine, horizon: int) -> int:
    """The fewest balls any action sequence loses within ``horizon`` steps, every action of
    every game stepped on its own copy (a branch ends where a ball is drawn again)."""
    frontier, fewest = {engine.key(): (engine, 0)}, None
    for _ in range(horizon):
        following = {}
        for game, lost in frontier.values():
            for action in ACTIONS:
                nxt = game.clone()
                reward, done = nxt.step(action)
                lost_now = lost + (reward < 0)
                if done or nxt.report.rng:
                    fewest = lost_now if fewest is None else min(fewest, lost_now)
                else:
                    following.setdefault(nxt.key(), (nxt, lost_now))
        if not following:
            return fewest
        frontier = following
    return min(lost for _, lost in frontier.values())


@pytest.mark.parametrize("scene", range(4))
def test_with_no_reward_in_reach_the_survivor_loses_the_fewest_balls(scene):
    """Juggling has no brick: the search's survivor plan loses the balls it says it loses, at
    those steps, and no action sequence loses fewer."""
    env, _ = observe_env("juggling", seed=scene, steps=15 + 29 * scene)
    engine = deterministic_copy(env.unwrapped.engine)
    result = earliest_reward(engine, 24)
    assert not result.reachable and len(result.survivor) == 24
    game = deterministic_copy(engine)
    lost = tuple(t for t, a in enumerate(result.survivor, 1) if game.step(a)[0] < 0)
    assert lost == result.losses
    assert len(lost) == fewest_losses(engine, 24)


def test_the_aim_plays_to_a_brick_beyond_the_horizon():
    """Where no brick is within the horizon, the oracle's aim is a plan that ends with a
    brick's reward on the engine and takes no penalty before it."""
    aimed = 0
    for scene in range(8):
        env, _ = observe_env("standard", seed=scene, steps=30 + 23 * scene)
        engine = deterministic_copy(env.unwrapped.engine)
        if earliest_reward(engine, 12).reachable:
            continue
        plan = aim_plan(engine, 130)
        if plan is None:
            continue
        rewards = played_rewards(engine, plan, len(plan))
        assert len(rewards) == len(plan) > 12
        assert rewards[-1] > 0 and all(r == 0 for r in rewards[:-1])
        aimed += 1
    assert aimed >= 2


def test_the_oracle_agent_aims_past_middle_walls_wall():
    """With the schema agent's aim the oracle sends its balls round the grey wall to the
    bricks; with only its horizon it sees no brick from the paddle and scores nothing."""
    assert baseline_episode("middle-wall", 7, 800, "oracle", 40, aim=130)[0] >= 5
    assert baseline_episode("middle-wall", 7, 800, "oracle", 40, aim=0)[0] == 0
