"""The covering LP encoded from numpy arrays is the model MathOpt's own setters build."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from ortools.math_opt import model_pb2
from schemalang.solver.lp_proto import covering_lp

from schemalang.kernels import varints


def built_field_by_field(cost, rows, fixed) -> model_pb2.ModelProto:
    n, m = len(cost), len(rows)
    proto = model_pb2.ModelProto()
    proto.variables.ids.extend(range(n))
    proto.variables.lower_bounds.extend(fixed.astype(float).tolist())
    proto.variables.upper_bounds.extend([1.0] * n)
    proto.variables.integers.extend([False] * n)
    proto.objective.linear_coefficients.ids.extend(range(n))
    proto.objective.linear_coefficients.values.extend(cost.tolist())
    proto.linear_constraints.ids.extend(range(m))
    proto.linear_constraints.lower_bounds.extend([1.0] * m)
    proto.linear_constraints.upper_bounds.extend([float("inf")] * m)
    r, c = np.nonzero(rows)
    proto.linear_constraint_matrix.row_ids.extend(r.tolist())
    proto.linear_constraint_matrix.column_ids.extend(c.tolist())
    proto.linear_constraint_matrix.coefficients.extend([1.0] * len(r))
    return proto


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 300), st.integers(0, 400))
def test_covering_lp_is_the_model_built_field_by_field(seed, n, m):
    rng = np.random.default_rng(seed)
    cost = rng.random(n) * rng.choice([1e-3, 1.0, 1e6])
    rows = rng.random((m, n)) < 0.3
    fixed = rng.random(n) < 0.1
    assert covering_lp(cost, rows, fixed) == built_field_by_field(cost, rows, fixed)


def test_varints_are_base_128_little_endian_groups():
    values = np.array([0, 1, 127, 128, 300, 16383, 16384, 2**35], dtype=np.int64)
    expected = "00 01 7f 8001 ac02 ff7f 808001 8080808080 01"  # 300: the format's own example
    assert varints(values).tobytes() == bytes.fromhex(expected)
