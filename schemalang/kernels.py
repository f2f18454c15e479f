"""Compiled inner loops (numba): the network's evaluation, the planner's bookkeeping, row digests.

A frame changes a few hundred entries and each touches a few hundred groundings: numpy spends
most of such a step on the overhead of dozens of small array operations, where one compiled
loop is an order of magnitude faster. Each kernel has the semantics of the numpy expression
its docstring names. A grounding is the key ``schema * cells + cell``; its literals read the
extended flat state, whose slot ``TRUE`` is always true and ``FALSE`` always false
(:class:`solver.unroll.Firings`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def _literal_entry(a, row, col, n_attr, cells, width, height, beyond):
    """The extended flat entry a literal on attribute ``a`` at (row, col) reads."""
    if a >= n_attr:
        return beyond[n_attr]  # padding: always true
    if 0 <= row < height and 0 <= col < width:
        return a * cells + row * width + col
    return beyond[a]


@njit(cache=True, nogil=True, inline="always")
def _n_occurrences(changed, flat, value, cells, occ_ptr):
    """Literal occurrences of the attributes of the ``changed`` entries now ``value``."""
    n = 0
    for e in changed:
        if flat[e] == value:
            a = e // cells
            n += occ_ptr[a + 1] - occ_ptr[a]
    return n


@njit(cache=True, nogil=True)
def _touched(changed, flat, value, cells, width, height, occ_ptr, occ_schema, occ_drow, occ_dcol):
    """(schema, row, col) of the on-screen groundings with a literal on an entry of
    ``changed`` now ``value``, once per such literal. Kept apart rather than as keys: the
    integer divisions a key costs per grounding dominated an earlier version."""
    total = _n_occurrences(changed, flat, value, cells, occ_ptr)
    schemas = np.empty(total, dtype=np.int64)
    rows = np.empty(total, dtype=np.int64)
    cols = np.empty(total, dtype=np.int64)
    n = 0
    for e in changed:
        if flat[e] != value:
            continue
        a, cell = e // cells, e % cells
        row0, col0 = cell // width, cell % width
        for o in range(occ_ptr[a], occ_ptr[a + 1]):
            row, col = row0 - occ_drow[o], col0 - occ_dcol[o]
            if 0 <= row < height and 0 <= col < width:
                schemas[n], rows[n], cols[n] = occ_schema[o], row, col
                n += 1
    return schemas[:n], rows[:n], cols[:n]


@njit(cache=True, nogil=True)
def _staying(
    changed,
    flat,
    keys,
    lits,
    scratch,
    cells,
    width,
    height,
    occ_ptr,
    occ_schema,
    occ_drow,
    occ_dcol,
):
    """Per firing, whether none of its literals is on an entry of ``changed`` that turned
    false: through those entries' literal occurrences when they are few (a step of the forward
    pass turns off a handful of entries among thousands of firings), else by reading every
    firing's literals (a rollout step moves the whole paddle among a few hundred firings)."""
    stays = np.ones(keys.size, dtype=np.bool_)
    if 8 * _n_occurrences(changed, flat, False, cells, occ_ptr) < keys.size * lits.shape[1]:
        schemas, rows, cols = _touched(
            changed, flat, False, cells, width, height, occ_ptr, occ_schema, occ_drow, occ_dcol
        )
        off = schemas * cells + rows * width + cols
        found = np.searchsorted(keys, off)
        for k in range(off.size):
            i = found[k]
            if i < keys.size and keys[i] == off[k]:
                stays[i] = False
        return stays
    for e in changed:
        if not flat[e]:
            scratch[e] = True
    for i in range(keys.size):
        for c in range(lits.shape[1]):
            if scratch[lits[i, c]]:
                stays[i] = False
                break
    for e in changed:
        scratch[e] = False
    return stays


@njit(cache=True, nogil=True)
def radix_sorted(values):
    """``np.sort(values)`` for non-negative integers, a byte at a time (least significant
    first): a step's few hundred starting groundings sort 3x faster than by numba's
    quicksort, which was a quarter of a Juggling step's update."""
    if values.size < 64:
        return np.sort(values)
    top = values.max()
    out = values.copy()
    spare = np.empty_like(out)
    count = np.empty(256, dtype=np.int64)
    shift = 0
    while shift < 64 and (top >> shift) > 0:  # a shift by 64 is undefined
        count[:] = 0
        for v in out:
            count[(v >> shift) & 255] += 1
        total = 0
        for d in range(256):
            total, count[d] = total + count[d], total
        for v in out:
            d = (v >> shift) & 255
            spare[count[d]] = v
            count[d] += 1
        out, spare = spare, out
        shift += 8
    return out


@njit(cache=True, nogil=True)
def update_firings(
    changed,
    flat,
    keys,
    lits,
    true_count,
    scratch,
    n_attr,
    cells,
    width,
    height,
    occ_ptr,
    occ_schema,
    occ_drow,
    occ_dcol,
    group_ptr,
    group_attr,
    group_first,
    gate_drow,
    gate_dcol,
    gate_first,
    test_attr,
    test_drow,
    test_dcol,
    lit_attr,
    lit_drow,
    lit_dcol,
    beyond,
):
    """The sorted keys and literal rows after the ``changed`` entries took their values in
    ``flat``: firings with a literal on an entry that turned false are dropped; groundings
    with a literal on one that turned true (found through the attribute's literal
    occurrences, a gate at a time: ``Firings._index_occurrences``) whose whole body now
    holds are merged in. ``true_count`` (per attribute, its true entries before the change)
    comes back updated, as a new array. The arguments from ``scratch`` on are the tables of
    :class:`solver.unroll.Firings`, the same at every update; ``scratch`` (all false, as
    long as ``flat``) is left as it was found."""
    true_count = true_count.copy()
    for e in changed:
        true_count[e // cells] += 1 if flat[e] else -1
    # the firings that stay: none of their literals turned false
    stays = _staying(
        changed,
        flat,
        keys,
        lits,
        scratch,
        cells,
        width,
        height,
        occ_ptr,
        occ_schema,
        occ_drow,
        occ_dcol,
    )
    # the groundings that start: a literal turned true and the whole body holds
    on = np.empty(_n_occurrences(changed, flat, True, cells, occ_ptr), dtype=np.int64)
    n_on = 0
    for e in changed:
        if not flat[e]:
            continue
        a, cell = e // cells, e % cells
        row0, col0 = cell // width, cell % width
        for k in range(group_ptr[a], group_ptr[a + 1]):
            gate_b = group_attr[k]
            nowhere = gate_b < n_attr and true_count[gate_b] == 0
            if nowhere and beyond[gate_b] != beyond[n_attr]:
                continue  # false on the screen and beyond it: every gate of the group fails
            if gate_b == n_attr:
                # one-literal schemas (their gate is padding): the entry that turned true is
                # their whole body, so they start wherever on screen; some 670 of a Juggling
                # step's ~680 starting groundings ("moving[vx,vy]@(dx,dy) -> not brick[i,j]")
                for o in range(gate_first[group_first[k]], gate_first[group_first[k + 1]]):
                    row, col = row0 - occ_drow[o], col0 - occ_dcol[o]
                    if 0 <= row < height and 0 <= col < width:
                        on[n_on] = occ_schema[o] * cells + row * width + col
                        n_on += 1
                continue
            for g in range(group_first[k], group_first[k + 1]):
                r, c = row0 + gate_drow[g], col0 + gate_dcol[g]
                if nowhere and 0 <= r < height and 0 <= c < width:
                    continue  # nowhere true: no need to read the state
                if not flat[_literal_entry(gate_b, r, c, n_attr, cells, width, height, beyond)]:
                    continue  # the gate's occurrences all need that entry
                for o in range(gate_first[g], gate_first[g + 1]):
                    row, col = row0 - occ_drow[o], col0 - occ_dcol[o]
                    if not (0 <= row < height and 0 <= col < width):
                        continue
                    s = occ_schema[o]
                    holds = True
                    for j in range(test_attr.shape[1]):
                        b = test_attr[s, j]
                        if b >= n_attr:
                            break  # padding sorts last
                        r, c = row + test_drow[s, j], col + test_dcol[s, j]
                        if not flat[_literal_entry(b, r, c, n_attr, cells, width, height, beyond)]:
                            holds = False
                            break
                    if holds:
                        on[n_on] = s * cells + row * width + col
                        n_on += 1
    on = radix_sorted(on[:n_on])
    # merge the staying firings and the distinct starting ones (none of which fired before)
    n_lits = lits.shape[1]
    out_keys = np.empty(keys.size + n_on, dtype=np.int64)
    out_lits = np.empty((keys.size + n_on, n_lits), dtype=lits.dtype)
    i = j = n = 0
    while i < keys.size or j < n_on:
        if j < n_on and j > 0 and on[j] == on[j - 1]:
            j += 1  # a grounding reached through two literals
        elif j >= n_on or (i < keys.size and keys[i] < on[j]):
            if stays[i]:
                out_keys[n] = keys[i]
                for c in range(n_lits):
                    out_lits[n, c] = lits[i, c]
                n += 1
            i += 1
        else:
            key = on[j]
            s, target = key // cells, key % cells
            row0, col0 = target // width, target % width
            out_keys[n] = key
            for c in range(n_lits):
                out_lits[n, c] = _literal_entry(
                    lit_attr[s, c],
                    row0 + lit_drow[s, c],
                    col0 + lit_dcol[s, c],
                    n_attr,
                    cells,
                    width,
                    height,
                    beyond,
                )
            n += 1
            j += 1
    return out_keys[:n], out_lits[:n], true_count


@njit(cache=True, nogil=True)
def number_solver_ids(ids, to_solver, top):
    """``sign(ids) * to_solver[abs(ids)]`` after numbering, in place, the magnitudes not
    numbered yet (``to_solver`` 0; 0 itself is padding) ``top + 1, top + 2, ...`` in
    increasing order: (the mapped ids, the new top). When a magnitude passes the end of
    ``to_solver``, nothing is numbered and the top comes back as -1."""
    highest = 0
    for v in ids:
        highest = max(highest, abs(v))
    if highest >= to_solver.size:
        return np.empty(0, dtype=np.int64), -1
    fresh = np.empty(ids.size, dtype=np.int64)
    n = 0
    for v in ids:
        m = abs(v)
        if m > 0 and to_solver[m] == 0:
            to_solver[m] = -1  # seen: listed once
            fresh[n] = m
            n += 1
    fresh = radix_sorted(fresh[:n])
    for k in range(n):
        top += 1
        to_solver[fresh[k]] = top
    out = np.empty(ids.size, dtype=np.int64)
    for i in range(ids.size):
        v = ids[i]
        out[i] = to_solver[v] if v >= 0 else -to_solver[-v]
    return out, top


@njit(cache=True, nogil=True)
def clause_groups(matrix):
    """The rows of a zero-padded clause matrix with the zeros dropped, grouped by length
    (shortest first, rows in order within a length): (their literals one after another, the
    lengths, the number of rows of each length)."""
    n, width = matrix.shape
    lengths = np.zeros(n, dtype=np.int64)
    for i in range(n):
        for j in range(width):
            if matrix[i, j] != 0:
                lengths[i] += 1
    rows_of = np.zeros(width + 1, dtype=np.int64)
    for length in lengths:
        rows_of[length] += 1
    at = np.zeros(width + 1, dtype=np.int64)  # where each length's literals start
    total = 0
    for length in range(width + 1):
        at[length] = total
        total += length * rows_of[length]
    out = np.empty(total, dtype=matrix.dtype)
    for i in range(n):
        k = at[lengths[i]]
        for j in range(width):
            if matrix[i, j] != 0:
                out[k] = matrix[i, j]
                k += 1
        at[lengths[i]] = k
    present = np.flatnonzero(rows_of)
    return out, present, rows_of[present]


@njit(cache=True, nogil=True)
def any_member(flat, members, cells, n_cells):
    """``flat[members[:, None] * n_cells + cells[None, :]].any(axis=0)``."""
    out = np.zeros(cells.size, dtype=np.bool_)
    for m in members:  # member-major: one member's entries lie together in ``flat``
        base = m * n_cells
        for i in range(cells.size):
            out[i] |= flat[base + cells[i]]
    return out


@njit(cache=True, nogil=True)
def digest_rows(keys, multipliers):
    """``keys.astype(np.uint64) @ multipliers`` (wrapping around 2**64): two linear hashes of
    each row of a uint16 matrix."""
    n, width = keys.shape
    out = np.zeros((n, 2), dtype=np.uint64)
    for i in range(n):
        high = np.uint64(0)
        low = np.uint64(0)
        for j in range(width):
            v = np.uint64(keys[i, j])
            high += v * multipliers[j, 0]
            low += v * multipliers[j, 1]
        out[i, 0] = high
        out[i, 1] = low
    return out


@njit(cache=True, nogil=True)
def digest_windows(narrow, wide, wide_row, actions, renumber, unseen, multipliers):
    """The digests of whole windows and their actions (``digest_rows`` of each row's narrow
    cells, its wide cells or ``unseen`` where it has none, all through ``renumber``, then its
    action), read in place rather than copied out whole."""
    n, n_narrow = narrow.shape
    n_wide = wide.shape[1]
    out = np.zeros((n, 2), dtype=np.uint64)
    for i in range(n):
        high = np.uint64(0)
        low = np.uint64(0)
        for j in range(n_narrow):
            v = np.uint64(renumber[narrow[i, j]])
            high += v * multipliers[j, 0]
            low += v * multipliers[j, 1]
        w = wide_row[i]
        for j in range(n_wide):
            v = np.uint64(renumber[wide[w, j]] if w >= 0 else renumber[unseen])
            high += v * multipliers[n_narrow + j, 0]
            low += v * multipliers[n_narrow + j, 1]
        v = np.uint64(np.uint16(actions[i]))
        high += v * multipliers[n_narrow + n_wide, 0]
        low += v * multipliers[n_narrow + n_wide, 1]
        out[i, 0] = high
        out[i, 1] = low
    return out


BLOCK_BITS = 16  # rows of one block share all but their low 16 bits


@njit(cache=True, nogil=True)
def group_rows(column, keep, starts, low, block_counts):
    """The rows whose type is kept, grouped by type, ascending within a type (``rows =
    np.flatnonzero(keep[column]); rows[np.argsort(column[rows], kind="stable")]``), in one
    pass, stored in halves: ``low`` gets each row's low 16 bits, ``block_counts[t, b]`` counts
    the rows of type t in block b (rows ``b << 16`` up). ``starts`` are where each type's rows
    begin (the cumulated counts of the kept types)."""
    at = starts[:-1].copy()
    for i in range(len(column)):
        t = column[i]
        if keep[t]:
            low[at[t]] = i & 0xFFFF
            at[t] += 1
            block_counts[t, i >> BLOCK_BITS] += 1


@njit(cache=True, nogil=True, inline="always")
def _first_slot(high, capacity):
    """Where a digest's probe starts: its top 32 bits scaled to the capacity. Top bits, since
    those of a linear hash mod 2**64 depend on every entry (its low bits only on the entries'
    low bits); scaled rather than masked, so a capacity need not be a power of two."""
    return np.int64(((high >> np.uint64(32)) * np.uint64(capacity)) >> np.uint64(32))


@njit(cache=True, nogil=True)
def table_find(high, low, ids, digests):
    """The id stored for each 128-bit digest (rows of ``digests``) in an open-addressing table
    with linear probing (``ids`` -1 where a slot is empty), -1 where it has none."""
    capacity = len(ids)
    out = np.empty(len(digests), dtype=np.int64)
    for i in range(len(digests)):
        h, lo = digests[i, 0], digests[i, 1]
        slot = _first_slot(h, capacity)
        while True:
            found = ids[slot]
            if found < 0 or (high[slot] == h and low[slot] == lo):
                out[i] = found
                break
            slot += 1
            if slot == capacity:
                slot = 0
    return out


@njit(cache=True, nogil=True)
def table_insert(high, low, ids, digests, values):
    """Store ``values`` for ``digests`` (none of them in the table yet) in the table of
    :func:`table_find`, which must have room: each in the first empty slot of its probe."""
    capacity = len(ids)
    for i in range(len(digests)):
        h = digests[i, 0]
        slot = _first_slot(h, capacity)
        while ids[slot] >= 0:
            slot += 1
            if slot == capacity:
                slot = 0
        high[slot], low[slot], ids[slot] = h, digests[i, 1], values[i]


@njit(cache=True, nogil=True)
def grid_digests(padded, base, offsets, n_narrow, wide, unseen, action, multipliers):
    """``digest_rows`` of the rows a store makes around cells of a padded type grid, read in
    place: row i is ``padded[base[i] + offsets]`` (past ``n_narrow`` entries ``unseen``
    unless ``wide[i]``), then ``action``."""
    n, size = len(base), len(offsets)
    # the unseen cells' share of a narrow row's digest is the same for every row
    rest_high = np.uint64(action) * multipliers[size, 0]
    rest_low = np.uint64(action) * multipliers[size, 1]
    for j in range(n_narrow, size):
        rest_high += np.uint64(unseen) * multipliers[j, 0]
        rest_low += np.uint64(unseen) * multipliers[j, 1]
    out = np.zeros((n, 2), dtype=np.uint64)
    for i in range(n):
        high = np.uint64(0)
        low = np.uint64(0)
        at = base[i]
        stop = size if wide[i] else n_narrow
        for j in range(stop):
            v = np.uint64(padded[at + offsets[j]])
            high += v * multipliers[j, 0]
            low += v * multipliers[j, 1]
        if wide[i]:
            high += np.uint64(action) * multipliers[size, 0]
            low += np.uint64(action) * multipliers[size, 1]
        else:
            high += rest_high
            low += rest_low
        out[i, 0] = high
        out[i, 1] = low
    return out


@njit(cache=True, nogil=True)
def cells_near(changed, extra, grid, width, drow, dcol, n_narrow, wide_types):
    """Sorted, once each: the cells of a flat type ``grid`` whose window holds a cell of
    ``changed`` (offsets past ``n_narrow`` count only for cells of ``wide_types``), and the
    cells of ``extra``."""
    height = len(grid) // width
    mark = np.zeros(len(grid), dtype=np.bool_)
    for e in extra:
        mark[e] = True
    for cell in changed:
        row0, col0 = cell // width, cell % width
        for j in range(len(drow)):
            row, col = row0 - drow[j], col0 - dcol[j]
            if 0 <= row < height and 0 <= col < width:
                near = row * width + col
                if j < n_narrow or wide_types[grid[near]]:
                    mark[near] = True
    return np.flatnonzero(mark)


@njit(cache=True, nogil=True)
def window_values(narrow, wide, wide_row, unseen, rows, cells, attrs, attrs_by_type):
    """``attrs_by_type[attrs[j], t]`` with ``t`` the type at window cell ``cells[j]`` of row
    ``rows[i]`` (``WindowMatrix.cells``: the narrow part, the row's wide part, or ``unseen``
    where it has none): bool (len(rows), len(cells)), read in place."""
    n_narrow = narrow.shape[1]
    out = np.empty((len(rows), len(cells)), dtype=np.bool_)
    for i in range(len(rows)):
        r = rows[i]
        w = wide_row[r]
        for j in range(len(cells)):
            k = cells[j]
            if k < n_narrow:
                t = narrow[r, k]
            elif w >= 0:
                t = wide[w, k - n_narrow]
            else:
                t = unseen
            out[i, j] = attrs_by_type[attrs[j], t]
    return out


@njit(cache=True, nogil=True)
def varints(values):
    """The protobuf base-128 varint encoding of each (non-negative) value, concatenated."""
    out = np.empty(10 * len(values), dtype=np.uint8)
    n = 0
    for v in values:
        x = np.uint64(v)
        while x >= np.uint64(0x80):
            out[n] = np.uint8((x & np.uint64(0x7F)) | np.uint64(0x80))
            n += 1
            x >>= np.uint64(7)
        out[n] = np.uint8(x)
        n += 1
    return out[:n]


@njit(cache=True, nogil=True)
def first_equal_rows(rows):
    """For each row, the first row holding the same values in some order (``np.unique`` of the
    rows sorted, ``axis=0``, as the first index of each row's class): rows compared exactly,
    through an open-addressing table keyed by a hash of the sorted row."""
    n, width = rows.shape
    ordered = rows.copy()
    for i in range(n):  # rows are short (a gate's literals): insertion sort
        for a in range(1, width):
            v = ordered[i, a]
            b = a - 1
            while b >= 0 and ordered[i, b] > v:
                ordered[i, b + 1] = ordered[i, b]
                b -= 1
            ordered[i, b + 1] = v
    capacity = 2 * n + 1
    table = np.full(capacity, -1, dtype=np.int64)
    first = np.empty(n, dtype=np.int64)
    for i in range(n):
        h = np.uint64(0)
        for a in range(width):
            h = (h + np.uint64(ordered[i, a])) * np.uint64(0x9E3779B97F4A7C15)
        slot = _first_slot(h, capacity)
        while True:
            j = table[slot]
            if j < 0:
                table[slot] = i
                first[i] = i
                break
            same = True
            for a in range(width):
                if ordered[j, a] != ordered[i, a]:
                    same = False
                    break
            if same:
                first[i] = j
                break
            slot += 1
            if slot == capacity:
                slot = 0
    return first


@njit(cache=True, nogil=True)
def count_cell_types(part, rows, hist):
    """``hist[k, t] +=`` how many rows of ``part`` (those listed in ``rows``, or every row
    where it is None) have type ``t`` at column ``k``: read in place, row by row."""
    n = part.shape[0] if rows is None else rows.size
    for i in range(n):
        r = i if rows is None else rows[i]
        for k in range(part.shape[1]):
            hist[k, part[r, k]] += 1


@njit(cache=True, nogil=True)
def mirrored_state(flat, shape, renamed, vertical):
    """The mirror image of the flat (attributes, rows, cols) ``state``: attribute ``a``
    becomes ``renamed[a]`` and the columns (``vertical``: the rows) are reversed; a new flat
    array. An entity state is about 1% true, so only its
    true entries are moved, found eight at a time (a strided copy of the whole array took 20
    times as long: a fifth of collecting a mirrored stream)."""
    height, width = shape[1], shape[2]
    cells = height * width
    out = np.zeros(flat.size, dtype=np.bool_)
    whole = flat.size - flat.size % 8
    words = flat[:whole].view(np.uint64)
    for w in range(words.size + 1):
        if w < words.size and not words[w]:
            continue
        stop = flat.size if w == words.size else 8 * w + 8
        for e in range(8 * w, stop):
            if flat[e]:
                a, cell = e // cells, e % cells
                row, col = cell // width, cell % width
                if vertical:
                    row = height - 1 - row
                else:
                    col = width - 1 - col
                out[renamed[a] * cells + row * width + col] = True
    return out
