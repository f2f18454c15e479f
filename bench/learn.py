"""Learning speed and quality: learn Mini from N frames, then score held-out transitions.

    python bench/learn.py [--frames 20000] [--score-frames 3000] [--deterministic] [--workers 0]

Prints the time to collect and to learn, the peak memory, and precision / recall per attribute
family on fresh Mini transitions (another seed) and, for transfer, on Standard, MiddleWall and
OffsetPaddle. Targets (issue: learning): 100,000 frames in <= 5 min and <= 2 GB; on Mini in
deterministic mode, precision 1.0 and recall >= 0.999 for every attribute.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import schemalang
from schemalang.agent.collect import vocabulary_of
from schemalang.agent.score import score
from schemalang.agent.training import LearnJob, run_learn


def family(name: str) -> str:
    return name.split("[")[0]


def print_score(label: str, report) -> None:
    sums: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0])
    for name, c in report.attributes.items():
        s = sums[family(name)]
        s[0], s[1], s[2] = s[0] + c.tp, s[1] + c.fp, s[2] + c.fn
    for name, c in report.rewards.items():
        sums[f"reward {name}"] = [c.tp, c.fp, c.fn]
    print(
        f"\n{label}: {report.transitions} transitions, {report.excluded} excluded, "
        f"exact {report.exact_share:.4f}"
    )
    print(f"  {'family':16} {'precision':>9} {'recall':>9} {'events':>8}")
    for name, (tp, fp, fn) in sums.items():
        if tp + fp + fn:
            p = f"{tp / (tp + fp):.4f}" if tp + fp else "-"
            r = f"{tp / (tp + fn):.4f}" if tp + fn else "-"
            print(f"  {name:16} {p:>9} {r:>9} {tp + fn:8d}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--score-frames", type=int, default=3000)
    parser.add_argument("--deterministic", action="store_true")
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("--policy", default="track")
    args = parser.parse_args()
    job = LearnJob("mini", args.frames, 0, args.policy, args.deterministic)
    phases: dict[str, float] = {}

    def log(phase: str, done: int, total: int | None) -> None:
        phases.setdefault(phase, time.perf_counter())

    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "mini.schema"
        start = time.perf_counter()
        report = run_learn(job, out, workers=args.workers, log=log)
        end = time.perf_counter()
        program = schemalang.load(out)
    collect_s = phases.get("learn", end) - start
    rss = (
        max(
            resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
            resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
        )
        / 1024
    )
    mode = "deterministic" if args.deterministic else "stochastic"
    print(
        f"Mini, {args.frames} frames ({mode}, {args.policy}): collect {collect_s:.1f} s, "
        f"learn {end - start - collect_s:.1f} s, total {end - start:.1f} s, "
        f"peak RSS {rss:.0f} MB (largest process)"
    )
    print(
        f"  {report['rows']} distinct rows of {report['row_occurrences']} occurrences, "
        f"{report['cell_types']} cell types, {report['schemas']} schemas, "
        f"{report['excluded_unpredictable_steps']} unpredictable steps left out"
    )
    for env in ("mini", "standard", "middle-wall", "offset-paddle"):
        network = schemalang.compile_program(program, vocabulary_of(env))
        held_out = score(
            network, env, args.score_frames, seed=12345, deterministic=args.deterministic
        )
        print_score(f"{env} (held out, seed 12345)", held_out)


if __name__ == "__main__":
    main()
