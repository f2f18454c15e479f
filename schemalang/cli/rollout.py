"""``schemalang rollout``: play a variation with a baseline policy and report the scores."""

from __future__ import annotations

import argparse
import statistics
import sys

from schemalang.cli.common import add_env_arguments, emit_json, nonnegative_int, positive_int


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "rollout",
        help="play a variation with a baseline policy (random or track) and print the scores",
        description="Play episodes of a variation with a policy that needs no model.",
    )
    add_env_arguments(parser)
    parser.add_argument("--episodes", type=positive_int, default=3, help="episodes (default 3)")
    parser.add_argument(
        "--max-frames",
        type=nonnegative_int,
        default=None,
        help="frames per episode (default: the variation's registered limit)",
    )
    parser.add_argument("--scene", metavar="FILE", help="start every episode from this scene file")
    parser.add_argument("--show", action="store_true", help="print the final frame as text")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from schemalang.envs import make, resolve
    from schemalang.envs.policies import get_policy
    from schemalang.envs.scene import load_scene

    variant = resolve(args.env)
    policy = get_policy(args.policy)
    scene = load_scene(args.scene) if args.scene else None
    limit = args.max_frames if args.max_frames is not None else variant.max_episode_steps
    env = make(
        variant.short,
        max_episode_steps=limit or None,
        deterministic=args.deterministic,
        render_mode="ansi",
    )
    rng = np.random.default_rng(args.seed + 1_000_003)
    episodes = []
    for episode in range(args.episodes):
        env.reset(seed=args.seed + episode, options={"scene": scene} if scene else None)
        engine = env.unwrapped.engine
        score, frames, done = 0.0, 0, False
        while not done and (limit == 0 or frames < limit):
            _, reward, terminated, truncated, _ = env.step(policy(engine, rng))
            score += reward
            frames += 1
            done = terminated or truncated
        episodes.append(
            {
                "episode": episode,
                "seed": args.seed + episode,
                "score": score,
                "frames": frames,
                "bricks_left": engine.n_bricks,
            }
        )
        if not args.json:
            print(
                f"episode {episode}: score {score:+g} in {frames} frames "
                f"({engine.n_bricks} bricks left)"
            )
    scores = [e["score"] for e in episodes]
    mean = statistics.fmean(scores)
    std = statistics.pstdev(scores)
    if args.json:
        emit_json(
            {
                "env": variant.env_id,
                "policy": args.policy,
                "episodes": episodes,
                "mean": mean,
                "std": std,
            }
        )
    else:
        n = len(scores)
        print(f"{variant.short} / {args.policy}: mean {mean:+.2f} ± {std:.2f} over {n} episodes")
        if args.show:
            sys.stdout.write(env.render())
    env.close()
    return 0
