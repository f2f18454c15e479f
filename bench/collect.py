"""Collecting speed: frames of a variation played into a row store, in one process.

    python bench/collect.py [--env mini] [--frames 5000] [--repeat 3]
        [--policy track] [--deterministic] [--mirror] [--workers 1]

Prints the seconds per run and the rows made. On its defaults, a fixed workload that changes
only with the collector: run it beside a timed learning job to tell a slow machine from a slow
change (it took 2.9 s for 5,000 Mini frames on a quick hour of the 2-core development machine,
4.2-5.7 s on a slow one, in which the full protocol's training took 1.7 times as long). With
``--frames 100000 --policy explore --deterministic --mirror --workers 2`` it times the
collection of one of the protocol's Mini models.
"""

from __future__ import annotations

import argparse
import time

from schemalang.envs.policies import POLICIES

from schemalang.agent.collect import collect_rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="mini")
    parser.add_argument("--frames", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--policy", default="track", choices=list(POLICIES))
    parser.add_argument("--deterministic", action="store_true")
    parser.add_argument("--mirror", action="store_true", help="the frames' mirror images too")
    parser.add_argument("--workers", type=int, default=1, help="0: one per core")
    args = parser.parse_args()
    for run in range(args.repeat + 1):  # the first run also compiles the kernels (cached)
        start = time.perf_counter()
        dataset = collect_rows(
            args.env,
            args.frames,
            args.seed,
            args.policy,
            args.deterministic,
            workers=args.workers,
            mirror=args.mirror,
        )
        seconds = time.perf_counter() - start
        label = "warm-up" if run == 0 else f"run {run}"
        print(f"{label}: {args.frames} frames in {seconds:.2f} s, {dataset.n_rows} rows")


if __name__ == "__main__":
    main()
