import subprocess
import sys

import numpy as np
import pytest
from schemalang.envs import constants as C
from schemalang.envs import make
from schemalang.envs.entities import entity_state_from_scratch
from schemalang.envs.policies import get_policy

from schemalang.agent.collect import ACTIONS, collect_rows, mirrored_transition, transitions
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


def test_mirroring_twice_gives_the_state_back_and_swaps_left_and_right():
    env = make("standard", entities=True)
    _, info = env.reset(seed=1)
    for _ in range(30):
        _, _, _, _, info = env.step(C.LEFT)
    state = info["entities"]
    names = list(env.unwrapped.vocabulary.names)
    mirror = Mirror(names, ACTIONS)
    flipped = mirror.state(state)
    assert not np.array_equal(flipped, state)
    assert np.array_equal(mirror.state(flipped), state)
    paddle = names.index("paddle[0,0]")
    assert np.array_equal(flipped[names.index("paddle[22,0]")], state[paddle][:, ::-1])
    assert [ACTIONS[mirror.action(a)] for a in range(3)] == ["noop", "right", "left"]
    cells = np.array([5, 94 * 2 + 10])
    assert list(Mirror.cells(cells, 94)) == [88, 94 * 2 + 83]


def test_a_mirrored_transition_mirrors_its_masked_cells():
    stream = transitions("juggling", 400, 0, "explore", deterministic=True)
    drawn = next(t for t in stream if t is not None and t.masked is not None and t.masked.size)
    mirror = Mirror(make("juggling").unwrapped.vocabulary.names, ACTIONS)
    image = mirrored_transition(drawn, mirror)
    width = drawn.state.shape[2]
    assert np.array_equal(image.masked, Mirror.cells(drawn.masked, width))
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
