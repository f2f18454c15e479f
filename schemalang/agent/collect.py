"""Playing an environment with a policy and streaming its transitions into a row store."""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import tempfile
from collections.abc import Callable
from concurrent.futures import FIRST_EXCEPTION, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from schemalang import nodes as N
from schemalang.agent.dataset_file import load_dataset, save_dataset
from schemalang.agent.mirror import Mirror
from schemalang.envs import constants as C
from schemalang.envs import make, resolve
from schemalang.envs.policies import get_policy
from schemalang.memory import release_freed_memory
from schemalang.solver.merge import merge_datasets
from schemalang.solver.rows import Dataset, RowStore, Window
from schemalang.workers import fork_pool

ACTIONS = ("noop", "left", "right")
REWARDS = {"positive": 1, "negative": -1}
OUTSIDE = ("wall",)
# Computed by the network from other attributes of the cell, not learned: ``empty`` holds
# exactly where no object is, and every object pixel but the floor's has a colour, so those few
# decide it (cheap to plan with); ``brick_pixel`` holds exactly where a brick part does.
DERIVED = (
    N.DerivedDecl(
        "absence",
        N.AttributeRef.of("empty"),
        tuple(N.AttributePattern(key) for key in ("floor", *C.PALETTE)),
    ),
    N.DerivedDecl(
        "presence",
        N.AttributeRef.of("brick_pixel"),
        (N.AttributePattern("brick", tuple(N.Dimension(0, n - 1) for n in C.BRICK_SHAPE)),),
    ),
)
# a 9 x 9 square plus the target's row out to 24 cells: a 23-px paddle's far end sees the wall;
# a brick part sees 19 x 11, so that every part of an 8 x 4 brick sees a ball touching it
DEFAULT_WINDOW = Window(4, 24, 0, wide_x=9, wide_y=5)
PROGRESS_EVERY = 1000  # frames between progress reports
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
    stream: int = 0,
):
    """Yield ``frames`` transitions of ``env_name`` played by ``policy`` (or by ``chooser``, which
    sees the entity state: the planning agent); ``None`` between episodes. ``stream`` > 0 gives
    another, independent stream of the same seed (its own episodes and policy draws).

    A transition is unpredictable from entity states when the previous step sped the ball up
    (its velocity index is re-read in the new table) or respawned it (its motion is unknown).
    In a respawn step itself only the cells the draw filled are masked.
    """
    variant = resolve(env_name)
    env = make(variant.short, entities=True, deterministic=deterministic)
    act = get_policy(policy) if chooser is None else None
    drawn = _drawn_attributes(env.unwrapped.vocabulary.names)
    rng = np.random.default_rng([seed, 7] if stream == 0 else [seed, 7, stream])
    # a stream has far fewer than 10,000 episodes, so no two streams of seeds up to 9 streams
    # apart share an episode seed
    episode = 10_000 * stream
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


CHUNK_FRAMES = 25_000  # frames per independent stream when collecting in parallel
_PROGRESS = None  # frames done by all chunks: a shared counter the forked workers inherit


@dataclass(frozen=True)
class StreamCache:
    """A folder that keeps the rows of the first ``streams`` streams of each collection (of
    CHUNK_FRAMES frames each), for a later collection that plays the same streams: the
    evaluation's curve models (25k and 50k frames of Mini, seed 0) are the first one and two
    streams of its 100k."""

    folder: Path
    streams: int

    def path(self, job: tuple) -> Path | None:
        """Where the stream of ``job`` (see :func:`collect_rows`) is kept; None: it is not."""
        _, frames, _, _, _, _, stream, *_ = job
        if stream >= self.streams or frames != CHUNK_FRAMES:
            return None
        return self.folder / f"{hashlib.sha256(repr(job).encode()).hexdigest()[:32]}.npz"


def collect_rows(
    env_name: str,
    frames: int,
    seed: int,
    policy: str = "track",
    deterministic: bool = False,
    window: Window = DEFAULT_WINDOW,
    progress: Callable[[int], None] | None = None,
    workers: int = 0,
    mirror: bool = False,
    upside_down: bool = False,
    cache: StreamCache | None = None,
) -> Dataset:
    """Deduplicated rows of ``frames`` transitions (see ``schemalang.solver.rows.RowStore``);
    with ``mirror``, of their left-right mirror images too (:mod:`schemalang.agent.mirror`),
    and ``progress`` counts the mirrored frames as well (up to twice ``frames``); with
    ``upside_down``, of the upside-down images of the steps :func:`near_top_wall` (and of
    their mirror images), which ``progress`` does not count.

    More than CHUNK_FRAMES frames are played as independent streams of CHUNK_FRAMES (the first
    is the stream a shorter run plays), ``workers`` processes at a time (0: one per core), and
    their rows merged in order: the dataset does not depend on ``workers``. A stream that
    ``cache`` keeps is read from it where an earlier collection left it, else kept there.
    """
    sizes = [min(CHUNK_FRAMES, frames - start) for start in range(0, frames, CHUNK_FRAMES)]
    jobs = [
        (env_name, n, seed, policy, deterministic, window, i, mirror, upside_down)
        for i, n in enumerate(sizes)
    ]
    kept = [cache.path(job) if cache else None for job in jobs]
    if cache:
        cache.folder.mkdir(parents=True, exist_ok=True)
    found = [path is not None and path.exists() for path in kept]
    workers = min(workers or os.cpu_count() or 1, found.count(False) or 1)
    passes = 2 if mirror else 1
    total = passes * frames
    if workers <= 1:
        done = 0

        def counted(n: int) -> None:
            if progress:
                progress(done + n)

        parts = []
        for job, path, there in zip(jobs, kept, found, strict=True):
            if there:
                parts.append(load_dataset(path))
            else:
                parts.append(_collect_stream(*job, progress=counted))
                if path is not None:
                    save_dataset(parts[-1], path, compress=False)
            done += passes * job[1]
        return parts[0] if len(parts) == 1 else merge_datasets(parts, n_parts=len(parts))
    global _PROGRESS
    context = multiprocessing.get_context("fork")
    cached_frames = sum(job[1] for job, there in zip(jobs, found, strict=True) if there)
    _PROGRESS = context.Value("q", passes * cached_frames)
    # each part goes through a file: a returned dataset would be pickled whole, twice its size
    with tempfile.TemporaryDirectory(
        prefix="schemalang-collect-", dir=cache.folder if cache else None
    ) as folder:
        paths = [Path(folder) / f"stream{i}.npz" for i in range(len(jobs))]
        try:
            with fork_pool(workers) as pool:
                futures = [
                    None if there else pool.submit(_collect_to_file, job, path)
                    for job, path, there in zip(jobs, paths, found, strict=True)
                ]
                running = [f for f in futures if f is not None]

                def finished_parts():
                    """The parts in order, each as soon as its stream is done: the merge runs
                    while the last streams are still played, on the core a worker left."""
                    for future, path, keep in zip(futures, paths, kept, strict=True):
                        if future is None:
                            yield load_dataset(keep)
                            continue
                        while not future.done():
                            wait(running, timeout=1.0, return_when=FIRST_EXCEPTION)
                            for failed in (f for f in running if f.done() and f.exception()):
                                failed.result()  # raises what a worker raised, at once
                            if progress:
                                progress(min(int(_PROGRESS.value), total))
                        future.result()
                        part = load_dataset(path)
                        if keep is None:
                            path.unlink()
                        else:  # the same folder: a rename
                            os.replace(path, keep)
                        yield part

                merged = merge_datasets(finished_parts(), n_parts=len(jobs))
                if progress:
                    progress(total)
        finally:
            _PROGRESS = None
    release_freed_memory()
    return merged


def _collect_to_file(job: tuple, path: Path) -> int:
    """Collect one stream into ``path``; its number of rows."""
    dataset = _collect_stream(*job, progress=_count)
    save_dataset(dataset, path, compress=False)
    return dataset.n_rows


def _count(done_in_stream: int) -> None:
    with _PROGRESS.get_lock():
        _PROGRESS.value += PROGRESS_EVERY


def _collect_stream(
    env_name, frames, seed, policy, deterministic, window, stream, mirror, upside_down, progress
):
    vocabulary = vocabulary_of(env_name)
    store = new_row_store(vocabulary, window)
    # the upside-down images of both passes, in a store of their own: runs of steps near the
    # top wall, each an episode
    turned = new_row_store(vocabulary, window) if upside_down else None

    def turning(steps):
        if turned is None:
            return steps
        upturn = Mirror(vocabulary, ACTIONS, vertical=True)
        return _turning_near_top_wall(steps, turned, upturn, vocabulary.index("ball"))

    played = transitions(env_name, frames, seed, policy, deterministic, stream=stream)
    add_transitions(store, turning(played), progress)
    parts = [store.dataset()]
    if mirror:
        # the stream played again (it is seeded), mirrored, into a store of its own, whose
        # rows continue from the mirrored previous frame: holding the frames between the two
        # passes would take 14 GB for a stream of Mini
        mirrored = new_row_store(vocabulary, window)
        flip = Mirror(vocabulary, ACTIONS)
        again = transitions(env_name, frames, seed, policy, deterministic, stream=stream)
        images = mirrored_transitions(again, flip)
        add_transitions(
            mirrored, turning(images), progress and (lambda done: progress(frames + done))
        )
        parts.append(mirrored.dataset())
    if turned is not None and turned.transitions:
        parts.append(turned.dataset())
    return parts[0] if len(parts) == 1 else merge_datasets(parts, n_parts=len(parts))


TOP_WALL_REACH = 8  # rows below the top wall within which a ball's step is turned upside down


def near_top_wall(transition: Transition, ball: int, reach: int = TOP_WALL_REACH) -> bool:
    """Whether ``transition`` has a ball, and every ball pixel of its two states lies within
    ``reach`` rows below the top wall: far from the paddle and the floor, whose bounce and
    loss have an up and a down, so that the step's upside-down image is physics too."""
    rows = np.flatnonzero((transition.state[ball] | transition.next_state[ball]).any(axis=1))
    return rows.size > 0 and rows[-1] < C.WALL_THICKNESS + reach


def _turning_near_top_wall(steps, store: RowStore, upturn: Mirror, ball: int):
    """Yield every item of ``steps``, feeding ``store`` the upside-down image of each step
    :func:`near_top_wall`, a run of them as one episode."""
    running = False
    for item in steps:
        if item is not None and near_top_wall(item, ball):
            image = mirrored_transition(item, upturn)
            if not running:
                store.start_episode(image.state)
                running = True
            _add_step(store, image)
        else:
            running = False
        yield item


def mirrored_transitions(stream, mirror: Mirror):
    """:func:`mirrored_transition` of each item of a :func:`transitions` stream (``None``
    kept): a state that is the step before's next state is mirrored once, not twice."""
    source = image = None
    for item in stream:
        if item is None:
            yield None
            continue
        mirrored = mirrored_transition(item, mirror, image if item.state is source else None)
        source, image = item.next_state, mirrored.next_state
        yield mirrored


def mirrored_transition(
    transition: Transition, mirror: Mirror, state_image: np.ndarray | None = None
) -> Transition:
    """``transition`` as it plays in the mirrored game (``state_image``: its state's mirror
    image, if known)."""
    _, height, width = transition.state.shape
    masked = transition.masked
    return Transition(
        mirror.state(transition.state) if state_image is None else state_image,
        mirror.action(transition.action),
        mirror.state(transition.next_state),
        transition.reward,
        transition.predictable,
        None if masked is None else mirror.cells(masked, height, width),
    )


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
        _add_step(store, item)
        done += 1
        if progress and done % PROGRESS_EVERY == 0:
            progress(done)


def _add_step(store: RowStore, step: Transition) -> None:
    """``step`` recorded in ``store``, which holds its state already."""
    store.add(
        step.action, step.next_state, int(np.sign(step.reward)), step.predictable, step.masked
    )
