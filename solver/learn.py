"""Learning a schema program from a :class:`~schemalang.solver.rows.Dataset` (DESIGN §6).

Per attribute, deactivation schemas first (rows where the attribute is on; positive: it switched
off), then activation schemas (positive: on at t+1 and not already predicted by the
self-transition; negative: every row where it is off at t+1). Then the two rewards, as
multiple-instance problems over the steps' bags of rows. Every schema has zero false positives on
the training rows; contradictory rows (both labels seen) take their majority label, ties dropped.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from schemalang.solver.features import WindowFeatures
from schemalang.solver.greedy import Conjunction, GreedyStats, learn_conjunctions
from schemalang.solver.rows import Dataset, attribute_mask, window_offsets

from schemalang import nodes as N
from schemalang.vocabulary import declare_attributes

POSITIVE, NEGATIVE = "positive", "negative"


@dataclass(frozen=True)
class LearnConfig:
    budget: int = 2000  # schemas per target, at most
    cp_sat_time: float = 2.0  # deterministic seconds per binarisation
    min_support: float = 3.0  # occurrences a schema must explain to be kept


@dataclass
class TargetReport:
    """What learning one target did (schemas, and the rows it could not use)."""

    target: str
    schemas: list[N.Schema] = field(default_factory=list)
    positives: int = 0
    negatives: int = 0
    contradictory_rows: int = 0
    unexplained: int = 0
    stats: GreedyStats = field(default_factory=GreedyStats)
    raw: list[Conjunction] = field(default_factory=list)

    def summary(self) -> dict:
        return {
            "target": self.target,
            "schemas": len(self.schemas),
            "positives": self.positives,
            "negatives": self.negatives,
            "contradictory_rows": self.contradictory_rows,
            "unexplained": self.unexplained,
        }


def name_part(key: str) -> str:
    """An attribute name usable inside a schema name: ``moving[-1,2]`` -> ``moving_m1_2``."""
    return re.sub(r"_+$", "", re.sub(r"[\[\],]+", "_", key.replace("-", "m")))


class Learner:
    """Turns a dataset into schemas; one target at a time so runs can checkpoint and resume."""

    def __init__(
        self,
        dataset: Dataset,
        vocabulary: Sequence[str],
        actions: Sequence[str],
        config: LearnConfig = LearnConfig(),
        derived: Sequence[str] = (),
    ):
        """``derived``: attributes the network computes from others of the cell (``empty``,
        ``brick_pixel``; the program declares them), so they are not learned."""
        self.dataset = dataset
        self.vocabulary = list(vocabulary)
        self.actions = list(actions)
        self.config = config
        self.derived = tuple(derived)
        self._changing: list[int] | None = None
        self._layout_cost: np.ndarray | None = None
        self.features = WindowFeatures(
            dataset.windows,
            dataset.actions,
            dataset.type_attrs,
            len(self.actions),
        )
        self.drow, self.dcol = window_offsets(dataset.window)
        # Prefer causes near the target: a feature costs 1 plus a little per cell of distance,
        # so a schema never trades a nearby literal for an equally separating faraway one.
        self.distance = np.abs(self.drow) + np.abs(self.dcol)  # per window cell, from the target
        cell_cost = np.repeat(1.0 + 0.01 * self.distance, len(self.vocabulary))
        self.feature_cost = np.concatenate([cell_cost, np.ones(len(self.actions))])
        # For rewards, try first the rows whose centre cell changes (events cause rewards), and
        # among those the rows centred on the rarest thing (the ball rather than a brick pixel).
        changed = np.zeros(dataset.n_rows, dtype=bool)
        centres = dataset.centre_types
        centre_type = centres[dataset.outcome_row]
        changed[dataset.outcome_row[dataset.outcome_type != centre_type]] = True
        totals = self.features.totals()[: self.features.n_cell_features]
        centre_totals = totals.reshape(-1, len(self.vocabulary))[dataset.centre].astype(np.float64)
        per_type = np.where(dataset.type_attrs, centre_totals, np.inf).min(axis=1)
        rarity = per_type[centres]
        self.seed_priority = np.lexsort((rarity, ~changed))
        self.seed_priority = np.argsort(self.seed_priority)  # rank of each row
        self._wide_guard(centre_totals)

    # per cell from the target beyond the adjacent ones: the share of coverage a static literal
    # costs (the floor just below a cell is what a ball entering it meets, not a coincidence)
    LAYOUT_COST = 0.01

    @property
    def layout_cost(self) -> np.ndarray:
        """Per feature, its price in the greedy step's first LP (``learn_conjunctions``): for an
        attribute that never changes in the data (a wall, the floor), LAYOUT_COST of the
        positives' weight per cell of distance from the target beyond the first; nothing for
        the others (nor for scenery next to the target).

        Such a literal holds in the training layout wherever the cause does, and may cover more:
        the floor is always 3 rows below Mini's paddle, so `floor@(-3,-1)` separates as well as
        `empty` and also holds with the ball in the target cell. Free, the LP took it from 100k
        frames, and the paddle stopped moving wherever it is raised (OffsetPaddle: 0.54 of the
        transitions predicted exactly; priced, 0.96). Priced next to the target too, the floor
        just below lost to a coincidence two cells away that covered as much (`red@(-2,2)`: the
        paddle, which the dodging explorer's balls had just passed), and no ball entered the
        floor at velocity (-2,-1) where the paddle was not beside it."""
        if self._layout_cost is None:
            static = np.ones(len(self.vocabulary), dtype=bool)
            static[self.changing_attributes()] = False
            static[[a for a, key in enumerate(self.vocabulary) if key in self.derived]] = False
            cells = np.outer(self.LAYOUT_COST * np.maximum(self.distance - 1, 0), static).ravel()
            self._layout_cost = np.concatenate([cells, np.zeros(len(self.actions))])
        return self._layout_cost

    def _wide_guard(self, centre_totals: np.ndarray) -> None:
        """What keeps a schema that reads the wide window to the cells that have one.

        A row centred on an object part shows the wide window, any other row shows only the
        narrow one (see :class:`~schemalang.solver.rows.RowStore`); a schema grown from a wide
        row could otherwise fire, beyond the training rows, on a cell that never showed it its
        wide window. So it must hold a centre attribute that only object parts have (a brick
        part, or a colour only bricks have) — the most common one, to split the rows least —
        unless it only deactivates such an attribute, which is a no-op anywhere else.
        """
        ds = self.dataset
        wide = attribute_mask(ds.wide_attributes, len(self.vocabulary))
        type_is_wide = (ds.type_attrs & wide).any(axis=1)
        seen = np.zeros(len(ds.type_attrs), dtype=bool)
        seen[ds.centre_types] = True
        # wide attributes, and those no centre outside an object part ever had (green, not red)
        self.only_on_parts = wide | ~ds.type_attrs[seen & ~type_is_wide].any(axis=0)
        self._type_is_wide = type_is_wide
        self._centre_totals = centre_totals

    def _required(self, deactivates: int | None) -> Callable[[int], np.ndarray] | None:
        if not self._type_is_wide.any() or (
            deactivates is not None and self.only_on_parts[deactivates]
        ):
            return None
        ds, n_attributes = self.dataset, len(self.vocabulary)

        def required(seed: int) -> np.ndarray:
            centre = ds.windows.cells(np.array([seed]), np.array([ds.centre]))[0, 0]
            if not self._type_is_wide[centre]:
                return np.zeros(0, dtype=np.int64)  # its wide cells are unseen: nothing to guard
            candidates = np.flatnonzero(ds.type_attrs[centre] & self.only_on_parts)
            best = candidates[np.argmax(self._centre_totals[candidates])]
            return np.array([ds.centre * n_attributes + best], dtype=np.int64)

        return required

    # ---------------------------------------------------------------- attribute targets
    def changing_attributes(self) -> list[int]:
        """Attributes whose value at t+1 ever differs from t (the others need no schema),
        derived attributes aside."""
        if self._changing is None:
            self._changing = [
                a
                for a, key in enumerate(self.vocabulary)
                if self.change_counts[a] and key not in self.derived
            ]
        return list(self._changing)

    @cached_property
    def change_counts(self) -> np.ndarray:
        """Per attribute, the rows whose clear label differs from its value at t."""
        return self.dataset.changes()

    def learn_attribute(self, a: int) -> list[TargetReport]:
        ds, key = self.dataset, self.vocabulary[a]
        label, clear, contradictory = ds.labels(a)
        current = ds.current(a)
        weight = self._row_weights()
        on_rows = np.flatnonzero(current & clear)
        off_pos = on_rows[~label[on_rows]]
        off_neg = on_rows[label[on_rows]]
        off = self._learn(f"{key} off", off_pos, weight[off_pos], off_neg, [], deactivates=a)
        off.contradictory_rows = contradictory
        off.schemas = [
            self._schema(f"{name_part(key)}_off_{i + 1}", f"not {key}", c)
            for i, c in enumerate(off.raw)
        ]
        # what the self-transition already predicts on (no schema holds on a negative)
        stays = current.copy()
        stays[off.stats.held_rows] = False
        on_pos = np.flatnonzero(clear & label & ~stays)
        on_neg = np.flatnonzero(clear & ~label)
        on = self._learn(f"{key} on", on_pos, weight[on_pos], on_neg, [])
        on.contradictory_rows = contradictory
        on.schemas = [
            self._schema(f"{name_part(key)}_on_{i + 1}", key, c) for i, c in enumerate(on.raw)
        ]
        return [off, on]

    def learn_reward(self, which: str) -> TargetReport:
        ds = self.dataset
        sign = 1 if which == POSITIVE else -1
        bags = [ds.bags[i] for i in np.flatnonzero(ds.step_rewards == sign)]
        # every row of a step without this reward: the unrewarded ones and the other sign's
        negative = ds.quiet_rows.copy()
        for i in np.flatnonzero(ds.step_rewards != sign):
            negative[ds.bags[i]] = True
        negatives = np.flatnonzero(negative)
        report = self._learn(f"reward {which}", None, np.ones(len(bags)), negatives, bags)
        report.schemas = [
            self._schema(f"{which}_{i + 1}", f"reward {which}", c) for i, c in enumerate(report.raw)
        ]
        return report

    # -------------------------------------------------------------------- helpers
    def _row_weights(self) -> np.ndarray:
        ds = self.dataset
        return np.bincount(ds.outcome_row, ds.outcome_count, minlength=ds.n_rows).astype(np.float64)

    def _learn(
        self, target, positives, weights, negatives, bags, deactivates: int | None = None
    ) -> TargetReport:
        if positives is not None:
            bags = [np.array([p]) for p in positives]
        report = TargetReport(target, positives=len(bags), negatives=len(negatives))
        if bags:
            raw, stats = learn_conjunctions(
                self.features,
                bags,
                weights,
                negatives,
                self.config.budget,
                self.config.cp_sat_time,
                self.feature_cost,
                self.seed_priority,
                self.config.min_support,
                self._required(deactivates),
                self.layout_cost,
            )
        else:
            raw, stats = [], GreedyStats()
        report.raw = raw
        report.stats = stats
        report.unexplained = stats.unexplained_bags
        return report

    def _schema(self, name: str, head: str, conjunction: Conjunction) -> N.Schema:
        literals, action = [], None
        f = self.features
        for feature in conjunction.features:
            if feature >= f.n_cell_features:
                action = self.actions[feature - f.n_cell_features]
                continue
            k, a = divmod(feature, f.n_attributes)
            literals.append(N.Literal.of(self.vocabulary[a], int(self.dcol[k]), int(-self.drow[k])))
        literals.sort(
            key=lambda lit: (
                max(abs(lit.offset[0]), abs(lit.offset[1])),
                -lit.offset[1],
                lit.offset[0],
                lit.key,
            )
        )
        return N.Schema.build(name, head, literals, action, {"support": round(conjunction.support)})


def program_header(
    vocabulary: Sequence[str],
    actions: Sequence[str],
    rewards: dict[str, int],
    outside: Sequence[str],
    radius: int,
    derived: Sequence[N.DerivedDecl] = (),
) -> tuple[N.Item, ...]:
    """The declarations a learned program starts with."""
    items: list[N.Item] = [declare_attributes(vocabulary), N.ActionDecl(tuple(actions))]
    items += [N.RewardDecl(name, value) for name, value in rewards.items()]
    items.append(N.OutsideDecl(tuple(N.AttributeRef.of(k) for k in outside)))
    items.append(N.RadiusDecl(radius))
    items += derived
    return tuple(items)


def learn_program(
    learner: Learner,
    rewards: dict[str, int],
    outside: Sequence[str],
    progress: Callable[[str], None] | None = None,
    finished: dict[str, list[N.Schema]] | None = None,
    on_target: Callable[[str, list[N.Schema], list[dict]], None] | None = None,
    derived: Sequence[N.DerivedDecl] = (),
) -> tuple[N.Program, list[dict]]:
    """Learn every target; ``finished`` (from a checkpoint) holds targets already learned."""
    finished = dict(finished or {})
    reports: list[dict] = []
    units = [("attribute", a) for a in learner.changing_attributes()]
    units += [("reward", name) for name in (POSITIVE, NEGATIVE) if name in rewards]
    schemas: list[N.Schema] = []
    for kind, what in units:
        unit = learner.vocabulary[what] if kind == "attribute" else f"reward {what}"
        if unit in finished:
            schemas += finished[unit]
            continue
        if progress:
            progress(unit)
        results = (
            learner.learn_attribute(what) if kind == "attribute" else [learner.learn_reward(what)]
        )
        learned = [s for r in results for s in r.schemas]
        summaries = [r.summary() for r in results]
        reports += summaries
        schemas += learned
        if on_target:
            on_target(unit, learned, summaries)
    header = program_header(
        learner.vocabulary,
        learner.actions,
        rewards,
        outside,
        learner.dataset.window.reach,
        derived,
    )
    return N.Program(header + tuple(schemas)), reports
