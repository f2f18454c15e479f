"""Random Negative Bricks (the paper's training set for the causes of reward) and Half Negative."""

from __future__ import annotations

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs.engine import EngineRules
from schemalang.envs.layout import draw_brick_wall, place_paddle
from schemalang.envs.variants.standard import StandardBreakout, mini_rules

NEGATIVE_PROBABILITY = 1 / 3


class RandomNegativeBreakout(StandardBreakout):
    """
    ## Description
    Mini Breakout (54 x 67, 6 x 6 bricks) with eight brick colours: each brick is negative with
    probability 1/3, then coloured by one of the two negative colours (magenta, teal, uniformly);
    a positive brick keeps its row's classic colour (six colours). Colour alone decides the sign.

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT.

    ## Rewards
    +1 per positive brick, -1 per negative brick, -1 per ball lost (clipped per step).

    ## Termination
    All positive bricks destroyed or 3 lives lost; 2500-frame limit.
    """

    name = "random-negative"

    def make_rules(self) -> EngineRules:
        return mini_rules()

    def layout(self, rng: np.random.Generator) -> None:
        def rule(column: int, row: int, rng: np.random.Generator):
            if rng.random() < NEGATIVE_PROBABILITY:
                return C.NEGATIVE_BRICK_COLORS[int(rng.integers(2))], -1
            return C.CLASSIC_BRICK_COLORS[row], 1

        draw_brick_wall(self.engine, rng, rule)
        place_paddle(self.engine, rng)


class HalfNegativeBreakout(StandardBreakout):
    """
    ## Description
    Standard layout split in two halves: the bricks left of x = W/2 (6 columns) and those right of
    it (5 columns). One half, drawn per episode, is negative (rows alternate magenta / teal, -1
    each); the other keeps the classic positive colours (+1). Same colour -> sign mapping as
    RandomNegative.

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT.

    ## Rewards
    +1 per positive brick, -1 per negative brick, -1 per ball lost (clipped per step).

    ## Termination
    All positive bricks destroyed or 3 lives lost; registered with a 1000-frame limit.
    """

    name = "half-negative"

    def layout(self, rng: np.random.Generator) -> None:
        negative_left = bool(rng.integers(2))
        t, bw = self.engine.rules.wall_thickness, self.engine.rules.brick_shape[0]
        centre = self.engine.width // 2

        def rule(column: int, row: int, rng: np.random.Generator):
            left = t + column * bw < centre
            if left == negative_left:
                return C.NEGATIVE_BRICK_COLORS[row % 2], -1
            return C.CLASSIC_BRICK_COLORS[row], 1

        draw_brick_wall(self.engine, rng, rule)
        place_paddle(self.engine, rng)
