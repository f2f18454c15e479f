"""Planning cost per variant and horizon: CNF sizes, build and solve times, decision p50 / p99.

    python bench/plan.py --model MODEL.schema [--variants standard,mini] [--horizons 25,50,100,200]
                         [--scenes 10] [--solver g4] [--compare-solvers g4,cd195,m22]
                         [--vanishing ball] [--repeat 3] [--budget 2] [--frames 1:80]

Each scene is a state of the deterministic variation after a random number of track-policy frames,
drawn from ``--frames LO:HI`` (from LO up to HI, excluded). The default's first 80 frames keep the
ball below MiddleWall's wall, so its row then equals Standard's; `--frames 100:800` gives scenes
around the wall. A decision is the paper's procedure (`Problem.decide`): ground + forward pass,
encode the cone of the queried rewards, solve. Clause counts: the full grounding with nothing
folded, what is left after the forward pass, what was actually emitted (the cone of influence), over
the steps the queries made the forward pass build ("steps unrolled": a reward found at step k needs
k of them); "T answered" is less than T where the grounding budget cut the unrolling. With --repeat
N each decision is made N times and timed by its fastest run (this machine's speed drifts 1.5-2x
within an hour; the first decision also loads the compiled kernels). Targets (issue: planning):
decision p50 <= 50 ms and p99 <= 1 s at the agent's horizon on Standard, <= 2 GB.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
from schemalang.solver.plan import Planner
from schemalang.solver.work import WorkBudget

import schemalang
from schemalang.agent.agent import DECISION_BUDGET
from schemalang.agent.collect import vocabulary_of
from schemalang.agent.observe import observe_env


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


SCENE_FRAMES = (1, 80)  # track-policy frames before a scene, by default


def scenes(
    variant: str, n: int, seed: int, frames: tuple[int, int] = SCENE_FRAMES
) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [observe_env(variant, seed + i, int(rng.integers(*frames)))[1] for i in range(n)]


def frame_range(text: str) -> tuple[int, int]:
    """``LO:HI`` as (LO, HI), for ``--frames``."""
    try:
        low, high = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO:HI (e.g. 1:80), got {text!r}") from None
    if not 0 <= low < high:
        raise argparse.ArgumentTypeError(f"expected 0 <= LO < HI, got {text!r}")
    return low, high


def measure(
    network,
    states,
    horizon: int,
    solver: str,
    vanishing: tuple[str, ...] = (),
    repeat: int = 1,
    budget: float | None = None,
) -> dict:
    planner = Planner(network, horizon=horizon, solver=solver, vanishing=vanishing)
    rows = []
    for state in states:
        total = float("inf")
        for _ in range(
            repeat
        ):  # the same decision each time: its best time, the machine's noise aside
            start = time.perf_counter()
            result = planner.decide(state, timeout=None if budget is None else WorkBudget(budget))
            total = min(total, time.perf_counter() - start)
        rows.append((result, total))
    stats = [r.stats for r, _ in rows]
    return {
        "answered": np.mean([s.horizon for s in stats]),
        "unrolled": np.mean([s.unrolled_steps for s in stats]),
        "naive": np.mean([s.clauses_naive for s in stats]),
        "folded": np.mean([s.clauses_folded for s in stats]),
        "emitted": np.mean([s.clauses_emitted for s in stats]),
        "build": np.mean([s.unroll_time + s.encode_time for s in stats]),
        "solve": np.mean([s.solve_time for s in stats]),
        "p50": percentile([t for _, t in rows], 50),
        "p99": percentile([t for _, t in rows], 99),
        "answers": [(r.status.value, r.step, len(r.penalties)) for r, _ in rows],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--variants", default="standard,mini,middle-wall,offset-paddle")
    parser.add_argument("--horizons", default="25,50,100,200")
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--frames",
        type=frame_range,
        default=SCENE_FRAMES,
        help="LO:HI, the track-policy frames before a scene (default {}:{})".format(*SCENE_FRAMES),
    )
    parser.add_argument("--solver", default="g4")
    parser.add_argument("--compare-solvers", default="", help="e.g. g4,cd195,m22")
    parser.add_argument(
        "--budget",
        type=float,
        default=None,
        help="a work budget per decision in nominal seconds, as the agent gives "
        f"(its default: {DECISION_BUDGET:g})",
    )
    parser.add_argument(
        "--repeat", type=int, default=1, help="decide each scene N times; time: the fastest"
    )
    parser.add_argument(
        "--vanishing",
        default="",
        help="attributes whose vanishing unrewarded is minimised second, e.g. ball (the agent's)",
    )
    args = parser.parse_args()
    if args.repeat < 1 or (args.budget is not None and args.budget < 0):
        parser.error("--repeat must be at least 1 and --budget not negative")
    program = schemalang.load(args.model)
    print(f"model {args.model}: {len(program.schemas)} schemas; solver {args.solver}")
    header = (
        "| variant | T | T answered | steps unrolled | clauses naive | after folding | emitted "
        "| build s | solve s | decision p50 ms | p99 ms |"
    )
    print(header)
    print("|" + "---|" * 11)
    horizons = [int(h) for h in args.horizons.split(",")]
    vanishing = tuple(n for n in args.vanishing.split(",") if n)
    for variant in args.variants.split(","):
        network = schemalang.compile_program(program, vocabulary_of(variant))
        states = scenes(variant, args.scenes, args.seed, args.frames)
        for horizon in horizons:
            m = measure(network, states, horizon, args.solver, vanishing, args.repeat, args.budget)
            print(
                f"| {variant} | {horizon} | {m['answered']:.0f} | {m['unrolled']:.0f} "
                f"| {m['naive']:.3g} "
                f"| {m['folded']:.3g} "
                f"| {m['emitted']:.0f} | {m['build']:.3f} | {m['solve']:.3f} "
                f"| {m['p50'] * 1000:.0f} | {m['p99'] * 1000:.0f} |",
                flush=True,
            )
        if args.compare_solvers:
            names = args.compare_solvers.split(",")
            results = {n: measure(network, states, horizons[0], n) for n in names}
            same = len({tuple(r["answers"]) for r in results.values()}) == 1
            timing = ", ".join(
                f"{n} solve {r['solve'] * 1000:.1f} ms p50 {r['p50'] * 1000:.0f} ms"
                for n, r in results.items()
            )
            print(f"  solvers at T={horizons[0]}: {timing}; same answers: {same}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {rss:.0f} MB")


if __name__ == "__main__":
    main()
