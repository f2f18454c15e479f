"""The best chance of keeping every ball, computed exactly on the true engine."""

import math

import numpy as np
import pytest
from schemalang.envs import constants as C
from schemalang.envs import make
from schemalang.envs.engine import Ball, BreakoutEngine, EngineRules

from schemalang.agent.bounds import keep_every_ball

DOWN = C.VELOCITY_INDEX[1][(0, -1)]  # straight down at speed 1


def falling(xs: list[int], paddle_x: int, *, slip: float = 0.0, y: int = 30) -> BreakoutEngine:
    """An empty screen, the paddle on the floor rows at ``paddle_x``, a ball falling straight
    down from height ``y`` at each of ``xs``."""
    rules = EngineRules(num_balls=len(xs), win_when_cleared=False, paddle_slip_probability=slip)
    engine = BreakoutEngine(rules, np.random.default_rng(0))
    engine.set_border_walls()
    engine.set_paddle(paddle_x, rules.wall_thickness)
    engine.balls = [Ball(x, y, DOWN) for x in xs]
    return engine


def test_two_balls_at_the_two_walls_cannot_both_be_kept():
    engine = falling([4, C.WIDTH - 5], paddle_x=30)
    assert keep_every_ball(engine, 40) == 0.0


def test_a_ball_over_the_paddle_is_kept_for_certain_even_with_slips():
    assert keep_every_ball(falling([40], paddle_x=30, slip=0.1), 40) == 1.0


def farthest_reach(slip: float) -> int:
    """The farthest ball x (right of the paddle) that is kept for certain, slip or not."""
    x = 30
    while keep_every_ball(falling([x + 1], paddle_x=3, slip=slip), 40) == 1.0:
        x += 1
    return x


def test_the_chance_weighs_every_slip_by_its_probability():
    """A ball the paddle only just reaches at full speed is kept only if no move slips:
    (1 − p)^n for the n moves there are; one pixel nearer, one slip is allowed as well:
    (1 − p)^n + n p (1 − p)^(n − 1)."""
    edge = farthest_reach(0.0)
    p = 0.1
    only_just = keep_every_ball(falling([edge], paddle_x=3, slip=p), 40)
    moves = math.log(only_just) / math.log(1 - p)
    assert moves == pytest.approx(round(moves)) and round(moves) >= 5
    n = round(moves)
    nearer = keep_every_ball(falling([edge - 1], paddle_x=3, slip=p), 40)
    assert nearer == pytest.approx((1 - p) ** n + n * p * (1 - p) ** (n - 1))
    assert keep_every_ball(falling([edge + 1], paddle_x=3, slip=p), 40) == 0.0


def test_the_engine_is_left_as_it_was():
    env = make("juggling")
    env.reset(seed=4001)
    engine = env.unwrapped.engine
    before = engine.key()
    keep_every_ball(engine, 10)
    assert engine.key() == before and engine.rules.paddle_slip_probability > 0


def test_the_ways_a_step_can_go_are_weighed_to_a_whole():
    """Where a bounce may be resampled, the step's outcomes (each draw's option, with its
    chance) add up to probability 1, and resampling gives games that keeping it does not."""
    from schemalang.agent.bounds import _ball_outcomes

    engine = falling([C.WIDTH - 6], paddle_x=30)
    engine.radius = 2
    engine.balls[0].vidx = C.VELOCITY_INDEX[2][(2, 1)]  # into the right wall
    for _ in range(5):
        outcomes = list(_ball_outcomes(engine, engine.paddle_x))
        if len(outcomes) > 1:
            break
        engine.step(C.NOOP)
    assert len({stepped.key() for _, stepped, _ in outcomes}) == 3  # kept, or 2 others
    assert sum(p for p, _, _ in outcomes) == pytest.approx(1.0)
