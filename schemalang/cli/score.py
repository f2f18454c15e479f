"""``schemalang score``: one-step prediction quality of a model on fresh transitions."""

from __future__ import annotations

import argparse

from schemalang.cli.common import add_env_arguments, emit_json, load_network, positive_int


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "score",
        help="measure a model's one-step predictions: precision / recall per attribute and reward",
        description="Play fresh transitions and compare the model's predicted next state and "
        "rewards with the engine's. Steps no entity state can predict are excluded and counted.",
    )
    parser.add_argument("model", metavar="MODEL.schema")
    add_env_arguments(parser)
    parser.add_argument("--frames", type=positive_int, default=2000, help="frames (default 2000)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.set_defaults(func=run)


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.4f}"


def run(args: argparse.Namespace) -> int:
    from schemalang.agent.score import score
    from schemalang.envs import resolve

    variant = resolve(args.env)
    network = load_network(args.model, args.env)
    report = score(network, variant.short, args.frames, args.seed, args.policy, args.deterministic)
    if args.json:
        emit_json({"model": args.model, "env": variant.env_id, **report.to_json()})
        return 0
    print(
        f"{report.transitions} transitions ({report.excluded} unpredictable excluded, "
        f"{report.masked_cells} randomly filled cells masked); "
        f"predicted exactly: {report.exact_share:.4f}"
    )
    print(f"{'target':18} {'precision':>9} {'recall':>9} {'events':>8}")
    for name, c in [
        *report.attributes.items(),
        *(("reward " + k, v) for k, v in report.rewards.items()),
    ]:
        if c.tp + c.fp + c.fn:
            print(f"{name:18} {_fmt(c.precision):>9} {_fmt(c.recall):>9} {c.tp + c.fn:8d}")
    return 0
