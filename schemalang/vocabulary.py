"""Declaring a vocabulary (a list of attribute names) in the language, compactly."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

from schemalang import nodes as N


def declare_attributes(names: Sequence[str]) -> N.AttributeDecl:
    """One ``attribute`` declaration listing ``names`` in order.

    A run of family members that is a full index product in product order becomes one range
    pattern (``paddle[0..22, 0..3]``); anything else is listed member by member, so the
    declaration expands to exactly ``names``.
    """
    patterns: list[N.AttributePattern] = []
    i = 0
    while i < len(names):
        base, index = N.split_key(names[i])
        j = i
        while j < len(names) and N.split_key(names[j])[0] == base and index is not None:
            j += 1
        if index is None:
            patterns.append(N.AttributePattern(base))
            i += 1
            continue
        members = [N.split_key(n)[1] for n in names[i:j]]
        lows = [min(m[d] for m in members) for d in range(len(index))]
        highs = [max(m[d] for m in members) for d in range(len(index))]
        full = list(
            itertools.product(*(range(lo, hi + 1) for lo, hi in zip(lows, highs, strict=True)))
        )
        if members == [tuple(m) for m in full]:
            dims = tuple(N.Dimension(lo, hi) for lo, hi in zip(lows, highs, strict=True))
            patterns.append(N.AttributePattern(base, dims))
        else:
            patterns.extend(
                N.AttributePattern(base, tuple(N.Dimension(v, v) for v in m)) for m in members
            )
        i = j
    return N.AttributeDecl(tuple(patterns))
