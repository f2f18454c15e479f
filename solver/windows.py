"""The training rows' windows, stored compactly: every row's narrow window, and the rest of the
window only for the rows that see it (those centred on an object part, see
:class:`~schemalang.solver.rows.RowStore`); the others read UNSEEN_TYPE there.

On Mini about one row in eight sees the wide window, so this holds 57% of a full matrix (a
100k-frame dataset has millions of rows of 239 cells).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

UNSEEN_TYPE = 1  # no attribute: the wide window's cells, for a target that gets the narrow one


class WindowMatrix:
    """Cell types (uint16) of ``n_rows`` windows of ``size`` cells, read by row and cell."""

    def __init__(self, narrow: np.ndarray, wide: np.ndarray, wide_row: np.ndarray, size: int):
        self.narrow = np.ascontiguousarray(narrow, dtype=np.uint16)  # (rows, narrow size)
        self.wide = np.ascontiguousarray(wide, dtype=np.uint16)  # (wide rows, the other cells)
        self.wide_row = np.asarray(wide_row, dtype=np.int64)  # per row: its wide row, or -1
        self.size = size
        self.narrow_size = self.narrow.shape[1]
        if self.wide.shape[1] != size - self.narrow_size or len(self.wide_row) != len(narrow):
            raise ValueError("inconsistent window parts")

    @classmethod
    def from_full(cls, windows: np.ndarray, narrow_size: int) -> WindowMatrix:
        """Split full windows (rows, size); a row sees the wide part unless it is all UNSEEN."""
        windows = np.asarray(windows, dtype=np.uint16)
        sees = (windows[:, narrow_size:] != UNSEEN_TYPE).any(axis=1)
        wide_row = np.full(len(windows), -1, dtype=np.int64)
        wide_row[sees] = np.arange(int(sees.sum()))
        return cls(
            windows[:, :narrow_size], windows[sees, narrow_size:], wide_row, windows.shape[1]
        )

    @property
    def n_rows(self) -> int:
        return len(self.narrow)

    @property
    def nbytes(self) -> int:
        return self.narrow.nbytes + self.wide.nbytes + self.wide_row.nbytes

    def cells(self, rows: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """uint16 (len(rows), len(cells)): the type at each (row, window cell)."""
        rows = np.asarray(rows, dtype=np.int64)
        cells = np.asarray(cells, dtype=np.int64)
        near = cells < self.narrow_size
        if near.all():
            return self.narrow.ravel().take(rows[:, None] * self.narrow_size + cells)
        out = np.empty((len(rows), len(cells)), dtype=np.uint16)
        out[:, near] = self.narrow.ravel().take(rows[:, None] * self.narrow_size + cells[near])
        out[:, ~near] = self._far(rows, cells[~near] - self.narrow_size)
        return out

    def _far(self, rows: np.ndarray, far: np.ndarray) -> np.ndarray:
        which = self.wide_row[rows]
        sees = which >= 0
        out = np.full((len(rows), len(far)), UNSEEN_TYPE, dtype=np.uint16)
        if sees.any():
            width = self.size - self.narrow_size
            out[sees] = self.wide.ravel().take(which[sees, None] * width + far)
        return out

    def column(self, cell: int) -> np.ndarray:
        """uint16 (rows,): the type at one window cell of every row (contiguous)."""
        if cell < self.narrow_size:
            return np.ascontiguousarray(self.narrow[:, cell])
        out = np.full(self.n_rows, UNSEEN_TYPE, dtype=np.uint16)
        out[self._seeing] = self.wide[self.wide_row[self._seeing], cell - self.narrow_size]
        return out

    @cached_property
    def _seeing(self) -> np.ndarray:
        """The rows that see the wide part."""
        return np.flatnonzero(self.wide_row >= 0)

    def row(self, row: int) -> np.ndarray:
        """uint16 (size,): one row's whole window."""
        return self.cells(np.array([row]), np.arange(self.size))[0]

    def full(self) -> np.ndarray:
        """uint16 (rows, size): every window whole (for small datasets: tests, inspection)."""
        return self.cells(np.arange(self.n_rows), np.arange(self.size))


class RowBuffer:
    """A growing (rows, width) matrix filled in large fixed chunks, so that turning it into one
    array frees each chunk as soon as it is copied: the peak is one copy, not two."""

    # Above glibc's largest mmap threshold (32 MB), so that a freed chunk goes back to the
    # system rather than to the heap (measured: with 8 MB chunks a 100k-frame merge ended 0.7 GB
    # higher); pages of a chunk are only backed once written.
    CHUNK_BYTES = 64 << 20

    def __init__(self, width: int, dtype=np.uint16):
        self.width, self.dtype = width, np.dtype(dtype)
        self.CHUNK_ROWS = max(1, self.CHUNK_BYTES // max(1, width * self.dtype.itemsize))
        self._done: np.ndarray | None = None  # rows already consolidated
        self._chunks: list[np.ndarray] = []
        self._fill = 0  # rows used in the last chunk
        self.n = 0

    def append(self, block: np.ndarray) -> None:
        block = np.asarray(block, dtype=self.dtype).reshape(-1, self.width)
        while len(block):
            if not self._chunks or self._fill == self.CHUNK_ROWS:
                self._chunks.append(np.empty((self.CHUNK_ROWS, self.width), dtype=self.dtype))
                self._fill = 0
            take = min(len(block), self.CHUNK_ROWS - self._fill)
            self._chunks[-1][self._fill : self._fill + take] = block[:take]
            self._fill += take
            self.n += take
            block = block[take:]

    def __getstate__(self) -> dict:
        # the rows only: a chunk's unwritten tail would be pickled too
        return {"width": self.width, "dtype": self.dtype.str, "rows": self.array()}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["width"], np.dtype(state["dtype"]))
        self._done, self.n = state["rows"], len(state["rows"])

    def array(self) -> np.ndarray:
        """All rows so far as one C-contiguous array (kept: later rows append after it)."""
        if not self._chunks:
            return self._done if self._done is not None else np.zeros((0, self.width), self.dtype)
        out = np.empty((self.n, self.width), dtype=self.dtype)
        at = 0
        if self._done is not None:
            out[: len(self._done)] = self._done
            at = len(self._done)
            self._done = None
        self._chunks.reverse()
        while self._chunks:
            chunk = self._chunks.pop()
            used = self._fill if not self._chunks else self.CHUNK_ROWS
            out[at : at + used] = chunk[:used]
            at += used
            del chunk  # freed before the next one is copied
        self._done, self._fill = out, 0
        return out
