"""The network's rollout of a known action sequence, incrementally: after the first step only
the groundings with a literal on a changed entry are looked at again (``predict`` looks at every
grounding every step; a frame changes in a few dozen entries)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from schemalang.solver.step_kernel import rollout_step
from schemalang.solver.unroll import (
    EffectiveFirings,
    Firings,
    StepScratch,
    derived_arrays,
    extended_flat,
)

from schemalang.network import Network


class FiringsTracker:
    """The firings of the last state asked about, carried to the next one by the entries that
    differ (consecutive frames differ in a few hundred of a million entries): what a planning
    agent hands to every rollout and unrolling instead of evaluating every grounding afresh.
    ``kind`` :class:`Firings` tracks every firing (a reference for tests)."""

    def __init__(self, network: Network, kind: type[Firings] = EffectiveFirings):
        self.network = network
        self.kind = kind
        self._flat: np.ndarray | None = None
        self._firings: Firings | None = None

    def at(self, state: np.ndarray) -> Firings:
        """A copy of the firings of ``state``, the caller's to update."""
        flat = extended_flat(state)
        if self._firings is None or self._flat is None or self._flat.shape != flat.shape:
            self._firings = self.kind(self.network, state)
        else:
            self._firings.update(np.flatnonzero(flat != self._flat), flat)
        self._flat = flat
        return self._firings.copy()


def same_entries(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.array_equal`` of two flat boolean arrays, compared eight entries at a time (a
    Standard state has 1.7 million: 0.5 ms a frame entry by entry)."""
    if a.shape != b.shape:
        return False
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    whole = a.size - a.size % 8
    return np.array_equal(a[:whole].view(np.uint64), b[:whole].view(np.uint64)) and bool(
        np.array_equal(a[whole:], b[whole:])
    )


class Trajectory(Sequence[np.ndarray]):
    """States one step apart, kept as the first one and the entries each step changed: a
    state is a megabyte, a step changes a few dozen entries, and a rollout's states are
    mostly never looked at. Indexing builds a state (a fresh array); walking forward is cheap."""

    def __init__(self, first: np.ndarray):
        self._first = first
        self._changes: list[tuple[np.ndarray, np.ndarray]] = []  # (flat entries, new values)
        self._cursor: np.ndarray | None = None  # the flat state at index ``_cursor_at``
        self._cursor_at = 0

    def append_change(self, entries: np.ndarray, values: np.ndarray) -> None:
        """Add the state that follows the last one, differing from it in ``entries``."""
        self._changes.append((entries, values))

    def __len__(self) -> int:
        return 1 + len(self._changes)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        return self._walk_to(index).reshape(self._first.shape).copy()

    def matches(self, index: int, state: np.ndarray) -> bool:
        """Whether ``state`` is the state at ``index`` (``np.array_equal(self[index], state)``,
        without building it: the agent asks at every frame)."""
        if state.shape != self._first.shape:
            return False
        return same_entries(self._walk_to(index), state.reshape(-1))

    def _walk_to(self, index: int) -> np.ndarray:
        """The flat state at ``index``, not to be written into (the first state, or the
        cursor moved there)."""
        if index < 0:
            index += len(self)
        if not 0 <= index < len(self):
            raise IndexError("trajectory index out of range")
        if index == 0:
            return self._first.reshape(-1)
        if self._cursor is None or index < self._cursor_at:
            self._cursor, self._cursor_at = self._first.reshape(-1).copy(), 0
        for entries, values in self._changes[self._cursor_at : index]:
            self._cursor[entries] = values
        self._cursor_at = index
        return self._cursor

    def __iter__(self) -> Iterator[np.ndarray]:
        return (self[i] for i in range(len(self)))

    def head(self, n: int) -> Trajectory:
        """The first ``n`` states."""
        out = Trajectory(self._first)
        out._changes = self._changes[: max(0, n - 1)]
        return out


def vanishing_attributes(network: Network, names: Sequence[str]) -> tuple[int, ...]:
    """The ids of the attributes ``names`` that the network has (the others are skipped): an
    object that should never disappear unrewarded (a ball leaves play with a penalty), so that
    its disappearing in the network's imagination means the network does not know what it
    does next."""
    return tuple(network.attributes.index(n) for n in names if n in network.attributes)


class Imagination:
    """Rollouts from one state that share their common beginnings: the state follows one
    action sequence at a time, and a sequence that parts from the one played last rewinds to
    where they part (the later steps undone: each only flipped its changed entries) instead
    of starting again from the first state. The aim's candidates, "move k times, then idle"
    for k = 1, 2, 3, ..., share their moves and, where the paddle has reached the wall, their
    idle tails (:meth:`play`); the state is copied once, not per rollout (5 MB on Standard)."""

    def __init__(self, network: Network, state: np.ndarray, firings: Firings | None = None):
        network._check_state(state)
        self.network = network
        self.cells = state.shape[1] * state.shape[2]
        self.flat = extended_flat(state)  # the state after the steps of ``path``
        self.path: list[int] = []  # the action ids played
        self.changes: list[np.ndarray] = []  # per step, the entries it flipped (sorted)
        self.rewards: list[np.ndarray] = []  # per step
        # per step t, the firings of the state after t steps, computed when first needed
        self._firings = [firings if firings is not None else EffectiveFirings(network, state)]
        self._mismatched = network.derived_mismatches(self.flat, self.cells)
        self._no_mismatch = self._mismatched[:0]
        _, flags, _, cell_mark, _ = StepScratch.for_thread(self.flat.size - 2, self.cells).arrays
        # what every step passes the kernel after the state, gathered once
        self._step_tables = (
            network.action, network.head_kind, network.head_index, len(network.rewards),
            *derived_arrays(network), flags, cell_mark, self.cells,
        )  # fmt: skip

    def step(self, action: int | str) -> np.ndarray:
        """Play ``action`` after the path: the step's rewards (``flat`` moves on in place)."""
        t = len(self.path)
        if len(self._firings) == t:  # the last step's firings, needed now
            firings = self._firings[-1].copy()
            firings.update(self.changes[-1], self.flat)
            self._firings.append(firings)
        action_id = self.network.action_id(action)
        # the first step sets every derived cell right, later ones where a member changed
        mismatched = self._mismatched if t == 0 else self._no_mismatch
        changed, reward = rollout_step(
            self._firings[t].keys, action_id, mismatched, self.flat, *self._step_tables
        )
        self.path.append(action_id)
        self.changes.append(changed)
        self.rewards.append(reward)
        return reward

    def rewind(self, t: int) -> _Branch:
        """Back to the state after the first ``t`` steps of the path: the steps undone."""
        branch = _Branch(t, self.path[t:], self.changes[t:], self.rewards[t:], self._firings[t:])
        for changed in reversed(branch.changes):
            self.flat[changed] = ~self.flat[changed]  # distinct entries, each flipped once
        del self.path[t:], self.changes[t:], self.rewards[t:], self._firings[t + 1 :]
        return branch

    def _adopt(self, branch: _Branch, ids: list[int]) -> int:
        """Redo the steps of ``branch`` (undone from the state the path is now in) while they
        play the next of the actions ``ids`` the path is to play; how many."""
        t = len(self.path)
        at = t - branch.start  # the branch's step that follows the state both are in
        n = 0
        while at + n < len(branch.path) and t + n < len(ids) and branch.path[at + n] == ids[t + n]:
            n += 1
        if not n:
            return 0
        for changed in branch.changes[at : at + n]:
            self.flat[changed] = ~self.flat[changed]
        self.path += branch.path[at : at + n]
        self.changes += branch.changes[at : at + n]
        self.rewards += branch.rewards[at : at + n]
        # the firings of states t..t+n, as far as the branch has them (it has those of every
        # state it stepped from)
        self._firings = self._firings[:t] + branch.firings[at : at + n + 1]
        return n

    def play(
        self, actions: Sequence[int | str], until_reward: bool | np.ndarray = False
    ) -> list[np.ndarray]:
        """The rewards per step of ``actions`` from the first state, as :func:`rollout` gives
        them (``until_reward`` likewise); the path is then ``actions``, or the part played.

        Where the path is rewound and the new actions flip the same entries as the undone
        steps did, step for step, the state is the one the undone steps reached; from there,
        while the actions agree again, the undone steps are redone rather than stepped (a
        paddle pushed against the wall does what an idle one does: the moves k and k + 4
        times, then idling, share their whole tail)."""
        stops = _stopping_rewards(self.network, until_reward, False)
        ids = [self.network.action_id(a) for a in actions]
        shared = 0
        while shared < min(len(ids), len(self.path)) and self.path[shared] == ids[shared]:
            shared += 1
        if stops is not None:
            for t in range(shared):
                if _any_at(self.rewards[t], stops):
                    return self.rewards[: t + 1]
        if shared == len(ids):
            return self.rewards[:shared]
        branch: _Branch | None = self.rewind(shared)
        t = shared
        while t < len(ids):
            adopted = self._adopt(branch, ids) if branch is not None else 0
            for reward in self.rewards[t : t + adopted]:
                t += 1
                if stops is not None and _any_at(reward, stops):
                    return self.rewards[:t]
            if adopted:
                branch = None  # followed as far as it agrees
                continue
            reward = self.step(ids[t])
            if branch is not None:
                at = t - branch.start
                if at >= len(branch.changes) or not np.array_equal(
                    self.changes[t], branch.changes[at]
                ):
                    branch = None  # the states part
            t += 1
            if stops is not None and _any_at(reward, stops):
                break
        return list(self.rewards)


class KeptRollouts:
    """Plays of "these actions, then idling" from one :class:`Imagination`, each sequence kept
    as played to ``reach`` steps or to its first ``stops`` reward (a penalty, say): a shorter
    question, or one that stops at more rewards, is read from that instead of played again.
    The aim asks of each candidate its first event over the horizon and over the aim, and its
    rewards up to its first penalty; the imagination shares only a play's common beginning
    with the play before, so each question cost a rollout (a sixth of the aim's steps)."""

    def __init__(self, imagination: Imagination, idle: int, reach: int, stops: np.ndarray):
        self.imagination, self.idle, self.reach = imagination, idle, reach
        self.stops = np.asarray(stops, dtype=bool)
        self._kept: dict[tuple[int, ...], list[np.ndarray]] = {}

    def play(
        self, actions: Sequence[int], limit: int, until: bool | np.ndarray, keep: bool = False
    ) -> list[np.ndarray]:
        """``imagination.play(actions + idling up to limit steps, until)``; with ``keep``, the
        sequence is played to ``reach`` first (once) and kept."""
        actions = list(actions)
        key = tuple(actions)
        while key and key[-1] == self.idle:
            key = key[:-1]
        if keep and key not in self._kept:
            idling = [self.idle] * (self.reach - len(key))
            self._kept[key] = self.imagination.play([*key, *idling], self.stops)
        length = max(limit, len(actions))  # the steps asked for: the actions, then idling
        if until is True or until is False:
            stops = np.full(self.stops.size, until)
        else:
            stops = np.asarray(until, dtype=bool)
        full = self._kept.get(key)
        if full is None or length > max(self.reach, len(key)) or (self.stops & ~stops).any():
            idling = [self.idle] * (limit - len(actions))
            return self.imagination.play(actions + idling, until)
        for t, reward in enumerate(full[:length], 1):
            if reward[stops].any():
                return full[:t]
        return full[:length]


@dataclass
class _Branch:
    """Steps undone by :meth:`Imagination.rewind`, from the state after ``start`` steps:
    their actions, flipped entries, rewards, and the firings of the states they stepped from
    (the first is that of the state at ``start``, which the path keeps)."""

    start: int
    path: list[int]
    changes: list[np.ndarray]
    rewards: list[np.ndarray]
    firings: list[Firings]


def rollout(
    network: Network,
    state: np.ndarray,
    actions: Sequence[int | str],
    firings: Firings | None = None,
    *,
    until_reward: bool | np.ndarray = False,
    vanishing: Sequence[int] = (),
) -> tuple[Trajectory, list[np.ndarray]]:
    """States (``state`` first) and rewards per step of ``actions`` from ``state``; the same
    values as calling ``network.predict`` step by step. ``firings`` of ``state`` (left as they
    are) save evaluating every grounding of the first state. With ``until_reward`` the
    rollout ends after the first step with any reward, or, given a mask over the network's
    rewards (e.g. its penalties), with any of those.

    With ``vanishing`` (attribute ids), each step's rewards carry one more entry, true at the
    step where the last true entry of those attributes turns false with no reward: the network
    lost track of the object (see :func:`vanishing_attributes`); ``until_reward`` stops there
    too."""
    run = Imagination(network, state, firings)
    states, rewards = Trajectory(state), []
    watched = np.zeros(len(network.attributes), dtype=bool)
    watched[list(vanishing)] = True
    present = int(state[watched].sum())
    stops = _stopping_rewards(network, until_reward, bool(vanishing))
    for action in actions:
        reward = run.step(action)
        changed = run.changes[-1]
        if vanishing:
            mine = changed[watched[changed // run.cells]]
            was_present, present = present, present + 2 * int(run.flat[mine].sum()) - mine.size
            reward = np.append(reward, was_present > 0 and present == 0 and not reward.any())
        states.append_change(changed, run.flat[changed])
        rewards.append(reward)
        if stops is not None and _any_at(reward, stops):
            break
    return states, rewards


def _stopping_rewards(
    network: Network, until_reward: bool | np.ndarray, vanishing: bool
) -> list[int] | None:
    """The indices of a step's reward entries that end a rollout (None: none does); a
    vanishing ends it whenever any reward would."""
    if until_reward is False:
        return None
    n = len(network.rewards)
    mask = np.ones(n, dtype=bool) if until_reward is True else np.asarray(until_reward, bool)
    if mask.shape != (n,):
        raise ValueError(f"until_reward: a mask over the {n} rewards, not of shape {mask.shape}")
    return np.flatnonzero(np.append(mask, True) if vanishing else mask).tolist()


def _any_at(reward: np.ndarray, indices: list[int]) -> bool:
    """``reward[indices].any()`` for a step's few reward entries, without numpy's per-call
    cost (1.7 us against 0.3): rollouts ask it at every step, ~300,000 times in 1,000 frames
    of Juggling."""
    values = reward.tolist()
    return any(values[i] for i in indices)
