"""The network's rollout of a known action sequence, incrementally: after the first step only
the groundings with a literal on a changed entry are looked at again (``predict`` looks at every
grounding every step; a frame changes in a few dozen entries)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from schemalang.solver.unroll import Firings, unique

from schemalang.network import ACTIVATE, DEACTIVATE, REWARD, Network


def rollout(
    network: Network, state: np.ndarray, actions: Sequence[int | str]
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """States (``state`` first) and rewards per step of ``actions`` from ``state``; the same
    values as calling ``network.predict`` step by step."""
    network._check_state(state)
    shape = state.shape
    n_cells = shape[1] * shape[2]
    # the extended flat state of Firings: two constant slots after the entries
    flat = np.concatenate((state.reshape(-1), [True, False]))
    firings = Firings(network, state)
    kind, head = network.head_kind, network.head_index
    states, rewards = [state], []
    for action in actions:
        a = network.action_id(action)
        schema, cell = np.divmod(firings.keys, n_cells)
        allowed = network.action[schema]
        live = (allowed == -1) | (allowed == a)
        schema, cell = schema[live], cell[live]
        entry = head[schema] * n_cells + cell
        k = kind[schema]
        off, on = entry[k == DEACTIVATE], entry[k == ACTIVATE]
        touched = unique(np.concatenate((off, on)))
        before = flat[touched]
        flat[off] = False
        flat[on] = True  # after the deactivations: an activation wins, as in predict
        changed = touched[flat[touched] != before]
        reward = np.zeros(len(network.rewards), dtype=bool)
        reward[head[schema[k == REWARD]]] = True
        states.append(flat[:-2].reshape(shape).copy())
        rewards.append(reward)
        firings.update(changed, flat)
    return states, rewards
