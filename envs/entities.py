"""The vision system: from a frame's objects to an entity state, one entity per object pixel.

The entity state is a boolean array ``state[attribute, row, col]`` with row 0 the top row of the
screen (the same pixel as ``observation[row, col]``); engine y maps to row ``H - 1 - y``.

Vocabulary (one global list, so that a model learned on one layout reads every other layout):

- ``empty``: no object pixel here.
- ``wall``: a border wall or a middle-wall pixel (solid, never moves).
- ``floor``: the invisible punishment rows at the bottom (a ball there is about to be lost).
- ``ball``: a ball pixel.
- ``brick_pixel``: a pixel of any brick, whatever its part and colour (the paper's "object
  category" attribute: a schema about bricks in general needs one literal, not one per colour or
  part; the language keeps ``brick`` for the family of parts).
- ``paddle[du,dv]``: paddle part at offset (du, dv) from its lower-left pixel (23 x 4 parts).
- ``brick[du,dv]``: brick part at offset (du, dv) inside its brick (8 x 4 parts).
- one colour per palette entry (``red``, ``grey``, ``blue``, ...), on every visible object pixel.
- ``moving[dx,dy]``: at a ball pixel, the ball's displacement since the previous frame, when that
  displacement is a ball velocity (speed 1 or 2). A tracker cannot know it on the first frame or
  right after a respawn, so then no ``moving`` attribute is set.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs.engine import BreakoutEngine

MOTIONS = tuple(sorted(set(C.VELOCITIES[1]) | set(C.VELOCITIES[2])))
COLOR_NAMES = {rgb: name for name, rgb in C.PALETTE.items()}


@dataclass(frozen=True)
class Vocabulary:
    """Names of the attributes, in array order, with fast lookups for the vision system."""

    names: tuple[str, ...]
    paddle_shape: tuple[int, int] = C.PADDLE_SHAPE
    brick_shape: tuple[int, int] = C.BRICK_SHAPE
    index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", {n: i for i, n in enumerate(self.names)})

    def __len__(self) -> int:
        return len(self.names)

    def __getitem__(self, name: str) -> int:
        return self.index[name]

    def part(self, family: str, du: int, dv: int) -> int:
        return self.index[f"{family}[{du},{dv}]"]

    def color(self, rgb: tuple[int, int, int]) -> int:
        return self.index[COLOR_NAMES[tuple(rgb)]]

    def motion(self, dx: int, dy: int) -> int:
        return self.index[f"moving[{dx},{dy}]"]


def default_vocabulary(
    paddle_shape: tuple[int, int] = C.PADDLE_SHAPE, brick_shape: tuple[int, int] = C.BRICK_SHAPE
) -> Vocabulary:
    names = ["empty", "wall", "floor", "ball", "brick_pixel"]
    names += [f"paddle[{u},{v}]" for u in range(paddle_shape[0]) for v in range(paddle_shape[1])]
    names += [f"brick[{u},{v}]" for u in range(brick_shape[0]) for v in range(brick_shape[1])]
    names += list(C.PALETTE)
    names += [f"moving[{dx},{dy}]" for dx, dy in MOTIONS]
    return Vocabulary(tuple(names), paddle_shape, brick_shape)


_MOTION_SET = frozenset(MOTIONS)


class _Canvas:
    """A state under construction plus the mask of pixels that hold an object."""

    def __init__(self, engine: BreakoutEngine, vocabulary: Vocabulary):
        self.h, self.w = engine.height, engine.width
        self.voc = vocabulary
        self.state = np.zeros((len(vocabulary), self.h, self.w), dtype=bool)
        self.taken = np.zeros((self.h, self.w), dtype=bool)

    def mark(self, x: int, y: int, *attributes: int) -> None:
        if 0 <= x < self.w and 0 <= y < self.h:
            for a in attributes:
                self.state[a, self.h - 1 - y, x] = True
            self.taken[self.h - 1 - y, x] = True

    def finish(self) -> np.ndarray:
        self.state[self.voc["empty"]] = ~self.taken
        return self.state


def _draw_static(canvas: _Canvas, engine: BreakoutEngine) -> None:
    voc = canvas.voc
    for y in range(min(engine.rules.wall_thickness, engine.height)):
        for x in range(engine.width):
            canvas.mark(x, y, voc["floor"])
    for rect in (*engine.walls, *engine.misc):
        for y in range(rect.y, rect.y + rect.h):
            for x in range(rect.x, rect.x + rect.w):
                canvas.mark(x, y, voc["wall"], voc.color(rect.color))


def entity_state_from_scratch(
    engine: BreakoutEngine, vocabulary: Vocabulary, motions: list[tuple[int, int] | None]
) -> np.ndarray:
    """The entity state, computed object by object with no cache (the reference definition)."""
    canvas = _Canvas(engine, vocabulary)
    voc = vocabulary
    _draw_static(canvas, engine)
    for brick in engine.live_bricks():
        for dv in range(brick.h):
            for du in range(brick.w):
                part = voc.part("brick", du, dv)
                canvas.mark(
                    brick.x + du, brick.y + dv, voc["brick_pixel"], part, voc.color(brick.color)
                )
    red = voc.color(C.PADDLE_COLOR)
    for dv in range(engine.paddle_h):
        for du in range(engine.paddle_w):
            canvas.mark(engine.paddle_x + du, engine.paddle_y + dv, voc.part("paddle", du, dv), red)
    for ball, motion in zip(engine.balls, motions, strict=True):
        attributes = [voc["ball"], voc.color(C.BALL_COLOR)]
        if motion is not None:
            attributes.append(voc.motion(*motion))
        canvas.mark(ball.x, ball.y, *attributes)
    return canvas.finish()


class EntityTracker:
    """Computes entity states frame after frame, caching the layers that rarely change.

    Walls and floor are drawn once per layout and bricks once per brick change; each frame then
    only copies that base and draws the paddle and balls. The result is identical to
    ``entity_state_from_scratch`` (a test pins this).
    """

    def __init__(self, vocabulary: Vocabulary):
        self.vocabulary = vocabulary
        pw, ph = vocabulary.paddle_shape
        self._paddle_parts = np.array(
            [vocabulary.part("paddle", u, v) for v in range(ph) for u in range(pw)]
        )
        self._paddle_du = np.array([u for v in range(ph) for u in range(pw)])
        self._paddle_dv = np.array([v for v in range(ph) for u in range(pw)])
        bw, bh = vocabulary.brick_shape
        self._brick_parts = np.array(
            [vocabulary.part("brick", u, v) for v in range(bh) for u in range(bw)]
        )
        self._brick_du = np.array([u for v in range(bh) for u in range(bw)])
        self._brick_dv = np.array([v for v in range(bh) for u in range(bw)])
        self.reset()

    def reset(self) -> None:
        self._previous: dict[int, tuple[int, int]] = {}
        self._motions: list[tuple[int, int] | None] = []
        self._static_key: object = None
        self._base_key: object = None

    def start(self, engine: BreakoutEngine, motions: list[tuple[int, int] | None] | None = None):
        """Begin tracking at a first frame; ``motions`` are known ones (a scene states them)."""
        self._motions = list(motions) if motions is not None else [None] * len(engine.balls)
        self._previous = {b.serial: (b.x, b.y) for b in engine.balls}

    def note_balls(self, engine: BreakoutEngine) -> None:
        """Track the balls of a new frame (cheap; needed even when no state is requested).

        A ball is followed by identity; its motion is its displacement since the previous
        frame when that is a ball velocity (not after a respawn or on a first sighting).
        """
        previous = self._previous
        motions = []
        for b in engine.balls:
            before = previous.get(b.serial)
            d = (b.x - before[0], b.y - before[1]) if before is not None else None
            motions.append(d if d in _MOTION_SET else None)
        self._motions = motions
        self._previous = {b.serial: (b.x, b.y) for b in engine.balls}

    def observe(self, engine: BreakoutEngine) -> np.ndarray:
        self.note_balls(engine)
        return self.current(engine)

    @property
    def motions(self) -> list[tuple[int, int] | None]:
        return list(self._motions)

    def current(self, engine: BreakoutEngine) -> np.ndarray:
        """Entity state of the engine's current frame, with the motions tracked so far."""
        voc = self.vocabulary
        h = engine.height
        base = self._base(engine)
        state = base.copy()
        empty = state[voc["empty"]]
        rows = h - 1 - (engine.paddle_y + self._paddle_dv)
        cols = engine.paddle_x + self._paddle_du
        keep = (rows >= 0) & (rows < h) & (cols < engine.width)
        rows, cols = rows[keep], cols[keep]
        state[self._paddle_parts[keep], rows, cols] = True
        state[voc.color(C.PADDLE_COLOR), rows, cols] = True
        empty[rows, cols] = False
        ball, red = voc["ball"], voc.color(C.BALL_COLOR)
        motions = self._motions
        for i, b in enumerate(engine.balls):
            if 0 <= b.y < h and 0 <= b.x < engine.width:
                row = h - 1 - b.y
                state[ball, row, b.x] = True
                state[red, row, b.x] = True
                empty[row, b.x] = False
                if i < len(motions) and motions[i] is not None:
                    state[voc.motion(*motions[i]), row, b.x] = True
        return state

    def _static(self, engine: BreakoutEngine) -> np.ndarray:
        key = engine.walls_stamp
        if key != self._static_key:
            self._static_key = key
            canvas = _Canvas(engine, self.vocabulary)
            _draw_static(canvas, engine)
            self._static_state = canvas.finish()
        return self._static_state

    def _base(self, engine: BreakoutEngine) -> np.ndarray:
        static = self._static(engine)
        key = (engine.walls_stamp, engine.bricks_stamp)
        if key == self._base_key:
            return self._base_state
        voc = self.vocabulary
        h = engine.height
        base = static.copy()
        empty = base[voc["empty"]]
        for brick in engine.live_bricks():
            rows = h - 1 - (brick.y + self._brick_dv)
            cols = brick.x + self._brick_du
            base[self._brick_parts, rows, cols] = True
            base[voc["brick_pixel"], rows, cols] = True
            base[voc.color(brick.color), rows, cols] = True
            empty[rows, cols] = False
        self._base_key, self._base_state = key, base
        return base
