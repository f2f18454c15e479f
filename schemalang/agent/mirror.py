"""Mirror images of entity states: more training data from the game's own symmetries.

Breakout's physics does not tell left from right: a game mirrored about the screen's vertical
axis, its actions swapped (left for right), plays as the mirror image of the original, step by
step (``tests/test_mirror.py`` plays both on the engine). So every transition seen is two, and a
paddle bounce seen on one side of the paddle at one velocity teaches its mirror too. A bounce is
learned per incoming velocity and paddle column (the ball lands at a different cell for each),
and at 100k frames of Mini a quarter of them are still seen too rarely to be learned: those
holes are where the imagined ball vanishes at a catch.

Nor, away from the paddle and the floor, does it tell up from down: walls and bricks turn a
ball by the same rules whichever way it comes (``vertical``). Mini has walls only above and
beside the ball, so a model learned from it alone has never seen a ball fall onto a wall: the
top of MiddleWall's grey wall, where its imagined ball vanished. The upside-down image of a
step near Mini's top wall is such a fall (:func:`schemalang.agent.collect.near_top_wall`).

Mirroring a state reverses its columns (its rows, ``vertical``) and renames what has a side: a
part ``family[u, v]`` of a ``w``-wide object becomes ``family[w - 1 - u, v]`` and
``moving[dx, dy]`` becomes ``moving[-dx, dy]`` (``family[u, h - 1 - v]`` and
``moving[dx, -dy]``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from schemalang.kernels import mirrored_state

_INDEXED = re.compile(r"(\w+)\[(-?\d+),\s*(-?\d+)\]")
MOTION = "moving"  # the family whose indices are a velocity, not a part's column and row
SWAPPED_ACTIONS = {"left": "right", "right": "left"}


class Mirror:
    """Mirrors states and actions over one vocabulary (attribute names in state order): left
    for right, or with ``vertical`` top for bottom (the actions unchanged)."""

    def __init__(self, vocabulary: Sequence[str], actions: Sequence[str], vertical: bool = False):
        self.vertical = vertical
        self.axis = 0 if vertical else 1  # the flipped axis of a (row, col) grid
        # the index of ``family[u, v]`` along it: u is a column, v a row
        self._flipped_index = 1 - self.axis
        names = list(vocabulary)
        index = {name: i for i, name in enumerate(names)}
        extents: dict[str, int] = {}  # per object family, its parts along the flipped axis
        for name in names:
            found = _INDEXED.fullmatch(name)
            if found and found.group(1) != MOTION:
                family, along = found.group(1), int(found.group(2 + self._flipped_index))
                extents[family] = max(extents.get(family, 0), along + 1)
        self.attributes = np.array([index[self._mirrored_name(n, extents)] for n in names])
        # what each attribute becomes: attribute a of the image is attribute attributes[a]
        self._renamed = np.argsort(self.attributes)
        swapped = {} if vertical else SWAPPED_ACTIONS
        self.actions = [actions.index(swapped.get(a, a)) for a in actions]

    def _mirrored_name(self, name: str, extents: dict[str, int]) -> str:
        found = _INDEXED.fullmatch(name)
        if not found:
            return name
        family, indices = found.group(1), [int(found.group(2)), int(found.group(3))]
        k = self._flipped_index
        if family == MOTION:
            indices[k] = -indices[k]
        else:
            indices[k] = extents[family] - 1 - indices[k]
        return f"{family}[{indices[0]},{indices[1]}]"

    def state(self, state: np.ndarray) -> np.ndarray:
        """``state[attribute, row, col]`` mirrored (a new array)."""
        flat = np.ascontiguousarray(state, dtype=bool).reshape(-1)
        shape = np.array(state.shape, dtype=np.int64)
        return mirrored_state(flat, shape, self._renamed, self.vertical).reshape(state.shape)

    def action(self, action: int) -> int:
        return self.actions[action]

    def cells(self, cells: np.ndarray, height: int, width: int) -> np.ndarray:
        """Flat cell indices (``row * width + col``) of a ``height`` x ``width`` grid
        mirrored, sorted."""
        rows, cols = np.divmod(np.asarray(cells), width)
        if self.vertical:
            rows = height - 1 - rows
        else:
            cols = width - 1 - cols
        return np.sort(rows * width + cols)
