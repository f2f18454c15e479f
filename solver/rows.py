"""Training rows for schema learning, built from entity states without materialising them all.

A row is what one schema grounding sees: the attributes of the cells in a window around a target
cell at time t, plus the action. Rows are stored compactly and deduplicated as they arrive:

- every distinct combination of attributes a cell can have is a *cell type* (Breakout has a few
  hundred), so a window is a short vector of type ids and a row is (window, action);
- per transition only the cells whose window changed since the previous frame, or whose own
  value changes, make rows (any other cell repeats the row it made a frame earlier, unless the
  action changed); every ``full_every`` frames (and on an episode's first) every cell makes one,
  so that the static windows are seen under every action;
- identical rows are merged; for each row we count the cell types that followed it, so a row seen
  with two outcomes (a stochastic engine, an unpredictable event) is resolved per target later.

Rewards are kept as bags of rows, one per rewarded step (multiple-instance learning: a rewarded
step is explained once any of its rows is); of the unrewarded steps only which rows they made
is kept (every such row is a negative for both rewards): a bag per step was 12% of a 100k-frame
dataset.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from schemalang.solver.digest_table import DigestTable
from schemalang.solver.sorted_values import unique
from schemalang.solver.windows import UNSEEN_TYPE, RowBuffer, WindowMatrix

from schemalang.kernels import cells_near, digest_rows, digest_windows, grid_digests

OUTSIDE_TYPE = 0  # type id of cells beyond the screen edge
TYPE_SPACE = 1 << 16  # cell types are uint16
MERGE_EVERY = 500  # transitions between merges of the outcome counts


@dataclass
class CellTypes:
    """The distinct attribute combinations seen so far; type 0 is 'beyond the screen', type 1
    has no attribute at all (a cell the window does not show)."""

    n_attributes: int
    outside: np.ndarray  # attributes true beyond the screen
    table: list[np.ndarray] = field(default_factory=list)
    # type id by the digest of its attributes (see _digests): a frame's changed cells are
    # looked up in one compiled pass
    _index: DigestTable = field(default_factory=DigestTable, repr=False)

    def __post_init__(self) -> None:
        if not self.table:
            self.table.append(np.asarray(self.outside, dtype=bool).copy())
            self.table.append(np.zeros(self.n_attributes, dtype=bool))
            # type 0 (beyond the screen) can share its attributes with a real type: not indexed
            self._index.add(_digests(self.table[UNSEEN_TYPE][None]), [UNSEEN_TYPE])

    def ids(self, cells: np.ndarray) -> np.ndarray:
        """Type ids of cells given as a bool array (n_cells, n_attributes)."""
        if len(cells) == 0:
            return np.zeros(0, dtype=np.uint16)
        digests = _digests(cells)
        ids = self._index.find(digests)
        missing = np.flatnonzero(ids < 0)
        if len(missing):
            ids[missing] = self._add(cells[missing], digests[missing])
        return ids.astype(np.uint16)

    def _add(self, cells: np.ndarray, digests: np.ndarray) -> np.ndarray:
        """New types for cells of unseen attribute combinations, numbered in the byte order
        of their packed attributes; each cell's id."""
        packed = np.ascontiguousarray(np.packbits(cells, axis=1))
        keys = packed.view(np.dtype((np.void, packed.shape[1]))).ravel()
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        start = len(self.table)
        if start + len(first) > np.iinfo(np.uint16).max:
            raise ValueError("more than 65534 distinct cell types")
        self.table.extend(cells[i].copy() for i in first)
        ids = np.arange(start, start + len(first))
        self._index.add(digests[first], ids)
        return ids[inverse.ravel()]

    def matrix(self) -> np.ndarray:
        """bool (n_types, n_attributes): which attributes each type has."""
        return np.stack(self.table)


@dataclass(frozen=True)
class Window:
    """The cells a schema may look at: a rectangle reaching ``radius`` columns and ``radius_y``
    rows (``radius`` when None) from the target, plus arms along the row (``arm_x``) and the
    column (``arm_y``) reaching further; and, for targets that are part of a larger object, a
    wider rectangle (``wide_x`` columns, ``wide_y`` rows).

    The arms let a local rule see a far wall on its own row (a 23-px paddle is blocked by a wall
    up to 24 px from its rightmost part) without the cost of a 49 x 49 square. The wide rectangle
    lets every part of an 8 x 4 brick see a ball touching any side of it (9 columns, 5 rows):
    a brick vanishes whole, and a part that cannot see the ball can only learn its removal from
    the layout around it, which does not transfer. Only object parts get it (see
    :class:`RowStore`): everything else keeps the narrow window and its cheap rows.
    """

    radius: int = 4
    arm_x: int = 0
    arm_y: int = 0
    radius_y: int | None = None
    wide_x: int = 0
    wide_y: int = 0

    @property
    def rows_reach(self) -> int:
        return self.radius if self.radius_y is None else self.radius_y

    def offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """Row and column offsets of the window cells, in a fixed order: the narrow window's
        (``narrow_size`` of them, (0, 0) among them) first, then the wide rectangle's others."""
        rx, ry = self.radius, self.rows_reach
        cells = _rectangle(rx, ry)
        cells += [(0, d) for d in range(-self.arm_x, self.arm_x + 1) if abs(d) > rx]
        cells += [(d, 0) for d in range(-self.arm_y, self.arm_y + 1) if abs(d) > ry]
        narrow = set(cells)
        cells += [c for c in _rectangle(self.wide_x, self.wide_y) if c not in narrow]
        rows, cols = zip(*cells, strict=True)
        return np.array(rows), np.array(cols)

    @property
    def narrow_size(self) -> int:
        rx, ry = self.radius, self.rows_reach
        arms = max(0, self.arm_x - rx) + max(0, self.arm_y - ry)
        return (2 * rx + 1) * (2 * ry + 1) + 2 * arms

    @property
    def reach(self) -> int:
        """The largest |offset| in the window (the program's declared radius)."""
        return max(self.radius, self.rows_reach, self.arm_x, self.arm_y, self.wide_x, self.wide_y)

    def describe(self) -> str:
        text = f"{2 * self.radius + 1} x {2 * self.rows_reach + 1}, arms {self.arm_x}x{self.arm_y}"
        if self.wide_x or self.wide_y:
            text += f", object parts {2 * self.wide_x + 1} x {2 * self.wide_y + 1}"
        return text


def attribute_mask(mask, n_attributes: int) -> np.ndarray:
    """``mask`` as a bool array per attribute; None selects none."""
    if mask is None:
        return np.zeros(n_attributes, dtype=bool)
    return np.asarray(mask, dtype=bool)


def _rectangle(rx: int, ry: int) -> list[tuple[int, int]]:
    drow, dcol = np.mgrid[-ry : ry + 1, -rx : rx + 1]
    return list(zip(drow.ravel().tolist(), dcol.ravel().tolist(), strict=True))


# Two independent 64-bit linear hashes of a row's uint16 entries (random multipliers from a fixed
# seed). Rows x != y collide in one only if sum((x - y) * m) = 0 mod 2**64, which for entries
# below 2**16 has probability at most 2**-49, so a 128-bit digest collides with probability
# ~2**-98 per pair: about 1e-16 at 5 million rows. (Numbers, not bytes, so a frame's few hundred
# new rows are hashed in one matrix product instead of one call each.)
_DIGEST_WIDTH = 1024  # entries per row at most (a 9 x 9 window and 24-cell arms use 240)
_MULTIPLIERS = np.random.default_rng(20170806).integers(
    0, np.iinfo(np.uint64).max, size=(_DIGEST_WIDTH, 2), dtype=np.uint64, endpoint=True
)


def _digests(keys: np.ndarray) -> np.ndarray:
    """uint64 (len(keys), 2): a 128-bit digest of each row of a uint16 matrix."""
    if keys.shape[1] > _DIGEST_WIDTH:
        raise ValueError(f"rows of more than {_DIGEST_WIDTH} entries")
    return digest_rows(np.ascontiguousarray(keys, dtype=np.uint16), _MULTIPLIERS[: keys.shape[1]])


def row_digests(
    windows: WindowMatrix, actions: np.ndarray, renumber: np.ndarray | None = None
) -> np.ndarray:
    """uint64 (rows, 2): each row's digest, as the store made it (window, then action), with
    the cell types ``renumber``ed first if given."""
    if windows.size + 1 > _DIGEST_WIDTH:
        raise ValueError(f"rows of more than {_DIGEST_WIDTH} entries")
    identity = np.arange(TYPE_SPACE, dtype=np.uint16)
    return digest_windows(
        windows.narrow,
        windows.wide,
        windows.wide_row,
        np.asarray(actions, dtype=np.int64),
        identity if renumber is None else np.asarray(renumber, dtype=np.uint16),
        UNSEEN_TYPE,
        _MULTIPLIERS,
    )


def count_keys(keys: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct keys, ascending, and the sum of ``counts`` of each."""
    distinct, inverse = np.unique(keys, return_inverse=True)
    summed = np.bincount(inverse.ravel(), weights=counts, minlength=len(distinct))
    return distinct, summed.astype(np.int64)


def counted_in(
    keys: np.ndarray, counts: np.ndarray, more: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The distinct ``keys`` (ascending) and their ``counts`` with each entry of ``more``
    counted once more, as ``count_keys`` of all of them would give: only ``more`` is sorted,
    then merged in (re-sorting the millions of keys a stream holds at every merge was a tenth
    of collecting it)."""
    ordered = np.sort(more)
    if not ordered.size:
        return keys, counts
    starts = np.flatnonzero(np.r_[True, ordered[1:] != ordered[:-1]])
    fresh = ordered[starts]
    fresh_counts = np.diff(np.append(starts, ordered.size)).astype(np.int64)
    at = np.searchsorted(keys, fresh)
    known = at < keys.size
    known[known] = keys[at[known]] == fresh[known]
    new = ~known
    merged_keys = np.insert(keys, at[new], fresh[new])
    merged_counts = np.insert(counts, at[new], fresh_counts[new])
    # a known key moved up by the new ones inserted before it, the smaller ones
    moved = np.cumsum(new)[known]
    merged_counts[at[known] + moved] += fresh_counts[known]
    return merged_keys, merged_counts


def window_offsets(window: Window) -> tuple[np.ndarray, np.ndarray]:
    return window.offsets()


class RowStore:
    """Accumulates deduplicated rows from a stream of transitions (arrays only).

    A target cell with any of ``wide_attributes`` (an object part) sees the whole window; any
    other sees only the narrow part, the rest of its row reading :data:`UNSEEN_TYPE`, so that
    its rows deduplicate as well as with the narrow window alone.
    """

    def __init__(
        self,
        n_attributes: int,
        outside: np.ndarray,
        window: Window = Window(),
        full_every: int = 200,
        wide_attributes: np.ndarray | None = None,
    ):
        self.window = window
        self.full_every = full_every
        self.types = CellTypes(n_attributes, np.asarray(outside, dtype=bool))
        self.drow, self.dcol = window.offsets()
        self.window_size = len(self.drow)
        if self.window_size + 1 > _DIGEST_WIDTH:
            raise ValueError(f"windows of more than {_DIGEST_WIDTH - 1} cells")
        self.narrow_size = window.narrow_size
        self.wide_attributes = attribute_mask(wide_attributes, n_attributes)
        self._wide_types = np.zeros(0, dtype=bool)  # per cell type, grown with the table
        self._row_ids = DigestTable()
        self._n_rows = 0
        # the rows' windows as a WindowMatrix holds them: narrow part, wide part, which rows
        self._narrow = RowBuffer(self.narrow_size)
        self._wide = RowBuffer(self.window_size - self.narrow_size)
        self._wide_row = RowBuffer(1, np.int64)
        self._actions = RowBuffer(1, np.int64)
        self._padded: np.ndarray | None = None  # the type grid inside a border of OUTSIDE_TYPE
        self._flat_offsets = np.zeros(0, dtype=np.int64)
        # outcomes as keys row * TYPE_SPACE + next type: recent ones raw, older ones merged
        self._recent: list[np.ndarray] = []
        self._keys = np.zeros(0, dtype=np.int64)
        self._counts = np.zeros(0, dtype=np.int64)
        self.bags: list[np.ndarray] = []  # per rewarded step: the rows it made ...
        self.step_rewards: list[int] = []  # ... and its reward's sign
        self._quiet = np.zeros(1 << 16, dtype=bool)  # per row: made in a step with no reward
        self.transitions = 0
        self.occurrences = 0
        self.excluded_steps = 0
        self.masked_cells = 0
        self._grid: np.ndarray | None = None
        self._frames_since_full = 0

    # ------------------------------------------------------------------ building
    def start_episode(self, state: np.ndarray) -> None:
        """First frame of an episode (or after anything the model cannot predict)."""
        self._grid = self._type_grid(state)
        self._state = state
        self._changed_before = np.zeros(0, dtype=np.int64)
        self._frames_since_full = self.full_every  # the first transition makes every row

    def add(
        self,
        action: int,
        next_state: np.ndarray,
        reward: int,
        predictable: bool = True,
        masked: np.ndarray | None = None,
    ):
        """Record the transition from the current frame to ``next_state``.

        An unpredictable transition (a speed-up's re-indexed velocity) makes no rows: it
        restarts the stream at ``next_state`` and is counted in ``excluded_steps``. ``masked``
        cells (flat indices filled by a random draw) give no outcome rows; the step's reward
        and every other cell count as usual.
        """
        if self._grid is None:
            raise ValueError("call start_episode first")
        if not predictable:
            self.excluded_steps += 1
            self.start_episode(next_state)
            return
        state, grid = self._state, self._grid
        changed_cells = np.flatnonzero((state != next_state).any(axis=0))
        h, w = grid.shape
        next_grid = grid.copy()
        if changed_cells.size:
            rows, cols = np.divmod(changed_cells, w)
            next_grid[rows, cols] = self.types.ids(next_state[:, rows, cols].T)
        full = self._frames_since_full >= self.full_every
        if full:
            cells = np.arange(h * w)
            self._frames_since_full = 0
        else:
            self._frames_since_full += 1
            # windows that changed since the previous frame, and cells whose own value changes
            cells = self._near(self._changed_before, grid, changed_cells)
        row_ids = self._rows(grid, cells, action)
        outcome = row_ids * TYPE_SPACE + next_grid.ravel()[cells].astype(np.int64)
        if masked is not None and masked.size:
            outcome = outcome[~np.isin(cells, masked)]
            self.masked_cells += int(masked.size)
        self._recent.append(outcome)
        if len(self._recent) >= MERGE_EVERY:
            self._merge()
        if reward:
            self.bags.append(unique(row_ids).astype(np.int32))
            self.step_rewards.append(int(np.sign(reward)))
        else:
            if self._n_rows > len(self._quiet):
                grown = np.zeros(max(2 * len(self._quiet), self._n_rows), dtype=bool)
                grown[: len(self._quiet)] = self._quiet
                self._quiet = grown
            self._quiet[row_ids] = True
        self.transitions += 1
        self.occurrences += len(cells)
        self._changed_before = changed_cells
        self._grid, self._state = next_grid, next_state

    def _merge(self) -> None:
        """Fold the recent outcomes into the (key, count) table: memory stays ~ distinct pairs."""
        if not self._recent:
            return
        recent, self._recent = np.concatenate(self._recent), []
        self._keys, self._counts = counted_in(self._keys, self._counts, recent)

    def _near(self, flat_cells: np.ndarray, grid: np.ndarray, extra: np.ndarray) -> np.ndarray:
        """The cells whose window (narrow, or wide for object parts) holds one of
        ``flat_cells``, and the cells of ``extra``: sorted, once each."""
        return cells_near(
            flat_cells,
            extra,
            grid.ravel(),
            grid.shape[1],
            self.drow,
            self.dcol,
            self.narrow_size,
            self._wide_table(),
        )

    def _wide_table(self) -> np.ndarray:
        """bool per cell type: whether its cells see the wide window."""
        table = self.types.table
        if len(self._wide_types) < len(table):
            self._wide_types = (np.stack(table) & self.wide_attributes).any(axis=1)
        return self._wide_types

    def _type_grid(self, state: np.ndarray) -> np.ndarray:
        n, h, w = state.shape
        return self.types.ids(state.reshape(n, -1).T).reshape(h, w)

    def _rows(self, grid: np.ndarray, cells: np.ndarray, action: int) -> np.ndarray:
        """Row ids of the windows around ``cells`` under ``action``; new rows are stored,
        numbered in the byte order of their windows (a frame's new rows in a fixed order)."""
        padded, base = self._padded_grid(grid), self._bases(grid, cells)
        wide = self._wide_table()[grid.ravel()[cells]]
        # a 128-bit digest stands for the row (see _digests): it keeps the index at a fraction
        # of the rows' size
        digests = grid_digests(
            padded,
            base,
            self._flat_offsets,
            self.narrow_size,
            wide,
            UNSEEN_TYPE,
            action,
            _MULTIPLIERS,
        )
        ids = self._row_ids.find(digests)
        missing = np.flatnonzero(ids < 0)
        if len(missing):
            windows = self._windows_at(padded, base[missing], wide[missing])
            view = windows.view(np.dtype((np.void, windows.shape[1] * windows.itemsize))).ravel()
            _, first, inverse = np.unique(view, return_index=True, return_inverse=True)
            fresh = np.arange(self._n_rows, self._n_rows + len(first))
            ids[missing] = fresh[inverse.ravel()]
            self._n_rows += len(first)
            self._row_ids.add(digests[missing[first]], fresh)
            self._store(windows[first], wide[missing[first]], action)
        return ids

    def _store(self, windows: np.ndarray, wide: np.ndarray, action: int) -> None:
        n = self.narrow_size
        self._narrow.append(windows[:, :n])
        wide_row = np.full(len(windows), -1, dtype=np.int64)
        if n < self.window_size:
            wide_row[wide] = np.arange(self._wide.n, self._wide.n + int(wide.sum()))
            self._wide.append(windows[wide, n:])
        self._wide_row.append(wide_row)
        self._actions.append(np.full(len(windows), action, dtype=np.int64))

    def _padded_grid(self, grid: np.ndarray) -> np.ndarray:
        """The type grid inside a border of OUTSIDE_TYPE as wide as the window's reach, flat."""
        h, w = grid.shape
        r0 = self.window.reach
        if self._padded is None or self._padded.shape != (h + 2 * r0, w + 2 * r0):
            self._padded = np.full((h + 2 * r0, w + 2 * r0), OUTSIDE_TYPE, dtype=grid.dtype)
            self._flat_offsets = self.drow * (w + 2 * r0) + self.dcol
        self._padded[r0 : r0 + h, r0 : r0 + w] = grid
        return self._padded.ravel()

    def _bases(self, grid: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Where ``cells`` lie in the flat padded grid."""
        w, r0 = grid.shape[1], self.window.reach
        rows, cols = np.divmod(cells, w)
        return (rows + r0) * (w + 2 * r0) + cols + r0

    def _windows_at(self, padded: np.ndarray, base: np.ndarray, wide: np.ndarray) -> np.ndarray:
        """uint16 (len(base), window size): the cell types around each padded position; those
        not ``wide`` read UNSEEN_TYPE beyond their narrow window."""
        offsets, n = self._flat_offsets, self.narrow_size
        windows = np.full((len(base), self.window_size), UNSEEN_TYPE, dtype=np.uint16)
        windows[:, :n] = padded.take(base[:, None] + offsets[:n])
        windows[wide, n:] = padded.take(base[wide, None] + offsets[n:])
        return windows

    # ------------------------------------------------------------------ results
    def _window_matrix(self) -> WindowMatrix:
        """The rows' windows, in order of their ids."""
        return WindowMatrix(
            self._narrow.array(),
            self._wide.array(),
            self._wide_row.array()[:, 0],
            self.window_size,
        )

    def dataset(self) -> Dataset:
        self._merge()
        rows_of, types_of = np.divmod(self._keys, TYPE_SPACE)
        return Dataset(
            windows=self._window_matrix(),
            actions=self._actions.array()[:, 0],
            outcome_row=rows_of,
            outcome_type=types_of,
            outcome_count=self._counts.copy(),
            type_attrs=self.types.matrix(),
            window=self.window,
            wide_attributes=self.wide_attributes.copy(),
            bags=self.bags,
            step_rewards=np.array(self.step_rewards, dtype=np.int64),
            quiet_rows=self._quiet[: self._n_rows].copy(),
            transitions=self.transitions,
            occurrences=self.occurrences,
            excluded_steps=self.excluded_steps,
            masked_cells=self.masked_cells,
        )


@dataclass
class Dataset:
    """Deduplicated rows and what followed them; everything the learner needs."""

    windows: WindowMatrix  # (rows, window cells) uint16 cell types
    actions: np.ndarray  # (rows,)
    outcome_row: np.ndarray  # (pairs,) row id ...
    outcome_type: np.ndarray  # ... the type its centre cell had at t+1 ...
    outcome_count: np.ndarray  # ... and how often
    type_attrs: np.ndarray  # (types, attributes) bool
    window: Window
    bags: list[np.ndarray]  # per rewarded step: the rows it made ...
    step_rewards: np.ndarray  # ... and its reward's sign (1 or -1)
    quiet_rows: np.ndarray  # (rows,) bool: made in some step with no reward
    transitions: int
    occurrences: int
    excluded_steps: int
    masked_cells: int = 0
    wide_attributes: np.ndarray | None = None  # the attributes of targets with the wide window

    @property
    def n_rows(self) -> int:
        return self.windows.n_rows

    @cached_property
    def centre(self) -> int:
        """Index of the target cell itself in a window."""
        drow, dcol = self.window.offsets()
        return int(np.flatnonzero((drow == 0) & (dcol == 0))[0])

    def labels(self, attribute: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Majority label of ``attribute`` at t+1 per row, a mask of rows with a clear label,
        and the number of contradictory rows (both labels seen; ties are dropped)."""
        sole, rows, _ = self._outcomes
        # a row followed by one cell type has that type's value, clearly (most rows); a
        # dummy last type marks the others: no label until their outcomes are counted
        value = np.append(self.type_attrs[:, attribute], False)
        label, clear = value.take(sole), sole != len(self.type_attrs)
        yes, no = self._votes(attribute)
        label[rows], clear[rows] = yes > no, yes != no
        return label, clear, int(((yes > 0) & (no > 0)).sum())

    def _votes(self, attribute: int) -> tuple[np.ndarray, np.ndarray]:
        """For each row several cell types followed (``_outcomes``), how often ``attribute``
        was true and false at t+1."""
        _, rows, pairs = self._outcomes
        on = self.type_attrs[self.outcome_type[pairs], attribute]
        local = np.searchsorted(rows, self.outcome_row[pairs])
        counts = self.outcome_count[pairs]
        yes = np.bincount(local[on], counts[on], minlength=len(rows))
        no = np.bincount(local[~on], counts[~on], minlength=len(rows))
        return yes, no

    def changes(self) -> np.ndarray:
        """Per attribute, the rows with a clear label (``labels``) that differs from its value
        at t (``current``). A row followed by one cell type changes what its pair of types
        differs in, so the distinct pairs count most rows: 0.4 s for every attribute of 8M
        rows, against 12 s for ``labels`` attribute by attribute."""
        sole, rows, _ = self._outcomes
        n_types = len(self.type_attrs)
        single = sole != n_types
        pairs, counts = np.unique(
            self.centre_types[single].astype(np.int64) * n_types + sole[single],
            return_counts=True,
        )
        before, after = np.divmod(pairs, n_types)
        differ = self.type_attrs[before] != self.type_attrs[after]
        changes = counts @ differ.astype(np.int64)
        now = self.type_attrs[self.centre_types[rows]]
        for attribute in range(len(changes)):
            yes, no = self._votes(attribute)
            changes[attribute] += ((yes != no) & ((yes > no) != now[:, attribute])).sum()
        return changes

    @cached_property
    def _outcomes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per row the one cell type that followed it (the dummy ``len(type_attrs)`` where
        several did, or none); the rows several followed, and their outcome pairs."""
        followers = np.bincount(self.outcome_row, minlength=self.n_rows)
        one = followers[self.outcome_row] == 1
        sole = np.full(self.n_rows, len(self.type_attrs), dtype=np.int32)
        sole[self.outcome_row[one]] = self.outcome_type[one]
        return sole, np.flatnonzero(followers > 1), np.flatnonzero(~one)

    @cached_property
    def centre_types(self) -> np.ndarray:
        """uint16 (rows,): the type of each row's centre cell at t, contiguous."""
        return np.ascontiguousarray(self.windows.column(self.centre))

    def current(self, attribute: int) -> np.ndarray:
        """The attribute's value at the row's centre cell at time t."""
        return self.type_attrs[:, attribute].take(self.centre_types)
