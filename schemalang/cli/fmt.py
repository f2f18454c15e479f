"""``schemalang fmt``: rewrite schema files in the canonical layout (comments kept)."""

from __future__ import annotations

import argparse
import difflib
import sys

from schemalang.errors import EXIT_INPUT, EXIT_OK, EXIT_UNREACHABLE, SourceError


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "fmt",
        help="format schema files in place in the canonical layout (--check, --diff)",
        description="Rewrite schema files in the canonical layout, atomically. Exit 1 with --check "
        "if a file would change, 3 if a file does not parse.",
    )
    parser.add_argument("files", nargs="+", metavar="FILE")
    parser.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 if a file would change"
    )
    parser.add_argument(
        "--diff", action="store_true", help="print a unified diff instead of writing"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from schemalang.fileio import atomic_write_text
    from schemalang.parser import parse
    from schemalang.printer import dumps

    status = EXIT_OK
    for path in args.files:
        try:
            with open(path, encoding="utf-8") as handle:
                text = handle.read()
            formatted = dumps(parse(text, path, check=False))
        except SourceError as error:
            print(str(error), file=sys.stderr)
            status = EXIT_INPUT
            continue
        except (OSError, UnicodeDecodeError) as error:
            print(f"schemalang: error: {path}: {error}", file=sys.stderr)
            status = EXIT_INPUT
            continue
        if formatted == text:
            continue
        if args.diff:
            sys.stdout.writelines(
                difflib.unified_diff(
                    text.splitlines(keepends=True),
                    formatted.splitlines(keepends=True),
                    fromfile=path,
                    tofile=f"{path} (formatted)",
                )
            )
        if args.check or args.diff:
            print(f"would reformat {path}", file=sys.stderr)
            if status == EXIT_OK:
                status = EXIT_UNREACHABLE
            continue
        atomic_write_text(path, formatted)
        print(f"reformatted {path}", file=sys.stderr)
    return status
