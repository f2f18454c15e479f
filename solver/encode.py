"""CNF for an unrolled network, emitted lazily: only the cone of influence of what is queried.

Every gate is a full equivalence (Tseitin), so unit propagation alone simulates the world once
the actions are fixed (DESIGN §7):

    g  <-> AND(literals, action)            one binary per literal, one long clause
    st <-> x(t) AND NOT OR(P)               binaries, one long clause (x(t) may be constant true)
    x' <-> st OR OR(H)                      binaries, the explanatory frame axiom
    d' <-> OR(its members in its cell)      a derived attribute; NOT OR for an absence
    r  <-> OR(reward groundings)
    exactly one action per step

Groundings with the same body and action (schemas for the parts of one event: a ball's move, its
colour's, its velocity's) share one gate variable. A variable's defining clauses do not depend on
the query, so the encoder keeps, per step, which gates it has emitted and, asked for new targets,
walks back only through gates not yet emitted.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from schemalang.solver.unroll import Step, Unrolled, prev_vars, take

from schemalang.kernels import clause_groups, first_equal_rows, number_solver_ids

Clause = list[int]


def _strip(matrix: np.ndarray) -> list[Clause]:
    """Rows of a zero-padded clause matrix as clauses (zeros dropped), grouped by length."""
    literals, lengths, counts = clause_groups(matrix)
    if lengths.size == 1 and lengths[0] == matrix.shape[1]:
        return matrix.tolist()
    clauses: list[Clause] = []
    at = 0
    for n, rows in zip(lengths.tolist(), counts.tolist(), strict=True):
        if n:
            clauses += literals[at : at + n * rows].reshape(rows, n).tolist()
        else:
            clauses += [[] for _ in range(rows)]
        at += n * rows
    return clauses


def _members(ptr: np.ndarray, idx: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For CSR (ptr, idx), the (row position, member) pairs of ``rows``."""
    counts = ptr[rows + 1] - ptr[rows]
    owner = np.repeat(np.arange(rows.size), counts)
    starts = np.repeat(ptr[rows] - np.cumsum(counts) + counts, counts)
    return owner, idx[starts + np.arange(owner.size)] if owner.size else idx[:0]


def _padded(owner: np.ndarray, values: np.ndarray, n_rows: int) -> np.ndarray:
    """Values grouped by owner into a zero-padded (n_rows, max count) matrix."""
    counts = np.bincount(owner, minlength=n_rows)
    width = int(counts.max()) if counts.size else 0
    out = np.zeros((n_rows, width), dtype=np.int64)
    if owner.size:
        order = np.argsort(owner, kind="stable")
        start = np.cumsum(counts) - counts
        slot = np.arange(owner.size) - np.repeat(start, counts)
        out[owner[order], slot] = values[order]
    return out


class VarMap:
    """Solver variables, numbered densely in the order they are first emitted.

    The unrolled network numbers every unknown it found, most of which no query ever needs;
    handing those ids to the solver would make every model as long as the whole unrolling.
    """

    def __init__(self):
        # sized by the highest id numbered, not by the unrolling's id space (millions of
        # ids, most never emitted: zeroing that much again per decision cost ~5 ms)
        self.to_solver = np.zeros(1, dtype=np.int64)
        self.top = 0

    def _cover(self, highest: int) -> None:
        if highest >= self.to_solver.size:
            grown = np.zeros(max(highest + 1, 2 * self.to_solver.size), dtype=np.int64)
            grown[: self.to_solver.size] = self.to_solver
            self.to_solver = grown

    def lookup(self, ids: np.ndarray) -> np.ndarray:
        """The solver ids of positive network ids, 0 for those not numbered."""
        ids = np.asarray(ids, dtype=np.int64)
        inside = ids < self.to_solver.size
        return np.where(inside, self.to_solver[np.where(inside, ids, 0)], 0)

    def alias(self, ids: np.ndarray, targets: np.ndarray) -> None:
        """Give the network ids ``ids`` the solver variables of ``targets`` (numbered already)."""
        if ids.size:
            self._cover(int(ids.max()))
            self.to_solver[ids] = self.to_solver[targets]

    def fresh(self) -> int:
        """A new solver variable for an encoding auxiliary."""
        self.top += 1
        return self.top

    def map(self, ids: np.ndarray) -> np.ndarray:
        """Signed network ids (0 = padding) to signed solver ids, numbering new ones."""
        flat = ids.reshape(-1)
        mapped, top = number_solver_ids(flat, self.to_solver, self.top)
        if top < 0:
            self._cover(int(np.abs(flat).max()))
            mapped, top = number_solver_ids(flat, self.to_solver, self.top)
        self.top = top
        return mapped.reshape(ids.shape)


class Encoder:
    """Emits the clauses of ``unrolled`` that queried variables depend on, each gate once."""

    def __init__(self, unrolled: Unrolled, sink: Callable[[list[Clause]], None]):
        self.u = unrolled
        self.sink = sink
        self.vars = VarMap()
        self.n_clauses = 0
        self._g_done: list[np.ndarray] = []  # per step built: which gates were emitted
        self._x_done: list[np.ndarray] = []  # per layer
        self._r_done: list[np.ndarray] = []
        self._actions_done: list[bool] = []
        self.sync()

    def sync(self) -> None:
        """Take in the steps the unrolling has built since the last call."""
        u = self.u
        for step in u.steps[len(self._g_done) :]:
            self._g_done.append(np.zeros(step.g_var.size, dtype=bool))
            self._r_done.append(np.zeros(len(step.reward_var), dtype=bool))
            self._actions_done.append(False)
        for layer in u.layers[len(self._x_done) :]:
            self._x_done.append(np.zeros(layer.unknown.size, dtype=bool))

    def _emit(self, clauses: list[Clause]) -> None:
        if clauses:
            self.n_clauses += len(clauses)
            self.sink(clauses)

    def _emit_matrix(self, matrix: np.ndarray) -> None:
        """Clauses as the rows of a zero-padded matrix of network ids."""
        if matrix.size:
            self._emit(_strip(self.vars.map(matrix)))

    def _emit_pairs(self, a: np.ndarray, b: np.ndarray) -> None:
        if a.size:
            self._emit_matrix(np.stack((a, b), axis=1))

    # ------------------------------------------------------------------ public
    def actions_upto(self, horizon: int) -> None:
        """Exactly one action per step for steps 0..horizon-1."""
        self.sync()
        for t in [t for t in range(horizon) if not self._actions_done[t]]:
            acts = self.vars.map(self.u.steps[t].actions).tolist()
            if len(acts) > 1:
                clauses = [acts] + [[-a, -b] for i, a in enumerate(acts) for b in acts[i + 1 :]]
                self._emit(clauses)
            elif acts:
                self._emit([acts])
            self._actions_done[t] = True

    def encoded_entries(self, t: int) -> np.ndarray:
        """Positions (in layer t's unknowns) of the entries whose gates have been emitted."""
        return np.flatnonzero(self._x_done[t])

    def rewards(self, reward: int, steps: range) -> None:
        """Define reward ``reward`` at each step in ``steps`` (1-based: after step t-1's action)."""
        self.sync()
        need_x = [np.zeros(layer.unknown.size, dtype=bool) for layer in self.u.layers]
        need_g = [np.zeros(s.g_var.size, dtype=bool) for s in self.u.steps]
        latest = 0
        for t in steps:
            step = self.u.steps[t - 1]
            if step.reward_var[reward] > 0 and not self._r_done[t - 1][reward]:
                need_g[t - 1][step.reward_groundings[reward]] = True
                latest = max(latest, t)
        if latest == 0:
            return
        self.actions_upto(latest)
        self._cone(need_x, need_g, latest)
        for t in steps:
            step = self.u.steps[t - 1]
            var = int(step.reward_var[reward])
            if var > 0 and not self._r_done[t - 1][reward]:
                members = step.g_var[step.reward_groundings[reward]]
                self._emit_pairs(-members, np.full(members.size, var))
                self._emit_matrix(np.concatenate(([-var], members))[None, :])
                self._r_done[t - 1][reward] = True

    def entries(self, t: int, positions: np.ndarray) -> None:
        """Define layer t's unknown entries at ``positions`` (and all they depend on)."""
        self.sync()
        need_x = [np.zeros(layer.unknown.size, dtype=bool) for layer in self.u.layers]
        need_g = [np.zeros(s.g_var.size, dtype=bool) for s in self.u.steps]
        need_x[t][positions] = True
        if t and not self._x_done[t][positions].all():
            self.actions_upto(t)
            self._cone(need_x, need_g, t)

    # ------------------------------------------------------------------ the cone
    def _cone(self, need_x: list[np.ndarray], need_g: list[np.ndarray], latest: int) -> None:
        """Walk back from step ``latest``, marking and emitting every gate not yet emitted."""
        for t in range(latest, 0, -1):
            step = self.u.steps[t - 1]
            derived = np.flatnonzero(need_x[t] & ~self._x_done[t] & (np.diff(step.a_ptr) > 0))
            need_x[t][_members(step.a_ptr, step.a_idx, derived)[1]] = True  # the same layer
            x_new = np.flatnonzero(need_x[t] & ~self._x_done[t])
            if x_new.size:
                _, p = _members(step.p_ptr, step.p_idx, x_new)
                _, h = _members(step.h_ptr, step.h_idx, x_new)
                need_g[t - 1][p] = True
                need_g[t - 1][h] = True
                prev = step.prev[x_new]
                need_x[t - 1][prev[prev >= 0]] = True
            g_new = np.flatnonzero(need_g[t - 1] & ~self._g_done[t - 1])
            if g_new.size:
                lits = step.g_lits[g_new]
                need_x[t - 1][lits[lits >= 0]] = True
            self._emit_groundings(t - 1, g_new)
            self._emit_entries(t - 1, x_new)
            self._g_done[t - 1][g_new] = True
            self._x_done[t][x_new] = True

    def _emit_groundings(self, t: int, g: np.ndarray) -> None:
        if not g.size:
            return
        step: Step = self.u.steps[t]
        layer_var = self.u.layers[t].var
        lits = step.g_lits[g]
        body = take(layer_var, lits)
        act_var = take(step.actions, step.g_action[g])
        body = np.concatenate((body, act_var[:, None]), axis=1)
        # groundings of schemas with the same body (a ball's move and its colour's) are one
        # gate: a fifth of a large cone's gates
        first = first_equal_rows(body)
        own = first == np.arange(g.size)
        gate = step.g_var[g]
        body_own, gate_own = body[own], gate[own]
        rows, cols = np.nonzero(body_own)
        self._emit_pairs(-gate_own[rows], body_own[rows, cols])
        self._emit_matrix(np.concatenate((gate_own[:, None], -body_own), axis=1))
        self.vars.alias(gate[~own], gate[first[~own]])

    def _emit_entries(self, t: int, x: np.ndarray) -> None:
        """Stay and successor gates of layer t+1's entries ``x``."""
        if not x.size:
            return
        step: Step = self.u.steps[t]
        derived = np.diff(step.a_ptr)[x] > 0
        self._emit_derived(t, x[derived])
        x = x[~derived]
        x_var = self.u.layers[t + 1].var[x]
        stay = step.stay[x]
        prev_var = prev_vars(step, self.u.layers[t].var)[x]
        p_owner, p = _members(step.p_ptr, step.p_idx, x)
        h_owner, h = _members(step.h_ptr, step.h_idx, x)
        p_var, h_var = step.g_var[p], step.g_var[h]
        # stay <-> prev AND NOT OR(P), only where stay is its own variable
        own = (stay > 0) & (stay != prev_var)
        own_p = own[p_owner]
        self._emit_pairs(-stay[own & (prev_var > 0)], prev_var[own & (prev_var > 0)])
        self._emit_pairs(-stay[p_owner[own_p]], -p_var[own_p])
        long_p = _padded(p_owner[own_p], p_var[own_p], x.size)[own]
        self._emit_matrix(np.concatenate((stay[own, None], -prev_var[own, None], long_p), axis=1))
        # x' <-> stay OR OR(H)
        self._emit_pairs(-h_var, x_var[h_owner])
        has_stay = stay > 0
        self._emit_pairs(-stay[has_stay], x_var[has_stay])
        long_h = _padded(h_owner, h_var, x.size)
        self._emit_matrix(np.concatenate((-x_var[:, None], stay[:, None], long_h), axis=1))

    def _emit_derived(self, t: int, x: np.ndarray) -> None:
        """d' <-> OR(its members' unknown entries in its cell) (NOT OR for an absence), for
        layer t+1's derived entries ``x``."""
        if not x.size:
            return
        step: Step = self.u.steps[t]
        layer = self.u.layers[t + 1]
        negated = np.zeros(len(self.u.network.attributes), dtype=bool)
        negated[[d.attribute for d in self.u.network.derived if d.negated]] = True
        # signed so that the gate reads d <-> OR(members): an absence's d is the negation
        d_var = np.where(negated[layer.unknown[x] // self.u.cells], -1, 1) * layer.var[x]
        owner, members = _members(step.a_ptr, step.a_idx, x)
        self._emit_pairs(d_var[owner], -layer.var[members])
        long = _padded(owner, layer.var[members], x.size)
        self._emit_matrix(np.concatenate((-d_var[:, None], long), axis=1))
