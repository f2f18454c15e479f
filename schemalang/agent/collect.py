"""Playing an environment with a policy and streaming its transitions into a row store."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from schemalang.envs import make, resolve
from schemalang.envs.policies import get_policy
from schemalang.solver.rows import Dataset, RowStore, Window

ACTIONS = ("noop", "left", "right")
REWARDS = {"positive": 1, "negative": -1}
OUTSIDE = ("wall",)
# a 9 x 9 square plus the target's row out to 24 cells: a 23-px paddle's far end sees the wall
DEFAULT_WINDOW = Window(4, 24, 0)


@dataclass(frozen=True)
class Transition:
    """One step as the model sees it; ``predictable`` is False for a respawn or a speed-up."""

    state: np.ndarray
    action: int
    next_state: np.ndarray
    reward: float
    predictable: bool


def transitions(
    env_name: str, frames: int, seed: int, policy: str = "track", deterministic: bool = False
):
    """Yield ``frames`` transitions of ``env_name`` played by ``policy``; ``None`` between episodes.

    A transition is unpredictable from entity states when the ball respawned (a random draw) or
    when the previous step sped the ball up (its velocity index is re-read in the new table).
    """
    variant = resolve(env_name)
    env = make(variant.short, entities=True, deterministic=deterministic)
    act = get_policy(policy)
    rng = np.random.default_rng([seed, 7])
    episode = 0
    _, info = env.reset(seed=seed * 100_003 + episode)
    state, radius, sped_up = info["entities"], info["radius"], False
    for _ in range(frames):
        action = act(env.unwrapped.engine, rng)
        _, reward, terminated, truncated, info = env.step(action)
        predictable = not info["respawned"] and not sped_up
        yield Transition(state, action, info["entities"], reward, predictable)
        sped_up = info["radius"] != radius
        state, radius = info["entities"], info["radius"]
        if terminated or truncated:
            episode += 1
            _, info = env.reset(seed=seed * 100_003 + episode)
            state, radius, sped_up = info["entities"], info["radius"], False
            yield None  # episode boundary
    env.close()


def vocabulary_of(env_name: str) -> list[str]:
    env = make(resolve(env_name).short)
    return list(env.unwrapped.vocabulary.names)


def collect_rows(
    env_name: str,
    frames: int,
    seed: int,
    policy: str = "track",
    deterministic: bool = False,
    window: Window = DEFAULT_WINDOW,
    progress: Callable[[int], None] | None = None,
) -> Dataset:
    """Deduplicated rows of ``frames`` transitions (see ``schemalang.solver.rows.RowStore``)."""
    vocabulary = vocabulary_of(env_name)
    outside = np.isin(vocabulary, OUTSIDE)
    store = RowStore(len(vocabulary), outside, window)
    started = False
    done = 0
    for item in transitions(env_name, frames, seed, policy, deterministic):
        if item is None:
            started = False
            continue
        if not started:
            store.start_episode(item.state)
            started = True
        store.add(item.action, item.next_state, int(np.sign(item.reward)), item.predictable)
        done += 1
        if progress and done % 1000 == 0:
            progress(done)
    return store.dataset()
