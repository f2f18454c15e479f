"""The paper's greedy schema learning (Algorithm 1): one conjunction at a time, by LP relaxations.

Each step takes an unexplained positive (the seed) and finds a conjunction of features that holds
on the seed, holds on no negative row (zero false positives), and holds on as many other positives
as possible:

1. LP over the seed's active features only (the seed's equality constraint forces every other
   weight to 0); negatives enter lazily (row generation) with GLOP.
2. Simplification LP: as few features as possible while keeping every positive that step 1 solved.
3. Binarisation: the LP is usually integral; when it is not, CP-SAT solves the 0/1 version on the
   LP's support, seeded with the rounded LP and limited in deterministic time.

One refinement keeps it fast on hundreds of thousands of rows: every conjunction contains an
*anchor*, the seed feature that best trades positives covered against rows that have it, so only
the negatives that have the anchor can ever be false positives and only those are looked at.

Positives come in bags (multiple-instance learning, for rewards): a bag is explained once any of
its rows is. A plain target gives every positive row its own bag.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from ortools.math_opt import (
    callback_pb2,
    model_parameters_pb2,
    parameters_pb2,
    result_pb2,
)
from ortools.math_opt.core.python import solver as core_solver
from ortools.math_opt.python import mathopt
from ortools.sat.python import cp_model
from schemalang.solver.lp_proto import covering_lp

EPS = 1e-7
# How much the anchor's rarity counts against the positives it covers. Squared, the anchor is
# nearly always the rarest thing that moves (the ball rather than a brick pixel), so a schema
# cannot fire on static scenery it never saw (measured: `empty` precision 0.55 -> 0.97 on Mini).
ANCHOR_RARITY = 2.0
# In the first LP, each feature also costs this share of the lightest positive's weight per
# unit of its feature cost: of two literals that lose the same positives, the nearer is taken
# (left to the LP, the paddle's colour two cells away won over the floor just below the target).
TIE_BREAK = 1e-3
PATTERN_BLOCK = 1 << 22  # entries of negatives x seed features read at a time
FIRST_NEGATIVES = 200
ADD_PER_ROUND = 500


@dataclass(frozen=True)
class Conjunction:
    """A learned body: feature ids, and the weight of the positives it explained when learned."""

    features: tuple[int, ...]
    support: float


@dataclass
class GreedyStats:
    seeds: int = 0
    unlearnable_seeds: int = 0
    unexplained_bags: int = 0
    lp_solves: int = 0
    cp_sat_solves: int = 0
    # every positive row some learned conjunction holds on (ids of ``features``' rows)
    held_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    extras: dict = field(default_factory=dict)


def unique_rows(matrix: np.ndarray) -> np.ndarray:
    """The distinct rows of a bool matrix (in a deterministic order), fast."""
    if len(matrix) <= 1:
        return matrix
    packed = np.ascontiguousarray(np.packbits(matrix, axis=1))
    keys = packed.view(np.dtype((np.void, packed.shape[1]))).ravel()
    _, first = np.unique(keys, return_index=True)
    return matrix[np.sort(first)]


def holds(features, rows: np.ndarray, body: tuple[int, ...]) -> np.ndarray:
    """Which rows a conjunction holds on."""
    if len(rows) == 0:
        return np.zeros(0, dtype=bool)
    return features.values(rows, np.array(body, dtype=np.int64)).all(axis=1)


def learn_conjunctions(
    features,
    bags: list[np.ndarray],
    bag_weights: np.ndarray,
    negatives: np.ndarray,
    budget: int = 1000,
    cp_sat_time: float = 2.0,
    feature_cost: np.ndarray | None = None,
    seed_priority: np.ndarray | None = None,
    min_support: float = 0.0,
    required: Callable[[int], np.ndarray] | None = None,
    layout_cost: np.ndarray | None = None,
) -> tuple[list[Conjunction], GreedyStats]:
    """Greedy cover of the bags by zero-false-positive conjunctions, at most ``budget`` of them.

    ``feature_cost`` (per feature, default 1) weighs the simplification step, so that among
    equally good schemas the cheaper features win (the learner uses it to prefer nearby cells).
    ``seed_priority`` (per row, lower first) orders the seeds tried inside a bag.
    ``min_support`` is the paper's complexity trade-off made concrete: a schema that explains
    less positive weight than this is not worth its literals, and its bag stays unexplained.
    ``required(seed)`` lists features every conjunction grown from that seed row must contain.
    ``layout_cost`` (per feature, default 0) prices a feature in the first LP as that share of
    the positives' weight (those holding the anchor): a schema gives up that much coverage
    rather than take it (the learner prices static scenery by its distance from the target).
    """
    stats = GreedyStats()
    negative = np.zeros(features.n_rows, dtype=bool)
    negative[np.asarray(negatives, dtype=np.int64)] = True
    bags = [np.asarray(b, dtype=np.int64) for b in bags]
    bags = [b if len(b) < 2 else np.unique(b) for b in bags]  # attribute targets: one row each
    # a row that is also a negative can never be explained by a zero-false-positive schema
    bags = [b[~negative[b]] for b in bags]
    open_bags = [i for i, b in enumerate(bags) if len(b)]
    stats.unexplained_bags += len(bags) - len(open_bags)
    bag_weights = np.asarray(bag_weights, dtype=np.float64)
    # heaviest bags first, then by first row: deterministic
    open_bags.sort(key=lambda i: (-bag_weights[i], int(bags[i][0])))
    learned: list[Conjunction] = []
    lengths = np.array([len(b) for b in bags], dtype=np.int64)
    all_rows = np.concatenate(bags) if bags else np.zeros(0, np.int64)
    all_owner = np.repeat(np.arange(len(bags)), lengths)
    all_weights = np.repeat(bag_weights / np.maximum(lengths, 1), lengths)
    exact_sums = bool(np.all(all_weights == np.floor(all_weights)) and all_weights.sum() < 2.0**52)
    is_open = np.zeros(len(bags), dtype=bool)
    is_open[open_bags] = True
    negative_rows = np.flatnonzero(negative)
    held = np.zeros(len(all_rows), dtype=bool)
    queue = iter(open_bags)
    first = next(queue, None)
    while first is not None and len(learned) < budget:
        if not is_open[first]:
            first = next(queue, None)
            continue
        live = is_open[all_owner]
        rows, owner, weights = all_rows[live], all_owner[live], all_weights[live]
        body = None
        positives = _Positives(rows, weights, owner, bag_weights, min_support, exact_sums)
        seeds = bags[first]
        if seed_priority is not None:
            seeds = seeds[np.argsort(seed_priority[seeds], kind="stable")]
        for i, seed in enumerate(seeds):
            stats.seeds += 1
            body = _fit(
                features,
                int(seed),
                i == len(seeds) - 1,
                positives,
                negative_rows,
                stats,
                cp_sat_time,
                feature_cost,
                required,
                layout_cost,
            )
            if body is not None:
                break
            stats.unlearnable_seeds += 1
        if body is None or body is TOO_RARE:
            is_open[first] = False
            stats.unexplained_bags += 1
            continue
        body, holds_on = body
        covered = np.unique(owner[holds_on])
        support = float(bag_weights[covered].sum())
        if support < min_support:
            is_open[first] = False
            stats.unexplained_bags += 1
            continue
        learned.append(Conjunction(body, support))
        is_open[covered] = False
        held[np.flatnonzero(live)[holds_on]] = True
    # a row closed unexplained may still hold a conjunction learned after it was closed
    left = np.flatnonzero(~held)
    for c in learned:
        held[left[holds(features, all_rows[left], c.features)]] = True
    stats.held_rows = np.unique(all_rows[held])
    return learned, stats


@dataclass(frozen=True)
class _Positives:
    """The rows of the bags still open, and what a conjunction must explain to be kept."""

    rows: np.ndarray
    weights: np.ndarray  # per row: its bag's weight shared among the bag's rows
    owner: np.ndarray  # per row: its bag
    bag_weights: np.ndarray
    min_support: float
    # every sum of weights is exact in floating point, in any order (whole numbers, as for
    # attribute targets), so sums may be taken in pieces
    exact_sums: bool

    def most_support(self, among: np.ndarray) -> float:
        """The support of a conjunction that holds on at most the rows ``among``."""
        return float(self.bag_weights[np.unique(self.owner[among])].sum())


# _fit's answer when no conjunction grown from the seed can reach the minimum support
TOO_RARE = object()
ANCHOR_BLOCK = 32  # features whose coverage is summed at a time in the anchor search


def _anchor(features, active: np.ndarray, positives: _Positives) -> tuple[int, np.ndarray]:
    """The anchor among the seed's ``active`` features (its index there), and the positives
    that have it (indices into ``positives.rows``).

    The anchor maximises coverage / (rows with it + 1) ** ANCHOR_RARITY, the first on ties.
    A feature's coverage is at most the positives' total weight, so once the rarest features
    not yet looked at cannot reach the best ratio even covering everything, the rest are never
    read (most of a seed's features are common scenery).
    """
    rows, weights = positives.rows, positives.weights
    denominator = (features.totals()[active].astype(np.float64) + 1.0) ** ANCHOR_RARITY
    if not positives.exact_sums:  # sums in another order could break a tie another way
        # a block of features at a time: the product reads the whole block as float64
        coverage = np.concatenate(
            [
                weights @ features.values(rows, active[start : start + ANCHOR_BLOCK])
                for start in range(0, len(active), ANCHOR_BLOCK)
            ]
        )
        at = int(np.argmax(coverage / denominator))
        return at, np.flatnonzero(features.values(rows, active[at : at + 1])[:, 0])
    order = np.argsort(denominator, kind="stable")
    bound = float(weights.sum())
    best_ratio, best_at, best_column = -1.0, -1, None
    for start in range(0, len(order), ANCHOR_BLOCK):
        block = order[start : start + ANCHOR_BLOCK]
        if bound / denominator[block[0]] < best_ratio:
            break
        present = features.values(rows, active[block])
        ratio = (weights @ present) / denominator[block]
        top = ratio.max()
        at = int(block[ratio == top].min())
        if top > best_ratio or (top == best_ratio and at < best_at):
            best_ratio, best_at = top, at
            best_column = present[:, np.flatnonzero(block == at)[0]]
    return best_at, np.flatnonzero(best_column)


def _fit(
    features,
    seed,
    last_seed,
    positives,
    negative_rows,
    stats,
    cp_sat_time,
    feature_cost,
    required,
    layout_cost,
):
    """A zero-false-positive conjunction grown from ``seed`` and the positives it holds on
    (indices into ``positives.rows``); None if none exists (the bag's next seed is tried),
    TOO_RARE if none can be kept (for the last seed, this comes first: both close the bag)."""
    active = features.active(seed)
    cost = np.ones(len(active)) if feature_cost is None else feature_cost[active]
    anchor_at, with_anchor = _anchor(features, active, positives)
    anchor = int(active[anchor_at])
    # every conjunction holds the anchor, so what it can explain is known before any LP
    too_rare = positives.most_support(with_anchor) < positives.min_support
    if too_rare and last_seed:
        return TOO_RARE
    missing_n = _missing_patterns(features, features.rows_with(anchor, among=negative_rows), active)
    if len(missing_n) and (~missing_n.any(axis=1)).any():
        return None  # a negative has every feature of the seed: nothing separates them
    if too_rare:
        return TOO_RARE
    missing_p = ~features.values(positives.rows[with_anchor], active)
    weights_p = positives.weights[with_anchor]
    fixed = np.isin(active, required(seed)) if required else np.zeros(len(active), dtype=bool)
    fixed[anchor_at] = True
    # 1. find the cluster of positives one relaxed schema can solve
    objective = weights_p @ missing_p + TIE_BREAK * float(weights_p.min()) * cost
    if layout_cost is not None:
        objective = objective + float(weights_p.sum()) * layout_cost[active]
    w = _lp(objective, missing_n, fixed, stats)
    solved = missing_p @ w < EPS
    # 2. simplify: as few features as possible, on features every solved positive has
    keep = ~missing_p[solved].any(axis=0) if solved.any() else np.ones(len(active), dtype=bool)
    keep[fixed] = True
    sub = np.flatnonzero(keep)
    w_sub = _lp(cost[sub], missing_n[:, sub], fixed[sub], stats)
    support = sub[w_sub > EPS]
    w_support = w_sub[w_sub > EPS]
    if np.all(np.abs(w_support - 1.0) < EPS):
        chosen = support
    else:
        chosen = _binarize(
            missing_n[:, support], w_support, fixed[support], cost[support], cp_sat_time, stats
        )
        chosen = support[chosen]
    body = tuple(sorted(int(f) for f in active[chosen]))
    in_body = np.isin(active, body)
    if len(missing_n) and (~missing_n[:, in_body].any(axis=1)).any():
        raise AssertionError("learned a schema with a false positive")  # cannot happen
    return body, with_anchor[~missing_p[:, in_body].any(axis=1)]


def _missing_patterns(features, near: np.ndarray, active: np.ndarray) -> np.ndarray:
    """The distinct patterns of seed features the negatives ``near`` miss, in order of first
    occurrence. Every use of the negatives (the LPs' rows, the checks) depends on these alone,
    so a block of negatives at a time is read and folded in: a common anchor's negatives can
    be a million rows, their distinct patterns a few thousand."""
    step = max(1, PATTERN_BLOCK // max(len(active), 1))
    patterns = np.zeros((0, len(active)), dtype=bool)
    for start in range(0, len(near), step):
        block = ~features.values(near[start : start + step], active)
        patterns = unique_rows(np.concatenate([patterns, block]) if len(patterns) else block)
    return patterns


def _lp(
    cost: np.ndarray, missing_n: np.ndarray, fixed: np.ndarray, stats: GreedyStats
) -> np.ndarray:
    """min cost.w s.t. missing_n.w >= 1, 0 <= w <= 1, w = 1 where ``fixed``.

    Negatives enter lazily: first those missing the fewest features, then, round after round,
    the ones the current solution violates most.
    """
    # negatives already hit by a fixed feature never bind; identical rows need one constraint
    open_rows = ~missing_n[:, fixed].any(axis=1) if fixed.any() else np.ones(len(missing_n), bool)
    patterns = missing_n[open_rows]
    if len(patterns) == 0:
        return fixed.astype(np.float64)
    patterns = unique_rows(patterns)
    order = np.argsort(patterns.sum(axis=1), kind="stable")
    active = np.zeros(len(patterns), dtype=bool)
    active[order[:FIRST_NEGATIVES]] = True
    while True:
        values = _glop(cost, patterns[active], fixed)
        stats.lp_solves += 1
        slack = _row_sums(patterns, values)
        violated = np.flatnonzero((slack < 1.0 - EPS) & ~active)
        if len(violated) == 0:
            return values
        worst = violated[np.argsort(slack[violated], kind="stable")]
        active[worst[:ADD_PER_ROUND]] = True


def _row_sums(matrix: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``matrix.astype(np.float64) @ values`` for a bool matrix, a block of rows at a time:
    whole, the float copy of a common anchor's negative patterns was 160 MB (45k x 449)."""
    step = max(1, PATTERN_BLOCK // max(matrix.shape[1], 1))
    return np.concatenate(
        [matrix[i : i + step].astype(np.float64) @ values for i in range(0, len(matrix), step)]
        or [np.zeros(0)]
    )


def _glop(cost: np.ndarray, rows: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Solve one covering LP with GLOP through MathOpt's proto interface, the model encoded
    from numpy arrays (:mod:`schemalang.solver.lp_proto`). (MathOpt's ``Model`` would turn
    the proto into a model and back, and parse a basis we never use: over half the time of
    these small LPs, measured.)"""
    n = len(cost)
    proto = covering_lp(np.asarray(cost, dtype=np.float64), rows, fixed)
    result = core_solver.solve(
        proto,
        mathopt.SolverType.GLOP.value,
        parameters_pb2.SolverInitializerProto(),
        parameters_pb2.SolveParametersProto(),
        model_parameters_pb2.ModelSolveParametersProto(),
        None,
        callback_pb2.CallbackRegistrationProto(),
        None,
        None,
    )
    if result.termination.reason != result_pb2.TERMINATION_REASON_OPTIMAL:
        raise RuntimeError(f"GLOP stopped: {result.termination}")
    primal = result.solutions[0].primal_solution.variable_values
    values = np.zeros(n)
    values[np.array(primal.ids, dtype=np.int64)] = primal.values
    return np.clip(values, 0.0, 1.0)


def _binarize(missing_n, w, fixed, cost, time_limit: float, stats: GreedyStats) -> np.ndarray:
    """Cheapest 0/1 features on the LP support hitting every negative (CP-SAT, hinted)."""
    n = len(w)
    patterns = unique_rows(missing_n[~missing_n[:, fixed].any(axis=1)])
    model = cp_model.CpModel()
    b = [model.new_bool_var(f"b{j}") for j in range(n)]
    for j in np.flatnonzero(fixed):
        model.add(b[j] == 1)
    for pattern in patterns:
        model.add_bool_or([b[j] for j in np.flatnonzero(pattern)])
    scale = 1000  # CP-SAT wants integer costs
    model.minimize(sum(round(scale * c) * v for c, v in zip(cost, b, strict=True)))
    for j in range(n):
        model.add_hint(b[j], bool(w[j] >= 0.5))
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1  # deterministic
    solver.parameters.max_deterministic_time = time_limit
    stats.cp_sat_solves += 1
    status = solver.solve(model)
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return np.array([bool(solver.value(v)) for v in b])
    return np.ones(n, dtype=bool)  # the whole support is always feasible
