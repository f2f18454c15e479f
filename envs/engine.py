"""The Breakout physics of the original schema-games engine, pixel for pixel, in plain Python.

Coordinates are the engine's: x grows to the right, y grows upward, (0, 0) is the bottom-left pixel,
and every object position is its lower-left pixel. The hot path works on Python ints and lists only
(numpy scalars are slower at this size).

Step order (as in the original): every ball moves against the paddle of the previous step; the
effects of the bricks hit; the paddle moves; the speed-up events; ball and life loss; the reward is
clipped to [-1, 1].
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from schemalang.envs import constants as C

FREE, SIDE_WALL, TOP_WALL, MISC_WALL, BRICK, PADDLE = 0, 1, 2, 3, 4, 5
WHAT = {
    SIDE_WALL: "side_wall",
    TOP_WALL: "top_wall",
    MISC_WALL: "midwall",
    BRICK: "brick",
    PADDLE: "paddle",
}

BRICK_KINDS = ("Brick", "AcceleratorBrick", "ResetterBrick")

# Process-wide stamps: a changed layer always gets a stamp never seen before, so caches keyed on
# them stay valid across resets and across engines.
_STAMPS = itertools.count(1)


@dataclass(frozen=True)
class Brick:
    """A brick; ``ResetterBrick`` is never destroyed, the other kinds by one direct hit."""

    x: int
    y: int
    w: int
    h: int
    color: tuple[int, int, int]
    reward: int = 1
    kind: str = "Brick"

    def record(self) -> list:
        return [self.x, self.y, self.w, self.h, list(self.color), self.reward, self.kind]


@dataclass
class Rect:
    """A solid rectangle that never moves (border walls, middle-wall segments)."""

    x: int
    y: int
    w: int
    h: int
    color: tuple[int, int, int] = C.WALL_COLOR


class Ball:
    """A 1-px ball: position and an index into the velocity table of the current radius."""

    __slots__ = ("serial", "vidx", "x", "y")

    def __init__(self, x: int, y: int, vidx: int):
        self.x, self.y, self.vidx = x, y, vidx
        self.serial = next(_STAMPS)  # identity for trackers: a respawned ball is a new ball

    def __repr__(self) -> str:
        return f"Ball({self.x}, {self.y}, vidx={self.vidx})"

    def copy(self) -> Ball:
        """The same ball (same serial), to move independently."""
        other = Ball.__new__(Ball)
        other.x, other.y, other.vidx, other.serial = self.x, self.y, self.vidx, self.serial
        return other


@dataclass
class EngineRules:
    """Everything that is constant during an episode, apart from the layout."""

    width: int = C.WIDTH
    height: int = C.HEIGHT
    wall_thickness: int = C.WALL_THICKNESS
    paddle_shape: tuple[int, int] = C.PADDLE_SHAPE
    num_balls: int = 1
    num_lives: int = C.NUM_LIVES
    starting_radius: int = 1
    speedup_at_bricks: tuple[int, ...] = C.SPEEDUP_AT_BRICKS
    accelerator_triggers: int = 1
    bounce_stochasticity: float = C.BOUNCE_STOCHASTICITY
    paddle_slip_probability: float = C.PADDLE_SLIP_PROBABILITY
    win_when_cleared: bool = True  # done once no positive brick is left (Juggling has no bricks)
    target_block: tuple[int, int] | None = None  # RandomTarget: (columns, rows) of resetter bricks
    brick_shape: tuple[int, int] = C.BRICK_SHAPE


@dataclass
class StepReport:
    """What happened in the last step, in the conformance traces' vocabulary."""

    events: list = field(default_factory=list)
    lost: list = field(default_factory=list)
    bricks_removed: list = field(default_factory=list)
    bricks_added: list = field(default_factory=list)
    rng: bool = False


class BreakoutEngine:
    """Game state and physics; layouts are set by the variations through the ``set_*`` methods."""

    def __init__(self, rules: EngineRules, rng: np.random.Generator, record_events: bool = False):
        self.rules = rules
        self.rng = rng
        self.record_events = record_events
        self.width, self.height = rules.width, rules.height
        self.paddle_w, self.paddle_h = rules.paddle_shape
        self.prf = {r: C.paddle_response(self.paddle_w, r) for r in C.VELOCITIES}
        self.walls: list[Rect] = []
        self.misc: list[Rect] = []
        self.clear()

    # ----------------------------------------------------------------- layout
    def clear(self) -> None:
        """Empty screen, fresh counters: the state before a layout is drawn."""
        w, h = self.width, self.height
        self.occ = [FREE] * (w * h)
        self.brick_at = [-1] * (w * h)
        self.walls, self.misc = [], []
        self.bricks: list[Brick | None] = []
        self.n_bricks = 0
        self.balls: list[Ball] = []
        self.radius = self.rules.starting_radius
        self.paddle_x = self.rules.wall_thickness
        self.paddle_y = self.rules.wall_thickness
        self.lives = self.rules.num_lives
        self.brick_hit_counter = 0
        self.accelerator_triggers = self.rules.accelerator_triggers
        self.speedup_events = [[n, 1] for n in self.rules.speedup_at_bricks]
        self.target_pos: tuple[int, int] | None = None
        self.done = False
        self.frame = 0
        self.report = StepReport()
        self.walls_stamp = next(_STAMPS)  # renewed whenever walls change
        self.bricks_stamp = next(_STAMPS)  # renewed whenever bricks change
        self._layout_shared = False  # another engine holds the same layout lists
        self._bricks_summary = (0, (), False)  # see _summary; stamps start at 1

    def clone(self) -> BreakoutEngine:
        """An independent copy (sharing the rng and the immutable parts) for search.

        The layout (the pixel grids, walls and bricks) is shared until either engine changes
        it, which copies it first: the oracle's search clones ~5,000 times a decision and
        almost never hits a brick, and copying the two 33,600-pixel grids was half its time."""
        other = object.__new__(BreakoutEngine)
        other.__dict__.update(self.__dict__)
        other.balls = [b.copy() for b in self.balls]
        other.speedup_events = [e[:] for e in self.speedup_events]
        other.report = StepReport()
        self._layout_shared = other._layout_shared = True
        return other

    def _own_layout(self) -> None:
        """Copy the layout lists before changing them, if another engine holds them too."""
        if self._layout_shared:
            self.occ, self.brick_at = self.occ[:], self.brick_at[:]
            self.walls, self.misc, self.bricks = self.walls[:], self.misc[:], self.bricks[:]
            self._layout_shared = False

    def key(self) -> tuple:
        """Everything that decides the future (in deterministic mode): equal keys, equal games.
        The paddle's x comes first (the oracle's search puts its own there)."""
        return (
            self.paddle_x,
            self.paddle_y,
            tuple((b.x, b.y, b.vidx) for b in self.balls),
            self.radius,
            self.lives,
            self.brick_hit_counter,
            self.accelerator_triggers,
            tuple(e[1] for e in self.speedup_events),
            self.target_pos,
            self._summary()[1],
            len(self.bricks),
            self.done,
        )

    def _summary(self) -> tuple[int, tuple[int, ...], bool]:
        """(bricks stamp, the indices of the bricks removed, whether a positive brick is
        left), computed once per change of the bricks: a search asks every step."""
        if self._bricks_summary[0] != self.bricks_stamp:
            removed = tuple(i for i, b in enumerate(self.bricks) if b is None)
            positive = any(b is not None and b.reward > 0 for b in self.bricks)
            self._bricks_summary = (self.bricks_stamp, removed, positive)
        return self._bricks_summary

    @property
    def positive_bricks_left(self) -> bool:
        """Whether a brick that rewards a hit is left."""
        return self._summary()[2]

    def set_border_walls(self) -> None:
        """Side walls over the full height and the top wall, ``wall_thickness`` px thick."""
        t, w, h = self.rules.wall_thickness, self.width, self.height
        self.add_wall(Rect(0, 0, t, h), SIDE_WALL)
        self.add_wall(Rect(w - t, 0, t, h), SIDE_WALL)
        self.add_wall(Rect(0, h - t, w, t), TOP_WALL)

    def add_wall(self, rect: Rect, code: int = MISC_WALL) -> None:
        self._own_layout()
        (self.walls if code != MISC_WALL else self.misc).append(rect)
        w, h = self.width, self.height
        for y in range(max(rect.y, 0), min(rect.y + rect.h, h)):
            row = y * w
            for x in range(max(rect.x, 0), min(rect.x + rect.w, w)):
                # the first wall drawn keeps the pixel: side walls own the top corners
                if self.occ[row + x] == FREE:
                    self.occ[row + x] = code
        self.walls_stamp = next(_STAMPS)

    def add_brick(self, brick: Brick) -> int:
        self._own_layout()
        index = len(self.bricks)
        self.bricks.append(brick)
        self.n_bricks += 1
        w = self.width
        for y in range(brick.y, brick.y + brick.h):
            for x in range(brick.x, brick.x + brick.w):
                self.occ[y * w + x] = BRICK
                self.brick_at[y * w + x] = index
        self.bricks_stamp = next(_STAMPS)
        return index

    def remove_brick(self, index: int) -> Brick:
        self._own_layout()
        brick = self.bricks[index]
        assert brick is not None
        self.bricks[index] = None
        self.n_bricks -= 1
        w = self.width
        for y in range(brick.y, brick.y + brick.h):
            for x in range(brick.x, brick.x + brick.w):
                self.occ[y * w + x] = FREE
                self.brick_at[y * w + x] = -1
        self.bricks_stamp = next(_STAMPS)
        return brick

    def live_bricks(self) -> list[Brick]:
        return [b for b in self.bricks if b is not None]

    def set_paddle(self, x: int, y: int) -> None:
        self.paddle_x, self.paddle_y = x, y

    def paddle_x_range(self) -> tuple[int, int]:
        """Inclusive range of the paddle's left x."""
        t = self.rules.wall_thickness
        return t, self.width - t - self.paddle_w

    def code_at(self, x: int, y: int) -> int:
        """What occupies pixel (x, y): FREE, a wall kind, BRICK or PADDLE. Off-screen is free."""
        if x < 0 or y < 0 or x >= self.width or y >= self.height:
            return FREE
        code = self.occ[y * self.width + x]
        if code:
            return code
        px, py = self.paddle_x, self.paddle_y
        if px <= x < px + self.paddle_w and py <= y < py + self.paddle_h:
            return PADDLE
        return FREE

    # -------------------------------------------------------------- respawns
    def respawn_balls(self) -> None:
        """Put every ball back in play: the original's ``randomize_ball_position_and_velocity``."""
        rng = self.rng
        n = self.rules.num_balls
        lows = [b.y for b in self.bricks if b is not None]
        base_y = (min(lows) if lows else self.height - self.rules.wall_thickness - 1) // 2
        down = [i for i, v in enumerate(C.VELOCITIES[self.radius]) if v[1] < 0]
        self.balls = []
        for _ in range(n):
            vidx = down[int(rng.integers(len(down)))]
            while True:
                x = self.width // 2 + int(rng.integers(-n - 1, n + 2))
                y = base_y - int(rng.integers(2))
                if self.code_at(x, y) == FREE:
                    break
            self.balls.append(Ball(x, y, vidx))

    def respawn_target(self) -> None:
        """RandomTarget: move the block of resetter bricks to a new place not holding a ball."""
        cols, rows = self.rules.target_block
        bw, bh = self.rules.brick_shape
        t = self.rules.wall_thickness
        old = self.target_pos
        for i, b in enumerate(self.bricks):
            if b is not None:
                self.remove_brick(i)
                self.report.bricks_removed.append([b.x, b.y])
        self.bricks = []
        self.bricks_stamp = next(_STAMPS)
        x_sup = self.width - t - cols * bw + 1
        row0 = self.height - t - C.BRICK_GAP_BELOW_TOP_WALL - C.NUM_BRICK_ROWS * bh
        while True:
            x = int(self.rng.integers(t, x_sup))
            y = row0 + bh * int(self.rng.integers(C.NUM_BRICK_ROWS - rows + 1))
            inside = any(
                x <= ball.x < x + cols * bw and y <= ball.y < y + rows * bh for ball in self.balls
            )
            if (x, y) != old and not inside:
                break
        self.place_target(x, y)

    def place_target(self, x: int, y: int) -> None:
        cols, rows = self.rules.target_block
        bw, bh = self.rules.brick_shape
        row0 = self.height - self.rules.wall_thickness - C.BRICK_GAP_BELOW_TOP_WALL
        row0 -= C.NUM_BRICK_ROWS * bh
        for c in range(cols):
            for r in range(rows):
                by = y + r * bh
                color = C.CLASSIC_BRICK_COLORS[(by - row0) // bh]
                brick = Brick(x + c * bw, by, bw, bh, color, 1, "ResetterBrick")
                self.add_brick(brick)
                self.report.bricks_added.append(brick.record())
        self.target_pos = (x, y)

    # ------------------------------------------------------------------- step
    def step(self, action: int) -> tuple[int, bool]:
        """Advance one frame; return the clipped reward and whether the episode is over."""
        self.report = StepReport()
        hits: list[int] = []
        for i, ball in enumerate(self.balls):
            hit = self._move_ball(ball, i)
            if hit >= 0 and hit not in hits:
                hits.append(hit)
        reward = 0
        speedups: list[str] = []
        for index in hits:
            reward += self._hit_brick(index, speedups)
        self._move_paddle(action)
        for event in self.speedup_events:
            if event[1] > 0 and self.brick_hit_counter == event[0]:
                event[1] -= 1
                speedups.append(f"bricks_destroyed_{event[0]}")
        for cause in speedups:
            self._speed_up(cause)
        reward += self._end_game()
        self.frame += 1
        return max(-1, min(1, reward)), self.done

    def _move_ball(self, ball: Ball, i: int) -> int:
        """Move one ball; return the index of the brick it hit directly, or -1."""
        r = self.radius
        table = C.VELOCITIES[r]
        x, y = ball.x, ball.y
        vx, vy = table[ball.vidx]
        px, py = self.paddle_x, self.paddle_y
        pw, ph = self.paddle_w, self.paddle_h
        events = self.report.events if self.record_events else None
        if px <= x < px + pw and py <= y < py + ph:
            ball.x, ball.y = x + vx, y + vy
            if events is not None:
                events.append([i, "inside_paddle"])
            return -1
        tx, ty = x + vx, y + vy
        code = self.code_at(tx, ty)
        if code == FREE:
            ball.x, ball.y = tx, ty
            return -1
        hit = self.brick_at[ty * self.width + tx] if code == BRICK else -1
        if code == PADDLE:
            side = not (px <= x < px + pw)
            impact = (px if x < px else px + pw - 1) if side else x
            nvx = self.prf[r][impact - px]
            nvy = -vy
            if abs(nvy) < r and abs(nvx) <= 1:
                nvy = r
            reflip = self.code_at(x + nvx, y + nvy) != FREE
            if events is not None:
                events.append([i, "paddle", nvx, impact - px, int(side), int(reflip)])
            if reflip:
                nvx = -nvx
        else:
            side_code = self.code_at(x + vx, y)
            if side_code:
                nvx, nvy, kind, what = -vx, vy, "bounce_x", side_code
            else:
                up_code = self.code_at(x, y + vy)
                if up_code:
                    nvx, nvy, kind, what = vx, -vy, "bounce_y", up_code
                else:
                    nvx, nvy, kind, what = -vx, -vy, "corner", code
            if events is not None:
                events.append([i, kind, WHAT[what]])
                if hit >= 0:
                    b = self.bricks[hit]
                    events.append([i, "brick_hit", b.x, b.y, b.reward, b.kind])
            stochasticity = self.rules.bounce_stochasticity
            if kind != "corner" and stochasticity > 0 and self.rng.random() < stochasticity:
                choices = C.SAME_QUADRANT[r][(nvx, nvy)]
                nvx, nvy = choices[int(self.rng.integers(len(choices)))]
        landing = self.code_at(x + nvx, y + nvy)
        if landing:
            if events is not None:
                events.append([i, "higher_order", WHAT[landing]])
            ball.x, ball.y = x - vx, y - vy
            ball.vidx = C.VELOCITY_INDEX[r][(-vx, -vy)]
        else:
            ball.x, ball.y = x + nvx, y + nvy
            ball.vidx = C.VELOCITY_INDEX[r][(nvx, nvy)]
        return hit

    def _hit_brick(self, index: int, speedups: list[str]) -> int:
        brick = self.bricks[index]
        if brick.kind == "ResetterBrick":
            self.respawn_target()
            self.report.rng = True
            return brick.reward
        self.remove_brick(index)
        self.report.bricks_removed.append([brick.x, brick.y])
        self.brick_hit_counter += 1
        if brick.kind == "AcceleratorBrick" and self.accelerator_triggers > 0:
            self.accelerator_triggers -= 1
            speedups.append("accelerator_brick")
        return brick.reward

    def _speed_up(self, cause: str) -> None:
        before = self.radius
        self.radius = min(before + 1, C.MAX_SPEED)
        if self.record_events:
            table = C.VELOCITIES[self.radius]
            old = C.VELOCITIES[before]
            moved = []
            if self.radius != before:
                moved = [[i, *old[b.vidx], *table[b.vidx]] for i, b in enumerate(self.balls)]
            self.report.events.append([-1, "speedup", cause, before, self.radius, moved])

    def _move_paddle(self, action: int) -> None:
        slip = self.rules.paddle_slip_probability
        speed = C.PADDLE_SPEED
        if slip > 0 and self.rng.random() < slip:
            speed = 1  # the draw is made every step, even on NOOP, as in the original
        self.paddle_x = self.paddle_x_after(action, speed)

    def paddle_x_after(self, action: int, speed: int = C.PADDLE_SPEED) -> int:
        """Where ``action`` takes the paddle's left x at ``speed`` (no slip drawn)."""
        if action == C.LEFT:
            return max(self.paddle_x - speed, self.paddle_x_range()[0])
        if action == C.RIGHT:
            return min(self.paddle_x + speed, self.paddle_x_range()[1])
        return self.paddle_x

    def _end_game(self) -> int:
        reward = 0
        if self.rules.win_when_cleared and not self.positive_bricks_left:
            self.done = True
        # The original removes caught balls from the list it is iterating over, so a ball right
        # after a caught one is not looked at in that step (it is caught one step later).
        balls, i = self.balls, 0
        while i < len(balls):
            ball = balls[i]
            if ball.y <= 0:
                vx, vy = C.VELOCITIES[self.radius][ball.vidx]
                self.report.lost.append([i + len(self.report.lost), ball.x, ball.y, vx, vy])
                del balls[i]
                reward += C.REWARD_UPON_BALL_LOSS
            i += 1
        if not balls:
            self.lives -= 1
            if self.lives <= 0:
                self.done = True
            self.respawn_balls()
            self.report.rng = True
        return reward
