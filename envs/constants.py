"""Constants of the original schema-games Breakout engine (vicariousinc/schema-games, MIT).

Values and their derivations are documented in the project's research notes; the few that we change
on purpose (Mini's paddle, re-armed speed-ups) are stated where they are used.
"""

from __future__ import annotations

import itertools

MAX_SPEED = 2
WALL_THICKNESS = 3
BRICK_SHAPE = (8, 4)
NUM_BRICK_COLS = 11
NUM_BRICK_ROWS = 6
WIDTH = WALL_THICKNESS * 2 + NUM_BRICK_COLS * BRICK_SHAPE[0]  # 94
HEIGHT = int(1.25 * WIDTH)  # 117
PADDLE_SHAPE = (int(WIDTH * 0.25), 4)  # 23 x 4
PADDLE_SPEED = 2
PADDLE_SLIP_PROBABILITY = 0.10  # a LEFT/RIGHT moves 1 px instead of 2
BOUNCE_STOCHASTICITY = (
    0.25  # chance to resample the velocity inside its quadrant at a wall/brick bounce
)
NUM_LIVES = 3
REWARD_UPON_BALL_LOSS = -1
BRICK_GAP_BELOW_TOP_WALL = 2
SPEEDUP_AT_BRICKS = (4, 8, 12)
ACCELERATOR_ROW = 2  # third brick row from the bottom

NOOP, LEFT, RIGHT = 0, 1, 2
ACTION_NAMES = ("noop", "left", "right")

BACKGROUND = (0, 0, 0)
BALL_COLOR = (200, 72, 73)
PADDLE_COLOR = (200, 72, 73)
WALL_COLOR = (142, 142, 142)
CLASSIC_BRICK_COLORS = (
    (66, 72, 200),
    (72, 160, 72),
    (163, 162, 42),
    (180, 122, 48),
    (198, 108, 58),
    (200, 72, 73),
)
# Colours of negative bricks in RandomNegative / HalfNegative (our choice: the original has no such
# variant). Together with the six classic colours they make the paper's eight brick colours.
NEGATIVE_BRICK_COLORS = ((214, 92, 214), (84, 184, 153))

# Named palette of every colour an entity can have; the vision system has one attribute per name.
PALETTE = {
    "red": (200, 72, 73),
    "grey": WALL_COLOR,
    "blue": (66, 72, 200),
    "green": (72, 160, 72),
    "yellow": (163, 162, 42),
    "tan": (180, 122, 48),
    "orange": (198, 108, 58),
    "magenta": NEGATIVE_BRICK_COLORS[0],
    "teal": NEGATIVE_BRICK_COLORS[1],
}


def velocity_table(radius: int) -> tuple[tuple[int, int], ...]:
    """Velocities on the L-infinity circle of ``radius``, purely horizontal ones excluded.

    The order is the original's itertools.product order; the engine stores an index into it.
    """
    span = range(-radius, radius + 1)
    return tuple(
        (dx, dy)
        for dx, dy in itertools.product(span, span)
        if max(abs(dx), abs(dy)) == radius and dy != 0
    )


VELOCITIES = {r: velocity_table(r) for r in range(1, MAX_SPEED + 1)}
VELOCITY_INDEX = {r: {v: i for i, v in enumerate(VELOCITIES[r])} for r in VELOCITIES}


def _sign(v: int) -> int:
    return (v > 0) - (v < 0)


# Velocities sharing a sign pattern (a quadrant), for the stochastic bounce resampling.
SAME_QUADRANT = {
    r: {
        v: tuple(
            w for w in VELOCITIES[r] if (_sign(w[0]), _sign(w[1])) == (_sign(v[0]), _sign(v[1]))
        )
        for v in VELOCITIES[r]
    }
    for r in VELOCITIES
}


def paddle_response(width: int, radius: int) -> tuple[int, ...]:
    """Outgoing vx for a ball hitting each paddle pixel (left to right).

    A centre of 1 px (odd width) or 2 px (even width) gives 0; each half is split into ``radius``
    zones whose sizes differ by at most one, the smaller zones nearer the centre, with |vx| growing
    outward.
    """
    centre = 1 if width % 2 else 2
    half = (width - centre) // 2
    base, extra = divmod(half, radius)
    sizes = [base] * (radius - extra) + [base + 1] * extra  # from the centre outward
    right: list[int] = []
    for speed, size in enumerate(sizes, start=1):
        right += [speed] * size
    left = [-v for v in reversed(right)]
    return tuple(left + [0] * centre + right)
