"""Binary features of training rows, as the greedy learner sees them.

A feature is either "attribute a at window cell k" (id ``k * A + a``) or "the action is j"
(id ``K * A + j``). Rows are never expanded to full feature vectors: the learner asks for the
values of a few features on a few rows at a time.
"""

from __future__ import annotations

import numpy as np
from schemalang.solver.windows import UNSEEN_TYPE, WindowMatrix

from schemalang.kernels import BLOCK_BITS, count_cell_types, group_rows, window_values

# Bytes of per-cell rare-row indexes kept (each learning worker builds its own): at least
# RARE_ROWS_BUDGET, and at least RARE_ROWS_SHARE of the windows' own bytes. Every cell's index
# together is about the windows' size at most (two bytes a row, rare types only), and one
# rebuilt is a pass over a column of every row: the 100k-frame stochastic dataset's 239 cells
# take 315 MB; at 200k frames of RandomNegative (8.4M rows) 206 cells took 1.24 GB, and within
# 320 MB the rebuilds were two thirds of learning a colour (840 in one target, 90 ms each).
RARE_ROWS_BUDGET = 320 << 20
RARE_ROWS_SHARE = 1.0


class WindowFeatures:
    """Features of rows stored as windows of cell types (see :mod:`schemalang.solver.rows`)."""

    def __init__(
        self,
        windows: WindowMatrix,
        actions: np.ndarray,
        type_attrs: np.ndarray,
        n_actions: int,
    ):
        # row-major: the learner reads hundreds of features (a seed's) of a few thousand rows at
        # a time, and a row's window cells are then next to each other in memory (measured: 3-5x
        # faster than column-major; ``rows_with``, one cell of many rows, has its own index)
        self.windows = windows
        self.actions = actions
        self.type_attrs = type_attrs
        self.n_rows, self.window_size = windows.n_rows, windows.size
        self.n_attributes = type_attrs.shape[1]
        self.n_actions = n_actions
        self.n_cell_features = self.window_size * self.n_attributes
        self.n_features = self.n_cell_features + n_actions
        self._totals: np.ndarray | None = None
        # per window cell, built on first use, kept within the budget
        self._rare: dict[int, _RareRows] = {}
        self._rare_bytes = 0
        self._rare_budget = max(RARE_ROWS_BUDGET, int(RARE_ROWS_SHARE * windows.nbytes))
        self._uses = np.zeros(self.window_size, dtype=np.int64)  # lookups per window cell
        self._types_with = [np.flatnonzero(type_attrs[:, a]) for a in range(self.n_attributes)]
        self._attrs_by_type = np.ascontiguousarray(type_attrs.T)  # a feature's row per type

    def split(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(window cell, attribute) of cell features."""
        return np.divmod(features, self.n_attributes)

    def is_action(self, features: np.ndarray) -> np.ndarray:
        return features >= self.n_cell_features

    def active(self, row: int) -> np.ndarray:
        """Sorted ids of the features that hold in one row."""
        k, a = np.nonzero(self.type_attrs[self.windows.row(row)])
        cell = k * self.n_attributes + a
        return np.append(cell, self.n_cell_features + self.actions[row]).astype(np.int64)

    def values(self, rows: np.ndarray, features: np.ndarray) -> np.ndarray:
        """bool (len(rows), len(features))."""
        rows = np.asarray(rows, dtype=np.int64)
        features = np.asarray(features, dtype=np.int64)
        action = self.is_action(features)
        k, a = self.split(np.where(action, 0, features))
        w = self.windows
        out = window_values(
            w.narrow, w.wide, w.wide_row, UNSEEN_TYPE, rows, k, a, self._attrs_by_type
        )
        if action.any():
            out[:, action] = self.actions[rows][:, None] == (
                features[action] - self.n_cell_features
            )
        return out

    def rows_with(self, feature: int, among: np.ndarray | None = None) -> np.ndarray:
        """Rows (optionally among a subset, given as sorted row ids) where ``feature`` holds,
        in ascending order."""
        rows = np.arange(self.n_rows) if among is None else np.asarray(among, dtype=np.int64)
        if feature >= self.n_cell_features:
            return rows[self.actions[rows] == feature - self.n_cell_features]
        k, a = divmod(int(feature), self.n_attributes)
        found = self._rare_rows(k).rows_of(self._types_with[a])
        if found is None:  # a common feature: read the cell of every row
            return rows[self.values(rows, np.array([feature]))[:, 0]]
        if among is None:
            return found
        at = np.minimum(np.searchsorted(rows, found), len(rows) - 1)
        return found[rows[at] == found] if len(rows) else rows

    def _rare_rows(self, k: int) -> _RareRows:
        self._uses[k] += 1
        index = self._rare.get(k)
        if index is not None:
            return index
        index = _RareRows(self.windows.column(k), len(self.type_attrs))
        # past the budget the least used go (ties: the oldest); the new one too if it is the
        # least used. Each seed's anchor search reads its cells in turn, a cycle that evicting
        # the least recently used thrashes (six brick and colour targets at 100k frames, rows
        # as int32: 920 rebuilds at 384 MB so, 665 by use).
        self._rare[k] = index
        self._rare_bytes += index.nbytes
        while self._rare_bytes > self._rare_budget and len(self._rare) > 1:
            drop = min(self._rare, key=self._uses.__getitem__)
            self._rare_bytes -= self._rare.pop(drop).nbytes
        return index

    def totals(self) -> np.ndarray:
        """How many rows have each feature (for choosing rare anchors)."""
        if self._totals is None:
            cells = (self._type_counts() @ self.type_attrs.astype(np.int64)).ravel()
            acts = np.bincount(self.actions, minlength=self.n_actions)
            self._totals = np.concatenate([cells, acts])
        return self._totals

    def _type_counts(self) -> np.ndarray:
        """int64 (window cells, types): how many rows have each type at each cell."""
        w, n_types = self.windows, len(self.type_attrs)
        hist = np.zeros((w.size, n_types), dtype=np.int64)
        count_cell_types(w.narrow, None, hist[: w.narrow_size])
        seeing = np.flatnonzero(w.wide_row >= 0)
        if seeing.size:
            count_cell_types(w.wide, w.wide_row[seeing], hist[w.narrow_size :])
        # the rows that do not see the wide part read UNSEEN_TYPE there
        hist[w.narrow_size :, UNSEEN_TYPE] += w.n_rows - len(seeing)
        return hist


class _RareRows:
    """For one window cell, the rows of each cell type that few rows have there, by type.

    The learner's anchors are rare features (see :mod:`schemalang.solver.greedy`), and finding
    the negatives that have one is otherwise a read of one cell of every row, strided across the
    row-major matrix; with this it costs about as much as the rows it returns. A row is kept in
    two bytes (its low 16 bits; the rest from its block's count), so that every cell's index
    of a 100k-frame dataset (600 MB as int32) fits the budget and none is rebuilt.
    """

    def __init__(self, column: np.ndarray, n_types: int, share: int = 64):
        counts = np.bincount(column, minlength=n_types)
        self.rare = counts <= len(column) // share
        self.counts = np.where(self.rare, counts, 0)
        self.starts = np.concatenate([[0], np.cumsum(self.counts)])
        self.low = np.empty(self.starts[-1], dtype=np.uint16)
        self.block_counts = np.zeros((n_types, (len(column) >> BLOCK_BITS) + 1), dtype=np.int32)
        group_rows(column, self.rare, self.starts, self.low, self.block_counts)
        self._block_starts = np.arange(self.block_counts.shape[1], dtype=np.int64) << BLOCK_BITS
        self.nbytes = sum(
            a.nbytes for a in (self.low, self.block_counts, self.counts, self.starts, self.rare)
        )

    def rows_of(self, types: np.ndarray) -> np.ndarray | None:
        """Ascending rows whose type is one of ``types``; None if one of them is common."""
        if not self.rare[types].all():
            return None
        types = types[self.counts[types] > 0]
        if len(types) == 0:
            return np.zeros(0, dtype=np.int64)
        if len(types) == 1:
            return self._rows(types[0])
        found = np.concatenate([self._rows(t) for t in types])
        found.sort()
        return found

    def _rows(self, t: int) -> np.ndarray:
        """The rows of one rare type, ascending."""
        low = self.low[self.starts[t] : self.starts[t + 1]]
        return np.repeat(self._block_starts, self.block_counts[t]) | low


class DenseFeatures:
    """Features given as an explicit bool matrix (tests, small synthetic problems)."""

    def __init__(self, matrix: np.ndarray):
        self.matrix = np.asarray(matrix, dtype=bool)
        self.n_rows, self.n_features = self.matrix.shape

    def active(self, row: int) -> np.ndarray:
        return np.flatnonzero(self.matrix[row])

    def values(self, rows: np.ndarray, features: np.ndarray) -> np.ndarray:
        return self.matrix[
            np.ix_(np.asarray(rows, dtype=np.int64), np.asarray(features, dtype=np.int64))
        ]

    def rows_with(self, feature: int, among: np.ndarray | None = None) -> np.ndarray:
        rows = np.arange(self.n_rows) if among is None else np.asarray(among, dtype=np.int64)
        return rows[self.matrix[rows, feature]]

    def totals(self) -> np.ndarray:
        return self.matrix.sum(axis=0)
