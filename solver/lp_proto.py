"""Covering LPs as MathOpt model protos, encoded straight from numpy arrays.

The learner solves tens of thousands of small LPs; filling a ``ModelProto`` field by field
copies every index and coefficient through Python lists (a fifth of an LP's time, measured).
Here the protobuf wire format of the same message is written with numpy (packed repeated
fields: varints for ids, little-endian doubles for values) and parsed once, in C.
"""

from __future__ import annotations

import numpy as np
from ortools.math_opt import model_pb2

from schemalang.kernels import varints

# field numbers (operations_research.math_opt protos)
_MODEL_VARIABLES, _MODEL_OBJECTIVE, _MODEL_CONSTRAINTS, _MODEL_MATRIX = 2, 3, 4, 5
_IDS, _LOWER, _UPPER, _INTEGERS = 1, 2, 3, 4  # VariablesProto; LinearConstraintsProto: 1-3
_OBJECTIVE_LINEAR = 3  # ObjectiveProto.linear_coefficients (a SparseDoubleVectorProto: 1, 2)
_ROW_IDS, _COLUMN_IDS, _COEFFICIENTS = 1, 2, 3  # SparseDoubleMatrixProto


def covering_lp(cost: np.ndarray, rows: np.ndarray, fixed: np.ndarray) -> model_pb2.ModelProto:
    """min cost.w s.t. rows.w >= 1 (``rows`` bool, one per constraint), fixed <= w <= 1."""
    n, m = len(cost), len(rows)
    r, c = np.divmod(np.flatnonzero(rows), n)  # np.nonzero of a 2-D array: 4x slower
    variables = (
        _ints(_IDS, np.arange(n))
        + _doubles(_LOWER, fixed.astype(np.float64))
        + _doubles(_UPPER, np.ones(n))
        + _ints(_INTEGERS, np.zeros(n, dtype=np.int64))
    )
    objective = _message(_OBJECTIVE_LINEAR, _ints(1, np.arange(n)) + _doubles(2, cost))
    constraints = (
        _ints(_IDS, np.arange(m))
        + _doubles(_LOWER, np.ones(m))
        + _doubles(_UPPER, np.full(m, np.inf))
    )
    matrix = _ints(_ROW_IDS, r) + _ints(_COLUMN_IDS, c) + _doubles(_COEFFICIENTS, np.ones(len(r)))
    return model_pb2.ModelProto.FromString(
        _message(_MODEL_VARIABLES, variables)
        + _message(_MODEL_OBJECTIVE, objective)
        + _message(_MODEL_CONSTRAINTS, constraints)
        + _message(_MODEL_MATRIX, matrix)
    )


def _varint(n: int) -> bytes:
    out = bytearray()
    while n >= 0x80:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _message(number: int, payload: bytes) -> bytes:
    """A length-delimited field: a sub-message, or a packed repeated field."""
    return _varint(number << 3 | 2) + _varint(len(payload)) + payload


def _ints(number: int, values: np.ndarray) -> bytes:
    return _message(number, varints(np.asarray(values, dtype=np.int64)).tobytes())


def _doubles(number: int, values: np.ndarray) -> bytes:
    return _message(number, np.asarray(values, dtype="<f8").tobytes())
