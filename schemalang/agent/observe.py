"""Observed states for planning: from a scene file or from a few steps of a variation, and a
text picture of an entity state (what the planner imagines)."""

from __future__ import annotations

import numpy as np

from schemalang.envs import make, resolve
from schemalang.envs.policies import get_policy
from schemalang.envs.scene import Scene

# drawing order: a later family overwrites an earlier one in the same cell
_GLYPHS = (("empty", "."), ("floor", "_"), ("wall", "#"), ("brick", "+"), ("paddle", "="))
_GLYPHS += (("ball", "o"),)


def observe_scene(scene: Scene, deterministic: bool = True):
    """(env, entity state) of ``scene``; its variant (default standard) gives the layout rules."""
    env = make(scene.variant or "standard", entities=True, deterministic=deterministic)
    _, info = env.reset(seed=0, options={"scene": scene})
    return env, info["entities"]


def observe_env(
    name: str, seed: int, steps: int, policy: str = "track", deterministic: bool = True
):
    """(env, entity state) after ``steps`` frames of ``policy`` from a seeded reset."""
    variant = resolve(name)
    env = make(variant.short, entities=True, deterministic=deterministic)
    _, info = env.reset(seed=seed)
    act = get_policy(policy)
    rng = np.random.default_rng(seed + 1_000_003)
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(act(env.unwrapped.engine, rng))
        if terminated or truncated:
            _, info = env.reset(seed=seed + 1)
    return env, info["entities"]


def render_state(state: np.ndarray, attributes: tuple[str, ...] | list[str]) -> str:
    """One character per cell, top row first: ``o`` ball, ``=`` paddle, ``+`` brick, ``#`` wall,
    ``_`` floor, ``.`` empty, space for a cell with none of these."""
    _, height, width = state.shape
    picture = np.full((height, width), " ", dtype="<U1")
    for family, glyph in _GLYPHS:
        rows = [i for i, a in enumerate(attributes) if a == family or a.startswith(family + "[")]
        if rows:
            picture[state[rows].any(axis=0)] = glyph
    return "\n".join("".join(row) for row in picture) + "\n"
