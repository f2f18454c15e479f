"""``schemalang learn``: learn a schema model from frames of a variation."""

from __future__ import annotations

import argparse
from pathlib import Path

from schemalang.cli.common import (
    add_env_arguments,
    emit_json,
    nonnegative_int,
    positive_int,
    reach_pair,
)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "learn",
        help="learn schemas from frames of a variation (OR-Tools LP), write a .schema file",
        description="Collect frames with a policy, learn every attribute's and reward's schemas "
        "with the paper's greedy LP algorithm (zero false positives on the training rows), and "
        "write the model atomically. A checkpoint MODEL.ckpt/ lets --resume continue a killed run.",
    )
    add_env_arguments(parser)
    parser.add_argument("--frames", type=positive_int, default=20000, help="frames (default 20000)")
    parser.add_argument("-o", "--output", required=True, metavar="MODEL.schema")
    parser.add_argument("--resume", action="store_true", help="continue from MODEL.ckpt/")
    parser.add_argument(
        "--radius",
        type=nonnegative_int,
        default=4,
        help="columns the neighbourhood reaches each side (default 4)",
    )
    parser.add_argument(
        "--radius-y",
        type=nonnegative_int,
        default=None,
        help="rows it reaches above and below (default: the same as --radius)",
    )
    parser.add_argument(
        "--arm-x",
        type=nonnegative_int,
        default=24,
        help="reach along the target's row (default 24: a paddle sees the wall)",
    )
    parser.add_argument("--arm-y", type=nonnegative_int, default=0, help="reach along its column")
    parser.add_argument(
        "--wide",
        type=reach_pair,
        default=None,
        metavar="COLSxROWS",
        help="reach of a brick part's window (default 9x5: every part of a brick sees a ball "
        "touching it; 0x0 gives bricks the same window as everything else)",
    )
    parser.add_argument(
        "--budget", type=positive_int, default=2000, help="schemas per target, at most"
    )
    parser.add_argument(
        "--min-support",
        type=float,
        default=3.0,
        help="occurrences a schema must explain to be kept (default 3; 0 keeps every schema)",
    )
    parser.add_argument(
        "--mirror",
        action="store_true",
        help="learn from each frame's left-right mirror image too (Breakout's physics is "
        "symmetric; about twice the time; the protocol learns Mini so, see eval --mirror)",
    )
    parser.add_argument(
        "--upside-down",
        action="store_true",
        help="learn from the upside-down image of each step near the top wall too (walls and "
        "bricks turn a ball alike from above and below; Mini alone shows no fall onto a wall)",
    )
    parser.add_argument(
        "--workers", type=nonnegative_int, default=0, help="processes (0: one per core)"
    )
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from schemalang.agent.collect import DEFAULT_WINDOW
    from schemalang.agent.training import LearnJob, run_learn
    from schemalang.envs import resolve
    from schemalang.progress import Progress

    variant = resolve(args.env)
    wide = args.wide or (DEFAULT_WINDOW.wide_x, DEFAULT_WINDOW.wide_y)
    job = LearnJob(
        variant.short,
        args.frames,
        args.seed,
        args.policy,
        args.deterministic,
        radius=args.radius,
        arm_x=args.arm_x,
        arm_y=args.arm_y,
        radius_y=args.radius_y,
        wide_x=wide[0],
        wide_y=wide[1],
        budget=args.budget,
        min_support=args.min_support,
        mirror=args.mirror,
        upside_down=args.upside_down,
    )
    bars: dict[str, Progress] = {}

    def log(phase: str, done: int, total: int | None) -> None:
        if phase not in bars:
            for other in bars.values():
                other.close()
            bars[phase] = Progress(phase, total, enabled=not args.quiet)
        bars[phase].update(done, "frames" if phase == "collect" else "targets")

    report = run_learn(job, Path(args.output), args.resume, args.workers, log)
    if bars:
        list(bars.values())[-1].close()
    if args.json:
        emit_json(report)
    else:
        print(
            f"{report['output']}: {report['schemas']} schemas for {report['targets']} targets "
            f"from {report['rows']} distinct rows ({report['frames']} frames"
            f"{', half of them mirror images' if args.mirror else ''}"
            f"{_upside_down_count(args, report)}, "
            f"{report['excluded_unpredictable_steps']} unpredictable steps left out)"
        )
    return 0


def _upside_down_count(args: argparse.Namespace, report: dict) -> str:
    """How many of the report's frames are upside-down images (those beyond the played ones
    and their mirror images), as the summary line says it."""
    if not args.upside_down:
        return ""
    played = args.frames * (2 if args.mirror else 1)
    return f", {report['frames'] - played} upside-down images"
