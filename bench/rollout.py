"""Imagining a plan: the incremental rollout against ``predict`` step by step, in one run.

    python bench/rollout.py --model MODEL.schema [--variant standard] [--steps 40] [--scenes 5]

Each scene is a deterministic state after a few track-policy frames; the plan cycles through the
actions. Prints both times, their ratio, and whether the states agree.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from schemalang.solver.rollout import rollout

import schemalang
from schemalang.agent.collect import vocabulary_of
from schemalang.agent.observe import observe_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--variant", default="standard")
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--scenes", type=int, default=5)
    args = parser.parse_args()
    network = schemalang.compile_program(schemalang.load(args.model), vocabulary_of(args.variant))
    plan = [k % max(len(network.actions), 1) for k in range(args.steps)]
    slow = fast = 0.0
    same = True
    for seed in range(args.scenes):
        _, state = observe_env(args.variant, seed, 20 + 7 * seed)
        start = time.perf_counter()
        states = [state]
        for action in plan:
            states.append(network.predict(states[-1], action)[0])
        slow += time.perf_counter() - start
        start = time.perf_counter()
        incremental, _ = rollout(network, state, plan)
        fast += time.perf_counter() - start
        same &= all(np.array_equal(a, b) for a, b in zip(states, incremental, strict=True))
    n = args.scenes
    print(
        f"{args.variant}, {args.steps} steps, {len(network.schemas)} schemas: predict "
        f"{slow / n * 1000:.0f} ms, incremental {fast / n * 1000:.0f} ms per rollout, "
        f"ratio {slow / fast:.1f}; same states: {same}"
    )


if __name__ == "__main__":
    main()
