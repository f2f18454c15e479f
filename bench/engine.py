"""Engine speed per variation: steps/s with entity extraction off and on (DESIGN §9 budgets).

    python bench/engine.py [--steps N]

Budgets on the 2-core reference machine: >= 20,000 steps/s without entities, >= 2,000 with.
The original engine runs about 22 steps/s (research notes), printed as the ratio's baseline.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from schemalang.envs import VARIANTS, make

ORIGINAL_STEPS_PER_S = 22.0


def measure(short: str, steps: int, entities: bool) -> float:
    env = make(short, entities=entities, max_episode_steps=None)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(3, size=steps).tolist()
    start = time.perf_counter()
    for i, a in enumerate(actions):
        _, _, terminated, _, _ = env.step(a)
        if terminated:
            env.reset(seed=i)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    print(f"{'variant':16} {'steps/s':>10} {'x orig':>8} {'+entities':>10} {'x orig':>8}")
    for v in VARIANTS:
        plain = measure(v.short, args.steps, entities=False)
        ent = measure(v.short, max(args.steps // 10, 500), entities=True)
        print(
            f"{v.short:16} {plain:10.0f} {plain / ORIGINAL_STEPS_PER_S:8.0f} "
            f"{ent:10.0f} {ent / ORIGINAL_STEPS_PER_S:8.0f}"
        )


if __name__ == "__main__":
    main()
