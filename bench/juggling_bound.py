"""The best Juggling score any policy can expect on the full protocol's games: per game, the
highest probability of keeping all three balls through their first fall, and what the misses
cost at the least.

    python bench/juggling_bound.py [--steps 60] [--train-seeds 5] [--episodes 3] [--workers 2]

The games are the protocol's (`schemalang eval --full`: seeds 1000 × train seed + episode, on
the stochastic default engine). The three balls start near the centre, 55 px up, with random
downward velocities (as in the original engine, research notes §5): all three reach the floor
within about 55 steps, and where two of them arrive too far apart for one paddle, a ball is
lost whatever the agent does. :func:`schemalang.agent.bounds.keep_every_ball` computes the
chance exactly, over every action, every slip of the paddle and every resampled bounce with
its probability. Each game then loses at least one ball with probability 1 − p, so no agent's
expected mean score can pass −mean(1 − p): only the first ball is counted, and only within
``--steps``.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from schemalang.envs import make

from schemalang.agent.bounds import keep_every_ball

PAPER = -0.11  # Schema Networks' Juggling score (the paper's Table)


def chance(seed: int, steps: int) -> tuple[int, float, float]:
    """(seed, the best chance to keep every ball for ``steps`` steps, seconds taken)."""
    env = make("juggling")
    env.reset(seed=seed)
    start = time.perf_counter()
    p = keep_every_ball(env.unwrapped.engine, steps)
    return seed, p, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--train-seeds", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if min(args.steps, args.train_seeds, args.episodes, args.workers) < 1:
        parser.error("--steps, --train-seeds, --episodes and --workers must be at least 1")
    seeds = [1000 * s + k for s in range(args.train_seeds) for k in range(args.episodes)]
    with ProcessPoolExecutor(args.workers) as pool:
        found = list(pool.map(chance, seeds, [args.steps] * len(seeds)))
    print(f"{'seed':>6} {'P(all kept ' + str(args.steps) + ' steps)':>24} {'seconds':>8}")
    for seed, p, seconds in found:
        print(f"{seed:>6} {p:>24.4f} {seconds:>8.1f}")
    lost = [1.0 - p for _, p, _ in found]
    forced = sum(p == 0.0 for _, p, _ in found)
    bound = -sum(lost) / len(lost) or 0.0  # not "-0.00"
    print(
        f"{forced} of {len(found)} games lose a ball whatever is done; the expected mean score "
        f"of any policy is at most {bound:.2f} (paper: {PAPER})"
    )


if __name__ == "__main__":
    main()
