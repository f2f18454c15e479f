"""The network's rollout of a known action sequence, incrementally: after the first step only
the groundings with a literal on a changed entry are looked at again (``predict`` looks at every
grounding every step; a frame changes in a few dozen entries)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
from schemalang.solver.step_kernel import rollout_step
from schemalang.solver.unroll import Firings, StepScratch, derived_arrays, extended_flat

from schemalang.network import Network


class FiringsTracker:
    """The firings of the last state asked about, carried to the next one by the entries that
    differ (consecutive frames differ in a few hundred of a million entries): what a planning
    agent hands to every rollout and unrolling instead of evaluating every grounding afresh."""

    def __init__(self, network: Network):
        self.network = network
        self._flat: np.ndarray | None = None
        self._firings: Firings | None = None

    def at(self, state: np.ndarray) -> Firings:
        """A copy of the firings of ``state``, the caller's to update."""
        flat = extended_flat(state)
        if self._firings is None or self._flat is None or self._flat.shape != flat.shape:
            self._firings = Firings(self.network, state)
        else:
            self._firings.update(np.flatnonzero(flat != self._flat), flat)
        self._flat = flat
        return self._firings.copy()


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
        if index < 0:
            index += len(self)
        if not 0 <= index < len(self):
            raise IndexError("trajectory index out of range")
        if index == 0:
            return self._first.copy()
        if self._cursor is None or index < self._cursor_at:
            self._cursor, self._cursor_at = self._first.reshape(-1).copy(), 0
        for entries, values in self._changes[self._cursor_at : index]:
            self._cursor[entries] = values
        self._cursor_at = index
        return self._cursor.reshape(self._first.shape).copy()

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
    values as calling ``network.predict`` step by step. ``firings`` of ``state`` (which this
    updates) save evaluating every grounding of the first state. With ``until_reward`` the
    rollout ends after the first step with any reward, or, given a mask over the network's
    rewards (e.g. its penalties), with any of those.

    With ``vanishing`` (attribute ids), each step's rewards carry one more entry, true at the
    step where the last true entry of those attributes turns false with no reward: the network
    lost track of the object (see :func:`vanishing_attributes`); ``until_reward`` stops there
    too."""
    network._check_state(state)
    shape = state.shape
    n_cells = shape[1] * shape[2]
    flat = extended_flat(state)
    firings = firings if firings is not None else Firings(network, state)
    states, rewards = Trajectory(state), []
    mismatched = network.derived_mismatches(flat, n_cells)
    watched = np.zeros(len(network.attributes), dtype=bool)
    watched[list(vanishing)] = True
    present = int(state[watched].sum())
    _, flags, _, cell_mark, _ = StepScratch.for_thread(flat.size - 2, n_cells).arrays
    derived = derived_arrays(network)
    stops = _stopping_rewards(network, until_reward, bool(vanishing))
    for action in actions:
        changed, reward = rollout_step(
            firings.keys, network.action_id(action), network.action, network.head_kind,
            network.head_index, len(network.rewards), flat, *derived, mismatched, flags,
            cell_mark, n_cells,
        )  # fmt: skip
        mismatched = mismatched[:0]  # the first step set every cell right
        if vanishing:
            mine = changed[watched[changed // n_cells]]
            was_present, present = present, present + 2 * int(flat[mine].sum()) - mine.size
            reward = np.append(reward, was_present > 0 and present == 0 and not reward.any())
        states.append_change(changed, flat[changed])
        rewards.append(reward)
        if stops is not None and reward[stops].any():
            break
        firings.update(changed, flat)
    return states, rewards


def _stopping_rewards(
    network: Network, until_reward: bool | np.ndarray, vanishing: bool
) -> np.ndarray | None:
    """The mask of a step's reward entries that end a rollout (None: none does); a vanishing
    ends it whenever any reward would."""
    if until_reward is False:
        return None
    n = len(network.rewards)
    mask = np.ones(n, dtype=bool) if until_reward is True else np.asarray(until_reward, bool)
    if mask.shape != (n,):
        raise ValueError(f"until_reward: a mask over the {n} rewards, not of shape {mask.shape}")
    return np.append(mask, True) if vanishing else mask
