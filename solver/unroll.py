"""The schema network unrolled over a horizon from an observed state, with what is decided folded.

The forward pass is the paper's max-product pass with 0/1 factors, which is ternary (0/1/unknown)
simulation with the actions unknown (DESIGN §7). A state is kept as ``must`` (true whatever the
actions) plus the sorted flat indices of the entries that are unknown; everything else is false.
Because every literal is positive, a schema *may* fire where its body holds in the "may be true"
state (any action) and *must* fire where its body holds in the ``must`` state and it names no
action. Only the groundings and entries left unknown get SAT variables; their gates are recorded
here, per step, as index arrays that :mod:`solver.encode` turns into clauses.

Variables have arithmetic ids, allocated step by step: the step's actions, its unknown
groundings, then the next layer's unknown entries, their "stay" variables and the rewards.
"""

from __future__ import annotations

import functools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from schemalang.solver.step_kernel import advance

from schemalang.kernels import update_firings
from schemalang.network import DEACTIVATE, REWARD, Network


@dataclass
class Layer:
    """The state at step t: the entries (flat ``attribute*cells + cell``) left unknown."""

    unknown: np.ndarray  # sorted flat indices
    var: np.ndarray  # SAT variable of each unknown entry
    must_count: np.ndarray  # per attribute, its entries true whatever the actions


@dataclass
class Step:
    """The transition from layer t to layer t+1: unknown groundings and the gates they feed."""

    actions: np.ndarray  # one variable per action (empty when the network has none)
    g_schema: np.ndarray  # schema id of each unknown grounding
    g_cell: np.ndarray  # its target cell (row * width + col)
    g_var: np.ndarray  # its gate variable
    g_action: np.ndarray  # action index it requires, or -1
    g_lits: np.ndarray  # (n, width): index into layer t's unknown entries, -1 = constant true
    # layer t+1's unknown entries: previous value (index into layer t, -1 = constant), and
    # whether that constant is true; stay variable (0 = constant false; prev var if no P)
    prev: np.ndarray
    prev_true: np.ndarray
    stay: np.ndarray
    # groundings that can switch each entry off (P) and on (H): CSR over layer t+1's entries
    p_ptr: np.ndarray
    p_idx: np.ndarray
    h_ptr: np.ndarray
    h_idx: np.ndarray
    # a derived attribute's entries: its members' unknown entries in the same cell, which it
    # is the OR (presence) or NOR (absence) of (CSR over layer t+1's entries; empty for others)
    a_ptr: np.ndarray
    a_idx: np.ndarray
    # per reward: -1 constant false, -2 constant true, else its variable; and its groundings
    reward_var: np.ndarray
    reward_groundings: list[np.ndarray] = field(default_factory=list)
    folded_clauses: int = 0  # its clauses after folding, as if every gate were emitted


def take(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``values[index]`` where ``index >= 0``, and 0 where it is -1 (a constant)."""
    if not values.size:
        return np.zeros(index.shape, dtype=np.int64)
    return np.where(index >= 0, values[np.maximum(index, 0)], 0)


def prev_vars(step: Step, previous_layer_var: np.ndarray) -> np.ndarray:
    """Each next-layer entry's previous value as a variable (0 where it was a constant)."""
    return take(previous_layer_var, step.prev)


def extended_flat(state: np.ndarray) -> np.ndarray:
    """The state as one flat array with the two constant slots of :class:`Firings` after it."""
    return np.concatenate((state.reshape(-1), [True, False]))


class Firings:
    """The groundings whose body holds in a state (in the forward pass: the "may be true"
    state), action literals aside, kept as sorted keys ``schema * cells + cell`` with their
    literals' flat entries, and updated from the entries
    whose value changed: a grounding none of whose literals changed fires as it did (most of a
    frame never changes). Literal entries index an extended state whose slot ``TRUE`` is always
    true (padding, or beyond the screen reading true) and ``FALSE`` always false."""

    def __init__(self, network: Network, state: np.ndarray):
        self.network = network
        n_attr, height, width = state.shape
        self.cells, self.width, self.height, self.n_attr = height * width, width, height, n_attr
        self.TRUE, self.FALSE = n_attr * self.cells, n_attr * self.cells + 1
        self.lit_attr, self.lit_drow, self.lit_dcol = self._literal_tables(network)
        self.body_width = network.lit_attr.shape[1]  # the first columns: the schemas' bodies
        # literals in the order a re-evaluation tests them: rarest attribute in ``state`` first,
        # so that most candidates are rejected on the first column
        self.true_count = np.bincount(np.flatnonzero(state) // self.cells, minlength=n_attr)
        counts = np.append(self.true_count, 0)
        rarity = np.where(self.lit_attr < n_attr, counts[self.lit_attr], np.iinfo(np.int64).max)
        by_rarity = np.argsort(rarity, axis=1, kind="stable")
        self.test_attr = np.take_along_axis(self.lit_attr, by_rarity, axis=1)
        self.test_drow = np.take_along_axis(self.lit_drow, by_rarity, axis=1)
        self.test_dcol = np.take_along_axis(self.lit_dcol, by_rarity, axis=1)
        self._index_occurrences()
        self.beyond = np.where(np.append(network.outside, True), self.TRUE, self.FALSE)
        fired = network.fire_schemas(state, np.arange(len(network.schemas)))
        keys = np.sort(fired.schema * self.cells + fired.row * width + fired.col)
        lits = self.literals(keys)
        holds = extended_flat(state)[lits].all(axis=1)  # the tables' own literals, if any
        self.keys, self.lits = keys[holds], lits[holds]
        # shared by copies, so two threads must not update copies at once; all false between updates
        self._scratch = np.zeros(self.FALSE + 1, dtype=bool)
        # what every update passes the kernel, gathered once (a rollout updates at every step)
        self._tables = (
            self._scratch,
            self.n_attr,
            self.cells,
            self.width,
            self.height,
            self.occ_ptr,
            self.occ_schema,
            self.occ_drow,
            self.occ_dcol,
            self.group_ptr,
            self.group_attr,
            self.group_first,
            self.gate_drow,
            self.gate_dcol,
            self.gate_first,
            self.test_attr,
            self.test_drow,
            self.test_dcol,
            self.lit_attr,
            self.lit_drow,
            self.lit_dcol,
            self.beyond,
        )

    @staticmethod
    def _literal_tables(network: Network) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per schema, the (attribute, row offset, column offset) of the literals a grounding
        needs to be kept: the network's own (padded with ``n_attr``, always true)."""
        return network.lit_attr, network.lit_drow, network.lit_dcol

    def _index_occurrences(self) -> None:
        """Every literal occurrence by attribute (``occ_*``, ``occ_ptr``), and within an
        attribute grouped by its *gate*: the first other literal its schema tests, at its
        offset from the occurrence's entry (``gate_*``, ``gate_first`` per gate into the
        occurrences). An entry that turns true makes its occurrences candidates; one read of a
        gate's entry rejects all of the gate's (a paddle move turns ~60 entries true, whose
        ~9,000 occurrences share ~3,300 gates). The gates of an attribute come in groups of
        one gate attribute (``group_attr``, ``group_ptr`` per attribute, ``group_first`` per
        group into the gates): a group whose attribute is nowhere true is passed over whole
        (three of five gates a Juggling step visits)."""
        n_attr = self.n_attr
        k, j = np.nonzero(self.lit_attr < n_attr)
        attr, drow, dcol = self.lit_attr[k, j], self.lit_drow[k, j], self.lit_dcol[k, j]
        tests = np.stack([self.test_attr, self.test_drow, self.test_dcol])  # (3, schemas, width)
        tests = np.concatenate([tests, np.zeros((3, len(tests[0]), 1), np.int64)], axis=2)
        tests[0, :, -1] = n_attr  # a schema with one literal: its gate is always true
        first = tests[:, k, 0]
        column = ((first[0] == attr) & (first[1] == drow) & (first[2] == dcol)).astype(np.int64)
        gate = tests[:, k, column]
        gate_attr, gate_drow, gate_dcol = gate[0], gate[1] - drow, gate[2] - dcol
        order = np.lexsort((gate_dcol, gate_drow, gate_attr, attr))
        self.occ_schema, self.occ_drow, self.occ_dcol = k[order], drow[order], dcol[order]
        self.occ_ptr = np.zeros(n_attr + 1, dtype=np.int64)
        np.cumsum(np.bincount(attr, minlength=n_attr), out=self.occ_ptr[1:])
        keys = np.stack([attr, gate_attr, gate_drow, gate_dcol])[:, order]
        # a run starts at the first occurrence, if there is one (a network may have no schema)
        starts = np.flatnonzero(np.r_[attr.size > 0, (keys[:, 1:] != keys[:, :-1]).any(axis=0)])
        self.gate_drow, self.gate_dcol = keys[2:, starts]
        self.gate_first = np.append(starts, attr.size)
        owner, gate_attr = keys[:2, starts]
        groups = np.flatnonzero(
            np.r_[starts.size > 0, (owner[1:] != owner[:-1]) | (gate_attr[1:] != gate_attr[:-1])]
        )
        self.group_attr = gate_attr[groups]
        self.group_first = np.append(groups, starts.size)
        self.group_ptr = np.searchsorted(owner[groups], np.arange(n_attr + 1))

    def copy(self) -> Firings:
        """An independent copy (updates replace the arrays, never write into them). Its
        attributes copied by hand: ``copy.copy`` took 6 us a copy through the pickle
        protocol against 2, and a rollout copies the firings at every step."""
        twin = object.__new__(type(self))
        twin.__dict__.update(self.__dict__)
        return twin

    def literals(self, keys: np.ndarray) -> np.ndarray:
        """(n, width) extended flat entries of the literals of the groundings ``keys``."""
        n_attr, cells, width = self.n_attr, self.cells, self.width
        schema, target = np.divmod(keys, cells)
        attrs = self.lit_attr[schema]
        rows = (target // width)[:, None] + self.lit_drow[schema]
        cols = (target % width)[:, None] + self.lit_dcol[schema]
        on_screen = (rows >= 0) & (rows < self.height) & (cols >= 0) & (cols < width)
        real = attrs < n_attr
        beyond = np.where(np.append(self.network.outside, True)[attrs], self.TRUE, self.FALSE)
        flat = np.where(on_screen & real, attrs * cells + rows * width + cols, beyond)
        index_type = np.int32 if self.FALSE < 2**31 else np.int64
        return np.where(real, flat, self.TRUE).astype(index_type)

    def update(self, changed: np.ndarray, flat: np.ndarray) -> None:
        """Follow the ``changed`` entries (``flat`` holds their new values): a grounding with a
        literal on an entry that turned false stops firing; one with a literal on an entry that
        turned true may start (it cannot have fired before)."""
        if not changed.size:
            return
        self.keys, self.lits, self.true_count = update_firings(
            changed.astype(np.int64, copy=False),
            flat,
            self.keys,
            self.lits,
            self.true_count,
            *self._tables,
        )


class EffectiveFirings(Firings):
    """The firings that can change a state: those of :class:`Firings` but for a deactivation
    of an entry that is false already (``a(c, t) ∧ ¬Deact`` is false whatever it does, and in
    the forward pass an entry false in the "may be true" state is false in every world), kept
    out by reading the head entry as one more literal, after the body's. A ball's
    ``moving[vx,vy]@(dx,dy) -> not brick[i,j]`` groundings over empty cells were half of a
    Juggling state's firings, and each ball step stopped and started some 440 of them; in the
    forward pass they were gates of the encoding that switched nothing."""

    @staticmethod
    def _literal_tables(network: Network) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n_attr = len(network.attributes)
        deactivation = network.head_kind == DEACTIVATE
        head = np.where(deactivation, network.head_index, n_attr)[:, None]
        at_target = np.zeros_like(head)
        return (
            np.hstack((network.lit_attr, head)),
            np.hstack((network.lit_drow, at_target)),
            np.hstack((network.lit_dcol, at_target)),
        )


class StepScratch:
    """The per-entry work arrays of the compiled steps (:func:`advance`, and ``rollout_step``
    for rollouts), which leave them as they found them (-1 or false): unrollings and rollouts
    in one thread share one set, since allocating them (~20 MB for a Standard frame) cost
    more than a cheap decision's whole forward pass."""

    _local = threading.local()

    def __init__(self, n_entries: int, cells: int):
        self.shape = (n_entries, cells)
        self.arrays = (
            np.full(n_entries + 2, -1, dtype=np.int32),  # entry -> its index in the layer
            np.zeros(n_entries, dtype=np.uint8),  # what the step's groundings do to an entry
            np.full(n_entries, -1, dtype=np.int32),  # entry -> its index in the next layer
            np.zeros(cells, dtype=bool),
            np.full(cells, -1, dtype=np.int64),
        )

    @classmethod
    def for_thread(cls, n_entries: int, cells: int) -> StepScratch:
        """This thread's scratch for states of that size (one size kept at a time)."""
        scratch = getattr(cls._local, "scratch", None)
        if scratch is None or scratch.shape != (n_entries, cells):
            scratch = cls._local.scratch = cls(n_entries, cells)
        return scratch


def _naive_clauses_per_step(network: Network, cells: int) -> int:
    """Clauses one step of the unfolded grounding would have (every schema at every cell)."""
    n_attr = len(network.attributes)
    body = network.n_literals + (network.action >= 0)
    gates = int((body + 1).sum()) * cells
    kind, head = network.head_kind, network.head_index
    per_attr = np.bincount(head[kind != REWARD], minlength=n_attr)
    # stay: (not st or x), one per deactivation, the long one; next: one per activation, two
    frames = (int(per_attr.sum()) + 5 * n_attr) * cells
    rewards = int((kind == REWARD).sum()) * cells + len(network.rewards)
    n_act = len(network.actions)
    return gates + frames + rewards + 1 + n_act * (n_act - 1) // 2


MAX_GROUNDINGS = 4_000_000  # unknown groundings kept in all (~150 bytes each)


class Unrolled:
    """The network unrolled from a state, one step at a time as queries reach further.

    ``steps[t]`` is the transition from ``layers[t]`` to ``layers[t+1]``; :meth:`extend` adds
    steps up to the requested horizon. When the unknown groundings would pass
    ``max_groundings``, the unrolling stops for good at the last step built (``cut``): memory is
    bounded, and queries are answered for the horizon that was unrolled (an imprecise model can
    make the unknown region explode over long horizons). A deadline given to :meth:`extend`
    only stops that call (``out_of_time`` records that one did).
    """

    def __init__(
        self,
        network: Network,
        state: np.ndarray,
        horizon: int,
        max_groundings: int = MAX_GROUNDINGS,
        firings: Firings | None = None,
    ):
        network._check_state(state)
        self.network = network
        self.shape = state.shape
        self.requested = horizon  # the horizon asked for
        self.max_groundings = max_groundings
        self.cut = False
        self.out_of_time = False  # whether a deadline ever stopped an extension
        self.seconds = 0.0  # time spent unrolling
        self.firings_seen = 0  # groundings the steps built looked at (their work)
        n_attr, height, width = state.shape
        self.cells = cells = height * width
        n_act = len(network.actions)
        # with a single action (or none) the action literals are decided too
        self._definite = np.ones(len(network.schemas), bool) if n_act <= 1 else network.action < 0
        self._must = extended_flat(state)
        self._may = self._must.copy()
        # ``firings`` of ``state`` given by the caller save the full evaluation (it is updated)
        self._firings = firings if firings is not None else EffectiveFirings(network, state)
        must_count = state.reshape(n_attr, -1).sum(axis=1, dtype=np.int64)
        self.layers = [Layer(np.zeros(0, np.int64), np.zeros(0, np.int64), must_count)]
        self.steps: list[Step] = []
        self.top = 0  # the highest variable id in use
        self._mismatched = network.derived_mismatches(self._must, cells)  # set right in step 1
        self._scratch = StepScratch.for_thread(n_attr * cells, cells)
        self._derived = derived_arrays(network)
        self._kept = 0
        self._naive_per_step = _naive_clauses_per_step(network, cells)

    @property
    def horizon(self) -> int:
        """The horizon this unrolling answers for: the requested one unless it was cut."""
        return len(self.steps) if self.cut else self.requested

    @property
    def naive_clauses(self) -> int:
        """Clauses of the full grounding of the steps built, with nothing folded."""
        return self._naive_per_step * len(self.steps)

    @property
    def folded_clauses(self) -> int:
        """Clauses of the steps built after folding, as if every gate were emitted."""
        return sum(step.folded_clauses for step in self.steps)

    def extend(self, t: int, out_of_time: Callable[[], bool] | None = None) -> int:
        """Unroll up to step ``t`` (at most the requested horizon); the steps now built.

        No further step is built once ``out_of_time()`` is true (one step always is)."""
        start = time.perf_counter()
        try:
            while len(self.steps) < min(t, self.requested) and not self.cut:
                if out_of_time is not None and self.steps and out_of_time():
                    self.out_of_time = True
                    break
                if self._kept + self._firings.keys.size > self.max_groundings:
                    self.cut = True  # a step's unknown groundings are a subset of its firings
                else:
                    self._advance()
        finally:
            self.seconds += time.perf_counter() - start
        return len(self.steps)

    def reward_status(self, reward: int) -> np.ndarray:
        """Per step built: 0 impossible, 1 certain, 2 depends on the actions."""
        codes = np.array([s.reward_var[reward] for s in self.steps], dtype=np.int64)
        return np.where(codes == -1, 0, np.where(codes == -2, 1, 2))

    def _advance(self) -> None:
        network, firings, layer = self.network, self._firings, self.layers[-1]
        self.firings_seen += firings.keys.size
        n_act = len(network.actions)
        actions = np.arange(self.top + 1, self.top + 1 + n_act, dtype=np.int64)
        (
            g_schema, g_cell, g_var, g_action, g_lits, prev, prev_true, stay, p_ptr, p_idx,
            h_ptr, h_idx, a_ptr, a_idx, reward_var, r_ptr, r_idx, next_unknown, x_var,
            must_count, changed, self.top, folded,
        ) = advance(
            firings.keys, firings.lits, firings.body_width, self._definite, network.head_kind,
            network.head_index, network.action, len(network.rewards), layer.unknown, layer.var,
            layer.must_count, self._must, self._may, network.is_derived, *self._derived,
            self._mismatched, *self._scratch.arrays, self.cells, n_act, self.top + n_act,
        )  # fmt: skip
        self._mismatched = self._mismatched[:0]  # the first step set every cell right
        self._kept += g_schema.size
        self.steps.append(
            Step(
                actions=actions,
                g_schema=g_schema,
                g_cell=g_cell,
                g_var=g_var,
                g_action=g_action,
                g_lits=g_lits,
                prev=prev,
                prev_true=prev_true,
                stay=stay,
                p_ptr=p_ptr,
                p_idx=p_idx,
                h_ptr=h_ptr,
                h_idx=h_idx,
                a_ptr=a_ptr,
                a_idx=a_idx,
                reward_var=reward_var,
                reward_groundings=[r_idx[r_ptr[r] : r_ptr[r + 1]] for r in range(r_ptr.size - 1)],
                folded_clauses=folded,
            )
        )
        firings.update(changed, self._may)
        self.layers.append(Layer(next_unknown, x_var, must_count))


@functools.lru_cache(maxsize=8)
def derived_arrays(network: Network) -> tuple[np.ndarray, ...]:
    """The network's derived attributes as arrays for :func:`advance`: attribute, whether an
    absence, members (CSR) and a member mask per derived attribute."""
    derived = network.derived
    n_attr = len(network.attributes)
    ptr = np.zeros(len(derived) + 1, dtype=np.int64)
    np.cumsum([d.members.size for d in derived], out=ptr[1:])
    members = np.concatenate([np.zeros(0, np.int64), *(d.members for d in derived)])
    mask = np.zeros((len(derived), n_attr), dtype=bool)
    for i, d in enumerate(derived):
        mask[i] = d.member_mask
    return (
        np.array([d.attribute for d in derived], dtype=np.int64),
        np.array([d.negated for d in derived], dtype=bool),
        ptr,
        members.astype(np.int64),
        mask,
    )


def unroll(
    network: Network, state: np.ndarray, horizon: int, max_groundings: int = MAX_GROUNDINGS
) -> Unrolled:
    """Ground ``network`` for ``horizon`` steps from ``state`` at once, folding what the pass
    decides (see :class:`Unrolled`; the planner extends it only as far as its queries need)."""
    unrolled = Unrolled(network, state, horizon, max_groundings)
    unrolled.extend(horizon)
    return unrolled
