import dataclasses
import itertools
import subprocess
import sys

import numpy as np
import pytest
from schemalang.envs import constants as C
from schemalang.envs import make
from schemalang.envs.engine import SIDE_WALL, Ball, Rect
from schemalang.envs.entities import entity_state_from_scratch
from schemalang.envs.policies import get_policy

from schemalang.agent.collect import (
    ACTIONS,
    TOP_WALL_REACH,
    collect_rows,
    mirrored_transition,
    mirrored_transitions,
    near_top_wall,
    transitions,
    vocabulary_of,
)
from schemalang.agent.mirror import Mirror


def _mirror_engine(engine) -> None:
    """Turn ``engine``'s game into its mirror image (a layout symmetric about the middle)."""
    width = engine.width
    table = C.VELOCITIES[engine.radius]
    for ball in engine.balls:
        vx, vy = table[ball.vidx]
        ball.x, ball.vidx = width - 1 - ball.x, C.VELOCITY_INDEX[engine.radius][(-vx, vy)]
    engine.paddle_x = width - engine.paddle_x - engine.paddle_w


def _frames(engine, vocabulary, before):
    """The entity state, each ball's motion read off its move since ``before``."""
    motions = [(b.x - x, b.y - y) for b, (x, y) in zip(engine.balls, before, strict=True)]
    return entity_state_from_scratch(engine, vocabulary, motions)


@pytest.mark.parametrize("variant", ["mini", "standard"])
def test_a_mirrored_game_plays_as_the_mirror_image_of_the_game(variant):
    # what learning from mirror images rests on: the engine's physics has no left and right
    games = [make(variant, deterministic=True) for _ in range(2)]
    for env in games:
        env.reset(seed=3)
    engine, image = (env.unwrapped.engine for env in games)
    _mirror_engine(image)
    engine.record_events = True
    vocabulary = games[0].unwrapped.vocabulary
    mirror = Mirror(vocabulary.names, ACTIONS)
    policy, rng = get_policy("track"), np.random.default_rng(0)
    compared = bounces = 0
    for _ in range(600):
        before = [[(b.x, b.y) for b in e.balls] for e in (engine, image)]
        radius = engine.radius
        action = policy(engine, rng)
        engine.step(action)
        image.step(mirror.action(action))
        if engine.report.lost or image.report.lost or engine.radius != radius:
            # the respawn is a random draw; a speed-up re-reads the velocity's index in the
            # faster table, which has no left and right. Learning leaves both steps out.
            break
        state = _frames(engine, vocabulary, before[0])
        mirrored = _frames(image, vocabulary, before[1])
        assert np.array_equal(mirror.state(state), mirrored)
        compared += 1
        bounces += any(event[1] == "paddle" for event in engine.report.events)
    assert compared > 100 and bounces > 0


def _standard_state() -> tuple[np.ndarray, list[str]]:
    """A Standard entity state with the paddle moved off its start, and its attribute names."""
    env = make("standard", entities=True)
    _, info = env.reset(seed=1)
    for _ in range(30):
        _, _, _, _, info = env.step(C.LEFT)
    names = list(env.unwrapped.vocabulary.names)
    return info["entities"], names


def test_mirroring_twice_gives_the_state_back_and_swaps_left_and_right():
    state, names = _standard_state()
    mirror = Mirror(names, ACTIONS)
    flipped = mirror.state(state)
    assert not np.array_equal(flipped, state)
    assert np.array_equal(mirror.state(flipped), state)
    paddle = names.index("paddle[0,0]")
    assert np.array_equal(flipped[names.index("paddle[22,0]")], state[paddle][:, ::-1])
    assert [ACTIONS[mirror.action(a)] for a in range(3)] == ["noop", "right", "left"]
    cells = np.array([5, 94 * 2 + 10])
    assert list(mirror.cells(cells, 117, 94)) == [88, 94 * 2 + 83]


@pytest.mark.parametrize("vertical", [False, True])
@pytest.mark.parametrize("density", [0.0, 0.01, 0.5, 1.0])
@pytest.mark.parametrize("shape", [(9, 13), (1, 1), (4, 3)])
def test_a_mirror_image_renames_and_flips_every_entry(vertical, density, shape):
    # the definition the compiled kernel must meet, on states sparse and dense, of sizes that
    # are and are not a multiple of the eight entries it reads at a time
    _, names = _standard_state()
    mirror = Mirror(names, ACTIONS, vertical=vertical)
    state = np.random.default_rng(3).random((len(names), *shape)) < density
    expected = np.flip(state[mirror.attributes], axis=1 if vertical else 2)
    image = mirror.state(state)
    assert image.flags.c_contiguous and image.dtype == bool
    assert np.array_equal(image, expected)


def test_a_mirrored_stream_mirrors_each_frame_once_and_each_step_as_alone():
    stream = list(transitions("mini", 300, 0, "explore", deterministic=True))
    mirror = Mirror(vocabulary_of("mini"), ACTIONS)
    images = list(mirrored_transitions(iter(stream), mirror))
    assert len(images) == len(stream)
    for step, image in zip(stream, images, strict=True):
        if step is None:
            assert image is None
            continue
        alone = mirrored_transition(step, mirror)
        assert np.array_equal(image.state, alone.state)
        assert np.array_equal(image.next_state, alone.next_state)
        assert image.action == alone.action and image.reward == alone.reward
    steps = [image for image in images if image is not None]
    assert sum(a.next_state is b.state for a, b in itertools.pairwise(steps)) > 250


def test_a_mirrored_transition_mirrors_its_masked_cells():
    stream = transitions("juggling", 400, 0, "explore", deterministic=True)
    drawn = next(t for t in stream if t is not None and t.masked is not None and t.masked.size)
    mirror = Mirror(make("juggling").unwrapped.vocabulary.names, ACTIONS)
    image = mirrored_transition(drawn, mirror)
    _, height, width = drawn.state.shape
    assert np.array_equal(image.masked, mirror.cells(drawn.masked, height, width))
    assert np.array_equal(mirror.state(image.next_state), drawn.next_state)
    assert image.reward == drawn.reward and image.predictable == drawn.predictable


def test_learning_with_mirror_images_adds_their_rows_and_counts_their_frames():
    plain = collect_rows("mini", 2000, 2, "explore", deterministic=True, workers=1)
    reported = []
    both = collect_rows(
        "mini",
        2000,
        2,
        "explore",
        deterministic=True,
        workers=1,
        mirror=True,
        progress=reported.append,
    )
    assert both.transitions == 2 * plain.transitions
    assert both.n_rows > plain.n_rows
    assert reported == [1000, 2000, 3000, 4000]  # the mirrored pass is progress too


def test_learn_mirror_says_so_in_the_model_and_the_report(tmp_path):
    out = tmp_path / "m.schema"
    args = ("mini", "--frames", "400", "--seed", "1", "--deterministic", "--policy", "explore")
    result = subprocess.run(
        [sys.executable, "-m", "schemalang", "learn", *args, "--mirror", "--quiet", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    assert "800 frames, half of them mirror images" in result.stdout
    assert "seed 1, and their mirror images)" in out.read_text().splitlines()[0]


def _upside_down_engine(engine, like):
    """``like`` (a fresh engine of the same size) made ``engine``'s game turned upside down:
    walls, bricks and balls turned about the screen's middle row, the paddle too."""
    h, r = engine.height, engine.radius
    like.clear()
    for rect in (*engine.walls, *engine.misc):
        like.add_wall(Rect(rect.x, h - rect.y - rect.h, rect.w, rect.h, rect.color), SIDE_WALL)
    for brick in engine.live_bricks():
        like.add_brick(dataclasses.replace(brick, y=h - brick.y - brick.h))
    table = C.VELOCITIES[r]
    like.balls = [
        Ball(b.x, h - 1 - b.y, C.VELOCITY_INDEX[r][(table[b.vidx][0], -table[b.vidx][1])])
        for b in engine.balls
    ]
    like.set_paddle(engine.paddle_x, h - engine.paddle_y - engine.paddle_h)
    like.radius, like.brick_hit_counter = r, engine.brick_hit_counter
    like.accelerator_triggers = engine.accelerator_triggers
    like.speedup_events = [e[:] for e in engine.speedup_events]


def test_near_the_top_wall_a_game_plays_as_its_upside_down_image():
    # what learning from upside-down images near the top wall rests on: walls and bricks turn
    # a ball by the same rules from above and below
    env, other = make("mini", deterministic=True), make("mini", deterministic=True)
    env.reset(seed=4)
    other.reset(seed=4)
    engine, image = env.unwrapped.engine, other.unwrapped.engine
    image.record_events = True
    h, wall, brick_h = engine.height, engine.rules.wall_thickness, engine.rules.brick_shape[1]
    policy, rng = get_policy("explore"), np.random.default_rng(0)

    def near(e) -> bool:
        return all(h - 1 - b.y < wall + TOP_WALL_REACH for b in e.balls)

    def turned(e) -> list[tuple[int, int, int, int]]:
        table = C.VELOCITIES[e.radius]
        return [(b.x, h - 1 - b.y, table[b.vidx][0], -table[b.vidx][1]) for b in e.balls]

    compared = falls = episode = 0
    for _ in range(60_000):
        if compared >= 200:
            break
        if engine.done:
            episode += 1
            env.reset(seed=4 + episode)
        if not near(engine):
            engine.step(policy(engine, rng))
            continue
        _upside_down_engine(engine, image)
        while near(engine) and not engine.done:
            radius, action = engine.radius, policy(engine, rng)
            assert engine.step(action)[0] == image.step(action)[0]
            if engine.radius != radius:
                break  # a speed-up re-reads the velocity's index, which has an up and a down
            table = C.VELOCITIES[image.radius]
            assert turned(engine) == [(b.x, b.y, *table[b.vidx]) for b in image.balls]
            assert sorted(map(tuple, image.report.bricks_removed)) == sorted(
                (x, h - y - brick_h) for x, y in engine.report.bricks_removed
            )
            compared += 1
            falls += any(e[1] == "bounce_y" and e[2] == "side_wall" for e in image.report.events)
    assert compared >= 200 and falls > 0


def test_a_step_is_near_the_top_wall_when_every_ball_pixel_is():
    ball = vocabulary_of("mini").index("ball")
    stream = transitions("mini", 2000, 2, "explore", deterministic=True)
    steps = [t for t in stream if t is not None]

    def lowest(t):
        rows = np.flatnonzero((t.state[ball] | t.next_state[ball]).any(axis=1))
        return rows[-1] if rows.size else None

    near = [t for t in steps if near_top_wall(t, ball)]
    assert near and len(near) < len(steps) / 10
    assert all(lowest(t) < C.WALL_THICKNESS + TOP_WALL_REACH for t in near)
    assert all(
        lowest(t) is None or lowest(t) >= C.WALL_THICKNESS + TOP_WALL_REACH
        for t in steps
        if not near_top_wall(t, ball)
    )


def test_learning_upside_down_adds_the_images_of_the_steps_near_the_top_wall():
    ball = vocabulary_of("mini").index("ball")
    stream = transitions("mini", 2000, 2, "explore", deterministic=True)
    near = sum(1 for t in stream if t is not None and near_top_wall(t, ball))
    options = {"deterministic": True, "workers": 1, "mirror": True}
    plain = collect_rows("mini", 2000, 2, "explore", **options)
    reported = []
    turned = collect_rows(
        "mini", 2000, 2, "explore", **options, upside_down=True, progress=reported.append
    )
    # the mirrored pass has its own steps near the top wall, as many as the played one
    assert turned.transitions + turned.excluded_steps == (
        plain.transitions + plain.excluded_steps + 2 * near
    )
    assert near and turned.n_rows > plain.n_rows
    assert reported == [1000, 2000, 3000, 4000]  # images are no frames played


def test_learn_upside_down_says_so_in_the_model_and_the_report(tmp_path):
    out = tmp_path / "m.schema"
    args = ("mini", "--frames", "800", "--seed", "2", "--deterministic", "--policy", "explore")
    command = [sys.executable, "-m", "schemalang", "learn", *args, "--upside-down"]
    result = subprocess.run(
        [*command, "--quiet", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    ball = vocabulary_of("mini").index("ball")
    stream = transitions("mini", 800, 2, "explore", deterministic=True)
    near = sum(1 for t in stream if t is not None and near_top_wall(t, ball))
    assert near > 0
    assert f"({800 + near} frames, {near} upside-down images," in result.stdout
    assert "seed 2, and upside down near the top wall)" in out.read_text().splitlines()[0]


def test_turning_upside_down_twice_gives_the_state_back_and_keeps_the_actions():
    state, names = _standard_state()
    upturn = Mirror(names, ACTIONS, vertical=True)
    turned = upturn.state(state)
    assert not np.array_equal(turned, state)
    assert np.array_equal(upturn.state(turned), state)
    assert np.array_equal(
        turned[names.index("paddle[0,3]")], state[names.index("paddle[0,0]")][::-1]
    )
    assert names[upturn.attributes[names.index("moving[1,2]")]] == "moving[1,-2]"
    assert [ACTIONS[upturn.action(a)] for a in range(3)] == ["noop", "left", "right"]
    assert list(upturn.cells(np.array([5, 94 * 2 + 10]), 117, 94)) == [94 * 114 + 10, 94 * 116 + 5]
