"""Planning queries on a schema network: exact answers by SAT over the unrolled network.

``Planner`` is built once from a compiled network and asked many times. Each observed state
becomes a :class:`Problem` (the forward pass, one incremental solver, the encoder); the queries
are its methods, and each returns a :class:`PlanResult`:

- :meth:`Problem.earliest` — the soonest step at which a positive reward can happen, and how;
- :meth:`Problem.fewest_penalties` — keeping that reward, the plan with the fewest penalty steps
  in the horizon (a totalizer and assumptions in the same solver);
- :meth:`Problem.avoid_earliest_penalties` — no reward reachable: avoid penalties earliest first;
- :meth:`Problem.decide` — the paper's procedure built from the three.

Rewards happen "at step t" when the network predicts them from the state after t-1 actions, so a
plan reaching step t has t actions.

With *watched* attributes (``vanishing``, the agent's ball), the last two procedures then keep
to the fewest the steps at which the watched object disappears with no reward: the network does
not know what it does there. That is checked by a rollout of the plan first, and encoded (where
the object may be at every step: most of the network) only when the plan loses it.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from pysat.card import ITotalizer
from schemalang.solver.encode import Encoder
from schemalang.solver.rollout import rollout, vanishing_attributes
from schemalang.solver.sat import DEFAULT_SOLVER, SatSolver, paused_collector
from schemalang.solver.unroll import MAX_GROUNDINGS, Firings, Unrolled
from schemalang.solver.work import SECONDS_PER_PROPAGATION, WorkBudget, nominal_seconds

from schemalang.network import Network


class Status(enum.Enum):
    REACHABLE = "reachable"
    UNREACHABLE = "unreachable"
    TIMEOUT = "timeout"


@dataclass
class Stats:
    """What a query cost; clause counts before folding, after folding, and as emitted."""

    horizon: int = 0  # the horizon answered for ...
    requested_horizon: int = 0  # ... and the one asked (more if memory or time cut it)
    unrolled_steps: int = 0  # steps the forward pass built (queries stop as soon as they can)
    variables: int = 0
    clauses_naive: int = 0
    clauses_folded: int = 0
    clauses_emitted: int = 0
    unroll_time: float = 0.0
    encode_time: float = 0.0
    solve_time: float = 0.0
    solver_calls: int = 0
    solver: str = ""

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class PlanResult:
    """An answer: the status, the step the goal is met (if any), the actions and what it costs.

    ``complete`` is false when the time budget cut an optimisation short: the plan is then the
    best one found so far (it still reaches ``step``), not a proven optimum.
    """

    status: Status
    step: int | None = None
    actions: tuple[str, ...] = ()
    penalties: tuple[int, ...] = ()  # steps at which the plan takes a penalty
    unavoidable: tuple[int, ...] = ()  # steps whose penalty no plan avoids (forward pass)
    vanishings: tuple[int, ...] = ()  # steps at which the watched object vanishes unrewarded
    earliest_possible: int | None = None  # the forward pass's lower bound on the reward step
    considered: int | None = None  # penalties were minimised over steps 1..considered
    complete: bool = True
    stats: Stats = field(default_factory=Stats)

    @property
    def reachable(self) -> bool:
        return self.status is Status.REACHABLE

    def as_dict(self) -> dict:
        return {
            "status": self.status.value,
            "step": self.step,
            "actions": list(self.actions),
            "penalties": list(self.penalties),
            "unavoidable": list(self.unavoidable),
            "vanishings": list(self.vanishings),
            "earliest_possible": self.earliest_possible,
            "considered": self.considered,
            "complete": self.complete,
            "stats": self.stats.as_dict(),
        }


Budget = float | WorkBudget | None  # wall-clock seconds, nominal seconds of work, or none


class _Deadline:
    """A budget's end on a clock: wall-clock time, or, for a :class:`WorkBudget`, the work
    the problem has done (so that the answer does not depend on the machine's load)."""

    BUILDING_SHARE = 0.5  # of a budget, the part the unrolling may use: the rest is the solver's

    def __init__(self, budget: Budget, work_clock: Callable[[], float]):
        self.work_clock = work_clock
        self.by_work = isinstance(budget, WorkBudget)
        seconds = budget.seconds if isinstance(budget, WorkBudget) else budget
        now = self.now()
        self.end = None if seconds is None else now + seconds
        self.building_end = None if seconds is None else now + self.BUILDING_SHARE * seconds

    def now(self) -> float:
        return self.work_clock() if self.by_work else time.perf_counter()

    def share(self, fraction: float) -> _Deadline:
        """A deadline for a first part of what is left."""
        left = self.left()
        part = None if left is None else fraction * left
        if self.by_work and part is not None:
            return _Deadline(WorkBudget(part), self.work_clock)
        return _Deadline(part, self.work_clock)

    def left(self) -> float | None:
        return None if self.end is None else max(0.0, self.end - self.now())

    def building_over(self) -> bool:
        return self.building_end is not None and self.now() >= self.building_end

    def solver_limits(self) -> dict:
        """What is left, as :meth:`SatSolver.solve`'s limits."""
        left = self.left()
        if self.by_work and left is not None:
            return {"propagations": int(left / SECONDS_PER_PROPAGATION)}
        return {"budget": left}


def _capped(limits: dict, propagations: int) -> dict:
    """Solver ``limits`` (:meth:`_Deadline.solver_limits`) with at most ``propagations``."""
    if "propagations" in limits:
        return {"propagations": min(limits["propagations"], propagations)}
    budget = limits["budget"]
    if budget is not None and budget < propagations * SECONDS_PER_PROPAGATION:
        return limits  # the time left binds first
    return {"propagations": propagations}


class _ClauseSink:
    """Where a problem's clauses go: its solver, and a record when DIMACS export is wanted.
    Its own object, not a method of the problem: the encoder holding a bound method made
    every problem a reference cycle, freed only by the garbage collector's full passes (a
    finished decision's unrolling, tens of MB, then lingered)."""

    def __init__(self, sat: SatSolver):
        self.sat = sat
        self.record: list[list[int]] | None = None

    def __call__(self, clauses: list[list[int]]) -> None:
        if self.record is not None:
            self.record.extend(clauses)
        self.sat.add(clauses)


class Problem:
    """One observed state unrolled for a horizon, with its own incremental solver."""

    REWARD_SEARCH_SHARE = 0.6  # of a decision's budget, what the search for a reward may use

    def __init__(
        self,
        network: Network,
        state: np.ndarray,
        horizon: int,
        solver: str,
        max_groundings: int = MAX_GROUNDINGS,
        firings: Firings | None = None,
        vanishing: tuple[int, ...] = (),
    ):
        """``vanishing`` (attribute ids, see :func:`vanishing_attributes`): the steps at which
        the last true entry of those attributes turns false with no reward are kept to the
        fewest, second to the penalties (:meth:`vanished`)."""
        if horizon < 1:
            raise ValueError("the horizon must be at least 1")
        start = time.perf_counter()
        self.network = network
        # the state's firings, kept for rollouts (the unrolling updates the ones it is given)
        self._firings = firings.copy() if firings is not None else None
        self._rollouts: dict[tuple[str, ...], tuple[int, ...]] = {}
        self.unrolled = Unrolled(network, state, horizon, max_groundings, firings)
        self.state = state
        self.stats = Stats(requested_horizon=horizon, solver=solver)
        self._setup_time = time.perf_counter() - start
        self.sat = SatSolver(solver)
        self._sink = _ClauseSink(self.sat)
        self.encoder = Encoder(self.unrolled, self._sink)
        values = network.reward_values
        self.positive = np.flatnonzero(values > 0)
        self.negative = np.flatnonzero(values < 0)
        self._goal: dict[int, int] = {}  # step -> cumulative "a positive reward by then"
        self._penalty: dict[int, int] = {}  # step -> "a penalty at this step" (0 = impossible)
        self.vanishing = vanishing
        self._watched = np.zeros(len(network.attributes), dtype=bool)
        self._watched[list(vanishing)] = True
        self._present: dict[int, int] = {}  # layer -> "a watched entry is true" (-1 = surely)
        self._vanish: dict[int, int] = {}  # step -> "the watched object vanishes unrewarded"
        # whether a plan can lose anything, a penalty or the watched object (the procedure
        # skips avoiding losses otherwise)
        self.penalizing = bool(self.negative.size or vanishing)
        # whether any action sequence may ever give a positive reward (by attribute alone)
        self._rewardable = bool(network.possible_rewards(state)[self.positive].any())

    @property
    def horizon(self) -> int:
        """The horizon answered for: the one asked, unless memory or time cut the unrolling."""
        return self.unrolled.horizon

    def _reach(self, t: int, deadline: _Deadline | None = None) -> int:
        """Unroll up to step ``t`` if need be; the last step that can be queried (<= t)."""
        built = self.unrolled.extend(t, deadline.building_over if deadline is not None else None)
        self.encoder.sync()
        return min(t, built)

    def __enter__(self) -> Problem:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.sat.close()

    # ------------------------------------------------------------------ encoding
    def work_done(self) -> float:
        """The work this problem has done so far, in nominal seconds (see :mod:`solver.work`)."""
        u = self.unrolled
        return nominal_seconds(
            len(u.steps), u.firings_seen, self.sat.n_clauses, self.sat.propagations
        )

    def _deadline(self, timeout: Budget) -> _Deadline:
        return _Deadline(timeout, self.work_done)

    def record_clauses(self) -> None:
        """Keep a copy of every clause from now on (for DIMACS export); call before querying."""
        if self._sink.record is None:
            self._sink.record = []

    def _new_var(self) -> int:
        return self.encoder.vars.fresh()

    def _solver_ids(self, ids) -> list[int]:
        return self.encoder.vars.map(np.asarray(ids, dtype=np.int64)).tolist()

    def _timed_encode(self, fn, *args):
        start = time.perf_counter()
        try:
            with paused_collector():
                return fn(*args)
        finally:
            self.stats.encode_time += time.perf_counter() - start

    def _reward_literals(self, rewards: np.ndarray, t: int) -> tuple[bool, list[int]]:
        """(certain, unknown variables) of "one of ``rewards`` happens at step t"."""
        self._reach(t)
        codes = self.unrolled.steps[t - 1].reward_var[rewards]
        return bool((codes == -2).any()), self._solver_ids(codes[codes > 0])

    def goal(self, t: int) -> int:
        """The literal "a positive reward at some step 1..t" (encoded on first use)."""
        for s in range(1, t + 1):
            if s in self._goal:
                continue
            self._timed_encode(self._define_goal, s)
        return self._goal[t]

    def _define_goal(self, s: int) -> None:
        for r in self.positive:
            self.encoder.rewards(int(r), range(s, s + 1))
        certain, lits = self._reward_literals(self.positive, s)
        g = self._new_var()
        members = lits + ([self._goal[s - 1]] if s > 1 else [])
        clauses = [[-m, g] for m in members] + ([[g]] if certain else [[-g, *members]])
        self._sink(clauses)
        self._goal[s] = g

    def penalty(self, t: int) -> int:
        """The literal "a penalty at step t"; 0 if none can happen, and -1 if one must."""
        if t not in self._penalty:
            self._penalty[t] = self._timed_encode(self._define_penalty, t)
        return self._penalty[t]

    def _define_penalty(self, t: int) -> int:
        certain, lits = self._reward_literals(self.negative, t)
        if certain:
            return -1
        for r in self.negative if lits else ():
            self.encoder.rewards(int(r), range(t, t + 1))
        return self._any(lits)

    def _any(self, lits: list[int]) -> int:
        """A literal equivalent to the OR of ``lits`` (0 if there are none)."""
        if len(lits) <= 1:
            return lits[0] if lits else 0
        p = self._new_var()
        self._sink([[-m, p] for m in lits] + [[-p, *lits]])
        return p

    def vanished(self, t: int) -> int:
        """The literal "the watched object disappears at step t, unrewarded" (0 if it cannot
        or nothing is watched, -1 if it must)."""
        if t not in self._vanish:
            self._vanish[t] = self._timed_encode(self._define_vanished, t) if self.vanishing else 0
        return self._vanish[t]

    def _define_vanished(self, t: int) -> int:
        before, after = self._watched_present(t - 1), self._watched_present(t)
        if before == 0 or after == -1:
            return 0
        every = np.arange(len(self.network.rewards))
        rewarded, lits = self._reward_literals(every, t)
        if rewarded:
            return 0
        for r in every if lits else ():
            self.encoder.rewards(int(r), range(t, t + 1))
        conjuncts = [before] * (before > 0) + [-after] * (after > 0) + [-m for m in lits]
        if not conjuncts:
            return -1
        v = self._new_var()
        self._sink([[-v, c] for c in conjuncts] + [[v, *(-c for c in conjuncts)]])
        return v

    def _watched_present(self, t: int) -> int:
        """The literal "some watched entry is true in layer t" (0 if none can be, -1 if one
        must)."""
        if t not in self._present:
            self._reach(t)
            layer = self.unrolled.layers[t]
            if layer.must_count[self._watched].any():
                self._present[t] = -1
            else:
                where = np.flatnonzero(self._watched[layer.unknown // self.unrolled.cells])
                self.encoder.entries(t, where)
                self._present[t] = self._any(self._solver_ids(layer.var[where]))
        return self._present[t]

    # ------------------------------------------------------------------ reading models
    def _actions(self, steps: int) -> tuple[str, ...]:
        """The model's first ``steps`` actions: the first action where it chose none (a step
        encoded nowhere, or not built)."""
        true = self.sat.true_set()
        names = self.network.actions
        plan = []
        for step in self.unrolled.steps[:steps]:
            ids = self.encoder.vars.lookup(step.actions).tolist()
            chosen = [i for i, v in enumerate(ids) if v in true]
            plan.append(names[chosen[0]] if chosen else names[0])
        return (*plan, *[names[0]] * (steps - len(plan)))

    def model_entries(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Layer t's encoded unknown entries (flat ``attribute*cells + cell``) and their values
        in the last model: what the solver imagines; the rest is decided or irrelevant."""
        layer = self.unrolled.layers[t]
        encoded = self.encoder.encoded_entries(t)
        true = self.sat.true_set()
        ids = self.encoder.vars.lookup(layer.var[encoded]).tolist()
        values = np.array([v in true for v in ids], dtype=bool)
        return layer.unknown[encoded], values

    def _penalties_in_model(self, upto: int) -> tuple[int, ...]:
        true = self.sat.true_set()
        return tuple(
            t for t in range(1, upto + 1) if self.penalty(t) == -1 or self.penalty(t) in true
        )

    def _imagined_vanishings(self, actions: tuple[str, ...], upto: int) -> tuple[int, ...]:
        """The steps (up to ``upto``) at which the watched object vanishes unrewarded when
        ``actions`` are played: by rollout, which is much cheaper than encoding where the
        object is at every step (most plans lose nothing, and then nothing more is asked)."""
        if not self.vanishing:
            return ()
        actions = tuple(actions[:upto])
        if actions not in self._rollouts:
            firings = self._firings.copy() if self._firings is not None else None
            _, rewards = rollout(
                self.network, self.state, actions, firings, vanishing=self.vanishing
            )
            self._rollouts[actions] = tuple(t for t, r in enumerate(rewards, 1) if r[-1])
        return self._rollouts[actions]

    def _finish(self, result: PlanResult) -> PlanResult:
        stats = replace(self.stats)
        u = self.unrolled
        stats.horizon, stats.unrolled_steps = self.horizon, len(u.steps)
        stats.clauses_naive, stats.clauses_folded = u.naive_clauses, u.folded_clauses
        stats.unroll_time = self._setup_time + u.seconds
        stats.variables = self.encoder.vars.top
        stats.clauses_emitted = self.sat.n_clauses
        stats.solve_time = self.sat.solve_time
        stats.solver_calls = self.sat.calls
        result.stats = stats
        return result

    def earliest_possible(self) -> int | None:
        """The forward pass's earliest step with a possible positive reward (a lower bound)."""
        return self._earliest_possible(None)

    def _earliest_possible(self, deadline: _Deadline | None) -> int | None:
        t = 1
        while self._reach(t, deadline) == t:
            if (self.unrolled.steps[t - 1].reward_var[self.positive] != -1).any():
                return t
            t += 1
        return None

    # ------------------------------------------------------------------ queries
    def earliest(self, timeout: Budget = None) -> PlanResult:
        """The soonest step at which a positive reward can happen within the horizon."""
        return self._earliest(self._deadline(timeout))

    def _earliest(self, deadline: _Deadline) -> PlanResult:
        if not self._rewardable:
            # none can ever come (Juggling has no brick): nothing to unroll the horizon for
            return self._finish(PlanResult(Status.UNREACHABLE))
        bound = self._earliest_possible(deadline)
        for h in range(bound or self.horizon + 1, self.horizon + 1):
            if self._reach(h, deadline) < h:
                break  # the unrolling was cut short
            answer = self.sat.solve([self.goal(h)], **deadline.solver_limits())
            if answer is None:
                return self._finish(PlanResult(Status.TIMEOUT, earliest_possible=bound))
            if answer:
                actions = self._actions(h)
                return self._finish(
                    PlanResult(Status.REACHABLE, step=h, actions=actions, earliest_possible=bound)
                )
        if self.unrolled.out_of_time:  # not proven for the horizon asked
            return self._finish(PlanResult(Status.TIMEOUT, earliest_possible=bound))
        return self._finish(PlanResult(Status.UNREACHABLE, earliest_possible=bound))

    def fewest_penalties(
        self, step: int | None = None, timeout: Budget = None, within: int | None = None
    ) -> PlanResult:
        """A plan with the fewest penalty steps among steps 1..``within``, with a positive
        reward by ``step``.

        ``within`` defaults to ``step`` (what follows the reward is the next decision's
        business) or, with no reward required (``step`` None), to the whole horizon. The
        search tightens a totalizer bound after each plan found; out of time, the best plan so
        far comes back with ``complete`` false.
        """
        return self._fewest(step, self._deadline(timeout), within)

    def _fewest(
        self, step: int | None, deadline: _Deadline, within: int | None = None
    ) -> PlanResult:
        wanted = within or step or self.horizon
        span = self._reach(max(wanted, step or 0), deadline)
        lits = [self.penalty(t) for t in range(1, min(span, wanted) + 1)]
        unavoidable = tuple(t for t, p in enumerate(lits, start=1) if p == -1)
        if step is not None and span < step:  # the unrolling was cut before the reward step
            cut = Status.TIMEOUT if self.unrolled.out_of_time else Status.UNREACHABLE
            return self._finish(PlanResult(cut, unavoidable=unavoidable))
        span = min(span, wanted)
        base = [self.goal(step)] if step is not None else []
        free = [p for p in lits if p > 0]
        status = Status.REACHABLE if step is not None else Status.UNREACHABLE
        answer = self.sat.solve(base, **deadline.solver_limits())
        if answer is None:
            return self._finish(PlanResult(Status.TIMEOUT, unavoidable=unavoidable))
        if not answer:  # the required reward is not reachable by `step`
            return self._finish(PlanResult(Status.UNREACHABLE, unavoidable=unavoidable))
        best = (self._actions(span), self._penalties_in_model(span))
        complete = span == wanted or not self.unrolled.out_of_time
        held: list[int] = []  # assumptions that keep the fewest penalties found
        if free:
            totalizer = ITotalizer(lits=free, ubound=len(free), top_id=self.encoder.vars.top)
            self.encoder.vars.top = totalizer.top_id
            self._sink(totalizer.cnf.clauses)
            while len(best[1]) > len(unavoidable):
                k = len(best[1]) - len(unavoidable)  # penalties taken that might be avoided
                answer = self.sat.solve([*base, -totalizer.rhs[k - 1]], **deadline.solver_limits())
                if answer is None:
                    complete = False
                    break
                if not answer:
                    break
                best = (self._actions(span), self._penalties_in_model(span))
            k = len(best[1]) - len(unavoidable)
            held = [-totalizer.rhs[k]] if k < len(free) else []
            totalizer.delete()
        if complete and self._imagined_vanishings(best[0], span):
            if not self.sat.has_model:  # the last tightening failed: the best plan again
                self.sat.solve([*base, *held], None)
            complete = self._fewest_vanishings([*base, *held], span, deadline)
            if self.sat.has_model:
                best = (self._actions(span), self._penalties_in_model(span))
        return self._finish(
            PlanResult(
                status,
                step=step,
                actions=best[0],
                penalties=best[1],
                unavoidable=unavoidable,
                considered=span,
                complete=complete,
                vanishings=self._imagined_vanishings(best[0], span),
            )
        )

    def avoid_earliest_penalties(self, timeout: Budget = None) -> PlanResult:
        """No reward wanted: the paper's "backtrack from the earliest predicted negative
        reward". The prediction is idling's: going through the possible penalties in time
        order, those idling avoids are kept avoided, those no plan avoids are taken, and the
        first one idling takes that some plan avoids is backtracked from; later ones are the
        next decision's.

        Not the earliest *possible* penalty: one that only some odd plan could cause (a
        raised paddle moved into the ball's path some steps ahead) is avoided by idling, and
        stopping there left the ball that idling does lose, ten steps later, to a decision
        twenty steps on, with no time left to reach it."""
        return self._avoid_earliest(self._deadline(timeout))

    def _avoid_earliest(self, deadline: _Deadline) -> PlanResult:
        unavoidable, kept = [], []
        complete, span = True, self.horizon
        idle = (self.network.actions[self._idle_action],) * self.horizon
        # Whether idling takes a penalty is read off idling's rollout, the world that
        # propagating its actions decides (the gates are full equivalences), so a penalty's
        # cone is encoded only once a solve needs it: to keep avoided one that idling avoids
        # when a later one is asked about. Most decisions ask about none (idling avoids every
        # penalty it can), and encoding every step's cone for nothing had made them the
        # costliest: Juggling's, out of budget at step 30 of 40 after 400,000 clauses.
        idle_takes = self._idle_penalty_steps(self.horizon)
        if not idle_takes and not self.vanishing and not self.unrolled.out_of_time:
            # idling takes none: the answer the pass below gives, every step's penalty avoided
            # by idling and none certain, without the forward pass it needs when no reward was
            # looked for (most of Juggling's decisions: 86 of 96 in 1,000 frames)
            return self._finish(
                PlanResult(
                    Status.UNREACHABLE,
                    actions=idle,
                    considered=self.horizon,
                    complete=True,
                )
            )
        deferred: list[int] = []  # steps whose penalty idling avoids, not encoded yet
        planned = False  # a plan that avoids more than idling was found
        for t in range(1, self.horizon + 1):
            if self._reach(t, deadline) < t:
                span, complete = t - 1, not self.unrolled.out_of_time
                break
            possible = self._penalty_possible(t)
            if possible == -1:
                unavoidable.append(t)
            if possible <= 0:
                continue
            if t not in idle_takes:
                deferred.append(t)  # avoided by idling, which every earlier choice allows
                continue
            kept.extend(self._kept_avoided(deferred))
            p = self.penalty(t)
            answer = self.sat.solve([*kept, -p], **deadline.solver_limits())
            if answer is False:
                kept.append(p)  # taken by every plan that keeps the earlier choices
                continue
            if answer is None:
                complete, span = False, t - 1
                break
            if self.vanishing:
                complete = self._fewest_vanishings(
                    [*kept, -p],
                    t,
                    deadline,
                    lambda held, p=p, t=t: self._with_slack([*kept, *held], p, t, deadline),
                )
            else:
                self._with_slack(kept, p, t, deadline)
            span, planned = t, True
            break
        else:  # idling avoids every penalty it can: idling, or the fewest vanishings
            if self.vanishing:
                kept.extend(self._kept_avoided(deferred))
                self._solve_trying(kept, [idle[: len(self.unrolled.steps)]], {"budget": None})
                complete = self._fewest_vanishings(kept, span, deadline)
                planned = True
        steps = self._plan_length()
        if planned:
            if not self.sat.has_model:  # take a model that keeps the choices made
                self._solve_trying(kept, [idle[: len(self.unrolled.steps)]], {"budget": None})
            actions, penalties = self._actions(steps), self._penalties_in_model(span)
        else:  # nothing avoids more than idling: idling, the model any solve here would give
            actions, penalties = idle[:steps], tuple(t for t in idle_takes if t <= span)
        return self._finish(
            PlanResult(
                Status.UNREACHABLE,
                actions=actions,
                penalties=penalties,
                unavoidable=tuple(unavoidable),
                considered=span,
                complete=complete,
                vanishings=self._imagined_vanishings(actions, span),
            )
        )

    def _plan_length(self) -> int:
        """The steps a plan avoiding penalties spans: those unrolled, which the search for a
        reward built to the horizon unless the budget or memory cut it. Where no reward is
        possible that search built nothing, and the steps after the last penalty asked about
        are not built: the horizon then, its steps beyond encoded nowhere and so the first
        action (``_actions``), as they were when built."""
        u = self.unrolled
        if self._rewardable or u.cut or u.out_of_time:
            return len(u.steps)
        return u.requested

    def _kept_avoided(self, deferred: list[int]) -> list[int]:
        """The literals that keep the penalties at the ``deferred`` steps avoided, encoded now
        in step order (the order they would have been met in); ``deferred`` is emptied."""
        literals = [-self.penalty(t) for t in deferred]
        deferred.clear()
        return literals

    def _penalty_possible(self, t: int) -> int:
        """What the forward pass says of a penalty at step ``t`` (reached), without encoding
        it: -1 one must happen, 0 none can, 1 one may."""
        if t in self._penalty:
            return max(-1, min(1, self._penalty[t]))
        codes = self.unrolled.steps[t - 1].reward_var[self.negative]
        if (codes == -2).any():
            return -1
        return int((codes > 0).any())

    def _idle_penalty_steps(self, steps: int) -> tuple[int, ...]:
        """The steps among 1..``steps`` at which idling takes a penalty, by rollout."""
        firings = self._firings.copy() if self._firings is not None else None
        _, rewards = rollout(self.network, self.state, [self._idle_action] * steps, firings)
        return tuple(t for t, r in enumerate(rewards, 1) if r[self.negative].any())

    def _fewest_vanishings(
        self,
        assumptions: list[int],
        upto: int,
        deadline: _Deadline,
        choose: Callable[[list[int]], None] | None = None,
    ) -> bool:
        """Among the plans that satisfy ``assumptions``, one where the watched object vanishes
        unrewarded (:meth:`vanished`) at the fewest steps of 1..``upto``: a second objective
        after the penalties, for a vanishing is the network not knowing, which is better than
        a known penalty (a ball caught where the network knows no bounce is usually still
        caught) and worse than a known escape. ``choose(extra)`` picks the plan under
        ``assumptions + extra`` (at least once; default: the model in hand, else any model of
        them); the solver's model is a plan of ``assumptions`` when this is called, and the
        plan chosen when it returns. False when the budget cut the search short (the plan is
        then the best found).

        Encoding where the object may be at every step is most of the network, so the
        vanishings are encoded lazily: only at the steps where some plan tried lost it. The
        fewest over those steps is a lower bound on the fewest over all steps; a plan that
        meets it is optimal, and one that does not vanishes at a step not yet encoded."""

        def any_model(extra: list[int]) -> None:
            self.sat.solve([*assumptions, *extra], None)

        chosen = choose is None  # the model in hand will do, if it loses no more than needed
        choose = choose or any_model
        watched: set[int] = set()
        fewest, held = 0, []  # over the watched steps
        while self.sat.has_model:
            steps = self._imagined_vanishings(self._actions(upto), upto)
            if len(steps) <= fewest and chosen:
                return True
            if len(steps) <= fewest:  # before the first choice: see what it picks
                choose(held)
                chosen = True
                continue
            watched.update(steps)
            lits = [self.vanished(t) for t in sorted(watched)]
            free = [v for v in lits if v > 0]
            count, held, complete = self._fewest_true(free, assumptions, deadline)
            if not self.sat.has_model:  # the last tightening failed: a model of the best
                self.sat.solve([*assumptions, *held], None)
            choose(held)
            chosen = True
            if not complete and self.sat.has_model:
                return False
            fewest = count + lits.count(-1)
        # the choice ran out of time without a plan: any plan that keeps the assumptions (a
        # penalty avoided stays avoided), not the caller's fallback, which may not
        self.sat.solve([*assumptions, *held], None)
        return False

    def _fewest_true(
        self, lits: list[int], assumptions: list[int], deadline: _Deadline
    ) -> tuple[int, list[int], bool]:
        """The fewest of ``lits`` true under ``assumptions`` (a totalizer, tightened after each
        model), the assumptions that hold them there, and whether that minimum was proven."""
        answer = self.sat.solve(assumptions, **deadline.solver_limits())
        if not answer:
            return 0, [], answer is False
        true = self.sat.true_set()
        count = sum(v in true for v in lits)
        totalizer = ITotalizer(lits=lits, ubound=len(lits), top_id=self.encoder.vars.top)
        self.encoder.vars.top = totalizer.top_id
        self._sink(totalizer.cnf.clauses)
        held = [-totalizer.rhs[count]] if count < len(lits) else []
        while count:
            answer = self.sat.solve(
                [*assumptions, -totalizer.rhs[count - 1]], **deadline.solver_limits()
            )
            if not answer:
                break
            true = self.sat.true_set()
            count = sum(v in true for v in lits)
            held = [-totalizer.rhs[count]]
        totalizer.delete()
        return count, held, answer is not None

    SLACK = (8, 4)  # idle steps tried before a penalty decided at its own step, most first
    # the most work one slack attempt may take (~0.12 nominal s): slack is a preference, and
    # the rare attempt that needs more (8M propagations, half a second, in one of 90 scenes)
    # is not worth a decision's time.
    SLACK_PROPAGATIONS = 3_000_000

    def _with_slack(self, kept: list[int], penalty: int, t: int, deadline: _Deadline) -> None:
        """Prefer a plan that is done early, so that it survives a world that slips now and
        then (the paddle moves 1 px instead of 2 on 10% of moves): one that gets there just in
        time fails, one with slack absorbs the slips. Where the ``penalty`` at ``t`` is decided
        at its own step (a ball caught by a paddle on the floor), the plan idles the 8, else 4,
        steps before it (all of them when it is that near). Where it is decided well before
        (the ball meets a raised paddle some 20 steps before the floor), those steps come
        after the moment that matters, and a move at that moment is a risk the model may not
        see (a paddle moved onto a ball lets it through): the plan is then done as soon as it
        can be and idles from there to the penalty. The solver is left holding a model of the
        plan chosen."""
        if not self._can_idle:
            return
        avoided = [*kept, -penalty]
        idle = self._action_literals(("noop",) * t)
        in_hand = self._actions(t)  # the plan that avoids it: tried first, idling from there
        if t - self._decisive_step(kept, penalty, t, deadline) <= max(self.SLACK):
            starts = [max(0, t - m) for m in self.SLACK]
        else:
            starts = [self._earliest_idle_start(avoided, idle, in_hand, deadline)]
        for first in dict.fromkeys(starts):  # distinct, in order
            limits = self._slack_limits(deadline)
            if self._solve_trying([*avoided, *idle[first:]], [in_hand[:first]], limits):
                return
        # back to a plan without slack: found before, so not left to a budget that the slack
        # attempts may have spent (that would lose the avoided penalty)
        self.sat.solve(avoided, None)

    def _slack_limits(self, deadline: _Deadline) -> dict:
        """The limits of one solver call made for slack: what is left of the decision's
        budget, and at most SLACK_PROPAGATIONS."""
        return _capped(deadline.solver_limits(), self.SLACK_PROPAGATIONS)

    # a candidate that propagates without conflict is a model in all but name; the cap only
    # stops one that leaves the solver something to search
    CANDIDATE_PROPAGATIONS = 200_000

    @property
    def _can_idle(self) -> bool:
        return "noop" in self.network.actions

    @property
    def _idle_action(self) -> int:
        """The action that stands for doing nothing: noop, else the first one."""
        return self.network.actions.index("noop") if self._can_idle else 0

    def _action_literals(self, actions: Sequence[str]) -> list[int]:
        """Solver literals that fix the first ``len(actions)`` steps' actions."""
        index = self.network.actions.index
        steps = self.unrolled.steps[: len(actions)]
        return self._solver_ids([s.actions[index(a)] for s, a in zip(steps, actions, strict=True)])

    def _solve_trying(
        self, assumptions: list[int], candidates: Sequence[Sequence[str]], limits: dict
    ) -> bool | None:
        """The answer for ``assumptions``, trying the action sequences ``candidates`` first.
        With the actions given, unit propagation decides the world (the gates are full
        equivalences): a candidate is checked by propagation alone, which leaves the solver
        as it was when it fails, and becomes the model when it holds. The search alone took
        up to 5.8M propagations (0.6 s) to find a plan as simple as standing still. Same
        answer; the model may differ."""
        for plan in candidates:
            trial = [*assumptions, *self._action_literals(plan)]
            if self.sat.propagates(trial) is False:
                continue
            if self.sat.solve(trial, **_capped(limits, self.CANDIDATE_PROPAGATIONS)):
                return True
        return self.sat.solve(assumptions, **limits)

    def _decisive_step(self, kept: list[int], penalty: int, t: int, deadline: _Deadline) -> int:
        """The fewest first actions of the plan in hand after which no continuation takes the
        ``penalty`` at ``t`` (binary search: what q actions settle, q + 1 settle too)."""
        true = self.sat.true_set()
        chosen = [
            [v for v in self._solver_ids(s.actions) if v in true][:1]
            for s in self.unrolled.steps[:t]
        ]
        settled, open_ = t, 0
        while settled - open_ > 1:
            q = (settled + open_) // 2
            prefix = [v for lits in chosen[:q] for v in lits]
            answer = self.sat.solve([*kept, *prefix, penalty], **self._slack_limits(deadline))
            if answer is None:
                return t  # out of time: take the penalty's own step
            settled, open_ = (q, open_) if not answer else (settled, q)
        return settled

    def _earliest_idle_start(
        self,
        avoided: list[int],
        idle: list[int],
        in_hand: tuple[str, ...],
        deadline: _Deadline,
    ) -> int:
        """The earliest step from which idling up to ``len(idle)`` still keeps ``avoided``
        (binary search: a plan that idles from p idles from p + 1 too), trying the plan
        ``in_hand`` up to there first."""
        feasible, infeasible = len(idle), -1
        while feasible - infeasible > 1:
            first = (feasible + infeasible) // 2
            answer = self._solve_trying(
                [*avoided, *idle[first:]], [in_hand[:first]], self._slack_limits(deadline)
            )
            if answer is None:
                break
            feasible, infeasible = (first, infeasible) if answer else (feasible, first)
        return feasible

    def decide(self, timeout: Budget = None) -> PlanResult:
        """The paper's planning step: soonest positive reward, then fewest penalties keeping it;
        with no positive reward in reach, avoid the earliest penalties.

        With a budget, the reward search has the first 60% of it; if it finds none in that
        time, the answer is a timeout that still carries a penalty-avoiding plan when one was
        found with the rest."""
        deadline = self._deadline(timeout)
        first = self._earliest(deadline.share(self.REWARD_SEARCH_SHARE))
        if first.status is Status.TIMEOUT and self.penalizing:
            # no reward found in the time the search had: the best answer left is a plan that
            # avoids penalties, made with the rest of the time (still marked a timeout)
            avoided = self._avoid_earliest(deadline)
            avoided.status, avoided.complete = Status.TIMEOUT, False
            avoided.earliest_possible = first.earliest_possible
            return avoided
        if first.status is Status.TIMEOUT:
            return first
        if first.reachable:
            if not self.penalizing:
                return first
            kept = self._fewest(first.step, deadline)
            if kept.status is Status.TIMEOUT:  # keep the reward plan found, marked incomplete
                first.complete = False
                return self._finish(first)
            kept.earliest_possible = first.earliest_possible
            return kept
        if not self.penalizing:
            return first
        avoided = self._avoid_earliest(deadline)
        if avoided.status is Status.TIMEOUT:
            return avoided
        avoided.earliest_possible = first.earliest_possible
        return avoided

    # ------------------------------------------------------------------ export
    def dimacs(self, horizon: int | None = None) -> str:
        """The CNF of "a positive reward by ``horizon``" (default: the whole horizon) as DIMACS.

        Satisfiable exactly when :meth:`earliest` finds a reward at or before that step.
        """
        h = self._reach(self.horizon if horizon is None else horizon)
        if self._sink.record is None:
            raise RuntimeError("call record_clauses() before the first query to export DIMACS")
        if self.earliest_possible() is None or self.earliest_possible() > h:
            clauses = [*self._sink.record, [1], [-1]]  # the forward pass proved it impossible
        else:
            clauses = [*self._sink.record, [self.goal(h)]]
        lines = [f"p cnf {max(self.encoder.vars.top, 1)} {len(clauses)}"]
        lines += [" ".join(map(str, c)) + " 0" for c in clauses]
        return "\n".join(lines) + "\n"


class Planner:
    """Planning on one network; each query grounds the observed state afresh."""

    def __init__(
        self,
        network: Network,
        *,
        horizon: int = 50,
        solver: str = DEFAULT_SOLVER,
        max_groundings: int = MAX_GROUNDINGS,
        vanishing: Sequence[str] = (),
    ):
        """``vanishing``: names of attributes whose disappearing unrewarded the queries keep to
        the fewest steps, second to penalties (see :func:`vanishing_attributes`)."""
        SatSolver(solver).close()  # refuse a bad solver name now, not at the first query
        self.network = network
        self.horizon = horizon
        self.solver = solver
        self.max_groundings = max_groundings
        self.vanishing = vanishing_attributes(network, vanishing)

    def problem(
        self, state: np.ndarray, horizon: int | None = None, firings: Firings | None = None
    ) -> Problem:
        """The state unrolled for ``horizon`` steps; use it as a context manager. ``firings``
        of ``state`` (see :class:`FiringsTracker`) save evaluating every grounding."""
        h = horizon or self.horizon
        return Problem(
            self.network, state, h, self.solver, self.max_groundings, firings, self.vanishing
        )

    def earliest(self, state, horizon: int | None = None, timeout: Budget = None):
        """The soonest reachable positive reward from ``state``."""
        with self.problem(state, horizon) as problem:
            return problem.earliest(timeout)

    def decide(
        self,
        state,
        horizon: int | None = None,
        timeout: Budget = None,
        firings: Firings | None = None,
    ):
        """The paper's planning step from ``state`` (see :meth:`Problem.decide`)."""
        with self.problem(state, horizon, firings) as problem:
            return problem.decide(timeout)

    def imagine(
        self, state: np.ndarray, actions, firings: Firings | None = None
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The network's rollout of ``actions`` from ``state``: states and rewards per step."""
        return rollout(self.network, state, actions, firings)
