"""The ``schemalang`` command: argument parsing, dispatch and the one shared error path.

Each subcommand lives in its own module exposing ``register(subparsers)``; the module sets
``func`` on its parser to a ``run(args) -> int`` callable.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Sequence

from schemalang._version import __version__
from schemalang.errors import EXIT_INPUT, SchemalangError

EPILOG = """exit codes:
  0  ok / reward reachable
  1  not reachable within the horizon, or a check found differences
  2  usage error
  3  input error (syntax, unknown name, bad scene or file)
  4  timeout or unknown
"""


def _subcommand_modules() -> list:
    from schemalang.cli import (
        check,
        conformance,
        evaluate,
        fmt,
        learn,
        play,
        query,
        rollout,
        scene,
        score,
        train,
    )

    return [rollout, scene, conformance, check, fmt, learn, train, score, query, play, evaluate]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="schemalang",
        description="Schema Networks: learn game physics as readable rules, plan by SAT.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"schemalang {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback of an error")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for module in _subcommand_modules():
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except SchemalangError as error:
        if args.debug:
            traceback.print_exc()
        print(f"schemalang: error: {error}", file=sys.stderr)
        return error.exit_code
    except BrokenPipeError:
        # the reader went away (e.g. `| head`): not an error of ours or the user's
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (silence the flush at exit)
        return 0
    except OSError as error:
        # A file the user named cannot be read or written: their input, not our bug.
        if args.debug:
            traceback.print_exc()
        print(f"schemalang: error: {_file_error(error)}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("schemalang: interrupted", file=sys.stderr)
        return 130


def _file_error(error: OSError) -> str:
    """``PATH: reason``, the path first as in every other input error (not ``[Errno 2] ...``)."""
    if error.filename is None or not error.strerror:
        return str(error)
    return f"{error.filename}: {error.strerror}"
