"""The compiled kernels equal the numpy expressions they stand for."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from schemalang.solver.windows import UNSEEN_TYPE, WindowMatrix

from schemalang.kernels import any_member, digest_rows, digest_windows, group_rows, split_certain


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
@given(st.integers(0, 2**32 - 1), st.integers(0, 30), st.integers(1, 5))
def test_split_certain_is_all_literals_decided_and_the_rest_s_variables(seed, n, width):
    rng = np.random.default_rng(seed)
    var_of = np.where(rng.random(100) < 0.1, rng.integers(0, 20, 100), -1).astype(np.int32)
    lits = rng.integers(0, 100, (n, width)).astype(np.int32)
    schemas = rng.integers(0, 7, n)
    definite = rng.random(7) < 0.6
    certain, lit_vars = split_certain(lits, var_of, schemas, definite)
    lit_var = var_of[lits]
    expected = (lit_var < 0).all(axis=1) & definite[schemas]
    assert np.array_equal(certain, expected)
    assert lit_vars.dtype == lit_var.dtype and np.array_equal(lit_vars, lit_var[~expected])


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
@given(st.integers(0, 2**32 - 1), st.integers(0, 200), st.integers(1, 9))
def test_group_rows_is_the_kept_rows_sorted_stably_by_type(seed, n, n_types):
    rng = np.random.default_rng(seed)
    column = rng.integers(0, n_types, n).astype(np.uint16)
    keep = rng.random(n_types) < 0.6
    counts = np.where(keep, np.bincount(column, minlength=n_types), 0)
    starts = np.concatenate([[0], np.cumsum(counts)])
    rows = np.flatnonzero(keep[column])
    expected = rows[np.argsort(column[rows], kind="stable")]
    out = group_rows(column, keep, starts, np.empty(starts[-1], np.int32))
    assert out.dtype == np.int32 and np.array_equal(out, expected)
