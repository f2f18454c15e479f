"""Why the agent loses balls: per lost ball, whether a paddle moved onto it let it through.

    python bench/losses.py --model MODEL.schema [--variant offset-paddle] [--seed 100]
                           [--episodes 4] [--max-frames F] [--horizon 40]

The engine lets a ball that is inside the paddle fly on (the paddle moved onto it from the
side); a model that has rarely seen this believes such a catch bounces. A lost ball counts as
"through the paddle" when it was inside the paddle after its last bounce off it, else "missed".
The episodes are those of `schemalang play` with the same seed and options.
"""

from __future__ import annotations

import argparse

from schemalang.envs.engine import BreakoutEngine

from schemalang.agent.play import play_episode
from schemalang.cli.common import load_network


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--variant", default="offset-paddle")
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--max-frames", type=int, default=None)
    parser.add_argument("--horizon", type=int, default=40)
    args = parser.parse_args()
    network = load_network(args.model, args.variant)
    total = LossWatcher()
    for seed in range(args.seed, args.seed + args.episodes):
        watcher = LossWatcher()
        episode = play_episode(
            network,
            args.variant,
            seed,
            max_frames=args.max_frames,
            horizon=args.horizon,
            watch=watcher,
        )
        print(
            f"seed {seed}: score {episode.score:+g} in {episode.frames} frames; balls lost "
            f"through the paddle {watcher.through}, missed {watcher.missed}",
            flush=True,
        )
        total.through += watcher.through
        total.missed += watcher.missed
    lost = total.through + total.missed
    print(f"{args.variant}: {total.through} of {lost} lost balls went through the paddle")


if __name__ == "__main__":
    main()
