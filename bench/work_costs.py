"""Fit the nominal costs of :mod:`solver.work` here and print them beside the ones in use.

    python bench/work_costs.py --model MODEL.schema [--decisions 40] [--horizon 40]

Each decision (Standard, OffsetPaddle and MiddleWall scenes after a random number of
track-policy frames, no budget) records the work it did — steps unrolled, groundings looked at,
clauses emitted, SAT propagations — and the time of each phase; least squares gives seconds per
unit. A fit far from the constants in use means a nominal second is no longer about a second
here (the agent still plays deterministically; it only plans more or less per real second).
"""

from __future__ import annotations

import argparse

import numpy as np
from schemalang.solver import work
from schemalang.solver.plan import Planner

import schemalang
from schemalang.agent.collect import vocabulary_of
from schemalang.agent.observe import observe_env

VARIANTS = ("standard", "offset-paddle", "middle-wall")


def fit(columns: list[np.ndarray], seconds: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares costs (no intercept) and r²."""
    x = np.stack(columns, axis=1)
    coef, *_ = np.linalg.lstsq(x, seconds, rcond=None)
    residual = seconds - x @ coef
    return coef, 1.0 - float(residual.var() / seconds.var())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--decisions", type=int, default=40)
    parser.add_argument("--horizon", type=int, default=40)
    args = parser.parse_args()
    program = schemalang.load(args.model)
    rng = np.random.default_rng(3)
    rows = []
    for i in range(args.decisions):
        variant = VARIANTS[i % len(VARIANTS)]
        network = schemalang.compile_program(program, vocabulary_of(variant))
        _, state = observe_env(variant, 50 + i, int(rng.integers(1, 150)))
        with Planner(network, horizon=args.horizon).problem(state) as problem:
            stats = problem.decide().stats
            u = problem.unrolled
            work_done = (len(u.steps), u.firings_seen, stats.clauses_emitted)
            times = (stats.unroll_time, stats.encode_time, stats.solve_time)
            rows.append((*work_done, problem.sat.propagations, *times))
    a = np.array(rows, dtype=np.float64)
    unroll, r2_unroll = fit([a[:, 0], a[:, 1]], a[:, 4])
    encode, r2_encode = fit([a[:, 2]], a[:, 5])
    solve, r2_solve = fit([a[:, 3]], a[:, 6])
    print(f"{len(a)} decisions at horizon {args.horizon}")
    print("| cost | fitted here | in use | r² |")
    print("|---|---|---|---|")
    table = [
        ("seconds per step", unroll[0], work.SECONDS_PER_STEP, r2_unroll),
        ("seconds per firing", unroll[1], work.SECONDS_PER_FIRING, r2_unroll),
        ("seconds per clause", encode[0], work.SECONDS_PER_CLAUSE, r2_encode),
        ("seconds per propagation", solve[0], work.SECONDS_PER_PROPAGATION, r2_solve),
    ]
    for name, fitted, used, r2 in table:
        print(f"| {name} | {fitted:.2e} | {used:.2e} | {r2:.2f} |")
    nominal = [work.nominal_seconds(*map(int, r[:4])) for r in rows]
    spent = a[:, 4:].sum(axis=1)
    ratio = spent / np.maximum(nominal, 1e-9)
    print(f"real / nominal seconds per decision: median {np.median(ratio):.2f}, ", end="")
    print(f"range {ratio.min():.2f}-{ratio.max():.2f}")


if __name__ == "__main__":
    main()
