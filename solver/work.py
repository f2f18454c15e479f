"""Budgets in work rather than time, so that a decision does not depend on the machine's load.

A wall-clock budget makes the planner's answers depend on how busy the machine is: the same
episode, seed and model play differently when another job shares the cores. A
:class:`WorkBudget` counts instead what the planner did — steps unrolled, groundings looked at,
clauses emitted, SAT propagations — each at a fixed cost in *nominal seconds*, so the same query
gets the same answer on any machine, loaded or not. The costs were fitted on the reference
machine (2 cores, 2026-12-15) by ``python bench/work_costs.py --model MODEL``, over 40 decisions
at horizon 40 on Standard, OffsetPaddle and MiddleWall scenes: there a nominal second is close
to a second (solve r² 0.99, encode 0.99, unroll 0.84, within 0.76–2.9× per decision).
The compiled firing kernels (2026-12-17) made unrolling about 1.5× faster than these costs say,
and the compiled forward-pass step (later that day) about 3× in all; the costs are kept as
fitted, so that a seed plays the game it played before (a refit changes games).
"""

from __future__ import annotations

from dataclasses import dataclass

SECONDS_PER_STEP = 1.8e-3  # one step of the forward pass, besides its groundings
SECONDS_PER_FIRING = 1.6e-7  # one grounding the forward pass looks at
SECONDS_PER_CLAUSE = 8.2e-7  # one clause encoded and handed to the solver
SECONDS_PER_PROPAGATION = 4.1e-8  # one SAT propagation
PROPAGATIONS_PER_CONFLICT = 20  # for solvers that can only limit conflicts (CaDiCaL)


@dataclass(frozen=True)
class WorkBudget:
    """A budget of ``seconds`` nominal seconds of work (see the module's docstring)."""

    seconds: float

    def __post_init__(self):
        if self.seconds < 0:
            raise ValueError("a work budget cannot be negative")


def nominal_seconds(steps: int, firings: int, clauses: int, propagations: int) -> float:
    """The nominal cost of the work counted."""
    return (
        steps * SECONDS_PER_STEP
        + firings * SECONDS_PER_FIRING
        + clauses * SECONDS_PER_CLAUSE
        + propagations * SECONDS_PER_PROPAGATION
    )
