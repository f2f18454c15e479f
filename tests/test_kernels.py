"""The compiled kernels equal the numpy expressions they stand for."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from schemalang.kernels import any_member, split_certain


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
