"""Left-right mirror images of entity states: more training data from the game's own symmetry.

Breakout's physics does not tell left from right: a game mirrored about the screen's vertical
axis, its actions swapped (left for right), plays as the mirror image of the original, step by
step (``tests/test_learn.py`` plays both on the engine). So every transition seen is two, and a
paddle bounce seen on one side of the paddle at one velocity teaches its mirror too. A bounce is
learned per incoming velocity and paddle column (the ball lands at a different cell for each),
and at 100k frames of Mini a quarter of them are still seen too rarely to be learned: those
holes are where the imagined ball vanishes at a catch.

Mirroring a state reverses its columns and renames what has a side: a part ``family[u, v]`` of
a ``w``-wide object becomes ``family[w - 1 - u, v]`` and ``moving[dx, dy]`` becomes
``moving[-dx, dy]``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

_INDEXED = re.compile(r"(\w+)\[(-?\d+),\s*(-?\d+)\]")
MOTION = "moving"  # the family whose first index is a horizontal velocity, not a column
SWAPPED_ACTIONS = {"left": "right", "right": "left"}


class Mirror:
    """Mirrors states and actions over one vocabulary (attribute names in state order)."""

    def __init__(self, vocabulary: Sequence[str], actions: Sequence[str]):
        names = list(vocabulary)
        index = {name: i for i, name in enumerate(names)}
        widths: dict[str, int] = {}
        for name in names:
            found = _INDEXED.fullmatch(name)
            if found and found.group(1) != MOTION:
                family, u = found.group(1), int(found.group(2))
                widths[family] = max(widths.get(family, 0), u + 1)
        self.attributes = np.array([index[self._mirrored_name(n, widths)] for n in names])
        self.actions = [actions.index(SWAPPED_ACTIONS.get(a, a)) for a in actions]

    @staticmethod
    def _mirrored_name(name: str, widths: dict[str, int]) -> str:
        found = _INDEXED.fullmatch(name)
        if not found:
            return name
        family, u, v = found.group(1), int(found.group(2)), int(found.group(3))
        if family == MOTION:
            return f"{MOTION}[{-u},{v}]"
        return f"{family}[{widths[family] - 1 - u},{v}]"

    def state(self, state: np.ndarray) -> np.ndarray:
        """``state[attribute, row, col]`` mirrored (a new array)."""
        return np.ascontiguousarray(state[self.attributes][:, :, ::-1])

    def action(self, action: int) -> int:
        return self.actions[action]

    @staticmethod
    def cells(cells: np.ndarray, width: int) -> np.ndarray:
        """Flat cell indices (``row * width + col``) mirrored, sorted."""
        rows, cols = np.divmod(np.asarray(cells), width)
        return np.sort(rows * width + (width - 1 - cols))
