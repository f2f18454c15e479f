"""Two evaluation runs, game by game: what a change to the agent did to each column's games.

    python bench/compare_runs.py BASE_DIR OTHER_DIR [--player agent]

Each folder is the output of `schemalang eval -o DIR` (its `games.jsonl`). The games are matched
by variant and seed (whatever else differs: the setting being compared). Per variant: the games
both runs played, how many of them scored differently, the two score sums with the standard
error of their difference (the games of two versions part at their first different decision,
so the sums are taken as independent samples), and frames/s averaged over the seed sets as the
protocol reports it (a seed set: one training seed's games of the variant), with the ratio of
the two runs' game time. Timings compare hours as much as code unless both runs shared one.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from collections import defaultdict
from pathlib import Path

from script_errors import fail

from schemalang.agent.game_journal import GameJournal

Outcome = tuple[float, int, float]  # (score, frames, seconds)


def games_of(folder: Path, player: str) -> dict[tuple[str, int], Outcome]:
    """(variant, seed) -> outcome of ``player``'s games in ``folder``'s journal."""
    journal = folder / "games.jsonl"
    if not journal.is_file():
        why = "not a file" if journal.exists() else "no such file (not an eval -o folder?)"
        fail(f"{journal}: {why}")
    games = {}
    for key, outcome in GameJournal(journal).finished().items():
        game = json.loads(key)
        if game.get("player") == player and isinstance(game.get("seed"), int):
            games[(str(game.get("variant")), game["seed"])] = outcome
    return games


def sum_difference_error(a: list[float], b: list[float]) -> float:
    """The standard error of ``sum(b) - sum(a)`` for independent games."""
    if len(a) < 2:
        return math.nan
    return math.sqrt(len(a) * statistics.variance(a) + len(b) * statistics.variance(b))


def seed_set_speeds(outcomes: dict[int, Outcome]) -> list[float]:
    """Frames/s of each seed set (seed // 1000, as the protocol numbers games)."""
    sets: dict[int, list[float]] = defaultdict(lambda: [0, 0.0])
    for seed, (_, frames, seconds) in outcomes.items():
        sets[seed // 1000][0] += frames
        sets[seed // 1000][1] += seconds
    return [f / s for f, s in sets.values() if s]


def compare(base: dict, other: dict) -> list[dict]:
    """One row per variant both runs played."""
    rows = []
    for variant in sorted({v for v, _ in base} & {v for v, _ in other}):
        seeds = sorted(s for v, s in base if v == variant and (v, s) in other)
        a = {s: base[(variant, s)] for s in seeds}
        b = {s: other[(variant, s)] for s in seeds}
        scores_a, scores_b = [a[s][0] for s in seeds], [b[s][0] for s in seeds]
        rows.append(
            {
                "variant": variant,
                "games": len(seeds),
                "changed": sum(x != y for x, y in zip(scores_a, scores_b, strict=True)),
                "base_sum": sum(scores_a),
                "other_sum": sum(scores_b),
                "difference_error": sum_difference_error(scores_a, scores_b),
                "base_speeds": seed_set_speeds(a),
                "other_speeds": seed_set_speeds(b),
                "time_ratio": sum(o[2] for o in b.values()) / sum(o[2] for o in a.values()),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("base", type=Path)
    parser.add_argument("other", type=Path)
    parser.add_argument("--player", default="agent", choices=("agent", "oracle", "random"))
    args = parser.parse_args(argv)
    rows = compare(games_of(args.base, args.player), games_of(args.other, args.player))
    if not rows:
        fail("the two runs share no game")
    print("| variant | games | changed | sum, base | sum, other | ± (s.e.) | frames/s | time |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['variant']} | {r['games']} | {r['changed']} | {r['base_sum']:g} | "
            f"{r['other_sum']:g} | {r['difference_error']:.0f} | "
            f"{statistics.fmean(r['base_speeds']):.0f} → "
            f"{statistics.fmean(r['other_speeds']):.0f} | {r['time_ratio']:.2f} |"
        )
    base = statistics.fmean(s for r in rows for s in r["base_speeds"])
    other = statistics.fmean(s for r in rows for s in r["other_speeds"])
    print(f"\nframes/s averaged over all the seed sets: {base:.0f} → {other:.0f}")


if __name__ == "__main__":
    main()
