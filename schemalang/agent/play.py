"""Playing episodes with the planning agent (no learning): scores, speed, optional frames."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from schemalang.agent.agent import AIM, DECISION_BUDGET, VANISHING, PlanningAgent
from schemalang.envs import make, resolve
from schemalang.envs.engine import BreakoutEngine
from schemalang.network import Network


@dataclass
class Episode:
    seed: int
    score: float
    frames: int
    bricks_left: int
    decisions: int
    plan_time: float
    wall_time: float

    @property
    def frames_per_second(self) -> float:
        return self.frames / self.wall_time if self.wall_time else float("inf")

    def as_dict(self) -> dict:
        return {**self.__dict__, "frames_per_second": self.frames_per_second}


def play_episode(
    network: Network,
    env_name: str,
    seed: int,
    *,
    max_frames: int | None = None,
    deterministic: bool = False,
    horizon: int = 50,
    solver: str = "g4",
    decision_budget: float | None = DECISION_BUDGET,
    wall_clock: bool = False,
    aim: int = AIM,
    vanishing: tuple[str, ...] = VANISHING,
    on_frame: Callable[[np.ndarray], None] | None = None,
    watch: Callable[[BreakoutEngine, float], None] | None = None,
    on_act: Callable[[np.ndarray, int], None] | None = None,
    agent_class: type[PlanningAgent] = PlanningAgent,
) -> Episode:
    """One episode of ``env_name`` played by a fresh agent; ``on_frame`` sees every RGB frame,
    ``watch`` the engine (recording its events) and the reward, after the reset and after
    every step, ``on_act`` each entity state the agent acted on and the action it chose.
    ``agent_class`` is the agent's class (a subclass that records more, for a benchmark)."""
    variant = resolve(env_name)
    limit = max_frames if max_frames is not None else variant.max_episode_steps
    env = make(variant.short, entities=True, deterministic=deterministic, max_episode_steps=limit)
    agent = agent_class(
        network,
        horizon=horizon,
        solver=solver,
        decision_budget=decision_budget,
        wall_clock=wall_clock,
        seed=seed,
        aim=aim,
        vanishing=vanishing,
    )
    start = time.perf_counter()
    observation, info = env.reset(seed=seed)
    if on_frame:
        on_frame(observation)
    if watch:
        env.unwrapped.engine.record_events = True
        watch(env.unwrapped.engine, 0.0)
    score, frames, done = 0.0, 0, False
    while not done:
        action = agent.act(info["entities"])
        if on_act:
            on_act(info["entities"], action)
        observation, reward, terminated, truncated, info = env.step(action)
        if on_frame:
            on_frame(observation)
        if watch:
            watch(env.unwrapped.engine, float(reward))
        score += reward
        frames += 1
        done = terminated or truncated
    engine = env.unwrapped.engine
    env.close()
    return Episode(
        seed=seed,
        score=score,
        frames=frames,
        bricks_left=engine.n_bricks,
        decisions=agent.stats.decisions,
        plan_time=agent.stats.plan_time,
        wall_time=time.perf_counter() - start,
    )
