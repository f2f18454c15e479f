"""The paper's zero-shot protocol: learn on Mini (and on RandomNegative), play the variations.

Per training seed: a model learned from Mini plays Standard, OffsetPaddle, MiddleWall,
RandomTarget and Juggling (2500-frame episodes), and a model learned from RandomNegative plays
HalfNegative (1000-frame episodes), all on the stochastic default engine, with no further
learning. Baselines measured in the same run: the random policy, and the oracle planner on the
true engine with the agent's horizon. Scores are per-episode means; a column's figure is the mean
± std over training seeds. Every model is a file in the output folder, and every finished game a
line of its ``games.jsonl``, so an interrupted run resumes where it stopped (and ``models`` skips
training altogether).
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

import schemalang
from schemalang.agent.agent import AIM, DECISION_BUDGET, VANISHING
from schemalang.agent.collect import CHUNK_FRAMES, StreamCache, vocabulary_of
from schemalang.agent.game_journal import GameJournal, file_digest, game_key
from schemalang.agent.models import model_program
from schemalang.agent.oracle import OracleAgent
from schemalang.agent.play import play_episode
from schemalang.agent.training import LearnJob, learned_by, run_learn
from schemalang.envs import make, resolve
from schemalang.errors import InputError
from schemalang.fileio import atomic_write_text
from schemalang.workers import fork_pool

ZERO_SHOT = ("standard", "offset-paddle", "middle-wall", "random-target", "juggling")
NEGATIVE = "half-negative"
JOURNAL = "games.jsonl"  # the finished games, in the output folder
LEARNED_NAMES = {"mini": "Mini", "random-negative": "RandomNegative"}  # what the protocol learns
# Kansky et al. 2017, Table 1 (Schema Networks, zero-shot mean score per episode)
PAPER = {
    "standard": 36.33,
    "offset-paddle": 41.42,
    "middle-wall": 35.22,
    "random-target": 21.38,
    "juggling": -0.11,
    "half-negative": 5.77,
}


@dataclass
class Protocol:
    train_seeds: int = 5
    frames: int = 100_000  # Mini
    negative_frames: int | None = None  # RandomNegative; None: twice ``frames`` (the paper)
    episodes: int = 3
    max_frames: int | None = None  # None: the paper's 2500 (1000 on HalfNegative)
    horizon: int = 40
    decision_budget: float = DECISION_BUDGET
    aim: int = AIM  # steps aimed ahead beyond the horizon (0: the paper's agent)
    vanishing: tuple[str, ...] = VANISHING  # what a plan must not lose from the model's sight
    policy: str = "explore"
    # the environments learned from mirror images too: Mini's double its learning time and fill
    # most of its models' missing paddle bounces; RandomNegative's would take the protocol
    # past 60 minutes and 9.7 GB (docs/measurements.md, "Holes in the paddle's bounces")
    mirror: tuple[str, ...] = ("mini",)
    curve_points: tuple[float, ...] = (0.25, 0.5, 1.0)
    variants: tuple[str, ...] = (*ZERO_SHOT, NEGATIVE)
    baselines: bool = True

    def episode_frames(self, variant: str) -> int:
        if self.max_frames is not None:
            return self.max_frames
        return 1000 if variant == NEGATIVE else 2500


QUICK = Protocol(  # <= 10 minutes on a 2-core machine
    train_seeds=1,
    frames=8_000,
    negative_frames=5_000,
    episodes=1,
    max_frames=400,
    curve_points=(0.5, 1.0),
    variants=("standard", "offset-paddle", "middle-wall", NEGATIVE),
)


@dataclass
class Results:
    protocol: dict
    models: dict[str, list[str]] = field(default_factory=dict)
    scores: dict[str, list[list[float]]] = field(default_factory=dict)  # variant -> per seed
    baselines: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    curve: list[tuple[int, float]] = field(default_factory=list)
    frames_per_second: list[float] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)
    trained: bool = True  # False when the Mini models were given
    negative_given: bool = False  # whether the RandomNegative models were

    def column(self, variant: str) -> tuple[float, float] | None:
        per_seed = [statistics.fmean(s) for s in self.scores.get(variant, []) if s]
        if not per_seed:
            return None
        return statistics.fmean(per_seed), statistics.pstdev(per_seed)


def _learn(
    env: str,
    frames: int,
    seed: int,
    protocol: Protocol,
    path: Path,
    log,
    workers: int,
    streams: StreamCache | None = None,
) -> Path:
    job = LearnJob(env, frames, seed, protocol.policy, True, mirror=env in protocol.mirror)
    if path.exists():  # a finished model is kept: re-running resumes here
        with path.open(encoding="utf-8") as model:
            first = model.readline()
        if not first.startswith(f"# {learned_by(job)};"):
            raise InputError(
                f"{path}: a model kept from another run ({first[2:].split(';')[0].strip()!r}); "
                "remove it, or write to another folder"
            )
        log(f"kept {path.name}, learned before")
        return path
    run_learn(job, path, resume=True, workers=workers, log=lambda *a: None, streams=streams)
    log(f"learned {path.name}")
    return path


def _counting(log: Callable[[str], None], total: int, what: str) -> Callable[[str], None]:
    """``log`` with "(k of ``total`` ``what``)" after its k-th message."""
    done = itertools.count(1)
    return lambda message: log(f"{message} ({next(done)} of {total} {what})")


def _network(model: Path, variant: str):
    return schemalang.compile_program(model_program(model), vocabulary_of(variant))


@dataclass(frozen=True)
class Game:
    """One episode the protocol plays: by the agent with ``model``, or by a baseline."""

    player: str  # "agent", "random" or "oracle"
    variant: str
    seed: int
    model: Path | None = None


def play_game(protocol: Protocol, game: Game) -> tuple[float, int, float]:
    """(score, frames, seconds) of one game."""
    frames = protocol.episode_frames(game.variant)
    if game.player != "agent":
        start = time.perf_counter()
        score, played = baseline_episode(
            game.variant, game.seed, frames, game.player, protocol.horizon, protocol.aim
        )
        return score, played, time.perf_counter() - start
    episode = play_episode(
        _network(game.model, game.variant),
        game.variant,
        game.seed,
        max_frames=frames,
        horizon=protocol.horizon,
        decision_budget=protocol.decision_budget,
        aim=protocol.aim,
        vanishing=protocol.vanishing,
    )
    return episode.score, episode.frames, episode.wall_time


def play_games(protocol: Protocol, games: list[Game], workers: int = 0):
    """The results of ``games`` in order, as they come, played by ``workers`` processes at a
    time (0: one per core). Decision budgets count work, so they do not depend on it."""
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(games) < 2:
        yield from (play_game(protocol, game) for game in games)
        return
    with fork_pool(min(workers, len(games))) as pool:
        yield from pool.map(play_game, [protocol] * len(games), games)


def _described(protocol: Protocol, game: Game, digests: dict[Path, str]) -> dict:
    """Everything ``game``'s outcome depends on, as the journal keys it."""
    return {
        "version": schemalang.__version__,
        "player": game.player,
        "variant": game.variant,
        "seed": game.seed,
        "model": digests[game.model] if game.model else None,
        "frames": protocol.episode_frames(game.variant),
        "horizon": protocol.horizon,
        "decision_budget": protocol.decision_budget,
        "aim": protocol.aim,
        "vanishing": list(protocol.vanishing),
    }


def baseline_episode(
    variant: str, seed: int, max_frames: int, agent: str, horizon: int, aim: int = 0
) -> tuple[float, int]:
    """(score, frames) of one episode of the ``random`` policy or the ``oracle`` planner on
    the true engine (aiming up to ``aim`` steps, as the schema agent does)."""
    env = make(resolve(variant).short, max_episode_steps=max_frames)
    env.reset(seed=seed)
    engine = env.unwrapped.engine
    rng = np.random.default_rng(seed)
    oracle = OracleAgent(horizon, aim) if agent == "oracle" else None
    score, frames, done = 0.0, 0, False
    while not done:
        action = oracle.act(engine) if oracle else int(rng.integers(3))
        _, reward, terminated, truncated, _ = env.step(action)
        score, frames = score + reward, frames + 1
        done = terminated or truncated
    env.close()
    return score, frames


def run_protocol(
    protocol: Protocol,
    out: Path,
    models: list[Path] | None = None,
    negative_models: list[Path] | None = None,
    log: Callable[[str], None] = lambda message: None,
    workers: int = 0,
) -> Results:
    """Run the protocol into ``out`` (models, results.json, results.md, curve.png); the games
    are played by ``workers`` processes at a time (0: one per core), with the same results."""
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    results = Results(
        protocol=asdict(protocol), trained=not models, negative_given=bool(negative_models)
    )
    seeds = range(protocol.train_seeds)
    curve_frames = [max(1000, int(protocol.frames * f)) for f in protocol.curve_points]
    wants_negative = NEGATIVE in protocol.variants
    to_learn = 0 if models else len(seeds) + sum(f != protocol.frames for f in curve_frames)
    to_learn += len(seeds) if wants_negative and not negative_models else 0
    learn_log = _counting(log, to_learn, "models")
    # the curve's smaller models of seed 0 play the first streams of its full one: kept
    shared = max((f for f in curve_frames if f < protocol.frames), default=0) // CHUNK_FRAMES
    streams = StreamCache(out / "mini-seed0.streams", shared) if shared and not models else None
    mini = models or [
        _learn(
            "mini",
            protocol.frames,
            s,
            protocol,
            out / f"mini-seed{s}.schema",
            learn_log,
            workers,
            streams if s == 0 else None,
        )
        for s in seeds
    ]
    results.seconds["train_mini"] = time.perf_counter() - started
    negative = negative_models or (
        [
            _learn(
                "random-negative",
                protocol.negative_frames or 2 * protocol.frames,
                s,
                protocol,
                out / f"random-negative-seed{s}.schema",
                learn_log,
                workers,
            )
            for s in seeds
        ]
        if wants_negative
        else []
    )
    curve = []
    if not models:
        for frames in curve_frames:
            path = (
                mini[0]
                if frames == protocol.frames
                else _learn(
                    "mini",
                    frames,
                    0,
                    protocol,
                    out / f"mini-{frames}.schema",
                    learn_log,
                    workers,
                    streams,
                )
            )
            curve.append((frames, path))
    if streams is not None:
        shutil.rmtree(streams.folder, ignore_errors=True)
    results.models = {"mini": [str(m) for m in mini], "random-negative": [str(m) for m in negative]}
    results.seconds["train"] = time.perf_counter() - started

    # every game at once, so that all the cores play: (what it counts for, the game)
    games: list[tuple[tuple, Game]] = []
    for variant in protocol.variants:
        for seed, model in enumerate(negative if variant == NEGATIVE else mini):
            for k in range(protocol.episodes):
                games.append(
                    (("agent", variant, seed), Game("agent", variant, 1000 * seed + k, model))
                )
    if protocol.baselines:
        for variant in protocol.variants:
            for player in ("random", "oracle"):
                for k in range(protocol.episodes):
                    games.append(((player, variant), Game(player, variant, 1000 + k)))
    for frames, path in curve:
        for k in range(protocol.episodes):
            games.append((("curve", frames), Game("agent", "mini", k, path)))
    journal = GameJournal(out / JOURNAL)
    digests = {path: file_digest(path) for path in {game.model for _, game in games} if path}
    described = [_described(protocol, game, digests) for _, game in games]
    keys = [game_key(d) for d in described]
    finished = journal.finished()
    fresh = [game for (_, game), k in zip(games, keys, strict=True) if k not in finished]
    if len(fresh) < len(games):
        log(f"kept {len(games) - len(fresh)} of {len(games)} games, played before")
    played: dict[tuple, list[tuple[float, int, float]]] = {}
    stream = play_games(protocol, fresh, workers)
    try:
        for done, ((key, _), game, k) in enumerate(zip(games, described, keys, strict=True), 1):
            outcome = finished.get(k)
            if outcome is None:
                outcome = next(stream)
                journal.record(game, outcome)
            played.setdefault(key, []).append(outcome)
            if len(played[key]) == protocol.episodes:
                scores = [score for score, _, _ in played[key]]
                log(f"{' '.join(map(str, key))}: {scores} ({done} of {len(games)} games)")
    finally:
        stream.close()  # every fresh game was taken: this ends the processes
    for key, outcomes in played.items():
        scores = [score for score, _, _ in outcomes]
        if key[0] == "agent":
            _, variant, seed = key
            results.scores.setdefault(variant, []).append(scores)
            seconds = sum(s for _, _, s in outcomes)
            results.frames_per_second.append(sum(f for _, f, _ in outcomes) / seconds)
        elif key[0] == "curve":
            results.curve.append((key[1], statistics.fmean(scores)))
        else:
            results.baselines.setdefault(key[1], {})[key[0]] = scores
    results.seconds["play"] = time.perf_counter() - started - results.seconds["train"]
    results.seconds["total"] = time.perf_counter() - started
    write_results(results, out)
    return results


def _cell(value: tuple[float, float] | None) -> str:
    return "—" if value is None else f"{value[0]:.2f} ± {value[1]:.2f}"


def _mirrored(envs, learns_mini: bool, learns_negative: bool) -> str:
    learned = {"mini": learns_mini, "random-negative": learns_negative}
    names = [name for env, name in LEARNED_NAMES.items() if env in envs and learned[env]]
    return f", {' and '.join(names)} frames mirrored too" if names else ""


def markdown_table(results: Results) -> str:
    p = results.protocol
    negative = results.models.get("random-negative")
    negative_frames = p["negative_frames"] or 2 * p["frames"]
    learns_negative = bool(negative) and not results.negative_given
    if results.trained:
        learned = f"{p['frames']:,} frames of Mini"
        if learns_negative:
            learned += f" ({negative_frames:,} of RandomNegative)"
    else:
        learned = f"{negative_frames:,} frames of RandomNegative" if learns_negative else ""
    given = [] if results.trained else ["mini: " + ", ".join(results.models["mini"])]
    if negative and results.negative_given:
        given.append("random-negative: " + ", ".join(negative))
    training = ""
    if learned:
        training += (
            f"Training: {p['train_seeds']} seed(s), {learned}, {p['policy']} policy, "
            "deterministic engine" + _mirrored(p["mirror"], results.trained, learns_negative) + ". "
        )
    if given:
        training += "Models given: " + ", ".join(given) + ". "
    lines = [
        training + f"Play: {p['episodes']} episode(s) per seed and variant, stochastic engine, "
        f"horizon {p['horizon']}, {p['decision_budget']:g} nominal second(s) of work per "
        "decision, "
        + (f"aiming up to {p['aim']} steps ahead" if p.get("aim") else "no aiming")
        + (f", avoiding {', '.join(p['vanishing'])} vanishing." if p.get("vanishing") else "."),
        "",
        "| variant | schemalang (mean ± std over seeds) | paper (Schema Networks) | random | "
        "oracle planner |",
        "|---|---|---|---|---|",
    ]
    for variant in results.scores:
        base = results.baselines.get(variant, {})

        def mean(agent: str, base=base) -> str:
            values = base.get(agent)
            return f"{statistics.fmean(values):.2f}" if values else "—"

        lines.append(
            f"| {variant} | {_cell(results.column(variant))} | {PAPER.get(variant, '—')} | "
            f"{mean('random')} | {mean('oracle')} |"
        )
    if results.frames_per_second:
        lines += ["", f"Agent speed: {statistics.fmean(results.frames_per_second):.0f} frames/s."]
    lines.append(f"Wall time: {results.seconds.get('total', 0):.0f} s.")
    return "\n".join(lines) + "\n"


def write_results(results: Results, out: Path) -> None:
    from schemalang.agent.media import write_line_plot

    atomic_write_text(out / "results.json", json.dumps(asdict(results), indent=1) + "\n")
    atomic_write_text(out / "results.md", markdown_table(results))
    if len(results.curve) > 0:
        write_line_plot(
            out / "curve.png", {"Mini score": [(float(f), s) for f, s in results.curve]}
        )
