"""The gymnasium environment shared by every variation: observation, rendering, scenes, entities."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from schemalang.envs.engine import BreakoutEngine, EngineRules
from schemalang.envs.entities import EntityTracker, Vocabulary, default_vocabulary
from schemalang.envs.render import render_ansi, render_rgb


class BreakoutEnv(gym.Env):
    """Base class of the Breakout variations; a subclass sets ``rules`` and draws ``layout``.

    Actions: 0 NOOP, 1 LEFT, 2 RIGHT. Observation: the RGB frame (H x W x 3, top row first).
    ``deterministic=True`` turns off the paddle slip and the bounce resampling; starts stay random.
    ``info["entities"]`` holds the vision system's entity state when ``entities=True``.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array", "ansi"], "render_fps": 30}
    name: ClassVar[str] = "standard"

    def __init__(
        self,
        render_mode: str | None = None,
        deterministic: bool = False,
        entities: bool = False,
        vocabulary: Vocabulary | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.render_mode = render_mode
        self.deterministic = deterministic
        self.entities = entities
        self.rules = self.make_rules()
        if deterministic:
            self.rules.bounce_stochasticity = 0.0
            self.rules.paddle_slip_probability = 0.0
        self.vocabulary = vocabulary or default_vocabulary()
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Box(
            0, 255, (self.rules.height, self.rules.width, 3), np.uint8
        )
        self.engine = BreakoutEngine(self.rules, np.random.default_rng())
        self.tracker = EntityTracker(self.vocabulary)
        self.score = 0

    # ---------------------------------------------------------------- variant hooks
    def make_rules(self) -> EngineRules:
        """Constants of this variation (called once, in ``__init__``)."""
        return EngineRules()

    def layout(self, rng: np.random.Generator) -> None:
        """Draw this episode's layout into ``self.engine`` (called at every reset)."""
        raise NotImplementedError

    # ------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        engine = self.engine
        engine.rng = self.np_random
        engine.clear()
        scene = (options or {}).get("scene")
        self.tracker.reset()
        if scene is not None:
            from schemalang.envs.scene import apply_scene

            apply_scene(engine, scene)
            self.tracker.start(engine, [(b.dx, b.dy) if b.seen else None for b in scene.balls])
        else:
            engine.set_border_walls()
            self.layout(self.np_random)
            engine.respawn_balls()
            self.tracker.start(engine)
        engine.report = type(engine.report)()
        self.score = 0
        return self._observation(), self._info(tracked=True)

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r}; expected 0, 1 or 2")
        reward, done = self.engine.step(int(action))
        self.score += reward
        return self._observation(), float(reward), bool(done), False, self._info(tracked=False)

    def render(self):
        if self.render_mode == "rgb_array":
            return render_rgb(self.engine)
        if self.render_mode == "ansi":
            return render_ansi(self.engine, self.score)
        return None

    # ------------------------------------------------------------------- helpers
    def entity_state(self) -> np.ndarray:
        """The vision system's entity state of the current frame (attributes x H x W, bool)."""
        return self.tracker.current(self.engine)

    def _observation(self) -> np.ndarray:
        return render_rgb(self.engine)

    def scene(self, comment: str = ""):
        """The current state as a :class:`~schemalang.envs.scene.Scene`."""
        from schemalang.envs.scene import scene_from_engine

        seen = [m is not None for m in self.tracker.motions]
        return scene_from_engine(self.engine, self.name, seen, comment)

    def _info(self, tracked: bool) -> dict:
        engine = self.engine
        if not tracked:
            self.tracker.note_balls(engine)
        info = {
            "lives": engine.lives,
            "bricks": engine.n_bricks,
            "radius": engine.radius,
            "respawned": engine.report.rng,
        }
        if self.entities:
            info["entities"] = self.tracker.current(engine)
        return info
