"""The compiled kernels equal the numpy expressions they stand for."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from schemalang.solver.digest_table import DigestTable
from schemalang.solver.windows import UNSEEN_TYPE, WindowMatrix

from schemalang.kernels import (
    BLOCK_BITS,
    any_member,
    cells_near,
    clause_groups,
    count_cell_types,
    digest_rows,
    digest_windows,
    first_equal_rows,
    grid_digests,
    group_rows,
    number_solver_ids,
    radix_sorted,
)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(1, 40), st.integers(0, 50))
def test_any_member_is_the_members_or_at_each_cell(seed, n_members, n_cells, n_asked):
    rng = np.random.default_rng(seed)
    flat = rng.random(8 * n_cells) < 0.2
    members = rng.choice(8, size=n_members, replace=False)
    cells = rng.integers(0, n_cells, n_asked)
    expected = flat[members[:, None] * n_cells + cells[None, :]].any(axis=0)
    assert np.array_equal(any_member(flat, members, cells, n_cells), expected)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 50), st.integers(1, 6), st.integers(1, 9))
def test_cell_type_counts_are_the_column_histograms_of_the_rows(seed, n, width, n_types):
    rng = np.random.default_rng(seed)
    part = rng.integers(0, n_types, (n, width)).astype(np.uint16)
    rows = rng.integers(0, max(n, 1), rng.integers(0, 20)) if n else np.zeros(0, np.int64)
    for chosen in (None, rows):
        hist = np.ones((width, n_types), dtype=np.int64)  # it adds to what is there
        count_cell_types(part, chosen, hist)
        picked = part if chosen is None else part[chosen]
        expected = 1 + np.stack([np.bincount(c, minlength=n_types) for c in picked.T])
        assert np.array_equal(hist, expected)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 700), st.integers(0, 62))
def test_radix_sorted_is_numpys_sort(seed, n, bits):
    # short arrays go to numpy's sort, long ones a byte at a time; ties and zeros included
    values = np.random.default_rng(seed).integers(0, 2**bits, n)
    sorted_values = radix_sorted(values)
    assert np.array_equal(sorted_values, np.sort(values))
    assert sorted_values is not values and sorted_values.dtype == values.dtype


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 300), st.integers(1, 30), st.integers(0, 20))
def test_solver_ids_number_new_magnitudes_in_increasing_order(seed, n, highest, numbered):
    rng = np.random.default_rng(seed)
    ids = rng.integers(-highest, highest + 1, n)
    to_solver = np.zeros(highest + 1, dtype=np.int64)
    known = rng.choice(np.arange(1, highest + 1), min(numbered, highest), replace=False)
    to_solver[known] = np.arange(1, known.size + 1)
    top = known.size
    expected_table = to_solver.copy()
    new = np.unique(np.abs(ids)[(ids != 0) & (expected_table[np.abs(ids)] == 0)])
    expected_table[new] = np.arange(top + 1, top + 1 + new.size)
    mapped, new_top = number_solver_ids(ids, to_solver, top)
    assert new_top == top + new.size
    assert np.array_equal(to_solver, expected_table)
    assert np.array_equal(mapped, np.sign(ids) * expected_table[np.abs(ids)])


def test_solver_ids_leave_the_table_alone_when_an_id_passes_its_end():
    to_solver = np.zeros(4, dtype=np.int64)
    _, top = number_solver_ids(np.array([1, -4]), to_solver, 0)
    assert top == -1 and not to_solver.any()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 60), st.integers(1, 6))
def test_clause_groups_are_the_nonzero_rows_by_length_in_order(seed, n, width):
    rng = np.random.default_rng(seed)
    matrix = rng.integers(-9, 10, (n, width)) * (rng.random((n, width)) < 0.7)
    literals, lengths, counts = clause_groups(matrix)
    rows = [[v for v in row if v] for row in matrix.tolist()]
    expected = [
        row for length in sorted({len(r) for r in rows}) for row in rows if len(row) == length
    ]
    assert lengths.tolist() == sorted({len(r) for r in rows})
    assert counts.tolist() == [sum(len(r) == k for r in rows) for k in lengths.tolist()]
    assert literals.tolist() == [v for row in expected for v in row]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 400), st.integers(1, 5), st.integers(1, 8))
def test_first_equal_rows_is_the_first_row_of_each_class_of_rows_equal_as_sets(seed, n, width, top):
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, top, (n, width))
    _, first, inverse = np.unique(
        np.sort(rows, axis=1), axis=0, return_index=True, return_inverse=True
    )
    assert np.array_equal(first_equal_rows(rows), first[inverse.reshape(-1)])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 20), st.integers(1, 6), st.integers(0, 4))
def test_window_digests_are_the_linear_hashes_of_the_whole_rows(seed, n, n_narrow, n_wide):
    rng = np.random.default_rng(seed)
    full = rng.integers(0, 9, (n, n_narrow + n_wide)).astype(np.uint16)
    full[rng.random(n) < 0.4, n_narrow:] = UNSEEN_TYPE  # rows that see only the narrow part
    windows = WindowMatrix.from_full(full, n_narrow)
    actions = rng.integers(0, 3, n)
    renumber = rng.permutation(9).astype(np.uint16)
    renumber[UNSEEN_TYPE] = UNSEEN_TYPE
    keys = np.concatenate([renumber[windows.full()], actions[:, None].astype(np.uint16)], axis=1)
    multipliers = rng.integers(0, 2**64 - 1, (keys.shape[1], 2), dtype=np.uint64, endpoint=True)
    with np.errstate(over="ignore"):
        expected = keys.astype(np.uint64) @ multipliers
    assert np.array_equal(digest_rows(keys, multipliers), expected)
    got = digest_windows(
        windows.narrow, windows.wide, windows.wide_row, actions, renumber, UNSEEN_TYPE, multipliers
    )
    assert np.array_equal(got, expected)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 300_000), st.integers(1, 9))
def test_group_rows_is_the_kept_rows_sorted_stably_by_type_in_halves(seed, n, n_types):
    rng = np.random.default_rng(seed)
    column = rng.integers(0, n_types, n).astype(np.uint16)
    keep = rng.random(n_types) < 0.6
    counts = np.where(keep, np.bincount(column, minlength=n_types), 0)
    starts = np.concatenate([[0], np.cumsum(counts)])
    rows = np.flatnonzero(keep[column])
    expected = rows[np.argsort(column[rows], kind="stable")]
    low = np.empty(starts[-1], np.uint16)
    block_counts = np.zeros((n_types, (n >> BLOCK_BITS) + 1), np.int32)
    group_rows(column, keep, starts, low, block_counts)
    assert np.array_equal(low, expected & 0xFFFF)
    for t in range(n_types):
        of_type = expected[starts[t] : starts[t + 1]]
        assert np.array_equal(
            block_counts[t], np.bincount(of_type >> BLOCK_BITS, minlength=len(block_counts[t]))
        )


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 30), st.integers(1, 9), st.integers(0, 6))
def test_grid_digests_are_the_linear_hashes_of_the_windows_read_off_the_grid(
    seed, n, n_narrow, n_wide
):
    rng = np.random.default_rng(seed)
    padded = rng.integers(0, 50, 400).astype(np.uint16)
    offsets = rng.integers(-20, 21, n_narrow + n_wide)
    base = rng.integers(20, 380, n)
    wide = rng.random(n) < 0.5
    action = int(rng.integers(0, 3))
    keys = np.full((n, n_narrow + n_wide + 1), UNSEEN_TYPE, dtype=np.uint16)
    keys[:, :n_narrow] = padded[base[:, None] + offsets[:n_narrow]]
    keys[wide, n_narrow:-1] = padded[base[wide, None] + offsets[n_narrow:]]
    keys[:, -1] = action
    multipliers = rng.integers(0, 2**64 - 1, (keys.shape[1], 2), dtype=np.uint64, endpoint=True)
    got = grid_digests(padded, base, offsets, n_narrow, wide, UNSEEN_TYPE, action, multipliers)
    assert np.array_equal(got, digest_rows(keys, multipliers))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 12), st.integers(0, 12), st.integers(1, 8))
def test_cells_near_are_the_cells_whose_window_holds_a_changed_cell(seed, n, n_extra, n_narrow):
    rng = np.random.default_rng(seed)
    height, width = 7, 9
    grid = rng.integers(0, 5, height * width).astype(np.uint16)
    wide_types = rng.random(5) < 0.5
    drow, dcol = rng.integers(-3, 4, 12), rng.integers(-3, 4, 12)
    changed = rng.choice(height * width, n, replace=False)
    extra = rng.choice(height * width, n_extra, replace=False)
    expected = set(extra.tolist())
    for cell in changed:
        for j in range(len(drow)):
            row, col = cell // width - drow[j], cell % width - dcol[j]
            inside = 0 <= row < height and 0 <= col < width
            if inside and (j < n_narrow or wide_types[grid[row * width + col]]):
                expected.add(row * width + col)
    got = cells_near(changed, extra, grid, width, drow, dcol, n_narrow, wide_types)
    assert got.tolist() == sorted(expected)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.lists(st.integers(0, 300), min_size=1, max_size=6))
def test_a_digest_table_finds_what_was_added_and_nothing_else(seed, batches):
    rng = np.random.default_rng(seed)
    table, known = DigestTable(capacity=4), {}
    for size in batches:
        # few distinct high words: probes run past slots whose high word matches
        digests = np.stack(
            [rng.integers(0, 4, size, dtype=np.uint64) << np.uint64(62), rng.integers(0, 50, size)],
            axis=1,
        ).astype(np.uint64)
        digests = np.unique(digests, axis=0)
        found = table.find(digests)
        expected = [known.get(tuple(d), -1) for d in digests.tolist()]
        assert found.tolist() == expected
        new = digests[found < 0]
        ids = np.arange(len(known), len(known) + len(new))
        table.add(new, ids)
        known.update(zip(map(tuple, new.tolist()), ids.tolist(), strict=True))
        assert len(table) == len(known)
    everything = np.array(list(known), dtype=np.uint64).reshape(-1, 2)
    assert table.find(everything).tolist() == list(known.values())


def test_a_digest_table_refuses_ids_it_cannot_hold():
    for bad in (2**31, -1):  # -1 marks an empty slot
        with pytest.raises(ValueError, match="ids from 0"):
            DigestTable().add(np.array([[1, 2]], dtype=np.uint64), [bad])
