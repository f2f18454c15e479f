"""Scene files: a full game state as hand-editable text, and resetting an engine from one.

Example (every line is ``key: value``; ``#`` starts a comment)::

    # Standard Breakout, 120 steps after reset
    variant: standard
    screen: 94 117
    walls: 3
    paddle: x=40 y=3 w=23 h=4
    speed: 1
    lives: 3
    bricks-destroyed: 0
    accelerator-triggers: 1
    speedups: 4 8 12
    ball: x=49 y=44 v=-1,-1 seen
    brick: x=3 y=88 w=8 h=4 color=blue reward=+1 kind=brick
    wall: x=23 y=85 w=8 h=3
    target: x=52 y=92 cols=2 rows=4

``ball ... seen`` says the tracker saw the ball move by ``v`` into this frame (it then has a
``moving`` attribute); ``speedups`` lists the brick counts whose speed-up is still armed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from schemalang.envs import constants as C
from schemalang.envs.engine import MISC_WALL, Ball, BreakoutEngine, Brick, Rect

from schemalang.errors import Diagnostic, SourceError, diagnostic_at, source_lines

KINDS = {"brick": "Brick", "accelerator": "AcceleratorBrick", "resetter": "ResetterBrick"}
KIND_NAMES = {v: k for k, v in KINDS.items()}
SINGLE_KEYS = (
    "variant",
    "screen",
    "walls",
    "paddle",
    "speed",
    "lives",
    "bricks-destroyed",
    "accelerator-triggers",
    "speedups",
    "target",
)
LIST_KEYS = ("ball", "brick", "wall")
REQUIRED = ("screen", "walls", "paddle", "speed", "lives")


@dataclass(frozen=True)
class SceneBall:
    x: int
    y: int
    dx: int
    dy: int
    seen: bool = True


@dataclass(frozen=True)
class Scene:
    """A complete game state; ``to_text``/``parse_scene`` round-trip it exactly."""

    width: int
    height: int
    wall_thickness: int
    paddle: tuple[int, int, int, int]
    radius: int
    lives: int
    variant: str | None = None
    bricks_destroyed: int = 0
    accelerator_triggers: int = 1
    speedups: tuple[int, ...] = C.SPEEDUP_AT_BRICKS
    balls: tuple[SceneBall, ...] = ()
    bricks: tuple[Brick, ...] = ()
    walls: tuple[tuple[int, int, int, int], ...] = ()
    target: tuple[int, int, int, int] | None = None
    comment: str = field(default="", compare=False)

    def to_text(self) -> str:
        lines = [f"# {line}" for line in self.comment.splitlines()]
        if self.variant:
            lines.append(f"variant: {self.variant}")
        px, py, pw, ph = self.paddle
        lines += [
            f"screen: {self.width} {self.height}",
            f"walls: {self.wall_thickness}",
            f"paddle: x={px} y={py} w={pw} h={ph}",
            f"speed: {self.radius}",
            f"lives: {self.lives}",
            f"bricks-destroyed: {self.bricks_destroyed}",
            f"accelerator-triggers: {self.accelerator_triggers}",
            "speedups:" + "".join(f" {n}" for n in self.speedups),
        ]
        if self.target:
            x, y, cols, rows = self.target
            lines.append(f"target: x={x} y={y} cols={cols} rows={rows}")
        for b in self.balls:
            lines.append(f"ball: x={b.x} y={b.y} v={b.dx},{b.dy}" + (" seen" if b.seen else ""))
        for b in self.bricks:
            lines.append(
                f"brick: x={b.x} y={b.y} w={b.w} h={b.h} color={_color_text(b.color)} "
                f"reward={b.reward:+d} kind={KIND_NAMES[b.kind]}"
            )
        for x, y, w, h in self.walls:
            lines.append(f"wall: x={x} y={y} w={w} h={h}")
        return "\n".join(lines) + "\n"


def _color_text(rgb: tuple[int, int, int]) -> str:
    for name, value in C.PALETTE.items():
        if value == tuple(rgb):
            return name
    return ",".join(str(c) for c in rgb)


# ------------------------------------------------------------------------------ parsing
_TOKEN = re.compile(r"\S+")


class _Line:
    def __init__(self, number: int, text: str, key: str, rest: str, rest_col: int):
        self.number, self.text, self.key, self.rest, self.rest_col = (
            number,
            text,
            key,
            rest,
            rest_col,
        )


def parse_scene(text: str, path: str = "<scene>") -> Scene:
    """Parse a scene file; every problem is reported as ``path:line:col: message``."""
    diagnostics: list[Diagnostic] = []

    def error(line: int, col: int, message: str) -> None:
        diagnostics.append(diagnostic_at(text, path, line, col, message))

    singles: dict[str, tuple[_Line, object]] = {}
    lists: dict[str, list[tuple[_Line, object]]] = {k: [] for k in LIST_KEYS}
    comment: list[str] = []
    for number, raw in enumerate(source_lines(text), start=1):
        body = raw.split("#", 1)[0]
        if not body.strip():
            if raw.strip().startswith("#") and not singles and not any(lists.values()):
                comment.append(raw.strip()[1:].strip())
            continue
        if ":" not in body:
            error(number, len(body) - len(body.lstrip()) + 1, "expected 'key: value'")
            continue
        key, rest = body.split(":", 1)
        key_col = len(key) - len(key.lstrip()) + 1
        key = key.strip()
        line = _Line(number, raw, key, rest, len(body) - len(rest) + 1)
        if key not in SINGLE_KEYS and key not in LIST_KEYS:
            known = ", ".join((*SINGLE_KEYS, *LIST_KEYS))
            error(number, key_col, f"unknown field {key!r} (known: {known})")
            continue
        try:
            value = _PARSERS[key](line)
        except _FieldError as problem:
            error(number, problem.col or line.rest_col, problem.message)
            continue
        if key in SINGLE_KEYS:
            if key in singles:
                error(
                    number, key_col, f"{key!r} given twice (first on line {singles[key][0].number})"
                )
                continue
            singles[key] = (line, value)
        else:
            lists[key].append((line, value))
    for key in REQUIRED:
        if key not in singles:
            error(max(1, len(text.rstrip("\n").split("\n"))), 1, f"missing field {key!r}")
    if diagnostics:
        raise SourceError(diagnostics)
    width, height = singles["screen"][1]
    scene = Scene(
        width=width,
        height=height,
        wall_thickness=singles["walls"][1],
        paddle=singles["paddle"][1],
        radius=singles["speed"][1],
        lives=singles["lives"][1],
        variant=singles.get("variant", (None, None))[1],
        bricks_destroyed=singles.get("bricks-destroyed", (None, 0))[1],
        accelerator_triggers=singles.get("accelerator-triggers", (None, 1))[1],
        speedups=singles.get("speedups", (None, C.SPEEDUP_AT_BRICKS))[1],
        balls=tuple(v for _, v in lists["ball"]),
        bricks=tuple(v for _, v in lists["brick"]),
        walls=tuple(v for _, v in lists["wall"]),
        target=singles.get("target", (None, None))[1],
        comment="\n".join(comment),
    )
    _validate(scene, singles, lists, error)
    if diagnostics:
        raise SourceError(diagnostics)
    return scene


class _FieldError(Exception):
    def __init__(self, message: str, col: int | None = None):
        super().__init__(message)
        self.message, self.col = message, col


def _tokens(line: _Line) -> list[tuple[str, int]]:
    return [(m.group(), line.rest_col + m.start()) for m in _TOKEN.finditer(line.rest)]


def _int(token: str, col: int, what: str) -> int:
    try:
        return int(token)
    except ValueError:
        raise _FieldError(f"{what}: expected an integer, got {token!r}", col) from None


def _positional(count: int, *names: str):
    def parse(line: _Line):
        tokens = _tokens(line)
        if len(tokens) != count:
            raise _FieldError(f"{line.key!r} takes {count} integer(s): {' '.join(names)}")
        values = [_int(t, c, line.key) for t, c in tokens]
        return tuple(values) if count > 1 else values[0]

    return parse


def _keyed(required: tuple[str, ...], optional: dict | None = None, flags: tuple[str, ...] = ()):
    optional = optional or {}

    def parse(line: _Line) -> dict:
        values: dict = dict(optional)
        seen: set[str] = set()
        for token, col in _tokens(line):
            if "=" not in token:
                if token in flags:
                    values[token] = True
                    continue
                raise _FieldError(f"expected name=value, got {token!r}", col)
            name, value = token.split("=", 1)
            if name not in required and name not in optional:
                known = ", ".join((*required, *optional, *flags))
                raise _FieldError(f"unknown {line.key} property {name!r} (known: {known})", col)
            if name in seen:
                raise _FieldError(f"{line.key} property {name!r} given twice", col)
            seen.add(name)
            values[name] = (value, col)
        missing = [n for n in required if n not in seen]
        if missing:
            raise _FieldError(f"{line.key} lacks {', '.join(missing)}")
        return values

    return parse


def _rect_of(values: dict, names: tuple[str, ...], key: str) -> tuple[int, ...]:
    return tuple(_int(values[n][0], values[n][1], f"{key} {n}") for n in names)


def _parse_paddle(line: _Line):
    return _rect_of(_keyed(("x", "y", "w", "h"))(line), ("x", "y", "w", "h"), "paddle")


def _parse_target(line: _Line):
    return _rect_of(_keyed(("x", "y", "cols", "rows"))(line), ("x", "y", "cols", "rows"), "target")


def _parse_wall(line: _Line):
    return _rect_of(_keyed(("x", "y", "w", "h"))(line), ("x", "y", "w", "h"), "wall")


def _parse_ball(line: _Line) -> SceneBall:
    values = _keyed(("x", "y", "v"), flags=("seen",))(line)
    x, y = _rect_of(values, ("x", "y"), "ball")
    text, col = values["v"]
    parts = text.split(",")
    if len(parts) != 2:
        raise _FieldError(f"ball v: expected dx,dy, got {text!r}", col)
    dx, dy = (_int(p, col, "ball v") for p in parts)
    return SceneBall(x, y, dx, dy, bool(values.get("seen", False)))


def _parse_color(text: str, col: int) -> tuple[int, int, int]:
    if text in C.PALETTE:
        return C.PALETTE[text]
    parts = text.split(",")
    if len(parts) == 3:
        rgb = tuple(_int(p, col, "color") for p in parts)
        if all(0 <= c <= 255 for c in rgb):
            return rgb  # type: ignore[return-value]
    names = ", ".join(C.PALETTE)
    raise _FieldError(f"color: expected a palette name ({names}) or r,g,b, got {text!r}", col)


def _parse_brick(line: _Line) -> Brick:
    values = _keyed(("x", "y", "w", "h", "color"), {"reward": ("+1", 0), "kind": ("brick", 0)})(
        line
    )
    x, y, w, h = _rect_of(values, ("x", "y", "w", "h"), "brick")
    color = _parse_color(*values["color"])
    reward = _int(values["reward"][0], values["reward"][1], "brick reward")
    kind_text, kind_col = values["kind"]
    if kind_text not in KINDS:
        raise _FieldError(
            f"brick kind: expected one of {', '.join(KINDS)}, got {kind_text!r}", kind_col or None
        )
    return Brick(x, y, w, h, color, reward, KINDS[kind_text])


def _parse_variant(line: _Line) -> str:
    from schemalang.envs.registration import BY_SHORT

    tokens = _tokens(line)
    if len(tokens) != 1 or tokens[0][0] not in BY_SHORT:
        raise _FieldError(f"variant: expected one of {', '.join(BY_SHORT)}")
    return tokens[0][0]


def _parse_speedups(line: _Line) -> tuple[int, ...]:
    return tuple(_int(t, c, "speedups") for t, c in _tokens(line))


_PARSERS = {
    "variant": _parse_variant,
    "screen": _positional(2, "width", "height"),
    "walls": _positional(1, "thickness"),
    "paddle": _parse_paddle,
    "speed": _positional(1, "radius"),
    "lives": _positional(1, "lives"),
    "bricks-destroyed": _positional(1, "count"),
    "accelerator-triggers": _positional(1, "count"),
    "speedups": _parse_speedups,
    "target": _parse_target,
    "ball": _parse_ball,
    "brick": _parse_brick,
    "wall": _parse_wall,
}


def _validate(scene: Scene, singles: dict, lists: dict, error) -> None:
    """Geometry checks: everything on screen, nothing solid overlapping, valid velocities."""
    w, h, t = scene.width, scene.height, scene.wall_thickness
    if not (2 * t < w and t < h and w <= 1000 and h <= 1000 and t >= 1):
        error(singles["screen"][0].number, 1, f"screen {w}x{h} with {t}-px walls is impossible")
        return
    if scene.radius not in C.VELOCITIES:
        error(singles["speed"][0].number, 1, f"speed must be 1 or 2, got {scene.radius}")
    owner = [[None] * w for _ in range(h)]
    for y in range(h):
        for x in range(w):
            if x < t or x >= w - t or y >= h - t:
                owner[y][x] = "the border wall"

    def claim(line, what: str, rect: tuple[int, int, int, int]) -> None:
        x0, y0, rw, rh = rect
        if rw <= 0 or rh <= 0 or x0 < 0 or y0 < 0 or x0 + rw > w or y0 + rh > h:
            error(line.number, line.rest_col, f"{what} {rect} is outside the {w}x{h} screen")
            return
        for y in range(y0, y0 + rh):
            for x in range(x0, x0 + rw):
                if owner[y][x] is not None:
                    error(
                        line.number,
                        line.rest_col,
                        f"{what} at ({x0},{y0}) overlaps {owner[y][x]} at pixel ({x},{y})",
                    )
                    return
        for y in range(y0, y0 + rh):
            for x in range(x0, x0 + rw):
                owner[y][x] = f"{what} of line {line.number}"

    for line, rect in lists["wall"]:
        claim(line, "wall", rect)
    for line, brick in lists["brick"]:
        claim(line, "brick", (brick.x, brick.y, brick.w, brick.h))
    claim(singles["paddle"][0], "paddle", scene.paddle)
    px, py, pw, ph = scene.paddle
    for line, ball in lists["ball"]:
        if not (0 <= ball.x < w and 0 <= ball.y < h):
            error(line.number, line.rest_col, f"ball ({ball.x},{ball.y}) is outside the screen")
            continue
        occupant = owner[ball.y][ball.x]
        in_paddle = px <= ball.x < px + pw and py <= ball.y < py + ph
        if occupant is not None and not in_paddle:
            error(line.number, line.rest_col, f"ball ({ball.x},{ball.y}) is inside {occupant}")
        if (ball.dx, ball.dy) not in C.VELOCITY_INDEX.get(scene.radius, {}):
            error(
                line.number,
                line.rest_col,
                f"ball velocity ({ball.dx},{ball.dy}) is not a speed-{scene.radius} velocity",
            )


def load_scene(path: str | Path) -> Scene:
    path = Path(path)
    return parse_scene(path.read_text(encoding="utf-8"), str(path))


# ------------------------------------------------------------------------ engine <-> scene
def scene_from_engine(
    engine: BreakoutEngine,
    variant: str | None = None,
    seen: list[bool] | None = None,
    comment: str = "",
) -> Scene:
    """The engine's current state as a scene (``seen``: per ball, whether its motion is known)."""
    table = C.VELOCITIES[engine.radius]
    seen = seen if seen is not None else [True] * len(engine.balls)
    return Scene(
        width=engine.width,
        height=engine.height,
        wall_thickness=engine.rules.wall_thickness,
        paddle=(engine.paddle_x, engine.paddle_y, engine.paddle_w, engine.paddle_h),
        radius=engine.radius,
        lives=engine.lives,
        variant=variant,
        bricks_destroyed=engine.brick_hit_counter,
        accelerator_triggers=engine.accelerator_triggers,
        speedups=tuple(n for n, left in engine.speedup_events if left > 0),
        balls=tuple(
            SceneBall(b.x, b.y, *table[b.vidx], s) for b, s in zip(engine.balls, seen, strict=True)
        ),
        bricks=tuple(engine.live_bricks()),
        walls=tuple((r.x, r.y, r.w, r.h) for r in engine.misc),
        target=(*engine.target_pos, *engine.rules.target_block) if engine.target_pos else None,
        comment=comment,
    )


def apply_scene(engine: BreakoutEngine, scene: Scene) -> None:
    """Set a cleared engine to ``scene``; its geometry must match the engine's."""
    mine = (
        engine.width,
        engine.height,
        engine.rules.wall_thickness,
        engine.paddle_w,
        engine.paddle_h,
    )
    theirs = (scene.width, scene.height, scene.wall_thickness, *scene.paddle[2:])
    if mine != theirs:
        from schemalang.errors import InputError

        raise InputError(
            "scene geometry (screen, walls, paddle size) "
            f"{theirs} does not match this environment's {mine}"
        )
    engine.set_border_walls()
    for x, y, w, h in scene.walls:
        engine.add_wall(Rect(x, y, w, h), MISC_WALL)
    for brick in scene.bricks:
        engine.add_brick(brick)
    if scene.target:
        engine.target_pos = scene.target[:2]
    engine.radius = scene.radius
    engine.balls = [
        Ball(b.x, b.y, C.VELOCITY_INDEX[scene.radius][(b.dx, b.dy)]) for b in scene.balls
    ]
    engine.set_paddle(*scene.paddle[:2])
    engine.lives = scene.lives
    engine.brick_hit_counter = scene.bricks_destroyed
    engine.accelerator_triggers = scene.accelerator_triggers
    engine.speedup_events = [
        [n, 1 if n in scene.speedups else 0]
        for n in sorted({*engine.rules.speedup_at_bricks, *scene.speedups})
    ]
