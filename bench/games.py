"""Full-length games per variant, as in the README's table: mean ± std per variant beside the paper.

    python bench/games.py --model MINI.schema [--negative-model RN.schema]
                          [--variants standard,offset-paddle,...] [--episodes 8] [--seed 100]
                          [--aim 130] [--vanishing ball|none] [--max-frames F] [--workers 2]

Each episode is `schemalang play MODEL VARIANT --seed S` (the same agent and options), so a
figure here is that command's; episodes run in parallel, one process per worker, and decision
budgets count work, so the scores do not depend on ``--workers`` or on the machine's load.
HalfNegative is played with ``--negative-model`` (learned on RandomNegative), the rest with
``--model`` (learned on Mini).
"""

from __future__ import annotations

import argparse
import statistics
from concurrent.futures import ProcessPoolExecutor

from schemalang.agent.agent import AIM, VANISHING
from schemalang.agent.evaluation import NEGATIVE, PAPER, ZERO_SHOT
from schemalang.agent.play import play_episode
from schemalang.cli.common import attribute_names, load_network


def one_episode(
    model: str,
    variant: str,
    seed: int,
    aim: int,
    vanishing: tuple[str, ...],
    max_frames: int | None,
):
    episode = play_episode(
        load_network(model, variant),
        variant,
        seed,
        aim=aim,
        vanishing=vanishing,
        max_frames=max_frames,
        horizon=40,
    )
    return variant, seed, episode.score, episode.frames, episode.frames_per_second


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="learned on Mini")
    parser.add_argument("--negative-model", help="learned on RandomNegative, for HalfNegative")
    parser.add_argument("--variants", default=",".join((*ZERO_SHOT, NEGATIVE)))
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seed", type=int, default=100, help="seed of the first episode")
    parser.add_argument("--aim", type=int, default=AIM, help=f"(default {AIM}; 0: off)")
    parser.add_argument(
        "--vanishing",
        type=attribute_names,
        default=",".join(VANISHING),
        help=f"e.g. ball (default {','.join(VANISHING) or 'none'})",
    )
    parser.add_argument("--max-frames", type=int, help="(default: the variation's limit)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    variants = [v for v in args.variants.split(",") if v]
    if NEGATIVE in variants and not args.negative_model:
        variants.remove(NEGATIVE)
    jobs = [
        (args.negative_model if v == NEGATIVE else args.model, v, args.seed + k)
        for v in variants
        for k in range(args.episodes)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [
            pool.submit(one_episode, *job, args.aim, args.vanishing, args.max_frames)
            for job in jobs
        ]
        results = [f.result() for f in futures]
    vanishing = ",".join(args.vanishing) or "none"
    print(
        f"aim {args.aim}, vanishing {vanishing}, {args.episodes} episodes per variant from seed "
        f"{args.seed}\n"
    )
    print("| variant | schemalang | paper | per episode | frames/s |")
    print("|---|---|---|---|---|")
    for variant in variants:
        mine = [r for r in results if r[0] == variant]
        scores = [r[2] for r in mine]
        fps = statistics.fmean(r[4] for r in mine)
        per_episode = ", ".join(f"{s:g}" for s in scores)
        print(
            f"| {variant} | {statistics.fmean(scores):.1f} ± {statistics.pstdev(scores):.1f} "
            f"| {PAPER.get(variant, float('nan')):.2f} | {per_episode} | {fps:.0f} |"
        )


if __name__ == "__main__":
    main()
