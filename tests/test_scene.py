import subprocess
import sys

import numpy as np
import pytest
from schemalang.envs import VARIANTS, make
from schemalang.envs.policies import track_policy
from schemalang.envs.scene import parse_scene

from schemalang.errors import SourceError


@pytest.mark.parametrize("short", [v.short for v in VARIANTS])
def test_scene_round_trips_exactly(short):
    env = make(short, entities=True)
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(150):
        env.step(track_policy(env.unwrapped.engine, rng))
    scene = env.unwrapped.scene("a comment")
    text = scene.to_text()
    parsed = parse_scene(text)
    assert parsed == scene
    assert parsed.to_text() == text
    # resetting another env from the scene continues exactly like the original
    other = make(short, entities=True, deterministic=False)
    _, info = other.reset(seed=99, options={"scene": parsed})
    assert other.unwrapped.scene() == scene
    assert np.array_equal(info["entities"], env.unwrapped.entity_state())


def test_scene_reset_continues_deterministically():
    env = make("standard", deterministic=True)
    env.reset(seed=1)
    scene = env.unwrapped.scene()
    a = make("standard", deterministic=True)
    b = make("standard", deterministic=True)
    a.reset(seed=5, options={"scene": scene})
    b.reset(seed=6, options={"scene": scene})
    rng = np.random.default_rng(0)
    for i in range(300):  # noqa: B007
        action = track_policy(a.unwrapped.engine, rng)
        oa, ra, _, _, info = a.step(action)
        ob, rb, _, _, _ = b.step(action)
        if info["respawned"]:  # a respawn is a random draw: the seeds differ from here on
            break
        assert np.array_equal(oa, ob) and ra == rb
    assert i > 100


GOOD = """variant: standard
screen: 94 117
walls: 3
paddle: x=40 y=3 w=23 h=4
speed: 1
lives: 3
ball: x=49 y=44 v=-1,-1 seen
brick: x=3 y=88 w=8 h=4 color=blue reward=+1 kind=brick
"""


@pytest.mark.parametrize(
    ("change", "line", "message"),
    [
        (("lives: 3", "lives: 3\ncolour: red"), 7, "unknown field 'colour'"),
        (("speed: 1", "speed: 3"), 5, "speed must be 1 or 2"),
        (("x=49 y=44", "x=49 y=200"), 7, "outside the screen"),
        (("x=49 y=44", "x=1 y=44"), 7, "inside the border wall"),
        (("v=-1,-1", "v=-2,-2"), 7, "not a speed-1 velocity"),
        (("x=3 y=88 w=8", "x=86 y=88 w=8"), 8, "overlaps the border wall"),
        (("paddle: x=40", "paddle: x=40 z=1"), 4, "unknown paddle property 'z'"),
        (("color=blue", "color=pink"), 8, "palette name"),
        (("kind=brick", "kind=gold"), 8, "brick kind"),
        (("walls: 3\n", ""), 7, "missing field 'walls'"),
        (("lives: 3", "lives: three"), 6, "expected an integer"),
    ],
)
def test_bad_scenes_are_clear_errors(change, line, message):
    text = GOOD.replace(*change)
    with pytest.raises(SourceError) as caught:
        parse_scene(text, "bad.scene")
    diagnostic = caught.value.diagnostics[0]
    assert diagnostic.path == "bad.scene"
    assert diagnostic.line == line, caught.value
    assert message in diagnostic.message


def test_overlapping_bricks_are_reported():
    text = GOOD + "brick: x=7 y=90 w=8 h=4 color=green\n"
    with pytest.raises(SourceError, match=r"bad.scene:9:\d+: brick at \(7,90\) overlaps brick"):
        parse_scene(text, "bad.scene")


def test_every_error_in_a_file_is_reported():
    text = GOOD.replace("speed: 1", "speed: x").replace("lives: 3", "lifes: 3")
    with pytest.raises(SourceError) as caught:
        parse_scene(text, "bad.scene")
    assert [d.line for d in caught.value.diagnostics][:2] == [5, 6]


def test_scene_cli_writes_a_parsable_file(tmp_path):
    out = tmp_path / "s.scene"
    result = subprocess.run(
        [sys.executable, "-m", "schemalang", "scene", "mini", "--steps", "40", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    scene = parse_scene(out.read_text())
    assert scene.variant == "mini" and (scene.width, scene.height) == (54, 67)


def test_rollout_from_a_scene_and_a_bad_scene_is_exit_3(tmp_path):
    good = tmp_path / "good.scene"
    good.write_text(GOOD)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "schemalang",
            "rollout",
            "standard",
            "--scene",
            str(good),
            "--episodes",
            "1",
            "--max-frames",
            "50",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    bad = tmp_path / "bad.scene"
    bad.write_text(GOOD.replace("speed: 1", "speed: 9"))
    result = subprocess.run(
        [sys.executable, "-m", "schemalang", "rollout", "standard", "--scene", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 3
    assert f"{bad}:5:1: speed must be 1 or 2" in result.stderr and "^" in result.stderr
    assert "Traceback" not in result.stderr
    mismatch = subprocess.run(
        [sys.executable, "-m", "schemalang", "rollout", "mini", "--scene", str(good)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert mismatch.returncode == 3 and "does not match" in mismatch.stderr
