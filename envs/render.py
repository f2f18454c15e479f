"""Frames of the engine: the RGB image (the original's colours) and a readable text picture."""

from __future__ import annotations

import numpy as np
from schemalang.envs import constants as C
from schemalang.envs.engine import BreakoutEngine


def _layer(engine: BreakoutEngine) -> np.ndarray:
    """Walls and bricks, redrawn only when one of them changed since the last frame."""
    key = (engine.walls_stamp, engine.bricks_stamp)
    cached = getattr(engine, "_rgb_layer", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    h = engine.height
    image = np.zeros((h, engine.width, 3), dtype=np.uint8)
    for rect in (*engine.walls, *engine.misc):
        image[max(h - rect.y - rect.h, 0) : h - rect.y, rect.x : rect.x + rect.w] = rect.color
    for brick in engine.live_bricks():
        image[h - brick.y - brick.h : h - brick.y, brick.x : brick.x + brick.w] = brick.color
    engine._rgb_layer = (key, image)
    return image


def render_rgb(engine: BreakoutEngine) -> np.ndarray:
    """H x W x 3 uint8 frame, top row first; the punishment rows are invisible (background)."""
    image = _layer(engine).copy()
    h = engine.height
    px, py = engine.paddle_x, engine.paddle_y
    image[max(h - py - engine.paddle_h, 0) : h - py, px : px + engine.paddle_w] = C.PADDLE_COLOR
    for ball in engine.balls:
        # a ball can pass through the paddle into a side wall and leave the screen (the
        # original's "inside_paddle" rule moves it unchecked); it is then not drawn
        if 0 <= ball.y < h and 0 <= ball.x < engine.width:
            image[h - 1 - ball.y, ball.x] = C.BALL_COLOR
    return image


def render_ansi(engine: BreakoutEngine, score: int | None = None) -> str:
    """Text picture: ``#`` wall, ``=`` paddle, ``o`` ball, ``+``/``-`` bricks by reward sign."""
    w, h = engine.width, engine.height
    grid = [[" "] * w for _ in range(h)]
    for y in range(min(engine.rules.wall_thickness, h)):
        grid[y] = ["_"] * w
    for rect in (*engine.walls, *engine.misc):
        for y in range(max(rect.y, 0), min(rect.y + rect.h, h)):
            for x in range(max(rect.x, 0), min(rect.x + rect.w, w)):
                grid[y][x] = "#"
    for brick in engine.live_bricks():
        mark = "+" if brick.reward > 0 else "-" if brick.reward < 0 else "*"
        for y in range(brick.y, brick.y + brick.h):
            for x in range(brick.x, brick.x + brick.w):
                grid[y][x] = mark
    for y in range(engine.paddle_y, min(engine.paddle_y + engine.paddle_h, h)):
        for x in range(engine.paddle_x, engine.paddle_x + engine.paddle_w):
            grid[y][x] = "="
    for ball in engine.balls:
        if 0 <= ball.y < h and 0 <= ball.x < w:
            grid[ball.y][ball.x] = "o"
    head = f"lives {engine.lives}  bricks {engine.n_bricks}  speed {engine.radius}"
    if score is not None:
        head = f"score {score}  " + head
    return "\n".join([head, *("".join(row) for row in reversed(grid))]) + "\n"
