"""Drawing the original layouts into an engine: border walls, the brick wall, the paddle, balls."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs.engine import BreakoutEngine, Brick, Rect

# brick_rule(column, row, rng) -> (colour, reward); rows count from the bottom row.
BrickRule = Callable[[int, int, np.random.Generator], tuple[tuple[int, int, int], int]]


def classic_brick(column: int, row: int, rng: np.random.Generator) -> tuple[tuple, int]:
    """Standard Breakout: each row its classic colour, +1 each."""
    return C.CLASSIC_BRICK_COLORS[row], 1


def brick_rows_bottom(engine: BreakoutEngine, rows: int = C.NUM_BRICK_ROWS) -> int:
    """y of the lowest brick row: the wall sits 2 px below the top wall."""
    bh = engine.rules.brick_shape[1]
    return engine.height - engine.rules.wall_thickness - C.BRICK_GAP_BELOW_TOP_WALL - rows * bh


def draw_brick_wall(
    engine: BreakoutEngine,
    rng: np.random.Generator,
    rule: BrickRule = classic_brick,
    accelerator_row: int | None = C.ACCELERATOR_ROW,
) -> None:
    """The full wall of bricks, filling the width between the side walls."""
    t = engine.rules.wall_thickness
    bw, bh = engine.rules.brick_shape
    columns = (engine.width - 2 * t) // bw
    y0 = brick_rows_bottom(engine)
    for c in range(columns):
        for r in range(C.NUM_BRICK_ROWS):
            color, reward = rule(c, r, rng)
            kind = "AcceleratorBrick" if r == accelerator_row else "Brick"
            engine.add_brick(Brick(t + c * bw, y0 + r * bh, bw, bh, color, reward, kind))


def place_paddle(engine: BreakoutEngine, rng: np.random.Generator, y: int | None = None) -> None:
    """Paddle at a uniform x over its reachable range, at ``y`` (default: on the floor rows)."""
    lo, hi = engine.paddle_x_range()
    engine.set_paddle(
        int(rng.integers(lo, hi + 1)), engine.rules.wall_thickness if y is None else y
    )


def middle_wall_segments(engine: BreakoutEngine) -> list[Rect]:
    """Brick-wide, wall-thick segments under the bricks, covering x from W/4 to 3W/4."""
    bw = engine.rules.brick_shape[0]
    t = engine.rules.wall_thickness
    lo, hi = engine.width // 4, 3 * engine.width // 4
    y = brick_rows_bottom(engine) - t
    return [Rect(x, y, bw, t) for x in range(lo, hi + 1 - bw + 1, bw)]
