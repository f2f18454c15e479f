"""A growing hash table from 128-bit row digests to row ids, kept in numpy arrays.

A Python dict of 16-byte keys cost most of a collected frame (the digests turned into bytes
objects one by one, then looked up one by one) and ~120 bytes a row; here a frame's digests are
looked up in one compiled pass, at 20 bytes a slot.
"""

from __future__ import annotations

import numpy as np

from schemalang.kernels import table_find, table_insert

# linear probing at three quarters full: 2.5 slots read per digest found, 8.5 per digest absent
MAX_LOAD = 0.75
# a full table grows to this times the room it needs: the merge adds a few million rows in a
# few parts, where doubling would leave it a quarter full (tens of MB more at the peak)
GROWTH = 1.25


class DigestTable:
    """Digests (uint64 pairs, as :func:`schemalang.solver.rows.row_digests` gives them) to ids."""

    def __init__(self, capacity: int = 1 << 12):
        self._allocate(max(16, int(capacity)))
        self.n = 0

    def _allocate(self, capacity: int) -> None:
        self._high = np.zeros(capacity, dtype=np.uint64)
        self._low = np.zeros(capacity, dtype=np.uint64)
        self._ids = np.full(capacity, -1, dtype=np.int32)  # row ids stay below 2**31

    def __len__(self) -> int:
        return self.n

    def find(self, digests: np.ndarray) -> np.ndarray:
        """int64 per digest: its id, -1 where the table has none."""
        return table_find(self._high, self._low, self._ids, _pairs(digests))

    def add(self, digests: np.ndarray, ids: np.ndarray) -> None:
        """Store new digests (none already in the table, none twice) with their ids."""
        digests, ids = _pairs(digests), np.asarray(ids, dtype=np.int64)
        if len(ids) and (ids.min() < 0 or ids.max() > np.iinfo(np.int32).max):
            raise ValueError("a digest table holds ids from 0 to 2**31 - 1")
        if (self.n + len(digests)) > MAX_LOAD * len(self._ids):
            self._grow(self.n + len(digests))
        table_insert(self._high, self._low, self._ids, digests, ids.astype(np.int32))
        self.n += len(digests)

    def _grow(self, needed: int) -> None:
        capacity = int(needed * GROWTH / MAX_LOAD)
        full = np.flatnonzero(self._ids >= 0)
        digests = np.stack([self._high[full], self._low[full]], axis=1)
        ids = self._ids[full]
        self._allocate(capacity)
        table_insert(self._high, self._low, self._ids, digests, ids)


def _pairs(digests: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(digests, dtype=np.uint64).reshape(-1, 2)
