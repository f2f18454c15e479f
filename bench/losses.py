"""Why the agent loses balls: per lost ball, whether a paddle moved onto it let it through,
and how far ahead the network saw the penalty coming.

    python bench/losses.py --model MODEL.schema [--variant offset-paddle] [--seed 100]
                           [--episodes 4] [--max-frames F] [--horizon 40] [--foresight 20]

The engine lets a ball that is inside the paddle fly on (the paddle moved onto it from the
side); a model that has rarely seen this believes such a catch bounces. A lost ball counts as
"through the paddle" when it was inside the paddle after its last bounce off it, else "missed".
*Foresight*: the most steps k (up to ``--foresight``) such that the network, rolling the actions
the agent went on to play forward from each of the last k real states, predicts the penalty at
its step. A ball lost with a foresight of a step or two is one the network did not see coming (a
velocity it has no schema for near the floor, a bounce the stochastic engine resampled), not one
the planner chose to lose. The episodes are those of `schemalang play` with the same seed and
options.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np
from schemalang.envs.engine import BreakoutEngine
from schemalang.solver.rollout import rollout
from schemalang.solver.unroll import Firings

from schemalang.agent.play import play_episode
from schemalang.cli.common import load_network
from schemalang.network import Network


class LossWatcher:
    """Follows each ball by identity through the engine's events."""

    def __init__(self) -> None:
        self.through = self.missed = 0
        self._serials: list[int] = []
        self._inside: set[int] = set()  # balls inside the paddle since their last bounce off it

    def __call__(self, engine: BreakoutEngine, reward: float) -> None:
        for event in engine.report.events if self._serials else []:
            ball, kind = event[0], event[1]
            if ball < 0 or ball >= len(self._serials):
                continue
            if kind == "inside_paddle":
                self._inside.add(self._serials[ball])
            elif kind == "paddle":
                self._inside.discard(self._serials[ball])
        alive = {b.serial for b in engine.balls}
        for serial in self._serials:
            if serial not in alive:
                if serial in self._inside:
                    self.through += 1
                else:
                    self.missed += 1
        self._inside &= alive
        self._serials = [b.serial for b in engine.balls]


class Foresight:
    """Per penalty taken, how many steps ahead the network foresaw it (see the module's doc)."""

    def __init__(self, network: Network, limit: int):
        self.network = network
        self.limit = limit
        self.negative = network.reward_values < 0
        self.states: list[np.ndarray] = []
        self.actions: list[int] = []
        self.steps: list[int] = []  # per penalty taken

    def on_act(self, state: np.ndarray, action: int) -> None:
        self.states.append(state.copy())
        self.actions.append(action)

    def __call__(self, engine: BreakoutEngine, reward: float) -> None:
        if reward < 0:
            self.steps.append(self._foresight())

    def _foresight(self) -> int:
        n = len(self.actions)
        for k in range(1, min(self.limit, n) + 1):
            start = self.states[n - k]
            _, rewards = rollout(
                self.network, start, self.actions[n - k :], Firings(self.network, start)
            )
            if not rewards[k - 1][self.negative].any():
                return k - 1
        return min(self.limit, n)


def watching(*watchers: Callable[[BreakoutEngine, float], None]):
    """One ``watch`` callback for :func:`play_episode` that calls each of ``watchers``."""

    def watch(engine: BreakoutEngine, reward: float) -> None:
        for watcher in watchers:
            watcher(engine, reward)

    return watch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--variant", default="offset-paddle")
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--max-frames", type=int, default=None)
    parser.add_argument("--horizon", type=int, default=40)
    parser.add_argument("--foresight", type=int, default=20, help="steps looked back at most")
    args = parser.parse_args()
    if args.foresight < 1:
        parser.error("--foresight must be at least 1")
    network = load_network(args.model, args.variant)
    total = LossWatcher()
    foreseen: list[int] = []
    for seed in range(args.seed, args.seed + args.episodes):
        watcher = LossWatcher()
        foresight = Foresight(network, args.foresight)
        episode = play_episode(
            network,
            args.variant,
            seed,
            max_frames=args.max_frames,
            horizon=args.horizon,
            watch=watching(watcher, foresight),
            on_act=foresight.on_act,
        )
        print(
            f"seed {seed}: score {episode.score:+g} in {episode.frames} frames; balls lost "
            f"through the paddle {watcher.through}, missed {watcher.missed}; foresight of "
            f"each penalty {foresight.steps} steps",
            flush=True,
        )
        total.through += watcher.through
        total.missed += watcher.missed
        foreseen += foresight.steps
    lost = total.through + total.missed
    blind = sum(k <= 2 for k in foreseen)
    print(
        f"{args.variant}: {total.through} of {lost} lost balls went through the paddle; "
        f"{blind} of {len(foreseen)} penalties were foreseen 2 steps ahead or less, "
        f"{sum(k >= args.foresight for k in foreseen)} {args.foresight} or more"
    )


if __name__ == "__main__":
    main()
