"""``schemalang train``: learn by planning with the schemas learned so far (the paper)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from schemalang.cli.common import emit_json, nonnegative_int, positive_int


def register(subparsers) -> None:
    from schemalang.envs.registration import BY_SHORT

    parser = subparsers.add_parser(
        "train",
        help="learn a model by playing with it: a model-free round, then rounds of planning",
        description="Round 0 plays the explore policy; each later round the planning agent plays "
        "(epsilon-greedy) with the model of the round before, and the model is learned again "
        "from all the data. Progress (frames, schemas, recent score) goes to stderr; a "
        "checkpoint folder MODEL.train/ lets --resume continue after the last finished round.",
    )
    parser.add_argument("env", metavar="ENV", help=f"variation: {', '.join(BY_SHORT)}")
    parser.add_argument("--frames", type=positive_int, default=20000, help="(default 20000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--output", required=True, metavar="MODEL.schema")
    parser.add_argument("--rounds", type=nonnegative_int, default=2, help="planning rounds (2)")
    parser.add_argument(
        "--agent-share", type=float, default=0.3, help="share of the frames the agent plays (0.3)"
    )
    parser.add_argument("--epsilon", type=float, default=0.1, help="random-action rate (0.1)")
    parser.add_argument("--horizon", type=positive_int, default=40, help="planning horizon (40)")
    parser.add_argument("--resume", action="store_true", help="continue from MODEL.train/")
    parser.add_argument("--workers", type=nonnegative_int, default=0, help="0: one per core")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from schemalang.agent.train import TrainJob, run_train
    from schemalang.envs import resolve
    from schemalang.errors import UsageError

    if not 0 <= args.agent_share <= 1 or not 0 <= args.epsilon <= 1:
        raise UsageError("--agent-share and --epsilon must be between 0 and 1")
    job = TrainJob(
        resolve(args.env).short,
        args.frames,
        args.seed,
        rounds=args.rounds,
        agent_share=args.agent_share,
        epsilon=args.epsilon,
        horizon=args.horizon,
    )
    report = run_train(
        job,
        Path(args.output),
        resume=args.resume,
        workers=args.workers,
        log=lambda message: print(f"train: {message}", file=sys.stderr, flush=True),
    )
    if args.json:
        emit_json(report)
    else:
        last = report["rounds"][-1]
        print(f"{args.output}: {last['schemas']} schemas from {last['frames']} frames")
    return 0
