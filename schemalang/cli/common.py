"""Small helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import json
import sys


def emit_json(obj: object) -> None:
    """One JSON object on stdout."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


def add_env_arguments(parser: argparse.ArgumentParser) -> None:
    from schemalang.envs.policies import POLICIES
    from schemalang.envs.registration import BY_SHORT

    parser.add_argument("env", metavar="ENV", help=f"variation: {', '.join(BY_SHORT)} (or an id)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episode(s) (default 0)")
    parser.add_argument(
        "--deterministic", action="store_true", help="no paddle slip, no bounce resampling"
    )
    parser.add_argument(
        "--policy",
        default="track",
        choices=list(POLICIES),
        help="action policy (default track)",
    )


def nonnegative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def reach_pair(text: str) -> tuple[int, int]:
    """``COLSxROWS``, e.g. ``9x5``."""
    cols, sep, rows = text.lower().partition("x")
    try:
        pair = (int(cols), int(rows))
    except ValueError:
        pair = None
    if not sep or pair is None or min(pair) < 0:
        raise argparse.ArgumentTypeError(f"expected COLSxROWS such as 9x5, got {text!r}")
    return pair


def attribute_names(text: str) -> tuple[str, ...]:
    """A comma-separated list of attribute names; ``none`` (or nothing) for none."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    return () if names == ("none",) else names


def check_attributes(option: str, names: tuple[str, ...], attributes) -> None:
    """An input error (an unknown attribute, DESIGN §8) naming the ``names`` that are not
    among ``attributes``."""
    from schemalang.errors import InputError

    unknown = [n for n in names if n not in attributes]
    if unknown:
        raise InputError(f"{option}: the model has no attribute {', '.join(unknown)}")


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:  # NaN too
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def load_network(model: str, env: str):
    """The model file compiled against ``env``'s vocabulary (a mismatch is an input error)."""
    import schemalang
    from schemalang.agent.collect import vocabulary_of
    from schemalang.envs import resolve
    from schemalang.errors import InputError

    variant = resolve(env)
    program = schemalang.load(model)
    try:
        return schemalang.compile_program(program, vocabulary_of(variant.short))
    except InputError as error:
        raise InputError(f"{model}: {error} of {variant.env_id}") from None
