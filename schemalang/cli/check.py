"""``schemalang check``: parse and check schema files, reporting every diagnostic."""

from __future__ import annotations

import argparse
import sys

from schemalang.cli.common import emit_json
from schemalang.errors import EXIT_INPUT, EXIT_OK, Diagnostic, SourceError


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "check",
        help="check schema files: syntax, names, duplicates, offsets (exit 3 on any problem)",
        description="Parse and check schema files; every problem is printed as "
        "path:line:col: message with the line and a caret.",
    )
    parser.add_argument("files", nargs="+", metavar="FILE")
    parser.add_argument("--json", action="store_true", help="list the diagnostics as JSON")
    parser.set_defaults(func=run)


def diagnostics_of(path: str) -> list[Diagnostic]:
    """Diagnostics of one file (an unreadable file is one diagnostic at 1:1)."""
    from schemalang.parser import parse

    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError) as error:
        return [Diagnostic(path, 1, 1, f"cannot read file: {error}")]
    try:
        parse(text, path)
    except SourceError as error:
        return error.diagnostics
    return []


def run(args: argparse.Namespace) -> int:
    results = {path: diagnostics_of(path) for path in args.files}
    problems = [d for ds in results.values() for d in ds]
    if args.json:
        emit_json(
            {
                "files": [
                    {"path": p, "ok": not ds, "diagnostics": [d.to_json() for d in ds]}
                    for p, ds in results.items()
                ],
                "errors": len(problems),
            }
        )
    else:
        for diagnostic in problems:
            print(diagnostic.format(), file=sys.stderr)
        for path, ds in results.items():
            print(f"{path}: {'ok' if not ds else f'{len(ds)} error(s)'}")
    return EXIT_INPUT if problems else EXIT_OK
