"""Registered ids ``SchemaBreakout/<Name>-v0``, their short CLI names and episode limits."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym

from schemalang.errors import UsageError


@dataclass(frozen=True)
class Variant:
    short: str
    env_id: str
    entry_point: str
    max_episode_steps: int


_ROOT = "schemalang.envs.variants"
VARIANTS = (
    Variant("standard", "SchemaBreakout/Standard-v0", f"{_ROOT}.standard:StandardBreakout", 2500),
    Variant("mini", "SchemaBreakout/Mini-v0", f"{_ROOT}.standard:MiniBreakout", 2500),
    Variant(
        "offset-paddle",
        "SchemaBreakout/OffsetPaddle-v0",
        f"{_ROOT}.offset_paddle:OffsetPaddleBreakout",
        2500,
    ),
    Variant(
        "middle-wall",
        "SchemaBreakout/MiddleWall-v0",
        f"{_ROOT}.middle_wall:MiddleWallBreakout",
        2500,
    ),
    Variant(
        "random-target",
        "SchemaBreakout/RandomTarget-v0",
        f"{_ROOT}.random_target:RandomTargetBreakout",
        2500,
    ),
    Variant("juggling", "SchemaBreakout/Juggling-v0", f"{_ROOT}.juggling:JugglingBreakout", 2500),
    Variant(
        "random-negative",
        "SchemaBreakout/RandomNegative-v0",
        f"{_ROOT}.negative_bricks:RandomNegativeBreakout",
        2500,
    ),
    Variant(
        "half-negative",
        "SchemaBreakout/HalfNegative-v0",
        f"{_ROOT}.negative_bricks:HalfNegativeBreakout",
        1000,
    ),
)
BY_SHORT = {v.short: v for v in VARIANTS}
BY_ID = {v.env_id: v for v in VARIANTS}


def register_all() -> None:
    for variant in VARIANTS:
        if variant.env_id not in gym.registry:
            gym.register(
                id=variant.env_id,
                entry_point=variant.entry_point,
                max_episode_steps=variant.max_episode_steps,
            )


def resolve(name: str) -> Variant:
    """Accept a short name (``mini``) or a registered id (``SchemaBreakout/Mini-v0``)."""
    variant = BY_SHORT.get(name) or BY_ID.get(name)
    if variant is None:
        choices = ", ".join(BY_SHORT)
        raise UsageError(f"unknown environment {name!r} (choose from: {choices})")
    return variant


def make(name: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` by short name or id, with the registered episode limit."""
    return gym.make(resolve(name).env_id, **kwargs)
