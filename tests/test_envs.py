import warnings

import gymnasium as gym
import numpy as np
import pytest
import schemalang.envs  # noqa: F401  (registers the ids)
from gymnasium.utils.env_checker import check_env
from schemalang.envs import VARIANTS, make
from schemalang.envs import constants as C
from schemalang.envs.entities import entity_state_from_scratch
from schemalang.envs.policies import get_policy, track_policy

IDS = [v.env_id for v in VARIANTS]


def test_every_variant_is_registered_with_its_limit():
    limits = {v.env_id: gym.spec(v.env_id).max_episode_steps for v in VARIANTS}
    assert limits["SchemaBreakout/HalfNegative-v0"] == 1000
    assert all(limit == 2500 for i, limit in limits.items() if "HalfNegative" not in i)
    assert {v.short for v in VARIANTS} == {
        "standard",
        "mini",
        "offset-paddle",
        "middle-wall",
        "random-target",
        "juggling",
        "random-negative",
        "half-negative",
    }


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory(env_id):
    def rollout(seed):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=seed)
        frames, rewards = [obs], []
        actions = np.random.default_rng(7).integers(3, size=300)
        for a in actions:
            obs, r, term, trunc, _ = env.step(int(a))
            frames.append(obs)
            rewards.append(r)
            if term or trunc:
                break
        return np.stack(frames), rewards

    a, ra = rollout(3)
    b, rb = rollout(3)
    c, _ = rollout(4)
    assert np.array_equal(a, b) and ra == rb
    assert not (a.shape == c.shape and np.array_equal(a, c))


@pytest.mark.parametrize("env_id", IDS)
def test_render_modes(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == obs.shape
    assert np.array_equal(frame, obs)
    text_env = gym.make(env_id, render_mode="ansi")
    text_env.reset(seed=0)
    text = text_env.render()
    assert "o" in text and "=" in text and "#" in text


def test_standard_geometry_matches_the_original():
    env = make("standard")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    bricks = engine.live_bricks()
    assert (engine.width, engine.height) == (94, 117)
    assert len(bricks) == 66
    assert {b.x for b in bricks} == set(range(3, 84, 8))
    assert {b.y for b in bricks} == set(range(88, 109, 4))
    assert {b.kind for b in bricks if b.y == 96} == {"AcceleratorBrick"}
    assert (engine.paddle_w, engine.paddle_h, engine.paddle_y) == (23, 4, 3)
    assert 3 <= engine.paddle_x <= 68
    (ball,) = engine.balls
    assert ball.y in (43, 44) and 45 <= ball.x <= 49


def test_mini_uses_the_standard_paddle():
    env = make("mini")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    assert (engine.width, engine.height) == (54, 67)
    assert len(engine.live_bricks()) == 36
    assert (engine.paddle_w, engine.paddle_h) == (23, 4)


def test_middle_wall_and_offset_paddle_layouts():
    env = make("middle-wall")
    env.reset(seed=0)
    misc = env.unwrapped.engine.misc
    assert [(r.x, r.y, r.w, r.h) for r in misc] == [(x, 85, 8, 3) for x in range(23, 64, 8)]
    ys = set()
    env = make("offset-paddle")
    for seed in range(60):
        env.reset(seed=seed)
        ys.add(env.unwrapped.engine.paddle_y)
    assert min(ys) >= 3 and max(ys) <= 28 and len(ys) > 10


def test_negative_brick_variants_share_one_colour_to_sign_mapping():
    signs: dict = {}
    env = make("random-negative")
    negatives = 0
    total = 0
    for seed in range(30):
        env.reset(seed=seed)
        for b in env.unwrapped.engine.live_bricks():
            signs.setdefault(b.color, set()).add(b.reward)
            negatives += b.reward < 0
            total += 1
    assert len(signs) == 8 and all(len(s) == 1 for s in signs.values())
    assert sum(1 for s in signs.values() if s == {-1}) == 2
    assert abs(negatives / total - 1 / 3) < 0.05
    env = make("half-negative")
    sides = set()
    for seed in range(20):
        env.reset(seed=seed)
        bricks = env.unwrapped.engine.live_bricks()
        for b in bricks:
            assert signs[b.color] == {b.reward}
        left = {b.reward for b in bricks if b.x < 47}
        right = {b.reward for b in bricks if b.x >= 47}
        assert len(left) == 1 and len(right) == 1 and left != right
        sides.add(left.pop())
    assert sides == {-1, 1}


def test_juggling_and_random_target_start_fast():
    env = make("juggling")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    assert len(engine.balls) == 3 and engine.radius == 2 and engine.n_bricks == 0
    env = make("random-target")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    assert engine.radius == 2 and engine.n_bricks == 8


def test_speedups_are_rearmed_every_episode():
    env = make("mini", deterministic=True)
    env.reset(seed=0)
    engine = env.unwrapped.engine
    engine.speedup_events = [[n, 0] for n, _ in engine.speedup_events]
    engine.accelerator_triggers = 0
    env.reset(seed=1)
    assert engine.accelerator_triggers == 1
    assert all(left == 1 for _, left in engine.speedup_events)
    assert engine.radius == 1


def _count_slips(seed: int, steps: int) -> tuple[int, int]:
    env = make("standard", max_episode_steps=None)
    env.reset(seed=seed)
    engine = env.unwrapped.engine
    slips = moves = 0
    for i in range(steps):
        engine.paddle_x = 40  # keep the paddle away from the walls
        action = C.LEFT if i % 2 else C.RIGHT
        env.step(action)
        moved = abs(engine.paddle_x - 40)
        moves += 1
        slips += moved == 1
        if engine.done:
            env.reset(seed=seed + i)
    return slips, moves


def test_paddle_slips_one_pixel_ten_percent_of_moves():
    slips, moves = _count_slips(0, 4000)
    p = slips / moves
    # 4000 Bernoulli(0.1) draws: std 0.0047; 5 sigma
    assert abs(p - 0.10) < 0.024


def test_deterministic_mode_never_slips_or_resamples():
    env = make("standard", deterministic=True)
    env.reset(seed=0)
    engine = env.unwrapped.engine
    for _ in range(200):
        engine.paddle_x = 40
        env.step(C.RIGHT)
        assert engine.paddle_x == 42


def test_bounce_resampling_rate_at_speed_two():
    """A speed-2 ball bouncing off a side wall keeps its velocity 1 - 0.25 * 2/3 of the time."""
    from schemalang.envs.engine import Ball

    env = make("standard")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    engine.radius = 2
    changed = total = 0
    for _ in range(3000):
        engine.balls = [Ball(4, 60, C.VELOCITY_INDEX[2][(-2, 2)])]
        engine.step(C.NOOP)
        (ball,) = engine.balls
        v = C.VELOCITIES[2][ball.vidx]
        assert v in ((2, 2), (1, 2), (2, 1))
        changed += v != (2, 2)
        total += 1
    expected = 0.25 * 2 / 3
    assert abs(changed / total - expected) < 5 * np.sqrt(expected * (1 - expected) / total)


@pytest.mark.parametrize("env_id", IDS)
def test_entity_state_invariants_and_incremental_equals_scratch(env_id):
    env = gym.make(env_id, entities=True, max_episode_steps=None)
    _, info = env.reset(seed=5)
    base = env.unwrapped
    voc = base.vocabulary
    rng = np.random.default_rng(0)
    parts = [i for n, i in voc.index.items() if n.startswith(("paddle[", "brick["))]
    for step in range(400):
        state = info["entities"]
        engine = base.engine
        expected = entity_state_from_scratch(engine, voc, base.tracker.motions)
        assert np.array_equal(state, expected), f"step {step}"
        empty = state[voc["empty"]]
        objects = state[[voc["wall"], voc["floor"], voc["ball"], *parts]].any(axis=0)
        assert np.array_equal(empty, ~objects)
        assert (state[parts].sum(axis=0) <= 2).all()  # a part label per object pixel (ball aside)
        brick_parts = [i for n, i in voc.index.items() if n.startswith("brick[")]
        assert np.array_equal(state[voc["brick_pixel"]], state[brick_parts].any(axis=0))
        on_screen = {(b.x, b.y) for b in engine.balls if 0 <= b.y < engine.height}
        assert state[voc["ball"]].sum() == len(on_screen)  # balls may share a pixel
        _, _, term, _, info = env.step(track_policy(engine, rng))
        if term:
            _, info = env.reset(seed=step)


def test_motion_attribute_is_the_ball_displacement():
    env = make("standard", entities=True, deterministic=True)
    _, info = env.reset(seed=0)
    voc = env.unwrapped.vocabulary
    motion_planes = [i for n, i in voc.index.items() if n.startswith("moving[")]
    assert not info["entities"][motion_planes].any()  # nothing seen on the first frame
    ball = env.unwrapped.engine.balls[0]
    before = (ball.x, ball.y)
    _, _, _, _, info = env.step(0)
    d = (ball.x - before[0], ball.y - before[1])
    row = env.unwrapped.engine.height - 1 - ball.y
    assert info["entities"][voc.motion(*d), row, ball.x]
    assert info["entities"][motion_planes].sum() == 1


def test_a_ball_that_leaves_the_screen_through_the_paddle_is_not_drawn():
    # the original moves a ball inside the paddle unchecked: at the paddle's end next to a side
    # wall it enters the wall and leaves the screen; rendering and entities must survive that
    env = make("mini", deterministic=True, entities=True, render_mode="ansi")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    engine.set_paddle(engine.width - engine.rules.wall_thickness - engine.paddle_w, 3)
    ball = engine.balls[0]
    ball.x, ball.y = engine.width - engine.rules.wall_thickness - 1, 6
    engine.radius = 2
    ball.vidx = C.VELOCITY_INDEX[2][(2, -2)]
    for _ in range(4):
        obs, _, terminated, _, info = env.step(0)
        assert obs.shape[:2] == (engine.height, engine.width)
        assert env.render()
        assert info["entities"].shape[1:] == (engine.height, engine.width)
        if terminated:
            break


def _floor_entries(policy_name: str, frames: int) -> tuple[list, set]:
    """(velocity of every ball that reached the floor rows, paddle parts that hit a ball)."""
    env = make("mini", deterministic=True)
    env.reset(seed=5)
    policy, rng = get_policy(policy_name), np.random.default_rng(6)
    entries, parts = [], set()
    for _ in range(frames):
        engine = env.unwrapped.engine
        before = {b.serial: (b.y, b.vidx) for b in engine.balls}
        _, _, terminated, truncated, _ = env.step(policy(engine, rng))
        engine = env.unwrapped.engine
        table = C.VELOCITIES[engine.radius]
        for ball in engine.balls:
            y, vidx = before.get(ball.serial, (None, None))
            if y is not None and y >= 3 > ball.y:
                entries.append(table[ball.vidx])
            if y is not None and table[vidx][1] < 0 < table[ball.vidx][1] and ball.y < 12:
                parts.add(min(max(ball.x - engine.paddle_x, 0), engine.paddle_w - 1))
        if terminated or truncated:
            env.reset(seed=len(entries))
    return entries, parts


def test_the_explore_policy_drops_slow_balls_and_uses_the_whole_paddle():
    entries, parts = _floor_entries("explore", 6000)
    tracked, _ = _floor_entries("mixed", 6000)
    slow = [v for v in entries if max(abs(v[0]), abs(v[1])) == 1]
    assert len(entries) > 2 * len(tracked)
    assert {(0, -1), (1, -1), (-1, -1)} <= set(slow)
    assert len(parts) >= 15  # most of the 23 columns of the paddle sent a ball back up


def test_a_stateful_policy_starts_afresh_and_is_seeded():
    def actions():
        env = make("mini", deterministic=True)
        env.reset(seed=1)
        policy, rng, out = get_policy("explore"), np.random.default_rng(2), []
        for _ in range(300):
            out.append(policy(env.unwrapped.engine, rng))
            env.step(out[-1])
        return out

    assert actions() == actions()
