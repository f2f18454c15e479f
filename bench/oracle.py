"""The oracle baseline's speed: seconds per game of the oracle planner on the true engine.

    python bench/oracle.py [--variants standard,juggling,...] [--frames 2500]
        [--seed 1000] [--aim 130]

Each game is one of the evaluation's oracle baseline games (``baseline_episode``, horizon 40):
a breadth-first search over actions on a deterministic copy of the engine at every decision
that needs one, and with nothing in reach the schema agent's aim up to ``--aim`` steps.
Prints each game's score, frames and seconds, and the total.
"""

from __future__ import annotations

import argparse
import time

from schemalang.agent.evaluation import NEGATIVE, ZERO_SHOT, baseline_episode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", default=",".join((*ZERO_SHOT, NEGATIVE)))
    parser.add_argument("--frames", type=int, default=2500, help="(1000 on HalfNegative)")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--horizon", type=int, default=40)
    parser.add_argument("--aim", type=int, default=130, help="steps (0: no aim)")
    args = parser.parse_args()
    total = 0.0
    print(f"{'variant':16} {'score':>6} {'frames':>7} {'seconds':>8}")
    for name in args.variants.split(","):
        frames = min(args.frames, 1000) if name == NEGATIVE else args.frames
        start = time.perf_counter()
        score, played = baseline_episode(name, args.seed, frames, "oracle", args.horizon, args.aim)
        seconds = time.perf_counter() - start
        total += seconds
        print(f"{name:16} {score:6.0f} {played:7d} {seconds:8.1f}", flush=True)
    print(f"total {total:.1f} s")


if __name__ == "__main__":
    main()
