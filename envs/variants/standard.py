"""Standard and Mini Breakout."""

from __future__ import annotations

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs.breakout_env import BreakoutEnv
from schemalang.envs.engine import EngineRules
from schemalang.envs.layout import draw_brick_wall, place_paddle


class StandardBreakout(BreakoutEnv):
    """
    ## Description
    The original schema-games Breakout: a 94 x 117 screen with 3-px walls, 11 x 6 bricks of 8 x 4
    px (+1 each; the third row from the bottom speeds the ball up), a 23 x 4 paddle at y = 3 and a
    1-px ball. The ball starts at speed 1 and reaches speed 2 at the first accelerator brick or at
    the 4th, 8th and 12th brick destroyed. Unlike the original, these speed-up triggers are re-armed
    at every reset (the original arms them once per instance, or once per process).

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT (2 px; 1 px with probability 0.1 unless ``deterministic``).

    ## Rewards
    +1 per brick destroyed, -1 per ball lost, clipped to [-1, 1] per step.

    ## Termination
    All positive bricks destroyed, or the 3 lives lost. Registered with a 2500-frame limit.
    """

    name = "standard"

    def layout(self, rng: np.random.Generator) -> None:
        draw_brick_wall(self.engine, rng)
        place_paddle(self.engine, rng)


MINI_COLUMNS = 6


def mini_rules() -> EngineRules:
    """Mini geometry: the standard formulas with 6 brick columns, but Standard's 23 x 4 paddle."""
    width = 2 * C.WALL_THICKNESS + MINI_COLUMNS * C.BRICK_SHAPE[0]
    return EngineRules(width=width, height=int(1.25 * width), paddle_shape=C.PADDLE_SHAPE)


class MiniBreakout(StandardBreakout):
    """
    ## Description
    Standard Breakout on a 54 x 67 screen with 6 x 6 bricks (36), the paper's training layout.
    The paddle is Standard's 23 x 4 (the original formulas would give 13 px on this width, and
    bounce zones learned on a 13-px paddle would not transfer to Standard's).

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT.

    ## Rewards
    +1 per brick, -1 per ball lost (clipped per step).

    ## Termination
    All bricks destroyed or 3 lives lost; 2500-frame limit.
    """

    name = "mini"

    def make_rules(self) -> EngineRules:
        return mini_rules()
