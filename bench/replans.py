"""Why the agent decides when it does, and what its aims find.

    python bench/replans.py --model MODEL.schema [--variant random-target] [--seed 1000]
                            [--episodes 3] [--max-frames F]

Per episode (the games of `schemalang play` with the same seed and options): the decisions; the
departures (the observed state is not the imagined one), kept or replanned, split by whether
only how cells look departed (the colours and ``empty``: a model that leaves a red pixel behind
a moving paddle departs every frame of a move) or an object did; and the aims (decisions with
no reward within the horizon): how many hit a brick, how many only keep the ball in play (a
plan held to its last step, so a departure replans it), how many give nothing (not worth
aiming, or nothing found); and the ball's bounces off the paddle, and how many of them were
followed by the next with no brick hit between (a ball sent up for nothing).
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
from schemalang.envs import constants as C

from schemalang.agent.agent import PlanningAgent
from schemalang.agent.play import play_episode
from schemalang.cli.common import load_network

APPEARANCE = frozenset(("empty", *C.PALETTE))


def watched_agent(tally: Counter) -> type[PlanningAgent]:
    """A :class:`PlanningAgent` that counts its departures and aims into ``tally``."""

    class WatchedAgent(PlanningAgent):
        def _plan_still_holds(self, state: np.ndarray) -> bool:
            departed = bool(self._plan) and not self._imagined.matches(self._imagined_at, state)
            if departed:
                differs = (self._imagined[self._imagined_at] != state).any(axis=(1, 2))
                looks = np.array([a in APPEARANCE for a in self.network.attributes])
                kind = "appearance only" if not differs[~looks].any() else "an object"
            held = super()._plan_still_holds(state)
            if departed:
                tally[f"departures in {kind}, {'kept' if held else 'replanned'}"] += 1
            return held

        def aim_plan(self, state: np.ndarray, plan: list[int]) -> list[int] | None:
            aimed = super().aim_plan(state, plan)
            if aimed is None:
                tally["aims giving nothing"] += 1
            else:
                _, rewards = self._imagine(state, aimed)
                hits = rewards[len(aimed) - 1][self.positive].any()
                tally["aims hitting a brick" if hits else "aims keeping the ball"] += 1
            return aimed

    return WatchedAgent


class BounceWatcher:
    """Counts the paddle's bounces, and those after which the ball came back with no hit."""

    def __init__(self, tally: Counter):
        self.tally = tally
        self._since_bounce: bool | None = None  # a hit since the last bounce (None: no bounce)

    def __call__(self, engine, reward: float) -> None:
        for event in engine.report.events:
            if event[1] == "brick_hit" and self._since_bounce is not None:
                self._since_bounce = True
            elif event[1] == "paddle":
                self.tally["paddle bounces"] += 1
                if self._since_bounce is False:
                    self.tally["bounces with no hit before the next"] += 1
                self._since_bounce = False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--variant", default="random-target")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--max-frames", type=int, default=None)
    parser.add_argument("--horizon", type=int, default=40)
    args = parser.parse_args()
    network = load_network(args.model, args.variant)
    total: Counter = Counter()
    for seed in range(args.seed, args.seed + args.episodes):
        tally: Counter = Counter()
        episode = play_episode(
            network,
            args.variant,
            seed,
            max_frames=args.max_frames,
            horizon=args.horizon,
            agent_class=watched_agent(tally),
            watch=BounceWatcher(tally),
        )
        tally["decisions"] = episode.decisions
        counts = ", ".join(f"{key} {n}" for key, n in sorted(tally.items()))
        print(f"seed {seed}: score {episode.score:+g} in {episode.frames} frames; {counts}")
        total.update(tally)
    print(f"{args.variant}, all: " + ", ".join(f"{k} {n}" for k, n in sorted(total.items())))


if __name__ == "__main__":
    main()
