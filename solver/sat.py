"""A CDCL solver from python-sat, with a budget on every call: wall-clock seconds, or a number
of propagations (the work budgets of :mod:`solver.work`).

Only solvers that honour assumptions and can be interrupted are offered: Kissat silently ignores
assumptions in python-sat, and Lingeling cannot be interrupted (research/solvers.md §2).
"""

from __future__ import annotations

import gc
import threading
import time
from collections import deque
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from itertools import repeat

import pysolvers  # python-sat's compiled backends
from pysat.solvers import Solver, SolverNames
from schemalang.solver.work import PROPAGATIONS_PER_CONFLICT, SECONDS_PER_PROPAGATION

from schemalang.errors import UsageError

DEFAULT_SOLVER = "g4"
_REFUSED = {"kissat404": "ignores assumptions", "lingeling": "cannot be interrupted"}
_REFUSED |= {"ergo": "is not a CDCL solver with assumptions"}


# How a work budget reaches a solver: as a propagation limit, except for these families.
_CONFLICTS_ONLY = {"cadical103", "cadical153", "cadical195", "cadical300"}  # conflicts only
_TIME_ONLY = {"maplecm", "maplesat", "cryptosat"}  # neither: the equivalent in wall-clock time

# Backends whose clauses go straight to the compiled function, past python-sat's wrapper (which
# only notes a root-level conflict, that the next solve call reports anyway): a third of the
# cost of adding the ~100k clauses of a decision. Family: (handle attribute, function).
_DIRECT_ADD = {"glucose4": ("glucose", pysolvers.glucose41_add_cl)}

_NO_PROPAGATE: set[str] = set()  # families whose backend has no propagate() (found on use)

SOLVERS = ("g4", "g3", "g42", "cd195", "cd153", "cd103", "cd300", "m22", "mgh", "mep", "mc")
SOLVERS += ("gc3", "gc4", "mcb", "mcm", "mpl", "mg3")


@contextmanager
def paused_collector() -> Iterator[None]:
    """Python's cyclic garbage collector off for a block that builds clauses as lists: the
    hundreds of thousands of small lists of a large encoding trigger collection after
    collection, each walking every live object (half the encoding time of a 0.5M-clause
    decision), and lists of ints cannot form cycles."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def solver_names() -> list[str]:
    """The short names accepted by :class:`SatSolver` (any python-sat alias works too)."""
    return list(SOLVERS)


def solver_family(name: str) -> str:
    """python-sat's family name of a solver alias (``g4`` -> ``glucose4``)."""
    for family, aliases in vars(SolverNames).items():
        if not family.startswith("_") and name in aliases:
            if family in _REFUSED:
                raise UsageError(f"solver {name!r} {_REFUSED[family]}; pick another")
            return family
    raise UsageError(f"unknown solver {name!r} (known: {', '.join(solver_names())})")


class SatSolver:
    """An incremental solver; a context manager like pysat's, with budgets in seconds."""

    def __init__(self, name: str = DEFAULT_SOLVER):
        self.family = solver_family(name)
        self.name = name
        self._solver = Solver(name=self.name)
        self.calls = 0
        self.solve_time = 0.0
        self.n_clauses = 0
        self.propagations = 0  # in all calls so far
        self._model: set[int] | None = None
        self._satisfied = False  # whether the last call found a model

    def __enter__(self) -> SatSolver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._solver is not None:
            self._solver.delete()
            self._solver = None

    def add(self, clauses: Iterable[list[int]]) -> None:
        """Add clauses in bulk (the collector is paused: it dominates large builds)."""
        with paused_collector():
            backend = self._solver.solver
            if self.family in _DIRECT_ADD:
                attribute, add = _DIRECT_ADD[self.family]
                clauses = clauses if isinstance(clauses, list) else list(clauses)
                # consumed in C: no Python loop around the calls
                deque(map(add, repeat(getattr(backend, attribute)), clauses), maxlen=0)
                self.n_clauses += len(clauses)
                return
            add = backend.add_clause  # the backend itself: one wrapper call less
            n = 0
            for clause in clauses:
                add(clause)
                n += 1
            self.n_clauses += n

    def solve(
        self,
        assumptions: list[int],
        budget: float | None = None,
        propagations: int | None = None,
    ) -> bool | None:
        """True (sat), False (unsat) or None when a budget ran out first: ``budget`` seconds
        of wall-clock time, or ``propagations`` (conflicts, at a fixed ratio, for solvers that
        cannot count propagations; solvers that honour neither get the equivalent in time)."""
        self.calls += 1
        self._model = None
        start = time.perf_counter()
        answer = None
        try:
            if propagations is not None:
                answer = self._solve_with_work_limit(assumptions, propagations)
            elif budget is None:
                answer = self._solver.solve(assumptions=assumptions)
            elif budget > 0:
                answer = self._solve_with_time_limit(assumptions, budget)
            return answer
        finally:
            self._satisfied = answer is True
            self.solve_time += time.perf_counter() - start
            self.propagations = self._solver.accum_stats().get("propagations", 0)

    def _solve_with_time_limit(self, assumptions: list[int], budget: float) -> bool | None:
        if self.family in _CONFLICTS_ONLY:
            return self._solve_in_slices(assumptions, budget)
        timer = threading.Timer(budget, self._solver.interrupt)
        timer.start()
        try:
            return self._solver.solve_limited(assumptions=assumptions, expect_interrupt=True)
        finally:
            timer.cancel()
            self._solver.clear_interrupt()

    def _solve_in_slices(self, assumptions: list[int], budget: float) -> bool | None:
        """A wall-clock budget for a solver python-sat cannot interrupt (CaDiCaL): calls
        limited in conflicts, each sized by the rate so far to a quarter of the time left (an
        interrupted call keeps what it learned, so slicing costs little)."""
        end = time.perf_counter() + budget
        conflicts = 100
        while True:
            start = time.perf_counter()
            before = self._solver.accum_stats().get("conflicts", 0)
            self._solver.conf_budget(conflicts)
            try:
                answer = self._solver.solve_limited(assumptions=assumptions)
            finally:
                self._solver.conf_budget(-1)
            now = time.perf_counter()
            if answer is not None or now >= end:
                return answer
            done = self._solver.accum_stats().get("conflicts", 0) - before
            rate = done / max(now - start, 1e-6)
            conflicts = max(100, int(rate * (end - now) / 4))

    def _solve_with_work_limit(self, assumptions: list[int], propagations: int) -> bool | None:
        if propagations <= 0:
            return None
        family = self.family
        if family in _TIME_ONLY:
            return self._solve_with_time_limit(assumptions, propagations * SECONDS_PER_PROPAGATION)
        if family in _CONFLICTS_ONLY:
            limit = self._solver.conf_budget
            limit(propagations // PROPAGATIONS_PER_CONFLICT + 1)
        else:
            limit = self._solver.prop_budget
            limit(propagations)
        try:
            return self._solver.solve_limited(assumptions=assumptions)
        finally:
            limit(-1)

    def propagates(self, assumptions: list[int]) -> bool | None:
        """Whether unit propagation alone under ``assumptions`` meets no conflict (None where
        the backend cannot say). Nothing the solver holds changes: no clause is learned, no
        phase saved, the last model is kept."""
        if self.family in _NO_PROPAGATE:
            return None
        try:
            status, _ = self._solver.propagate(assumptions=assumptions, phase_saving=0)
        except NotImplementedError:
            _NO_PROPAGATE.add(self.family)
            return None
        self.propagations = self._solver.accum_stats().get("propagations", 0)
        return bool(status)

    @property
    def has_model(self) -> bool:
        """Whether the last call found a model (so :meth:`true_set` can read one)."""
        return self._satisfied

    def true_set(self) -> set[int]:
        """The variables true in the last model."""
        if self._model is None:
            self._model = {v for v in self._solver.get_model() if v > 0}
        return self._model
