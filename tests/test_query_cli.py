"""``schemalang query`` end to end: answers, exit codes, JSON, frames, DIMACS, bad input."""

import dataclasses
import json
from pathlib import Path

import pytest
from pysat.formula import CNF
from pysat.solvers import Solver
from schemalang.envs import make
from schemalang.envs.scene import SceneBall, load_scene
from schemalang.solver.plan import Planner

import schemalang
from schemalang.agent.collect import vocabulary_of
from schemalang.agent.observe import observe_scene
from schemalang.agent.oracle import earliest_reward
from schemalang.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "breakout_flight.schema"


@pytest.fixture
def model(tmp_path) -> Path:
    path = tmp_path / "model.schema"
    path.write_text(EXAMPLE.read_text())  # flight, wall bounces, diagonal brick hits
    return path


@pytest.fixture
def scene(tmp_path) -> Path:
    """Standard with the ball flying up-right from the middle of the screen."""
    env = make("standard", deterministic=True)
    env.reset(seed=0)
    start = env.unwrapped.scene()
    ball = SceneBall(x=start.width // 2, y=start.height // 2, dx=1, dy=1)
    path = tmp_path / "up.scene"
    path.write_text(dataclasses.replace(start, balls=(ball,)).to_text())
    return path


def expected_step(model: Path, scene: Path) -> int:
    _, state = observe_scene(load_scene(scene))
    network = schemalang.compile_program(schemalang.load(model), vocabulary_of("standard"))
    result = Planner(network, horizon=100).earliest(state)
    assert result.reachable
    return result.step


def test_reachable_prints_the_step_and_the_actions(model, scene, capsys):
    step = expected_step(model, scene)
    env, _ = observe_scene(load_scene(scene))
    assert earliest_reward(env.unwrapped.engine, 100).step == step  # the real engine agrees
    assert main(["query", str(model), str(scene), "--horizon", "100"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"reachable at t={step}"
    assert out[1].startswith("actions: ") and len(out[1].split()) == step + 1


def test_too_short_a_horizon_is_exit_1(model, scene, capsys):
    step = expected_step(model, scene)
    assert main(["query", str(model), str(scene), "--horizon", str(step - 1)]) == 1
    assert capsys.readouterr().out.strip() == f"unreachable within {step - 1}"


def test_json_and_show(model, scene, capsys):
    step = expected_step(model, scene)
    assert main(["query", str(model), str(scene), "--horizon", "100", "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert answer["status"] == "reachable" and answer["step"] == step
    assert len(answer["actions"]) == step
    assert answer["stats"]["clauses_emitted"] <= answer["stats"]["clauses_folded"]
    assert answer["stats"]["clauses_folded"] < answer["stats"]["clauses_naive"]
    assert main(["query", str(model), str(scene), "--horizon", "100", "--show"]) == 0
    out = capsys.readouterr().out
    assert out.count("\nt=") == step
    assert f"t={step} after" in out and "reward: positive" in out
    assert "o" in out and "=" in out


def test_timeout_is_exit_4(model, scene, capsys):
    assert main(["query", str(model), str(scene), "--horizon", "100", "--timeout", "0"]) == 4
    assert capsys.readouterr().out.startswith("timeout")


def test_dimacs_export_is_checked_by_another_solver(model, scene, tmp_path, capsys):
    out = tmp_path / "q.cnf"
    args = ["query", str(model), str(scene), "--horizon", "100", "--dimacs", str(out)]
    assert main(args) == 0
    with Solver(name="cd195", bootstrap_with=CNF(from_file=str(out)).clauses) as other:
        assert other.solve()
    step = expected_step(model, scene)
    args = ["query", str(model), str(scene), "--horizon", str(step - 1), "--dimacs", str(out)]
    assert main(args) == 1
    with Solver(name="m22", bootstrap_with=CNF(from_file=str(out)).clauses) as other:
        assert not other.solve()


def test_goals_plan_and_avoid_and_env_states(model, capsys):
    assert main(["query", str(model), "--env", "mini", "--steps", "3", "--goal", "plan"]) in (0, 1)
    assert "actions:" in capsys.readouterr().out
    code = main(["query", str(model), "--env", "mini", "--steps", "3", "--goal", "avoid"])
    out = capsys.readouterr().out
    assert code in (0, 1) and out.startswith("penalties at t=")


def test_vanishings_are_reported_when_watched(model, scene, capsys):
    args = ["query", str(model), str(scene), "--horizon", "60", "--goal", "plan", "--json"]
    assert main([*args, "--vanishing", "ball"]) == 0
    assert json.loads(capsys.readouterr().out)["vanishings"] == []  # the brick hit comes first


@pytest.mark.parametrize(
    "extra, code, message",
    [
        ([], 2, "give either a SCENE file or --env"),
        (["--env", "mini", "--solver", "nope"], 2, "unknown solver"),
        (["--env", "mini", "--solver", "ks"], 2, "ignores assumptions"),
        (["--env", "no-such-env"], 2, "unknown"),
        (["--env", "mini", "--vanishing", "bal"], 3, "the model has no attribute bal"),
    ],
)
def test_usage_errors(model, extra, code, message, capsys):
    assert main(["query", str(model), *extra]) == code
    assert message in capsys.readouterr().err


def test_bad_model_and_bad_scene_are_input_errors(model, scene, tmp_path, capsys):
    bad = tmp_path / "bad.schema"
    bad.write_text("attribute ball\nschema s: ball & -> ball\n")
    assert main(["query", str(bad), str(scene)]) == 3
    err = capsys.readouterr().err
    assert f"{bad}:2:" in err and "^" in err
    bad_scene = tmp_path / "bad.scene"
    bad_scene.write_text("width: ten\n")
    assert main(["query", str(model), str(bad_scene)]) == 3
    assert f"{bad_scene}:1:" in capsys.readouterr().err
