"""Sorted distinct values of an integer array, by sorting.

``np.unique`` hashes plain arrays (numpy >= 2.3) and sorts the result: on the few hundred to
few thousand values a frame or a planning step produces, that is several times slower than one
sort and a comparison of neighbours.
"""

from __future__ import annotations

import numpy as np


def unique(values: np.ndarray) -> np.ndarray:
    """``np.unique(values)`` for a 1-D array: its distinct values, ascending."""
    ordered = np.sort(values)
    if ordered.size < 2:
        return ordered
    keep = np.empty(ordered.size, dtype=bool)
    keep[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    return ordered[keep]
