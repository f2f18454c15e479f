"""What no policy can do: bounds computed exactly on the true engine, over every action and
every random draw it makes, each draw with its own probability.

A game's score has a ceiling that no agent, however good, can pass: on Juggling the three
balls are launched at random (as in the original engine), and often two of them reach the
floor too far apart, too soon, for one paddle to catch both. :func:`keep_every_ball` gives the
best chance any policy has of keeping them all for a number of steps: the search steps every
game by every way its bounces may be resampled, moves the paddle by every action, slipping
or not, merges equal games, and then takes, step by step from the last, the best action's
chance in each game (a finite-horizon MDP solved by backward induction).
"""

from __future__ import annotations

from dataclasses import replace

from schemalang.envs import constants as C
from schemalang.envs.engine import BreakoutEngine


class _ChosenDraws:
    """Stands in for the engine's rng and answers its draws from a script: draw ``i`` takes
    option ``script[i]`` (0 past the script's end); every draw made is recorded with its
    number of options and the option's probability, so that a search can go through all the
    ways one step can go and weigh each."""

    def __init__(self, script: tuple[int, ...], resample: float):
        self.script = script
        self.resample = resample  # the probability that random() is below the threshold
        self.made: list[tuple[int, int]] = []  # (option taken, options there were)
        self.probability = 1.0

    def _draw(self, options: int) -> int:
        i = len(self.made)
        option = self.script[i] if i < len(self.script) else 0
        self.made.append((option, options))
        return option

    def random(self) -> float:
        # asked only as "resample this bounce?" (random() < the stochasticity): option 0
        # keeps the bounce, option 1 resamples it
        if self._draw(2) == 0:
            self.probability *= 1.0 - self.resample
            return 1.0
        self.probability *= self.resample
        return 0.0

    def integers(self, low: int, high: int | None = None) -> int:
        low, high = (0, low) if high is None else (low, high)
        self.probability /= high - low
        return low + self._draw(high - low)


def _ball_outcomes(game: BreakoutEngine, paddle_x: int):
    """Each way the balls of ``game`` can move in one step with the paddle at ``paddle_x``
    (the paddle's own move comes after theirs): (its probability, the stepped copy, reward)."""
    scripts: list[tuple[int, ...]] = [()]
    while scripts:
        script = scripts.pop()
        stepped = game.clone()
        stepped.paddle_x = paddle_x
        stepped.rng = draws = _ChosenDraws(script, game.rules.bounce_stochasticity)
        reward, _ = stepped.step(C.NOOP)
        taken = [option for option, _ in draws.made]
        for i in range(len(script), len(draws.made)):
            scripts.extend((*taken[:i], other) for other in range(1, draws.made[i][1]))
        yield draws.probability, stepped, reward


def keep_every_ball(engine: BreakoutEngine, steps: int) -> float:
    """The highest probability with which any policy keeps every ball of ``engine``'s game
    for ``steps`` steps (0.0: a ball is lost whatever is done), under the engine's own
    probabilities of slipping and of resampling bounces. ``engine`` is not modified."""
    start = engine.clone()
    slip = engine.rules.paddle_slip_probability
    start.rules = replace(engine.rules, paddle_slip_probability=0.0)  # slips: weighed below
    low, high = start.paddle_x_range()

    def landing(x: int, action: int) -> list[tuple[int, float]]:
        """Where ``action`` takes a paddle at ``x``, and how likely each place is."""
        if action == C.NOOP:
            return [(x, 1.0)]
        sign = -1 if action == C.LEFT else 1
        full, slipped = (min(max(x + sign * d, low), high) for d in (C.PADDLE_SPEED, 1))
        return [(full, 1.0 - slip), (slipped, slip)] if slip else [(full, 1.0)]

    # Forward: the games of every step, merged by key; for each, how its balls may move
    # (probability, the key without the paddle's x; None where a ball is lost).
    layers: list[list[tuple[tuple, int, list[tuple[float, tuple | None]]]]] = []
    frontier = {start.key(): (start, start.paddle_x)}
    for _ in range(steps):
        layer, following = [], {}
        for key, (game, paddle_x) in frontier.items():
            moves = []
            for probability, stepped, reward in _ball_outcomes(game, paddle_x):
                if reward < 0 or stepped.done:
                    moves.append((probability, None))
                    continue
                _, *rest = stepped.key()  # the paddle's x first, as the oracle's search has it
                moves.append((probability, tuple(rest)))
                for move in (-C.PADDLE_SPEED, -1, 0, 1, C.PADDLE_SPEED):
                    x = min(max(paddle_x + move, low), high)
                    following.setdefault((x, *rest), (stepped, x))
            layer.append((key, paddle_x, moves))
        layers.append(layer)
        frontier = following

    # Backward: each game's chance under the best action, from the last step to the first.
    chance = dict.fromkeys(frontier, 1.0)
    for layer in reversed(layers):
        earlier = {}
        for key, paddle_x, moves in layer:
            earlier[key] = max(
                sum(
                    p * q * chance[(x, *rest)]
                    for p, rest in moves
                    if rest is not None
                    for x, q in landing(paddle_x, action)
                )
                for action in (C.NOOP, C.LEFT, C.RIGHT)
            )
        chance = earlier
    return chance[start.key()]
