"""``schemalang scene``: write the game state reached after some steps as a scene file."""

from __future__ import annotations

import argparse
import sys

from schemalang.cli.common import add_env_arguments, nonnegative_int


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "scene",
        help="write the state reached after K steps of a variation as a scene file",
        description="Play K steps with a policy, then write the full game state as a scene file.",
    )
    add_env_arguments(parser)
    parser.add_argument(
        "--steps", type=nonnegative_int, default=0, help="steps to play (default 0)"
    )
    parser.add_argument(
        "-o", "--output", metavar="FILE", help="scene file to write (default stdout)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from schemalang.envs import make, resolve
    from schemalang.envs.policies import get_policy
    from schemalang.fileio import atomic_write_text

    variant = resolve(args.env)
    policy = get_policy(args.policy)
    env = make(variant.short, max_episode_steps=None, deterministic=args.deterministic)
    env.reset(seed=args.seed)
    base = env.unwrapped
    rng = np.random.default_rng(args.seed + 1_000_003)
    played = 0
    for _ in range(args.steps):
        _, _, terminated, _, _ = env.step(policy(base.engine, rng))
        played += 1
        if terminated:
            break
    mode = "deterministic" if args.deterministic else "stochastic"
    comment = (
        f"{variant.env_id} ({mode}), seed {args.seed}, {played} steps of the {args.policy} policy"
    )
    text = base.scene(comment).to_text()
    if args.output:
        atomic_write_text(args.output, text)
    else:
        sys.stdout.write(text)
    return 0
