"""``schemalang eval``: the paper's training + zero-shot evaluation protocol, as tables."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from schemalang.cli.common import (
    check_attributes,
    emit_json,
    nonnegative_int,
    positive_float,
    positive_int,
)

MIRROR_DEFAULT = "mini"  # what Protocol().mirror is: a test keeps the two the same


def register(subparsers) -> None:
    from schemalang.agent.agent import DECISION_BUDGET
    from schemalang.cli.play import add_vanishing_argument

    parser = subparsers.add_parser(
        "eval",
        help="train on Mini, play the variations zero-shot; write the tables (quick by default)",
        description="The paper's protocol: learn Mini per training seed, play Standard, "
        "OffsetPaddle, MiddleWall, RandomTarget, Juggling zero-shot; learn RandomNegative, play "
        "HalfNegative; random and oracle baselines. Without --full a quick preset runs (1 seed, "
        "8k frames of Mini, 5k of RandomNegative, 400-frame episodes, four variants). "
        "Writes results.md, results.json and curve.png into -o DIR; the models and the "
        "finished games (games.jsonl) are kept there, so a re-run resumes.",
    )
    parser.add_argument("--full", action="store_true", help="the whole protocol (long)")
    parser.add_argument("--train-seeds", type=positive_int, help="(full: 5)")
    parser.add_argument("--frames", type=positive_int, help="Mini training frames (full: 100000)")
    parser.add_argument("--episodes", type=positive_int, help="per seed and variant (full: 3)")
    parser.add_argument("--max-frames", type=positive_int, help="frames per episode")
    parser.add_argument("--horizon", type=positive_int, help="planning horizon (default 40)")
    parser.add_argument(
        "--aim",
        type=nonnegative_int,
        metavar="STEPS",
        help="aim up to STEPS ahead beyond the horizon (see play --aim; 0: off)",
    )
    parser.add_argument(
        "--decision-budget",
        type=positive_float,
        help="the agent's planning per decision, in nominal seconds of work (see play "
        f"--decision-budget; default {DECISION_BUDGET:g})",
    )
    add_vanishing_argument(parser, None)
    parser.add_argument(
        "--mirror",
        nargs="*",
        choices=("mini", "random-negative", "none"),  # evaluation.LEARNED_NAMES, unimported
        metavar="ENV",
        help="the environments (mini, random-negative) whose models learn from each frame's "
        "left-right mirror image too (see learn --mirror); no ENV: both; none: neither "
        f"(default: {MIRROR_DEFAULT})",
    )
    parser.add_argument("--models", nargs="+", type=Path, help="trained Mini models: no training")
    parser.add_argument(
        "--negative-models", nargs="+", type=Path, help="trained RandomNegative models"
    )
    parser.add_argument("--no-baselines", action="store_true", help="skip random and oracle")
    parser.add_argument(
        "--workers",
        type=nonnegative_int,
        default=0,
        help="games played at a time, and learning processes (0: one per core); the same "
        "results for any number",
    )
    parser.add_argument("-o", "--output", type=Path, default=Path("eval-results"), help="folder")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from schemalang.agent.evaluation import QUICK, Protocol, markdown_table, run_protocol

    protocol = Protocol() if args.full else QUICK
    overrides = {
        "train_seeds": args.train_seeds,
        "frames": args.frames,
        "episodes": args.episodes,
        "max_frames": args.max_frames,
        "horizon": args.horizon,
        "aim": args.aim,
        "decision_budget": args.decision_budget,
        "vanishing": args.vanishing,
    }
    if args.vanishing:
        from schemalang.agent.collect import vocabulary_of

        check_attributes("--vanishing", args.vanishing, vocabulary_of("mini"))
    given = {k: v for k, v in overrides.items() if v is not None}
    protocol = dataclasses.replace(protocol, **given)
    if args.no_baselines:
        protocol = dataclasses.replace(protocol, baselines=False)
    if args.mirror is not None:
        from schemalang.agent.evaluation import LEARNED_NAMES
        from schemalang.errors import InputError

        mirror = tuple(LEARNED_NAMES) if not args.mirror else tuple(args.mirror)
        if "none" in mirror and len(mirror) > 1:
            raise InputError("--mirror: none goes alone")
        protocol = dataclasses.replace(protocol, mirror=() if "none" in mirror else mirror)
    for path in (*(args.models or ()), *(args.negative_models or ())):
        if not path.exists():
            from schemalang.errors import InputError

            raise InputError(f"{path}: no such model file")
    start = time.monotonic()

    def log(message: str) -> None:
        elapsed = time.monotonic() - start
        print(f"eval: {message} [{elapsed:.0f}s]", file=sys.stderr, flush=True)

    results = run_protocol(
        protocol,
        args.output,
        models=args.models,
        negative_models=args.negative_models,
        log=log,
        workers=args.workers,
    )
    if args.json:
        emit_json(dataclasses.asdict(results))
    else:
        sys.stdout.write(markdown_table(results))
        print(f"written: {args.output}/results.md, results.json, curve.png")
    return 0
