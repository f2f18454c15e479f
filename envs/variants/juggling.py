"""Juggling Breakout."""

from __future__ import annotations

import numpy as np
from schemalang.envs.engine import EngineRules
from schemalang.envs.layout import place_paddle
from schemalang.envs.variants.standard import StandardBreakout


class JugglingBreakout(StandardBreakout):
    """
    ## Description
    No bricks; three balls start at speed 2 near the centre with random downward velocities. A life
    is lost when all three are down, then all three respawn. (As in the original, launches are
    random, so a perfect juggle is not guaranteed to exist.)

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT.

    ## Rewards
    -1 per ball lost (clipped per step); the best return is 0.

    ## Termination
    The 3 lives lost; 2500-frame limit.
    """

    name = "juggling"

    def make_rules(self) -> EngineRules:
        return EngineRules(num_balls=3, starting_radius=2, win_when_cleared=False)

    def layout(self, rng: np.random.Generator) -> None:
        place_paddle(self.engine, rng)
