"""Game speed against a baseline checkout, the two played at once so that they share the hour.

    python bench/paired.py --baseline-python OTHER/.venv/bin/python --model MODEL.schema
                           [--games juggling:1000:400,random-target:1000:600,...] [--rounds 2]
    python bench/paired.py --baseline-play-args="--horizon 36" --model MODEL.schema

The second form compares two settings of this checkout: ``--play-args`` and
``--baseline-play-args`` are added to each side's `schemalang play` (the baseline's Python is
then this one). Games that differ are reported as such; their times are still compared.

This 2-core machine's speed changes by 10-40 % from hour to hour, more than most speed-ups
being measured, so runs of two versions one after the other compare the hours as much as the
code. Here each game is `schemalang play MODEL VARIANT --seed S --max-frames F --json`, run by
this checkout's Python and by ``--baseline-python`` (another checkout's environment) at the
same time, one per core; the figure is the ratio of their game times (`wall_time`, start-up
left out), per game and in all, with a 95% interval for the per-game ratio (the same code
against itself varies that much: see ``spread``). Both must play the same game — score,
frames and decisions — or the pair is reported as a mismatch: a speed-up is only a speed-up
of the same decisions.
Each game is first played for 30 frames by both, untimed, so that numba's caches are warm.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass

from script_errors import fail

DEFAULT_GAMES = "juggling:1000:400,random-target:1000:600,middle-wall:2000:800,standard:3:800"


@dataclass(frozen=True)
class GameSpec:
    variant: str
    seed: int
    frames: int


def game_list(text: str) -> list[GameSpec]:
    """``VARIANT:SEED:FRAMES,...`` as games (argparse's type: a usage error otherwise)."""
    games = []
    for part in filter(None, text.split(",")):
        try:
            variant, seed, frames = part.split(":")
            games.append(GameSpec(variant, int(seed), int(frames)))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{part!r} is not VARIANT:SEED:FRAMES") from None
    if not games:
        raise argparse.ArgumentTypeError("no games given")
    return games


def positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


# Games run from an empty folder: ``python -m`` puts the working folder first on the path, so
# run from a checkout both Pythons imported that checkout's package, and every ratio was ~1.
NEUTRAL = tempfile.mkdtemp(prefix="paired-")


@dataclass(frozen=True)
class Side:
    """One side of the comparison: a Python (its checkout) and settings of `schemalang play`."""

    python: str
    play_args: tuple[str, ...] = ()


def start(side: Side, model: str, game: GameSpec) -> subprocess.Popen:
    command = [side.python, "-m", "schemalang", "play", model, game.variant]
    command += ["--seed", str(game.seed), "--max-frames", str(game.frames), "--json"]
    command += side.play_args
    try:
        return subprocess.Popen(command, stdout=subprocess.PIPE, text=True, cwd=NEUTRAL)
    except OSError as error:
        fail(f"cannot run {side.python}: {error.strerror}")


def package_of(python: str) -> str:
    """The folder of the schemalang package that ``python`` imports (from the empty folder)."""
    command = [python, "-c", "import schemalang, os; print(os.path.dirname(schemalang.__file__))"]
    try:
        found = subprocess.run(command, capture_output=True, text=True, cwd=NEUTRAL)
    except OSError as error:
        fail(f"cannot run {python}: {error.strerror}")
    if found.returncode:
        fail(f"{python} cannot import schemalang: {found.stderr.strip()}")
    return found.stdout.strip()


def episode_of(process: subprocess.Popen) -> dict:
    out, _ = process.communicate()
    if process.returncode:
        fail(f"a game failed (exit {process.returncode}): {' '.join(process.args)}")
    return json.loads(out)["episodes"][0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--baseline-python", default=sys.executable, help="the other checkout's python (this one)"
    )
    parser.add_argument(
        "--play-args", type=shlex.split, default=[], help="added to this side's play command"
    )
    parser.add_argument(
        "--baseline-play-args", type=shlex.split, default=[], help="added to the baseline's"
    )
    parser.add_argument("--model", required=True)
    parser.add_argument(
        "--games", type=game_list, default=DEFAULT_GAMES, help="VARIANT:SEED:FRAMES,..."
    )
    parser.add_argument("--rounds", type=positive, default=2)
    args = parser.parse_args()
    model = os.path.abspath(args.model)
    if not os.path.isfile(model):
        fail(f"{args.model}: no such model file")
    this_package, base_package = package_of(sys.executable), package_of(args.baseline_python)
    this = Side(sys.executable, tuple(args.play_args))
    baseline = Side(args.baseline_python, tuple(args.baseline_play_args))
    if this_package == base_package and this.play_args == baseline.play_args:
        fail(
            f"both sides play the same schemalang ({this_package}) with the same settings: "
            "nothing to compare (give --baseline-python or --baseline-play-args)"
        )
    print(f"this: {this_package} {shlex.join(this.play_args)}")
    print(f"baseline: {base_package} {shlex.join(baseline.play_args)}\n")
    games = args.games
    for game in games:  # warm the compiled kernels' caches of both checkouts
        warm = GameSpec(game.variant, game.seed, 30)
        runs = [start(this, model, warm), start(baseline, model, warm)]
        for run in runs:
            episode_of(run)
    print("| round | game | this (s) | baseline (s) | ratio | same game |")
    print("|---|---|---|---|---|---|")
    total_this = total_base = 0.0
    ratios = []
    for round_ in range(1, args.rounds + 1):
        for game in games:
            this_run, base_run = start(this, model, game), start(baseline, model, game)
            mine, base = episode_of(this_run), episode_of(base_run)
            same = all(mine[k] == base[k] for k in ("score", "frames", "decisions"))
            total_this += mine["wall_time"]
            total_base += base["wall_time"]
            ratios.append(mine["wall_time"] / base["wall_time"])
            label = f"{game.variant} {game.seed} ({game.frames} frames)"
            print(
                f"| {round_} | {label} | {mine['wall_time']:.2f} | {base['wall_time']:.2f} "
                f"| {mine['wall_time'] / base['wall_time']:.3f} | {'yes' if same else 'NO'} |"
            )
    print(
        f"\nin all: {total_this:.1f} s against {total_base:.1f} s, "
        f"ratio {total_this / total_base:.3f}"
    )
    print(spread(ratios))


def spread(ratios: list[float]) -> str:
    """The per-game ratios' geometric mean and a 95% interval for it (from the spread of
    their logarithms, a normal approximation): this checkout against itself gave 1.046 in
    all over 12 games, single games from 0.82 to 1.52, so a change of a few percent needs
    many rounds to be told from the machine's noise."""
    logs = [math.log(r) for r in ratios]
    mean = statistics.fmean(logs)
    if len(logs) < 2:
        return f"per game: geometric mean {math.exp(mean):.3f} (one game: no interval)"
    half = 1.96 * statistics.stdev(logs) / math.sqrt(len(logs))
    return (
        f"per game: geometric mean {math.exp(mean):.3f}, 95% interval "
        f"{math.exp(mean - half):.3f}-{math.exp(mean + half):.3f} over {len(logs)} games"
    )


if __name__ == "__main__":
    main()
