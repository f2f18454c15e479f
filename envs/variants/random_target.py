"""Random Target Breakout."""

from __future__ import annotations

import numpy as np
from schemalang.envs.engine import EngineRules
from schemalang.envs.layout import place_paddle
from schemalang.envs.variants.standard import StandardBreakout


class RandomTargetBreakout(StandardBreakout):
    """
    ## Description
    A 2 x 4 block of bricks (16 x 16 px) at a random x and one of the three upper row positions.
    Every direct hit on it gives +1 and moves the whole block to a new random place (not where it
    was, not over the ball). The ball starts at speed 2.

    ## Actions
    0 NOOP, 1 LEFT, 2 RIGHT.

    ## Rewards
    +1 per hit on the block, -1 per ball lost (clipped per step).

    ## Termination
    The 3 lives lost (the block never runs out); 2500-frame limit.
    """

    name = "random-target"

    def make_rules(self) -> EngineRules:
        return EngineRules(starting_radius=2, target_block=(2, 4))

    def layout(self, rng: np.random.Generator) -> None:
        self.engine.respawn_target()
        self.engine.report.bricks_removed.clear()
        place_paddle(self.engine, rng)
