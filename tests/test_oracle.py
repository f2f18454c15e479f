"""The oracle's search on the true engine, and the engine copies it is made of."""

import pytest
from schemalang.envs import make

from schemalang.agent.observe import observe_env
from schemalang.agent.oracle import ACTIONS, deterministic_copy, earliest_reward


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
