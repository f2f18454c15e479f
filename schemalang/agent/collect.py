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
# a 9 x 9 square plus the target's row out to 24 cells: a 23-px paddle's far end sees the wall;
# a brick part sees 19 x 11, so that every part of an 8 x 4 brick sees a ball touching it
DEFAULT_WINDOW = Window(4, 24, 0, wide_x=9, wide_y=5)
OBJECT = "brick"  # the object whose attributes get the wide window: it vanishes whole


def is_object_attribute(key: str) -> bool:
    """Whether ``key`` is the object's category (``brick_pixel``) or one of its parts."""
    return key == OBJECT + "_pixel" or key.startswith(OBJECT + "[")


def object_parts(vocabulary) -> np.ndarray:
    """bool per attribute: a brick pixel or part (see :func:`is_object_attribute`)."""
    return np.array([is_object_attribute(key) for key in vocabulary], dtype=bool)


def new_row_store(vocabulary, window: Window = DEFAULT_WINDOW) -> RowStore:
    return RowStore(
        len(vocabulary),
        np.isin(vocabulary, OUTSIDE),
        window,
        wide_attributes=object_parts(vocabulary),
    )


@dataclass(frozen=True)
class Transition:
    """One step as the model sees it.

    ``predictable`` is False when nothing of the step can be predicted from the state (the
    velocity re-read after a speed-up, the first flight of a respawned ball). ``masked`` lists
    the cells (flat ``row * width + col``) that a random draw filled — the respawned ball, a
    respawned target —; the rest of that step, its reward included, is ordinary data.
    """

    state: np.ndarray
    action: int
    next_state: np.ndarray
    reward: float
    predictable: bool
    masked: np.ndarray | None = None


def transitions(
    env_name: str,
    frames: int,
    seed: int,
    policy: str = "track",
    deterministic: bool = False,
    chooser: Callable[[np.ndarray], int] | None = None,
):
    """Yield ``frames`` transitions of ``env_name`` played by ``policy`` (or by ``chooser``, which
    sees the entity state: the planning agent); ``None`` between episodes.

    A transition is unpredictable from entity states when the previous step sped the ball up
    (its velocity index is re-read in the new table) or respawned it (its motion is unknown).
    In a respawn step itself only the cells the draw filled are masked.
    """
    variant = resolve(env_name)
    env = make(variant.short, entities=True, deterministic=deterministic)
    act = get_policy(policy) if chooser is None else None
    drawn = _drawn_attributes(env.unwrapped.vocabulary.names)
    rng = np.random.default_rng([seed, 7])
    episode = 0
    _, info = env.reset(seed=seed * 100_003 + episode)
    state, radius, sped_up, respawned = info["entities"], info["radius"], False, False
    for _ in range(frames):
        action = chooser(state) if act is None else act(env.unwrapped.engine, rng)
        _, reward, terminated, truncated, info = env.step(action)
        nxt = info["entities"]
        masked = None
        if info["respawned"]:
            appeared = (nxt[drawn] & ~state[drawn]).any(axis=0)
            masked = np.flatnonzero(appeared)
        predictable = not sped_up and not respawned
        yield Transition(state, action, nxt, reward, predictable, masked)
        sped_up, respawned = info["radius"] != radius, info["respawned"]
        state, radius = nxt, info["radius"]
        if terminated or truncated:
            episode += 1
            _, info = env.reset(seed=seed * 100_003 + episode)
            state, radius, sped_up, respawned = info["entities"], info["radius"], False, False
            yield None  # episode boundary
    env.close()


def _drawn_attributes(names) -> np.ndarray:
    """Attributes a random draw can switch on: a respawned ball, a respawned target's bricks."""
    return np.array([i for i, n in enumerate(names) if n == "ball" or is_object_attribute(n)])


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
    store = new_row_store(vocabulary, window)
    add_transitions(store, transitions(env_name, frames, seed, policy, deterministic), progress)
    return store.dataset()


def add_transitions(
    store: RowStore, stream, progress: Callable[[int], None] | None = None, on_episode=None
) -> None:
    """Feed a :func:`transitions` stream into ``store``; ``on_episode`` is called between
    episodes (e.g. to reset an agent)."""
    started = False
    done = 0
    for item in stream:
        if item is None:
            started = False
            if on_episode:
                on_episode()
            continue
        if not started:
            store.start_episode(item.state)
            started = True
        store.add(
            item.action,
            item.next_state,
            int(np.sign(item.reward)),
            item.predictable,
            masked=item.masked,
        )
        done += 1
        if progress and done % 1000 == 0:
            progress(done)
