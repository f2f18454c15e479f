"""Replaying recorded traces of the original engine against ours, step for step.

Trace format: ``schema-games-trace/1`` (JSON Lines; a header line, then one trace per line). A trace
gives the full initial state; every later step is deterministic, except a last step marked ``rng``
(a respawn), where only the fields that involve no random draw are compared.
"""

from __future__ import annotations

import gzip
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs.engine import (
    MISC_WALL,
    SIDE_WALL,
    TOP_WALL,
    Ball,
    BreakoutEngine,
    Brick,
    EngineRules,
    Rect,
)

from schemalang.errors import InputError

TRACE_FORMAT = "schema-games-trace/1"
STATE_FIELDS = (
    "balls",
    "r",
    "paddle",
    "reward",
    "done",
    "lives",
    "n_bricks",
    "bricks_removed",
    "bricks_added",
    "lost",
    "events",
)
# In a step holding a random draw (ball respawn, target respawn) these depend on the draw.
RANDOM_FIELDS = ("balls", "bricks_added")


@dataclass(frozen=True)
class TraceFile:
    header: dict
    traces: list[dict]


@dataclass(frozen=True)
class TraceResult:
    """Outcome of one replay: ``step`` and ``field`` locate the first difference, if any."""

    trace_id: str
    config: str
    n_steps: int
    match: bool
    step: int | None = None
    field: str | None = None
    expected: object = None
    actual: object = None

    def describe(self) -> str:
        if self.match:
            return f"{self.trace_id}: match ({self.n_steps} steps)"
        return (
            f"{self.trace_id}: differs at step {self.step}, field {self.field!r}: "
            f"expected {json.dumps(self.expected)}, got {json.dumps(self.actual)}"
        )


def load_trace_file(path: str | Path) -> TraceFile:
    """Read a trace file (plain or gzip-compressed JSON Lines); raise InputError if unreadable."""
    path = Path(path)
    try:
        opener = gzip.open if path.suffix == ".gz" else open
        with opener(path, "rt", encoding="utf-8") as handle:
            lines = [line for line in handle if line.strip()]
    except (OSError, UnicodeDecodeError, EOFError) as error:
        raise InputError(f"{path}: cannot read trace file: {error}") from None
    records = []
    for number, line in enumerate(lines, start=1):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as error:
            raise InputError(f"{path}:{number}:{error.colno}: invalid JSON: {error.msg}") from None
    if not records or records[0].get("format") != TRACE_FORMAT:
        raise InputError(f"{path}:1:1: not a {TRACE_FORMAT} file (missing header line)")
    traces = records[1:]
    for number, trace in enumerate(traces, start=2):
        missing = [k for k in ("id", "config", "params", "init", "steps") if k not in trace]
        if missing:
            raise InputError(f"{path}:{number}:1: trace lacks field(s) {', '.join(missing)}")
    return TraceFile(records[0], traces)


def engine_from_trace(trace: dict, record_events: bool = True) -> BreakoutEngine:
    """Build a deterministic engine set to a trace's initial state, whatever geometry it names."""
    params, init = trace["params"], trace["init"]
    width, height = init["screen"]
    target = init.get("target_block")
    rules = EngineRules(
        width=width,
        height=height,
        wall_thickness=params.get("wall_thickness", C.WALL_THICKNESS),
        paddle_shape=tuple(init["paddle"][2:4]),
        num_balls=params.get("num_balls", 1),
        num_lives=params.get("num_lives", C.NUM_LIVES),
        starting_radius=init["r"],
        speedup_at_bricks=tuple(n for n, _ in init["speedup_events_armed"]),
        accelerator_triggers=init["accelerator_brick_triggers_left"],
        bounce_stochasticity=0.0,
        paddle_slip_probability=0.0,
        win_when_cleared=params.get("class") != "JugglingBreakout",
        target_block=tuple(target[2:4]) if target else None,
        brick_shape=tuple(params.get("brick_shape", C.BRICK_SHAPE)),
    )
    engine = BreakoutEngine(rules, np.random.default_rng(0), record_events=record_events)
    kinds = {"side_wall": SIDE_WALL, "top_wall": TOP_WALL}
    for x, y, w, h, kind in init["walls"]:
        if kind in kinds:
            engine.add_wall(Rect(x, y, w, h), kinds[kind])
    for x, y, w, h, color, _cls in init["misc"]:
        engine.add_wall(Rect(x, y, w, h, tuple(color)), MISC_WALL)
    for x, y, w, h, color, reward, kind in init["bricks"]:
        engine.add_brick(Brick(x, y, w, h, tuple(color), reward, kind))
    if target:
        engine.target_pos = (target[0], target[1])
    engine.radius = init["r"]
    engine.balls = [
        Ball(x, y, C.VELOCITY_INDEX[init["r"]][(dx, dy)]) for x, y, dx, dy in init["balls"]
    ]
    engine.set_paddle(*init["paddle"][:2])
    engine.lives = init["lives"]
    engine.brick_hit_counter = init["brick_hit_counter"]
    engine.speedup_events = [list(e) for e in init["speedup_events_armed"]]
    return engine


def observed_step(engine: BreakoutEngine, action: int, reward: int, done: bool) -> dict:
    """Our engine's state after a step, in the trace's step format."""
    table = C.VELOCITIES[engine.radius]
    report = engine.report
    return {
        "a": action,
        "balls": [[b.x, b.y, *table[b.vidx]] for b in engine.balls],
        "r": engine.radius,
        "paddle": [engine.paddle_x, engine.paddle_y, engine.paddle_w, engine.paddle_h],
        "reward": reward,
        "done": done,
        "lives": engine.lives,
        "n_bricks": engine.n_bricks,
        "bricks_removed": report.bricks_removed,
        "bricks_added": report.bricks_added,
        "lost": report.lost,
        "events": report.events,
        "rng": report.rng,
    }


def replay(trace: dict) -> TraceResult:
    """Replay one trace's actions from its initial state and compare every step."""
    engine = engine_from_trace(trace)
    steps = trace["steps"]
    for number, expected in enumerate(steps, start=1):
        reward, done = engine.step(expected["a"])
        actual = observed_step(engine, expected["a"], reward, done)
        for name in STATE_FIELDS:
            if expected.get("rng") and name in RANDOM_FIELDS:
                continue
            if name in expected and _normal(expected[name]) != _normal(actual[name]):
                return TraceResult(
                    trace["id"],
                    trace["config"],
                    len(steps),
                    False,
                    number,
                    name,
                    expected[name],
                    actual[name],
                )
    return TraceResult(trace["id"], trace["config"], len(steps), True)


def _normal(value: object) -> object:
    return json.loads(json.dumps(value))
