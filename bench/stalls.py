"""Games that stop scoring: per episode, the frame of the last reward and whether the ball ended
in an orbit that nothing the agent does can change.

    python bench/stalls.py --model MODEL.schema [--variant middle-wall] [--seed 100]
                           [--episodes 4] [--max-frames F] [--horizon 40] [--workers 1]

The engine reverses a ball exactly, with no random draw, at a pure corner and at a higher-order
collision (the landing pixel of a bounce occupied: the ball goes back the way it came, whatever
the draw); only the other side and vertical bounces may resample the velocity (the original
engine's rules, in the research notes on it). A ball between two such reversals, away from the
paddle, flies the same loop for ever: on MiddleWall, in the pocket between the grey wall and the
bricks. From the episode's last engine state, idling, the script looks for a ball state that
comes back with nothing in between but exact reversals and free flight — no paddle, no bounce
a draw could change, no reward — and reports its period. The episodes are those of
`schemalang play` with the same seed and options.
"""

from __future__ import annotations

import argparse
import copy
from concurrent.futures import ProcessPoolExecutor

from schemalang.envs.engine import BreakoutEngine

from schemalang.agent.play import play_episode
from schemalang.cli.common import load_network

RANDOM = {"bounce_x", "bounce_y"}  # may resample the velocity


def orbit_period(engine: BreakoutEngine, limit: int = 3000) -> int | None:
    """The period of the loop the balls of ``engine`` fly when idling, if it is one that only
    exact reversals close (None: none within ``limit`` frames)."""
    engine = copy.deepcopy(engine)
    engine.record_events = True
    seen: dict[tuple, int] = {}
    inexact_at = -1  # the last frame with a random bounce, a paddle bounce or a reward
    for frame in range(limit):
        key = (tuple((b.x, b.y, b.vidx) for b in engine.balls), engine.n_bricks)
        if key in seen and seen[key] > inexact_at:
            return frame - seen[key]
        seen[key] = frame
        reward, done = engine.step(0)
        if reward or done or not engine.balls or not all(map(_exact, _per_ball(engine))):
            inexact_at = frame
    return None


def _per_ball(engine: BreakoutEngine) -> list[set[str]]:
    """The kinds of the last step's events, per ball."""
    kinds: list[set[str]] = [set() for _ in engine.balls]
    for event in engine.report.events:
        if 0 <= event[0] < len(kinds):
            kinds[event[0]].add(event[1])
    return kinds


def _exact(kinds: set[str]) -> bool:
    """Whether a ball's step left no room for chance or the agent: free flight, or a bounce
    whose landing pixel was occupied, which reverses the ball whatever the draw."""
    if "paddle" in kinds or "inside_paddle" in kinds:
        return False
    return not kinds & RANDOM or "higher_order" in kinds


def one_episode(model: str, variant: str, seed: int, max_frames: int | None, horizon: int):
    last_reward = frame = 0
    final: list[BreakoutEngine] = []

    def watch(engine: BreakoutEngine, reward: float) -> None:
        nonlocal last_reward, frame
        if reward:
            last_reward = frame
        frame += 1
        final[:] = [engine]

    episode = play_episode(
        load_network(model, variant),
        variant,
        seed,
        max_frames=max_frames,
        horizon=horizon,
        watch=watch,
    )
    period = orbit_period(final[0]) if final and final[0].balls else None
    return seed, episode.score, episode.frames, last_reward, period


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--variant", default="middle-wall")
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--max-frames", type=int, default=None)
    parser.add_argument("--horizon", type=int, default=40)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    seeds = range(args.seed, args.seed + args.episodes)
    stalled = 0
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        jobs = [
            pool.submit(one_episode, args.model, args.variant, s, args.max_frames, args.horizon)
            for s in seeds
        ]
        for job in jobs:
            seed, score, frames, last, period = job.result()
            ending = (
                f"the ball ends in an exact loop of {period} frames (nothing the agent does "
                f"changes it)"
                if period
                else "no exact loop at the end"
            )
            print(f"seed {seed}: score {score:+g} in {frames} frames; last reward at frame "
                  f"{last}; {ending}", flush=True)  # fmt: skip
            stalled += period is not None
    print(f"{args.variant}: {stalled} of {len(seeds)} games end in a loop no action can change")


if __name__ == "__main__":
    main()
