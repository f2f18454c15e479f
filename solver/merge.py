"""Merging datasets collected apart (in parallel) into one.

Each part numbers its cell types and rows in the order it met them; the merged dataset keeps
the first part's numbering and appends what each later part adds, in the part's order, so the
result depends only on the parts and their order. A row of a later part that the merged rows
already hold (same window and action) becomes that row: its outcomes add to that row's counts.
The result holds what one store fed the parts' streams in turn would hold, with the same cell
type ids; only the order of the rows one frame added can differ (a store orders them by their
type ids, which the part numbered its own way).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from schemalang.solver.digest_table import GROWTH, MAX_LOAD, DigestTable
from schemalang.solver.rows import (
    OUTSIDE_TYPE,
    TYPE_SPACE,
    Dataset,
    count_keys,
    row_digests,
)
from schemalang.solver.windows import UNSEEN_TYPE, RowBuffer, WindowMatrix


class _TypeTable:
    """Cell types by attribute combination, numbered as the first part numbered them."""

    def __init__(self, type_attrs: np.ndarray):
        self.rows = [row for row in np.asarray(type_attrs, dtype=bool)]
        # type 0 (beyond the screen) can share its attributes with a real cell type: never merged
        self.ids = {np.packbits(r).tobytes(): i for i, r in enumerate(self.rows) if i > 0}

    def remap(self, type_attrs: np.ndarray) -> np.ndarray:
        """Global ids of another part's types (appending the new ones)."""
        out = np.empty(len(type_attrs), dtype=np.uint16)
        for i, row in enumerate(np.asarray(type_attrs, dtype=bool)):
            if i in (OUTSIDE_TYPE, UNSEEN_TYPE):
                out[i] = i
                continue
            key = np.packbits(row).tobytes()
            if key not in self.ids:
                self.ids[key] = len(self.rows)
                self.rows.append(row)
            out[i] = self.ids[key]
        return out

    def matrix(self) -> np.ndarray:
        return np.stack(self.rows)


BLOCK_ROWS = 1 << 16  # rows renumbered and copied at a time


def _append_rows(buffer: RowBuffer, source: np.ndarray, rows: np.ndarray, remap: np.ndarray):
    """``remap[source[rows]]`` appended to ``buffer``, a block at a time: whole, the copy and
    its renumbering are two temporaries the size of a part's windows (700 MB each at 100k
    frames)."""
    for start in range(0, len(rows), BLOCK_ROWS):
        buffer.append(remap[source[rows[start : start + BLOCK_ROWS]]])


def merge_datasets(parts: Iterable[Dataset], n_parts: int | None = None) -> Dataset:
    """One dataset holding every part's rows, outcomes and steps (parts in order). Parts are
    read one at a time, as they come (they may still be being collected), and their windows
    copied into chunked buffers: at the peak the merged rows and one part are in memory, not
    every part and a copy of them. The digest index is sized once for ``n_parts`` times the
    first part's rows, if the parts are counted (growing, it briefly holds two copies)."""
    parts = iter(parts)
    first = next(parts)
    size, window, wide_attributes = first.windows.size, first.window, first.wide_attributes
    types = _TypeTable(first.type_attrs)
    narrow = RowBuffer(first.windows.narrow_size)
    wide = RowBuffer(size - first.windows.narrow_size)
    wide_row, actions = RowBuffer(1, np.int64), RowBuffer(1, np.int64)
    bags = list(first.bags)
    quiet = [np.flatnonzero(first.quiet_rows)]
    # the merged rows' digests: a part's rows are looked up in one compiled pass (sorted
    # digests, re-sorted as each part added rows, took 7 of a 100k-frame merge's 12 s)
    index = DigestTable(first.windows.n_rows * (n_parts or GROWTH) / MAX_LOAD)
    index.add(row_digests(first.windows, first.actions), np.arange(first.windows.n_rows))
    narrow.append(first.windows.narrow)
    wide.append(first.windows.wide)
    wide_row.append(first.windows.wide_row)
    actions.append(first.actions)
    keys = [first.outcome_row * TYPE_SPACE + first.outcome_type]
    counts = [first.outcome_count]
    step_rewards = [first.step_rewards]
    tallies = np.array([first.transitions, first.occurrences, first.excluded_steps])
    masked = first.masked_cells
    del first
    for part in parts:
        remap = types.remap(part.type_attrs)
        local = part.windows
        part_digests = row_digests(local, part.actions, remap)
        ids = index.find(part_digests)
        new = np.flatnonzero(ids < 0)
        ids[new] = np.arange(narrow.n, narrow.n + len(new))
        # before the part's rows are appended: a growing table briefly holds two copies
        index.add(part_digests[new], ids[new])
        sees = local.wide_row[new] >= 0
        new_wide_row = np.full(len(new), -1, dtype=np.int64)
        new_wide_row[sees] = np.arange(wide.n, wide.n + int(sees.sum()))
        _append_rows(narrow, local.narrow, new, remap)
        _append_rows(wide, local.wide, local.wide_row[new][sees], remap)
        wide_row.append(new_wide_row)
        actions.append(part.actions[new])
        keys.append(ids[part.outcome_row] * TYPE_SPACE + remap[part.outcome_type])
        counts.append(part.outcome_count)
        bags += [np.sort(ids[b]).astype(np.int32) for b in part.bags]
        quiet.append(ids[part.quiet_rows])
        step_rewards.append(part.step_rewards)
        tallies += [part.transitions, part.occurrences, part.excluded_steps]
        masked += part.masked_cells
        del part, local  # before the next part is read
    del index
    merged_keys, merged_counts = count_keys(np.concatenate(keys), np.concatenate(counts))
    rows_of, types_of = np.divmod(merged_keys, TYPE_SPACE)
    quiet_rows = np.zeros(narrow.n, dtype=bool)
    quiet_rows[np.concatenate(quiet)] = True
    return Dataset(
        windows=WindowMatrix(narrow.array(), wide.array(), wide_row.array()[:, 0], size),
        actions=actions.array()[:, 0],
        outcome_row=rows_of,
        outcome_type=types_of,
        outcome_count=merged_counts,
        type_attrs=types.matrix(),
        window=window,
        bags=bags,
        step_rewards=np.concatenate(step_rewards),
        quiet_rows=quiet_rows,
        transitions=int(tallies[0]),
        occurrences=int(tallies[1]),
        excluded_steps=int(tallies[2]),
        masked_cells=masked,
        wide_attributes=wide_attributes,
    )
