"""Middle Wall Breakout."""

from __future__ import annotations

import numpy as np
from schemalang.envs.layout import draw_brick_wall, middle_wall_segments, place_paddle
from schemalang.envs.variants.standard import StandardBreakout


class MiddleWallBreakout(StandardBreakout):
    """
    ## Description
    Standard Breakout with an unbreakable grey wall (six 8 x 3 segments, x 23..70) right under the
    lowest brick row, so the ball must be aimed around it to reach the bricks.

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT.

    ## Rewards
    +1 per brick, -1 per ball lost (clipped per step).

    ## Termination
    All bricks destroyed or 3 lives lost; 2500-frame limit.
    """

    name = "middle-wall"

    def layout(self, rng: np.random.Generator) -> None:
        draw_brick_wall(self.engine, rng)
        for segment in middle_wall_segments(self.engine):
            self.engine.add_wall(segment)
        place_paddle(self.engine, rng)
