"""``schemalang conformance``: replay the original engine's traces and compare step for step."""

from __future__ import annotations

import argparse
from collections import Counter

from schemalang.cli.common import emit_json
from schemalang.errors import EXIT_OK, EXIT_UNREACHABLE


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "conformance",
        help="replay recorded traces of the original engine and report which match",
        description="Replay every trace of a schema-games-trace/1 file (.jsonl or .jsonl.gz) and "
        "compare each step. Exit 0 if all match, 1 if any differ, 3 if unreadable.",
    )
    parser.add_argument("file", metavar="FILE.jsonl", help="trace file")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from schemalang.envs.conformance import load_trace_file, replay

    trace_file = load_trace_file(args.file)
    results = [replay(trace) for trace in trace_file.traces]
    total, matched = Counter(), Counter()
    for result in results:
        total[result.config] += 1
        matched[result.config] += result.match
    n_ok = sum(matched.values())
    if args.json:
        emit_json(
            {
                "file": args.file,
                "variants": {c: {"match": matched[c], "total": total[c]} for c in total},
                "match": n_ok,
                "total": len(results),
                "failures": [
                    {
                        "id": r.trace_id,
                        "step": r.step,
                        "field": r.field,
                        "expected": r.expected,
                        "actual": r.actual,
                    }
                    for r in results
                    if not r.match
                ],
            }
        )
    else:
        for config in total:
            print(f"{config}: {matched[config]}/{total[config]} traces match")
        for result in results:
            if not result.match:
                print(result.describe())
        print(f"{n_ok}/{len(results)} traces match")
    return EXIT_OK if n_ok == len(results) else EXIT_UNREACHABLE
