"""Offset Paddle Breakout."""

from __future__ import annotations

import numpy as np
from schemalang.envs.layout import draw_brick_wall, place_paddle
from schemalang.envs.variants.standard import StandardBreakout


class OffsetPaddleBreakout(StandardBreakout):
    """
    ## Description
    Standard Breakout with the paddle raised: each episode its y is drawn uniformly from
    [3, H/4) = [3, 28], i.e. 0 to 25 px above the standard position.

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT.

    ## Rewards
    +1 per brick, -1 per ball lost (clipped per step).

    ## Termination
    All bricks destroyed or 3 lives lost; 2500-frame limit.
    """

    name = "offset-paddle"

    def layout(self, rng: np.random.Generator) -> None:
        draw_brick_wall(self.engine, rng)
        low = self.engine.rules.wall_thickness
        place_paddle(self.engine, rng, y=int(rng.integers(low, self.engine.height // 4)))
