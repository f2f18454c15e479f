"""One step of the forward pass, and one of a rollout, as compiled loops (numba).

A step of a Breakout scene looks at ~500 firings and changes a few dozen entries; written as
numpy it was ~100 calls on small arrays, ~3 ms a step, most of it call overhead. This kernel
does the same work in one pass over the firings and the candidate entries (its outputs are
:class:`solver.unroll.Step`'s arrays, with the same variable numbering), using scratch arrays
that it leaves as it found them. A rollout step (:func:`solver.rollout.rollout`, a known
action on a known state: aiming makes ~35 rollouts a decision) is the same bookkeeping without
the unknowns.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from schemalang.kernels import radix_sorted
from schemalang.network import ACTIVATE, DEACTIVATE, REWARD

# bits of the per-entry scratch flags: a candidate, and what the step's groundings do to it
_CANDIDATE, _ACT_MUST, _ACT_MAY, _DEACT_MUST, _DEACT_MAY = 1, 2, 4, 8, 16


@njit(cache=True, nogil=True)
def _group_by(keys, n):
    """CSR grouping positions 0..len(keys)-1 by ``keys`` in 0..n-1, stably; -1 keys left out."""
    ptr = np.zeros(n + 1, dtype=np.int64)
    for k in keys:
        if k >= 0:
            ptr[k + 1] += 1
    for i in range(n):
        ptr[i + 1] += ptr[i]
    fill = ptr[:-1].copy()
    idx = np.empty(ptr[n], dtype=np.int64)
    for i in range(keys.size):
        k = keys[i]
        if k >= 0:
            idx[fill[k]] = i
            fill[k] += 1
    return ptr, idx


@njit(cache=True, nogil=True)
def _cells_to_update(entries, mismatched, d, d_mask, cells, cell_mark, room):
    """The distinct cells of the ``entries`` on a member of derived attribute ``d``, then the
    ``mismatched`` cells not among them, marked in ``cell_mark`` (the caller clears it): an
    array with ``room`` free slots at the end, and how many are filled."""
    at = np.empty(entries.size + mismatched.size + room, dtype=np.int64)
    n = 0
    for e in entries:
        if d_mask[d, e // cells] and not cell_mark[e % cells]:
            cell_mark[e % cells] = True
            at[n] = e % cells
            n += 1
    for c in mismatched:
        if not cell_mark[c]:
            cell_mark[c] = True
            at[n] = c
            n += 1
    return at, n


@njit(cache=True, nogil=True)
def _derived_entries(
    moved, derived_now, mismatched, flat_must, flat_may, var_of, cells, d, d_attr, d_negated,
    d_ptr, d_members, d_mask, cell_mark,
):  # fmt: skip
    """Derived attribute ``d`` where a member ``moved`` (its must or may value changed),
    where it was unknown and at the mismatched cells (elsewhere it cannot change): (entries,
    old must, old may, new must, new may), written to the flat states. A presence must be
    true where a member must, may be where one may; an absence must be true where no member
    may be, may be where none must."""
    attr = d_attr[d]
    at, n = _cells_to_update(moved, mismatched, d, d_mask, cells, cell_mark, derived_now.size)
    n_computed = n  # the rest: unknown entries whose members did not move keep their values
    for e in derived_now:
        if e // cells == attr and not cell_mark[e % cells]:
            cell_mark[e % cells] = True
            at[n] = e % cells
            n += 1
    must = np.zeros(n, dtype=np.bool_)
    may = np.zeros(n, dtype=np.bool_)
    for i in range(n_computed):
        for k in range(d_ptr[d], d_ptr[d + 1]):
            m = d_members[k] * cells + at[i]
            must[i] |= flat_must[m]
            may[i] |= flat_may[m]
    if d_negated[d]:
        must[:n_computed], may[:n_computed] = ~may[:n_computed], ~must[:n_computed]
    order = np.argsort(at[:n])
    at = at[order]
    must, may = must[order], may[order]
    entries = attr * cells + at
    old_must = np.empty(n, dtype=np.bool_)
    old_may = np.empty(n, dtype=np.bool_)
    for i in range(n):
        e = entries[i]
        cell_mark[at[i]] = False
        old_must[i] = flat_must[e]
        old_may[i] = old_must[i] or var_of[e] >= 0
        if order[i] >= n_computed:
            must[i], may[i] = flat_must[e], flat_may[e]
        flat_must[e], flat_may[e] = must[i], may[i]
    return entries, old_must, old_may, must, may


@njit(cache=True, nogil=True)
def _folded_clauses(n_g, n_lits, prev_var, stay, p_ptr, h_idx, a_idx, r_ptr, n_act):
    """Clauses the step would take if every gate were emitted (:mod:`solver.encode`'s
    clauses): the action choice, the ``n_g`` gates' equivalences (one clause per literal,
    ``n_lits`` of them, and one), each entry's stay and next-value definitions, the derived
    entries' and the rewards' ORs."""
    total = 1 + n_act * (n_act - 1) // 2 if n_act else 0
    total += n_g + n_lits
    for i in range(stay.size):
        if stay[i] > 0 and stay[i] != prev_var[i]:  # a stay variable of its own
            total += (prev_var[i] > 0) + p_ptr[i + 1] - p_ptr[i] + 1
        total += (stay[i] > 0) + 1
    total += h_idx.size + a_idx.size
    for r in range(r_ptr.size - 1):
        if r_ptr[r + 1] > r_ptr[r]:
            total += r_ptr[r + 1] - r_ptr[r] + 1
    return total


@njit(cache=True, nogil=True)
def advance(
    keys, lits, width, definite, kind, head, action, n_rewards, unknown, unknown_var,
    must_count, flat_must, flat_may, is_derived, d_attr, d_negated, d_ptr, d_members, d_mask,
    mismatched, var_of, flags, next_of, cell_mark, cell_slot, cells, n_act, top,
):  # fmt: skip
    """The transition from the layer whose unknown entries are ``unknown`` (variables
    ``unknown_var``), the step's ``n_act`` actions being variables up to ``top``: the next
    layer written into ``flat_must``/``flat_may``, the step's arrays (see the caller), the
    highest variable now in use and the step's clauses after folding."""
    for i in range(unknown.size):
        var_of[unknown[i]] = i
    # candidates: the layer's unknowns and the heads of firings (a reward has no head entry)
    cand = np.empty(unknown.size + keys.size, dtype=np.int64)
    n_cand = 0
    for e in unknown:
        flags[e] |= _CANDIDATE
        cand[n_cand] = e
        n_cand += 1
    # a firing is certain when its literals are all definitely true and it names no action
    # choice; the others are the step's groundings, their body's ``width`` literals (the
    # first columns of ``lits``) read as layer indices
    g_lits = np.empty((keys.size, width), dtype=var_of.dtype)
    g_schema = np.empty(keys.size, dtype=np.int64)
    g_cell = np.empty(keys.size, dtype=np.int64)
    c_reward = np.zeros(n_rewards, dtype=np.bool_)
    n_g = n_lits = 0  # the groundings, and their literals on unknown entries
    for i in range(keys.size):
        s = keys[i] // cells
        cell = keys[i] - s * cells
        sure = definite[s]
        row_unknown = 0
        for c in range(width):
            v = var_of[lits[i, c]]
            g_lits[n_g, c] = v
            row_unknown += v >= 0
        sure &= row_unknown == 0
        if sure:
            bits = _ACT_MUST | _ACT_MAY if kind[s] == ACTIVATE else _DEACT_MUST | _DEACT_MAY
        else:
            g_schema[n_g], g_cell[n_g] = s, cell
            n_g += 1
            n_lits += row_unknown
            bits = _ACT_MAY if kind[s] == ACTIVATE else _DEACT_MAY
        if kind[s] == REWARD:
            c_reward[head[s]] |= sure
            continue
        e = head[s] * cells + cell
        if flags[e] == 0:
            cand[n_cand] = e
            n_cand += 1
        flags[e] |= bits | _CANDIDATE
    g_lits, g_schema, g_cell = g_lits[:n_g], g_schema[:n_g], g_cell[:n_g]
    # the layer's unknowns are sorted: only the new candidates need sorting
    extra = radix_sorted(cand[unknown.size : n_cand])
    ordered = np.empty(n_cand, dtype=np.int64)
    i = j = 0
    for k in range(n_cand):
        if j >= extra.size or (i < unknown.size and unknown[i] < extra[j]):
            ordered[k] = unknown[i]
            i += 1
        else:
            ordered[k] = extra[j]
            j += 1
    n_derived_now = 0
    for e in ordered:
        n_derived_now += is_derived[e // cells]
    plain = np.empty(n_cand - n_derived_now, dtype=np.int64)
    derived_now = np.empty(n_derived_now, dtype=np.int64)
    a = b = 0
    for e in ordered:
        if is_derived[e // cells]:
            derived_now[b] = e
            b += 1
        else:
            plain[a] = e
            a += 1
    n_plain = plain.size
    was_must = np.empty(n_plain, dtype=np.bool_)
    was_may = np.empty(n_plain, dtype=np.bool_)
    now_must = np.empty(n_plain, dtype=np.bool_)
    now_may = np.empty(n_plain, dtype=np.bool_)
    moved = np.empty(n_plain, dtype=np.int64)
    n_moved = 0
    for i in range(n_plain):
        e, f = plain[i], flags[plain[i]]
        was_must[i] = flat_must[e]
        was_may[i] = was_must[i] or var_of[e] >= 0
        now_must[i] = (was_must[i] and not f & _DEACT_MAY) or f & _ACT_MUST != 0
        now_may[i] = (was_may[i] and not f & _DEACT_MUST) or f & _ACT_MAY != 0
        flat_must[e], flat_may[e] = now_must[i], now_may[i]
        if now_must[i] != was_must[i] or now_may[i] != was_may[i]:
            moved[n_moved] = e
            n_moved += 1
    moved = moved[:n_moved]
    candidates = plain
    for d in range(d_attr.size):
        entries, old_must, old_may, must, may = _derived_entries(
            moved, derived_now, mismatched, flat_must, flat_may, var_of, cells, d, d_attr,
            d_negated, d_ptr, d_members, d_mask, cell_mark,
        )  # fmt: skip
        # one attribute's entries: a block of the sorted candidates
        at = np.searchsorted(candidates, d_attr[d] * cells)
        candidates = np.concatenate((candidates[:at], entries, candidates[at:]))
        was_must = np.concatenate((was_must[:at], old_must, was_must[at:]))
        was_may = np.concatenate((was_may[:at], old_may, was_may[at:]))
        now_must = np.concatenate((now_must[:at], must, now_must[at:]))
        now_may = np.concatenate((now_may[:at], may, now_may[at:]))
    n_c = candidates.size
    new_must_count = must_count.copy()
    n_next = n_changed = 0
    for i in range(n_c):
        new_must_count[candidates[i] // cells] += np.int64(now_must[i]) - np.int64(was_must[i])
        n_next += now_may[i] and not now_must[i]
        n_changed += now_may[i] != was_may[i]
    # the next layer's unknown entries and their previous values
    next_unknown = np.empty(n_next, dtype=np.int64)
    next_attr = np.empty(n_next, dtype=np.int64)
    next_cell = np.empty(n_next, dtype=np.int64)
    prev = np.empty(n_next, dtype=np.int64)
    prev_true = np.empty(n_next, dtype=np.bool_)
    changed = np.empty(n_changed, dtype=np.int64)
    j = m = 0
    for i in range(n_c):
        e = candidates[i]
        if now_may[i] != was_may[i]:
            changed[m] = e
            m += 1
        if now_may[i] and not now_must[i]:
            attr = e // cells
            derived = is_derived[attr]
            next_unknown[j], next_attr[j], next_cell[j] = e, attr, e - attr * cells
            prev[j] = -1 if derived else var_of[e]
            prev_true[j] = was_must[i] and not derived
            next_of[e] = j
            j += 1
    g_var = np.arange(top + 1, top + 1 + n_g)
    top += n_g
    x_var = np.arange(top + 1, top + 1 + n_next)
    top += n_next
    # the groundings that can switch each next-layer entry off (P) and on (H)
    p_target = np.full(n_g, -1, dtype=np.int64)
    h_target = np.full(n_g, -1, dtype=np.int64)
    g_action = np.empty(n_g, dtype=np.int64)
    for i in range(n_g):
        s = g_schema[i]
        g_action[i] = action[s]
        n_lits += action[s] >= 0
        if kind[s] == ACTIVATE:
            h_target[i] = next_of[head[s] * cells + g_cell[i]]
        elif kind[s] == DEACTIVATE:
            p_target[i] = next_of[head[s] * cells + g_cell[i]]
    p_ptr, p_idx = _group_by(p_target, n_next)
    h_ptr, h_idx = _group_by(h_target, n_next)
    # stay: constant false, the previous entry's variable (nothing can switch it off), or new
    stay = np.zeros(n_next, dtype=np.int64)
    for i in range(n_next):
        e = next_unknown[i]
        next_of[e] = -1
        if not (prev[i] >= 0 or prev_true[i]) or flags[e] & _DEACT_MUST:
            continue
        if prev[i] >= 0 and p_ptr[i + 1] == p_ptr[i]:
            stay[i] = unknown_var[prev[i]]
        else:
            top += 1
            stay[i] = top
    # a derived entry's members: the unknown entries of its members in its cell
    member_owner = np.full(n_next, -1, dtype=np.int64)
    n_pairs = 0
    pair_owner = np.empty(0, dtype=np.int64)
    pair_member = np.empty(0, dtype=np.int64)
    for d in range(d_attr.size):
        any_owner = False
        for i in range(n_next):
            if next_attr[i] == d_attr[d]:
                cell_slot[next_cell[i]] = i
                any_owner = True
        if not any_owner:
            continue
        member_owner[:] = -1
        count = 0
        for i in range(n_next):
            if d_mask[d, next_attr[i]]:
                member_owner[i] = cell_slot[next_cell[i]]
                count += member_owner[i] >= 0
        for i in range(n_next):
            if next_attr[i] == d_attr[d]:
                cell_slot[next_cell[i]] = -1
        grown_owner = np.empty(n_pairs + count, dtype=np.int64)
        grown_member = np.empty(n_pairs + count, dtype=np.int64)
        grown_owner[:n_pairs] = pair_owner
        grown_member[:n_pairs] = pair_member
        for i in range(n_next):
            if member_owner[i] >= 0:
                grown_owner[n_pairs] = member_owner[i]
                grown_member[n_pairs] = i
                n_pairs += 1
        pair_owner, pair_member = grown_owner, grown_member
    a_ptr, a_pos = _group_by(pair_owner, n_next)
    a_idx = pair_member[a_pos]
    # rewards: certain where a certain grounding gives it, else a variable where one may
    reward_var = np.full(n_rewards, -1, dtype=np.int64)
    r_key = np.full(n_g, -1, dtype=np.int64)
    for i in range(n_g):
        if kind[g_schema[i]] == REWARD:
            r_key[i] = head[g_schema[i]]
    r_ptr, r_idx = _group_by(r_key, n_rewards)
    for r in range(n_rewards):
        if c_reward[r]:
            reward_var[r] = -2
        elif r_ptr[r + 1] > r_ptr[r]:
            top += 1
            reward_var[r] = top
    prev_var = np.zeros(n_next, dtype=np.int64)
    for i in range(n_next):
        if prev[i] >= 0:
            prev_var[i] = unknown_var[prev[i]]
    folded = _folded_clauses(n_g, n_lits, prev_var, stay, p_ptr, h_idx, a_idx, r_ptr, n_act)
    for i in range(n_cand):
        flags[cand[i]] = 0
    for e in unknown:
        var_of[e] = -1
    return (
        g_schema, g_cell, g_var, g_action, g_lits, prev, prev_true, stay, p_ptr, p_idx, h_ptr,
        h_idx, a_ptr, a_idx, reward_var, r_ptr, r_idx, next_unknown, x_var, new_must_count,
        changed, top, folded,
    )  # fmt: skip


@njit(cache=True, nogil=True)
def rollout_step(
    keys, action, mismatched, flat, allowed, kind, head, n_rewards, d_attr, d_negated, d_ptr,
    d_members, d_mask, flags, cell_mark, cells,
):  # fmt: skip
    """The firings ``keys`` of the state ``flat`` under ``action`` applied to it in place, as
    ``Network.predict`` does: the entries that changed (sorted; derived ones included) and
    the rewards given. An activation wins over a deactivation of the same entry. The
    arguments from ``allowed`` on are the same at every step of a rollout."""
    reward = np.zeros(n_rewards, dtype=np.bool_)
    touched = np.empty(keys.size, dtype=np.int64)
    n = 0
    for key in keys:
        s = key // cells
        if allowed[s] != -1 and allowed[s] != action:
            continue
        if kind[s] == REWARD:
            reward[head[s]] = True
            continue
        e = head[s] * cells + key - s * cells
        if flags[e] == 0:
            touched[n] = e
            n += 1
        flags[e] |= _ACT_MAY if kind[s] == ACTIVATE else _DEACT_MAY
    touched = radix_sorted(touched[:n])
    changed = np.empty(n, dtype=np.int64)
    m = 0
    for e in touched:
        value = flags[e] & _ACT_MAY != 0 or (flat[e] and not flags[e] & _DEACT_MAY)
        flags[e] = 0
        if value != flat[e]:
            flat[e] = value
            changed[m] = e
            m += 1
    changed = base = changed[:m]
    # derived attributes where a member changed (no member is derived: any order will do)
    for d in range(d_attr.size):
        at, k = _cells_to_update(base, mismatched, d, d_mask, cells, cell_mark, 0)
        moved = np.empty(k, dtype=np.int64)
        j = 0
        for i in range(k):
            c = at[i]
            cell_mark[c] = False
            held = False
            for q in range(d_ptr[d], d_ptr[d + 1]):
                if flat[d_members[q] * cells + c]:
                    held = True
                    break
            entry = d_attr[d] * cells + c
            if flat[entry] != (held != d_negated[d]):  # its value: held, negated for an absence
                moved[j] = entry
                j += 1
        for i in range(j):
            flat[moved[i]] = not flat[moved[i]]
        if j:
            changed = np.concatenate((changed, moved[:j]))
    if changed.size > base.size:
        changed = radix_sorted(changed)
    return changed, reward
