"""``schemalang play``: the planning agent plays a variation with a learned model."""

from __future__ import annotations

import argparse
import statistics

from schemalang.cli.common import (
    attribute_names,
    check_attributes,
    emit_json,
    load_network,
    nonnegative_int,
    positive_int,
)


def add_vanishing_argument(parser: argparse.ArgumentParser, default: str | None) -> None:
    from schemalang.agent.agent import VANISHING

    parser.add_argument(
        "--vanishing",
        type=attribute_names,
        default=default,
        metavar="ATTRS",
        help="attributes (comma-separated, e.g. ball) whose vanishing from the model's "
        "imagination with no reward the planner avoids, second to penalties: the model does "
        f"not know what the ball does there; none: off (default {','.join(VANISHING) or 'none'})",
    )


def add_agent_arguments(parser: argparse.ArgumentParser) -> None:
    from schemalang.agent.agent import AIM, DECISION_BUDGET, VANISHING
    from schemalang.solver.sat import DEFAULT_SOLVER

    parser.add_argument("--horizon", type=positive_int, default=40, help="T (default 40)")
    parser.add_argument("--solver", default=DEFAULT_SOLVER, help=f"(default {DEFAULT_SOLVER})")
    parser.add_argument(
        "--decision-budget",
        type=float,
        default=DECISION_BUDGET,
        help="planning per decision before the best plan so far is taken, in nominal seconds "
        f"of work, so that a seed plays the same game under any load (default "
        f"{DECISION_BUDGET:g})",
    )
    parser.add_argument(
        "--wall-clock",
        action="store_true",
        help="count the decision budget in elapsed seconds instead (the game then depends on "
        "the machine's speed and load)",
    )
    parser.add_argument(
        "--aim",
        type=nonnegative_int,
        default=AIM,
        metavar="STEPS",
        help="with no reward within the horizon, pick the simple plan (one move k times, then "
        "idle) that the model foresees hitting bricks fastest (none hitting: keeping the ball "
        f"longest), over STEPS steps; 0: off (default {AIM})",
    )
    add_vanishing_argument(parser, ",".join(VANISHING))
    parser.add_argument(
        "--deterministic", action="store_true", help="no paddle slip, no bounce resampling"
    )


def register(subparsers) -> None:
    from schemalang.envs.registration import BY_SHORT

    parser = subparsers.add_parser(
        "play",
        help="play episodes with the planning agent and a model; print the scores",
        description="Play a variation with the planning agent (no learning): each episode's "
        "score, then the mean and standard deviation.",
    )
    parser.add_argument("model", metavar="MODEL.schema")
    parser.add_argument("env", metavar="ENV", help=f"variation: {', '.join(BY_SHORT)}")
    parser.add_argument("--episodes", type=positive_int, default=1, help="(default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument(
        "--max-frames",
        type=nonnegative_int,
        default=None,
        help="frames per episode (default: the variation's limit)",
    )
    add_agent_arguments(parser)
    parser.add_argument("--record", metavar="FILE.gif", help="animate the real frames")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from schemalang.agent.media import write_gif
    from schemalang.agent.play import play_episode
    from schemalang.envs import resolve
    from schemalang.errors import InputError, UsageError

    if args.decision_budget is not None and args.decision_budget < 0:
        raise UsageError("--decision-budget must be >= 0")
    if args.record and not Path(args.record).resolve().parent.is_dir():
        raise InputError(f"{args.record}: its folder does not exist")
    variant = resolve(args.env)
    network = load_network(args.model, args.env)
    check_attributes("--vanishing", args.vanishing, network.attributes)
    frames = [] if args.record else None
    episodes = []
    for k in range(args.episodes):
        episode = play_episode(
            network,
            variant.short,
            args.seed + k,
            max_frames=args.max_frames,
            deterministic=args.deterministic,
            horizon=args.horizon,
            solver=args.solver,
            decision_budget=args.decision_budget,
            wall_clock=args.wall_clock,
            aim=args.aim,
            vanishing=args.vanishing,
            on_frame=frames.append if frames is not None and k == 0 else None,
        )
        episodes.append(episode)
        if not args.json:
            print(
                f"episode {k}: score {episode.score:+g} in {episode.frames} frames "
                f"({episode.bricks_left} bricks left; {episode.decisions} plans, "
                f"{episode.frames_per_second:.0f} frames/s)"
            )
    if frames:
        write_gif(args.record, frames)
    scores = [e.score for e in episodes]
    mean, std = statistics.fmean(scores), statistics.pstdev(scores)
    if args.json:
        emit_json(
            {
                "model": args.model,
                "env": variant.env_id,
                "episodes": [e.as_dict() for e in episodes],
                "mean": mean,
                "std": std,
            }
        )
    else:
        print(f"{variant.short}: mean {mean:+.2f} ± {std:.2f} over {len(scores)} episodes")
    return 0
