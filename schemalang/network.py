"""The schema network's semantics (DESIGN §5), compiled once and evaluated on whole states.

For attribute ``a`` at cell ``c``::

    a(c, t+1) = OR_{s in Act(a)} s(c, t)  or  ( a(c, t) and not OR_{s in Deact(a)} s(c, t) )
    r(t+1)    = OR over cells c of OR_{s in Reward(r)} s(c, t)
    s(c, t)   = AND of its literals "b at c + offset" (and "action = k" if it names one)

except the program's derived attributes, which no schema sets: ``presence p: m...`` is
``p(c, t+1) = OR_{a in m} a(c, t+1)`` (``brick_pixel``, any brick part) and ``absence e: m...``
is ``e(c, t+1) = NOT OR_{a in m} a(c, t+1)`` (``empty``; with no members listed, every attribute
that is not derived).

A state is a boolean array ``state[attribute, row, col]`` with row 0 at the top (the vision
system's layout); a literal offset (dx, dy) has y pointing up, so it reads ``row - dy, col + dx``.
Cells beyond the screen read as the program's ``outside`` attributes. This module is the single
definition of that meaning: learning and planning are tested against it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from schemalang import nodes as N
from schemalang.errors import InputError
from schemalang.kernels import any_member

ACTIVATE, DEACTIVATE, REWARD = 0, 1, 2


@dataclass(frozen=True)
class Derived:
    """A derived attribute: true where any member is (presence) or where none is (absence)."""

    attribute: int
    negated: bool  # absence
    members: np.ndarray  # attribute ids
    member_mask: np.ndarray  # bool per attribute

    def at(self, flat: np.ndarray, cells: np.ndarray, n_cells: int) -> np.ndarray:
        """Its value at ``cells`` given the members' values in the flat state ``flat``."""
        held = any_member(flat, self.members, cells, n_cells)
        return ~held if self.negated else held


@dataclass(frozen=True)
class Firing:
    """The grounded schemas that fired in one step: schema ids and their target cells."""

    schema: np.ndarray
    row: np.ndarray
    col: np.ndarray


class Network:
    """A program compiled against a vocabulary (attribute names in state-array order)."""

    def __init__(self, program: N.Program, vocabulary: Sequence[str] | None = None):
        self.program = program
        self.attributes: tuple[str, ...] = tuple(
            vocabulary if vocabulary is not None else program.attributes()
        )
        index = {name: i for i, name in enumerate(self.attributes)}
        self.actions: tuple[str, ...] = tuple(program.actions())
        action_index = {name: i for i, name in enumerate(self.actions)}
        rewards = program.rewards()
        self.rewards: tuple[str, ...] = tuple(rewards)
        self.reward_values = np.array([rewards[r] for r in self.rewards], dtype=np.int64)
        reward_index = {name: i for i, name in enumerate(self.rewards)}
        n_attr = len(self.attributes)

        def attribute(key: str, where: str) -> int:
            if key not in index:
                raise InputError(f"{where}: attribute {key!r} is not in the vocabulary")
            return index[key]

        self.outside = np.zeros(n_attr, dtype=bool)
        for key in program.outside():
            self.outside[attribute(key, "outside")] = True
        declared = [(kind, attribute(key, kind), keys) for kind, key, keys in program.derived()]
        self.is_derived = np.zeros(n_attr, dtype=bool)
        self.is_derived[[a for _, a, _ in declared]] = True
        self.derived: tuple[Derived, ...] = ()
        for kind, a, keys in declared:
            members = [attribute(k, kind) for k in keys] or np.flatnonzero(~self.is_derived)
            mask = np.zeros(n_attr, dtype=bool)
            mask[members] = True
            ids = np.flatnonzero(mask)
            self.derived += (Derived(a, kind == "absence", ids, mask),)
        schemas = program.schemas
        self.schemas: tuple[N.Schema, ...] = tuple(schemas)
        self.schema_names = tuple(s.name for s in schemas)
        width = max([1, *(len(s.body) for s in schemas)])
        n = len(schemas)
        self.lit_attr = np.full((n, width), n_attr, dtype=np.int64)  # n_attr = "always true"
        self.lit_drow = np.zeros((n, width), dtype=np.int64)
        self.lit_dcol = np.zeros((n, width), dtype=np.int64)
        self.action = np.full(n, -1, dtype=np.int64)
        self.head_kind = np.zeros(n, dtype=np.int64)
        self.head_index = np.zeros(n, dtype=np.int64)
        for k, schema in enumerate(schemas):
            j = 0
            for literal in schema.body:
                if literal.ref.index is None and literal.ref.name in action_index:
                    self.action[k] = action_index[literal.ref.name]
                    continue
                self.lit_attr[k, j] = attribute(literal.key, f"schema {schema.name}")
                self.lit_drow[k, j] = -literal.offset[1]
                self.lit_dcol[k, j] = literal.offset[0]
                j += 1
            head = schema.head
            if isinstance(head, N.RewardHead):
                if head.name not in reward_index:
                    raise InputError(f"schema {schema.name}: unknown reward {head.name!r}")
                self.head_kind[k], self.head_index[k] = REWARD, reward_index[head.name]
            else:
                kind = ACTIVATE if head.activate else DEACTIVATE
                self.head_kind[k] = kind
                self.head_index[k] = attribute(head.ref.key, f"schema {schema.name}")
                if self.is_derived[self.head_index[k]]:
                    raise InputError(
                        f"schema {schema.name}: {head.ref.key} is derived; no schema may set it"
                    )
        self.n_literals = (self.lit_attr < n_attr).sum(axis=1)
        # attributes present somewhere (bytes) -> possible_rewards: few sets recur in a game
        self._rewards_possible_with: dict[bytes, np.ndarray] = {}

    # ------------------------------------------------------------------ evaluation
    def action_id(self, action: int | str | None) -> int:
        if type(action) is int and 0 <= action < len(self.actions):
            return action  # the common case first: a rollout asks at every step
        if action is None:
            return -1
        if isinstance(action, str):
            if action not in self.actions:
                raise InputError(f"unknown action {action!r} (known: {', '.join(self.actions)})")
            return self.actions.index(action)
        if not 0 <= int(action) < max(len(self.actions), 1):
            raise InputError(f"action {action} is out of range 0..{len(self.actions) - 1}")
        return int(action)

    def fire(self, state: np.ndarray, action: int | str | None) -> Firing:
        """Every (schema, target cell) whose body holds in ``state`` under ``action``."""
        self._check_state(state)
        a = self.action_id(action)
        return self.fire_schemas(state, np.flatnonzero((self.action == -1) | (self.action == a)))

    def fire_schemas(self, state: np.ndarray, live: np.ndarray) -> Firing:
        """Every grounding of the schemas ``live`` whose literals hold in ``state``.

        Action literals are not looked at: the caller picks the schemas an action allows
        (the planner's forward pass fires all of them on the "may be true" state).
        """
        n_attr, height, width = state.shape
        if live.size == 0:
            empty = np.zeros(0, dtype=np.int64)
            return Firing(empty, empty, empty)
        attrs = self.lit_attr[live]
        drow, dcol = self.lit_drow[live], self.lit_dcol[live]
        # Every true (attribute, cell), sorted by attribute: one flat scan of the state.
        cells = height * width
        true_flat = np.flatnonzero(state)
        counts = np.bincount(true_flat // cells, minlength=n_attr)
        first_of = np.concatenate(([0], np.cumsum(counts)[:-1]))
        # Anchor each schema on its rarest literal in this state, so that only the few cells
        # where that literal holds are tried. Literals true beyond the screen cannot anchor
        # (a target near the edge may rely on them), nor can the padding.
        cost = np.append(counts, 0).astype(np.float64)[attrs]
        cost[(attrs == n_attr) | np.append(self.outside, False)[attrs]] = np.inf
        anchor = np.argmin(cost, axis=1)
        rows_of = np.arange(live.size)
        anchor_attr = attrs[rows_of, anchor]
        dense = np.isinf(cost[rows_of, anchor])
        pair_schema, pair_row, pair_col = [], [], []
        sparse = ~dense
        if sparse.any():
            ids = rows_of[sparse]
            reps = counts[anchor_attr[sparse]]
            total = int(reps.sum())
            if total:
                # pair k of schema i reads the (k - pairs before i)-th true cell of its anchor
                before = np.concatenate(([0], np.cumsum(reps)[:-1]))
                position = np.repeat(first_of[anchor_attr[sparse]] - before, reps)
                cell = true_flat[position + np.arange(total)] % cells
                owner = np.repeat(ids, reps)
                r, c = np.divmod(cell, width)
                pair_schema.append(owner)
                pair_row.append(r - drow[owner, anchor[owner]])
                pair_col.append(c - dcol[owner, anchor[owner]])
        if dense.any():
            ids = rows_of[dense]
            grid_r, grid_c = np.divmod(np.arange(height * width), width)
            pair_schema.append(np.repeat(ids, height * width))
            pair_row.append(np.tile(grid_r, ids.size))
            pair_col.append(np.tile(grid_c, ids.size))
        owner = np.concatenate(pair_schema) if pair_schema else np.zeros(0, np.int64)
        tr = np.concatenate(pair_row) if pair_row else owner
        tc = np.concatenate(pair_col) if pair_col else owner
        inside = (tr >= 0) & (tr < height) & (tc >= 0) & (tc < width)
        owner, tr, tc = owner[inside], tr[inside], tc[inside]
        holds = self._literals_hold(
            state, attrs[owner], tr[:, None] + drow[owner], tc[:, None] + dcol[owner]
        )
        fired = holds.all(axis=1)
        return Firing(live[owner[fired]], tr[fired], tc[fired])

    def _literals_hold(self, state, attrs, rows, cols) -> np.ndarray:
        n_attr, height, width = state.shape
        real = attrs < n_attr
        on_screen = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        safe_attr = np.minimum(attrs, n_attr - 1)
        value = state[safe_attr, np.clip(rows, 0, height - 1), np.clip(cols, 0, width - 1)]
        value = np.where(on_screen, value, self.outside[safe_attr])
        return value | ~real

    def predict(self, state: np.ndarray, action: int | str | None) -> tuple[np.ndarray, np.ndarray]:
        """Next state and the rewards (bool per name in ``self.rewards``) after ``action``."""
        firing = self.fire(state, action)
        kind = self.head_kind[firing.schema]
        head = self.head_index[firing.schema]
        next_state = state.copy()
        de = kind == DEACTIVATE
        next_state[head[de], firing.row[de], firing.col[de]] = False
        act = kind == ACTIVATE  # after the deactivations: an activation wins
        next_state[head[act], firing.row[act], firing.col[act]] = True
        cells = np.arange(next_state[0].size)
        for d in self.derived:  # no member is derived: the order does not matter
            next_state[d.attribute] = d.at(next_state.reshape(-1), cells, cells.size).reshape(
                next_state.shape[1:]
            )
        rewards = np.zeros(len(self.rewards), dtype=bool)
        rewards[head[kind == REWARD]] = True
        return next_state, rewards

    def explain(
        self,
        state: np.ndarray,
        action: int | str | None,
        attribute: str | None = None,
        cell: tuple[int, int] | None = None,
        reward: str | None = None,
    ) -> list[tuple[str, tuple[int, int]]]:
        """The schemas that fired for ``attribute`` at ``cell`` (row, col), or for ``reward``.

        Returns (schema name, target cell) pairs; for an attribute, activations and
        deactivations both count.
        """
        firing = self.fire(state, action)
        kind = self.head_kind[firing.schema]
        head = self.head_index[firing.schema]
        if reward is not None:
            if reward not in self.rewards:
                raise InputError(f"unknown reward {reward!r}")
            keep = (kind == REWARD) & (head == self.rewards.index(reward))
        else:
            if attribute not in self.attributes:
                raise InputError(f"unknown attribute {attribute!r}")
            keep = (kind != REWARD) & (head == self.attributes.index(attribute))
            if cell is not None:
                keep &= (firing.row == cell[0]) & (firing.col == cell[1])
        return [
            (self.schema_names[s], (int(r), int(c)))
            for s, r, c in zip(firing.schema[keep], firing.row[keep], firing.col[keep], strict=True)
        ]

    def possible_rewards(self, state: np.ndarray) -> np.ndarray:
        """Per reward, whether any action sequence from ``state`` may ever give it (bool per
        name in ``self.rewards``): false only where none can, at any step.

        By attribute alone, ignoring cells: an attribute may be true later if it is true
        somewhere now, is read beyond the screen, is an absence (any entry may turn false), is
        a presence with a member that may be true, or heads an activation whose body holds
        only attributes that may be true; a reward may come only from a schema like that. So
        Juggling, with no brick on the screen and no schema making one, can never be
        rewarded, which the aim need not roll out 35 candidates to learn."""
        present = state.reshape(state.shape[0], -1).any(axis=1)
        key = present.tobytes()
        if key not in self._rewards_possible_with:
            self._rewards_possible_with[key] = self._possible_rewards(present)
        return self._rewards_possible_with[key].copy()

    def _possible_rewards(self, present: np.ndarray) -> np.ndarray:
        possible = present | self.outside
        for d in self.derived:
            possible[d.attribute] |= d.negated
        activation = self.head_kind == ACTIVATE
        while True:
            holds = np.append(possible, True)[self.lit_attr].all(axis=1)  # padding: true
            grown = possible.copy()
            grown[self.head_index[holds & activation]] = True
            for d in self.derived:  # an absence is possible already
                grown[d.attribute] |= not d.negated and bool(grown[d.members].any())
            if (grown == possible).all():
                break
            possible = grown
        rewards = np.zeros(len(self.rewards), dtype=bool)
        rewards[self.head_index[holds & (self.head_kind == REWARD)]] = True
        return rewards

    def derived_mismatches(self, flat: np.ndarray, n_cells: int) -> np.ndarray:
        """The cells where a derived attribute of the flat state ``flat`` is not what its
        members make it (none in a state the vision system saw): the first step sets them
        right everywhere, later steps only where a member changed."""
        cells = np.arange(n_cells)
        wrong = np.zeros(n_cells, dtype=bool)
        for d in self.derived:
            wrong |= flat[d.attribute * n_cells + cells] != d.at(flat, cells, n_cells)
        return np.flatnonzero(wrong)

    def _check_state(self, state: np.ndarray) -> None:
        if (
            not isinstance(state, np.ndarray)
            or state.ndim != 3
            or state.shape[0] != len(self.attributes)
            or state.dtype != bool
        ):
            raise InputError(
                f"state must be a bool array (attributes={len(self.attributes)}, rows, cols); "
                f"got {state.dtype} {state.shape}"
            )


def compile_program(program: N.Program, vocabulary: Sequence[str] | None = None) -> Network:
    """Compile ``program`` once; evaluate it with :meth:`Network.predict`."""
    return Network(program, vocabulary)
