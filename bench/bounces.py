"""Which bounces off the paddle a model knows: per speed, falling velocity and paddle column,
whether the network carries the ball through the bounce exactly as the engine plays it.

    python bench/bounces.py --model MODEL.schema [MODEL.schema ...] [--variant standard]

A bounce is learned for each incoming velocity and paddle column apart (the ball lands at a
different cell for each); one that training never showed often enough is a hole in the model,
where the imagined ball vanishes at the catch and a plan through it cannot be judged. Each
case starts the ball three steps above the paddle's top row, over the column, on the
deterministic engine with the paddle idle, and compares the network's rollout of the ball with
the engine's for seven steps. A row per velocity shows the columns: ``#`` carried, ``.`` a hole,
``-`` not a catch on the engine (the ball misses the paddle's top there).
"""

from __future__ import annotations

import argparse

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs import make
from schemalang.envs.entities import entity_state_from_scratch
from schemalang.solver.rollout import rollout

from schemalang.cli.common import load_network

STEPS_BEFORE = 3  # steps the ball falls before it meets the paddle
STEPS_AFTER = 4  # steps it is followed after
PADDLE_X = 35  # the paddle's left x: the middle of Standard, away from the walls


def bounce_case(network, variant: str, radius: int, vidx: int, column: int) -> bool | None:
    """Whether the network carries the ball through the bounce on ``column`` (None: the engine
    does not bounce it there)."""
    env = make(variant, deterministic=True)
    env.reset(seed=0)
    engine, vocabulary = env.unwrapped.engine, env.unwrapped.vocabulary
    vx, vy = C.VELOCITIES[radius][vidx]
    engine.radius, engine.paddle_x = radius, PADDLE_X
    ball = engine.balls[0]
    engine.balls = [ball]
    ball.x = PADDLE_X + column - STEPS_BEFORE * vx
    ball.y = engine.paddle_y + engine.paddle_h - STEPS_BEFORE * vy
    ball.vidx = vidx
    engine.record_events = True
    states, bounced = [entity_state_from_scratch(engine, vocabulary, [(vx, vy)])], False
    for _ in range(STEPS_BEFORE + STEPS_AFTER):
        x, y = ball.x, ball.y
        engine.step(C.NOOP)
        if engine.report.lost or not engine.balls or engine.balls[0] is not ball:
            return None
        bounced |= any(event[1] == "paddle" for event in engine.report.events)
        states.append(entity_state_from_scratch(engine, vocabulary, [(ball.x - x, ball.y - y)]))
    if not bounced:
        return None
    imagined, _ = rollout(network, states[0], [C.NOOP] * (len(states) - 1))
    plane = network.attributes.index("ball")
    return all(np.array_equal(imagined[t][plane], s[plane]) for t, s in enumerate(states))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", nargs="+", required=True)
    parser.add_argument("--variant", default="standard")
    parser.add_argument("--speeds", default="1,2", help="ball speeds (radii), comma-separated")
    args = parser.parse_args()
    try:
        speeds = [int(s) for s in args.speeds.split(",")]
    except ValueError:
        speeds = []
    if not speeds or not set(speeds) <= set(C.VELOCITIES):
        parser.error(f"--speeds: expected speeds among {sorted(C.VELOCITIES)}, got {args.speeds!r}")
    width = make(args.variant).unwrapped.engine.paddle_w
    for model in args.model:
        network = load_network(model, args.variant)
        print(model)
        for radius in speeds:
            carried = cases = 0
            for vidx, (vx, vy) in enumerate(C.VELOCITIES[radius]):
                if vy >= 0:
                    continue
                marks = ""
                for column in range(width):
                    known = bounce_case(network, args.variant, radius, vidx, column)
                    marks += "-" if known is None else "#" if known else "."
                    cases += known is not None
                    carried += bool(known)
                print(f"  speed {radius} v=({vx:+d},{vy:+d}) {marks}")
            print(f"  speed {radius}: {carried} of {cases} bounces carried")


if __name__ == "__main__":
    main()
