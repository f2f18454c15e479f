"""The planner on the real game, the agent, play, the oracle and the evaluation protocol."""

import json
import re
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest
from schemalang.envs import constants as C
from schemalang.envs import make
from schemalang.solver.plan import Planner
from schemalang.solver.rollout import rollout
from schemalang.solver.work import WorkBudget

import schemalang
from schemalang.agent import agent as agent_module
from schemalang.agent.agent import PlanningAgent
from schemalang.agent.collect import vocabulary_of
from schemalang.agent.evaluation import Protocol, Results, markdown_table, run_protocol
from schemalang.agent.media import write_line_plot
from schemalang.agent.models import forget_models
from schemalang.agent.observe import observe_env
from schemalang.agent.oracle import OracleAgent, deterministic_copy, earliest_reward
from schemalang.agent.play import play_episode
from schemalang.agent.training import LearnJob, run_learn
from schemalang.cli import main
from schemalang.errors import EXIT_INPUT

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "breakout_flight.schema"
HORIZON = 40


def network_for(env):
    return schemalang.compile_program(schemalang.load(EXAMPLE), env.unwrapped.vocabulary.names)


def within_the_example(engine, step: int) -> bool:
    """Whether doing nothing gets the reward at ``step`` by what the example model knows: a
    speed-1 flight with side / top wall bounces, ending diagonally up in a non-red brick."""
    game = deterministic_copy(engine)
    game.record_events = True
    for t in range(1, step + 1):
        if game.radius != 1 or len(game.balls) != 1:
            return False
        ball = game.balls[0]
        vx, vy = C.VELOCITIES[1][ball.vidx]
        target = game.brick_at[(ball.y + vy) * game.width + ball.x + vx]
        reward, _ = game.step(0)
        kinds = {(e[1], e[2] if len(e) > 2 else None) for e in game.report.events}
        if reward > 0:
            brick = engine.bricks[target] if target >= 0 else None
            return t == step and vy == 1 and brick is not None and brick.color != C.BALL_COLOR
        if not kinds <= {("bounce_x", "side_wall"), ("bounce_y", "top_wall")}:
            return False
    return False


@pytest.mark.parametrize("variant", ["mini", "standard", "middle-wall", "offset-paddle"])
def test_plans_match_the_oracle_and_the_real_game(variant):
    """The hand-written model is exact for flights and diagonal hits: wherever the oracle's
    soonest reward needs no paddle, the planner finds the same step; every plan it returns,
    played in the real deterministic game, gets the reward at the step it promised."""
    rng = np.random.default_rng(5)
    compared = played = 0
    for scene in range(20):
        env, state = observe_env(variant, seed=scene, steps=int(rng.integers(5, 150)))
        engine = env.unwrapped.engine
        if not engine.balls:
            continue
        network = network_for(env)
        # a work budget: a wall-clock one also counts compiling the kernels on a fresh install
        # (44 s of a 30-s budget once, on a busy machine)
        result = Planner(network, horizon=HORIZON).earliest(state, timeout=WorkBudget(30))
        oracle = earliest_reward(deterministic_copy(engine), HORIZON)
        if oracle.reachable and within_the_example(engine, oracle.step):
            assert result.reachable and result.step == oracle.step
            compared += 1
        if result.reachable:
            assert oracle.reachable and oracle.step <= result.step
            game = deterministic_copy(engine)
            rewards = [game.step(network.actions.index(a))[0] for a in result.actions]
            assert rewards[result.step - 1] > 0
            played += 1
    assert compared >= 2 and played >= 2


def test_the_agent_gets_the_rewards_it_plans_for():
    env, state = observe_env("standard", seed=0, steps=80)  # the ball is on its way up
    network = network_for(env)
    promised = Planner(network, horizon=HORIZON).earliest(state).step
    agent = PlanningAgent(network, horizon=HORIZON)
    for t in range(1, promised + 1):
        _, reward, _, _, info = env.step(agent.act(state))
        state = info["entities"]
        assert (reward > 0) == (t == promised)
    assert agent.stats.decisions == 1  # the plan held all the way


CONVEYOR = """attribute a, wall
action noop, left
reward pain = -1
outside wall
schema carried: a@(-1,0) -> a
schema leaves: a -> not a
schema falls: a & wall@(1,0) -> reward pain
"""


@pytest.mark.parametrize("width, first_look_again", [(10, 3), (30, 5)])
def test_with_nothing_in_sight_the_agent_looks_again_when_an_event_nears(width, first_look_again):
    """A token carried right falls off the end (a penalty no action changes). With a horizon
    of 8 and the fall at step 10, the agent decides again two frames in, as soon as the fall
    is inside the horizon, not halfway through the plan; with the fall far away, halfway."""
    network = schemalang.compile_program(schemalang.parse(CONVEYOR), ["a", "wall"])
    state = np.zeros((2, 1, width), dtype=bool)
    state[0, 0, 0] = True
    agent = PlanningAgent(network, horizon=8, decision_budget=None)
    decided_at = []
    for frame in range(1, 6):
        before = agent.stats.decisions
        action = agent.act(state)
        if agent.stats.decisions > before:
            decided_at.append(frame)
        state, _ = network.predict(state, action)
    assert decided_at[:2] == [1, first_look_again]


def test_an_event_that_appears_mid_plan_brings_the_next_decision_forward():
    """The token appears only on the second frame (like a ball after a respawn, which the
    first frame shows with no velocity): the plan still holds, but the fall now ten steps away
    is in sight two frames later, so the agent decides again at frame 4, not at halfway (5)."""
    network = schemalang.compile_program(schemalang.parse(CONVEYOR), ["a", "wall"])
    state = np.zeros((2, 1, 10), dtype=bool)
    agent = PlanningAgent(network, horizon=8, decision_budget=None)
    decided_at = []
    for frame in range(1, 6):
        if frame == 2:
            state[0, 0, 0] = True
        before = agent.stats.decisions
        action = agent.act(state)
        if agent.stats.decisions > before:
            decided_at.append(frame)
        state, _ = network.predict(state, action)
    assert decided_at[:2] == [1, 4] and agent.stats.kept_after_departure == 1


TWO_TOKENS = """attribute a, b, wall
action noop, catch
reward pain = -1
outside wall
schema carried_a: a@(-1,0) -> a
schema carried_b: b@(-1,0) -> b
schema leaves_a: a -> not a
schema leaves_b: b -> not b
schema b_falls: b & wall@(1,0) -> reward pain
schema a_falls: a & wall@(1,0) & noop -> reward pain
"""


def test_a_penalty_already_taken_does_not_excuse_a_new_one():
    """Token b falls at frame 3 whatever the agent does; the plan takes that penalty. Token a
    appears at the edge at frame 4, like a ball respawned after a loss: a plan that took one
    penalty and now takes another has got worse, so the agent decides again and catches a."""
    network = schemalang.compile_program(schemalang.parse(TWO_TOKENS), ["a", "b", "wall"])
    state = np.zeros((3, 1, 8), dtype=bool)
    state[1, 0, 5] = True
    agent = PlanningAgent(network, horizon=8, decision_budget=None)
    penalties = []
    for frame in range(1, 7):
        if frame == 4:
            state[0, 0, 7] = True
        state, rewards = network.predict(state, agent.act(state))
        if rewards.any():
            penalties.append(frame)
    assert penalties == [3]


def test_a_seed_plays_the_same_game_however_busy_the_machine(monkeypatch):
    """Decision budgets count work, not time: with budgets small enough to cut decisions
    short, a run whose forward pass is slowed down (a loaded machine) acts exactly alike."""
    from schemalang.solver.unroll import Unrolled

    def actions_played() -> tuple[list[int], int]:
        env, state = observe_env("standard", seed=3, steps=60, deterministic=False)
        agent = PlanningAgent(network_for(env), horizon=HORIZON, decision_budget=0.01, seed=3)
        played = []
        for _ in range(40):
            played.append(agent.act(state))
            state = env.step(played[-1])[4]["entities"]
        return played, agent.stats.timeouts

    fast, cut_short = actions_played()
    advance = Unrolled._advance

    def slow_advance(self):
        time.sleep(0.002)
        advance(self)

    monkeypatch.setattr(Unrolled, "_advance", slow_advance)
    assert actions_played() == (fast, cut_short) and cut_short > 0


def test_play_cli_prints_scores_json_and_records_a_gif(tmp_path, capsys):
    gif = tmp_path / "game.gif"
    args = ["play", str(EXAMPLE), "mini", "--max-frames", "40", "--deterministic"]
    assert main([*args, "--record", str(gif), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["episodes"][0]["frames"] == 40 and "mean" in report
    assert gif.read_bytes()[:6] == b"GIF89a"
    assert main([*args, "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert out.count("episode ") == 2 and "mean" in out
    assert main([*args, "--vanishing", "ball"]) == 0
    assert main([*args, "--vanishing", "bal"]) == 3
    assert "the model has no attribute bal" in capsys.readouterr().err


def test_watching_an_episode_sees_every_step_and_changes_nothing():
    network = schemalang.compile_program(schemalang.load(EXAMPLE), vocabulary_of("mini"))
    seen = []

    def watch(engine, reward):
        seen.append((engine.record_events, engine.frame, reward))

    acted = []
    options = {"max_frames": 60, "deterministic": True, "horizon": 20}
    watched = play_episode(
        network, "mini", 4, watch=watch, on_act=lambda s, a: acted.append((s, a)), **options
    )
    plain = play_episode(network, "mini", 4, **options)
    assert [frame for _, frame, _ in seen] == list(range(watched.frames + 1))
    assert all(recording for recording, _, _ in seen)
    assert sum(reward for _, _, reward in seen) == watched.score
    # on_act saw the states acted on and the actions played: replayed, they give the same game
    env = make("mini", entities=True, deterministic=True, max_episode_steps=60)
    _, info = env.reset(seed=4)
    assert len(acted) == watched.frames
    score = 0.0
    for state, action in acted:
        assert np.array_equal(state, info["entities"])
        _, reward, *_, info = env.step(action)
        score += reward
    assert score == watched.score
    assert (watched.score, watched.frames, watched.decisions) == (
        plain.score,
        plain.frames,
        plain.decisions,
    )


def test_oracle_agent_plays_a_deterministic_copy():
    env = make("mini", max_episode_steps=300)
    env.reset(seed=1)
    engine = env.unwrapped.engine
    agent, score, done = OracleAgent(HORIZON), 0.0, False
    while not done:
        _, reward, terminated, truncated, _ = env.step(agent.act(engine))
        score, done = score + reward, terminated or truncated
    assert score >= 3  # it aims every serve at a brick


def test_evaluation_protocol_with_given_models_writes_the_tables(tmp_path):
    protocol = Protocol(
        train_seeds=1,
        episodes=1,
        max_frames=30,
        variants=("standard", "half-negative"),
        horizon=20,
    )
    results = run_protocol(
        protocol, tmp_path, models=[EXAMPLE], negative_models=[EXAMPLE], workers=2
    )
    alone = run_protocol(
        protocol, tmp_path / "alone", models=[EXAMPLE], negative_models=[EXAMPLE], workers=1
    )
    assert (results.scores, results.baselines) == (alone.scores, alone.baselines)
    table = (tmp_path / "results.md").read_text()
    assert "| standard |" in table and "36.33" in table and "| half-negative |" in table
    assert table.startswith("Models given: ")
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["scores"]["standard"] == results.scores["standard"]
    assert set(saved["baselines"]["standard"]) == {"random", "oracle"}


def test_an_interrupted_evaluation_plays_only_the_games_it_had_not_finished(tmp_path, monkeypatch):
    from schemalang.agent import evaluation

    model = tmp_path / "model.schema"
    model.write_text(EXAMPLE.read_text())
    protocol = Protocol(
        train_seeds=1, episodes=2, max_frames=20, variants=("standard",), horizon=20
    )  # 2 agent games, 2 random, 2 oracle
    whole = run_protocol(protocol, tmp_path / "whole", models=[model], workers=1)
    play, played = evaluation.play_game, []

    def counted(protocol, game):
        played.append(game)
        return play(protocol, game)

    def cut_after_three(protocol, game):
        if len(played) == 3:
            raise KeyboardInterrupt
        return counted(protocol, game)

    out, log = tmp_path / "cut", []
    monkeypatch.setattr(evaluation, "play_game", cut_after_three)
    with pytest.raises(KeyboardInterrupt):
        run_protocol(protocol, out, models=[model], workers=1)
    assert len((out / "games.jsonl").read_text().splitlines()) == 3
    monkeypatch.setattr(evaluation, "play_game", counted)
    played.clear()
    resumed = run_protocol(protocol, out, models=[model], workers=1, log=log.append)
    assert len(played) == 3 and log[0] == "kept 3 of 6 games, played before"
    assert (resumed.scores, resumed.baselines) == (whole.scores, whole.baselines)
    played.clear()
    again = run_protocol(protocol, out, models=[model], workers=1)
    assert not played and again.scores == whole.scores
    model.write_text(EXAMPLE.read_text() + "\n")  # another file: its games are played again
    run_protocol(protocol, out, models=[model], workers=1)
    assert [game.player for game in played] == ["agent", "agent"]
    played.clear()
    run_protocol(replace(protocol, horizon=10), out, models=[model], workers=1)
    assert len(played) == 6  # other settings: every game again, the random policy's too


def test_a_journal_line_cut_short_is_skipped_and_the_next_one_starts_afresh(tmp_path):
    from schemalang.agent.game_journal import GameJournal, game_key

    journal = GameJournal(tmp_path / "games.jsonl")
    first, second = {"seed": 1, "player": "agent"}, {"seed": 2, "player": "agent"}
    journal.record(first, (3.0, 20, 0.5))
    with journal.path.open("a") as file:
        file.write('{"game": {"seed": 9}, "sco')  # a crash in mid-line
    journal.record(second, (-1.0, 20, 0.25))
    assert journal.finished() == {
        game_key(first): (3.0, 20, 0.5),
        game_key({"player": "agent", "seed": 2}): (-1.0, 20, 0.25),
    }


@pytest.mark.parametrize(
    "trained, negative_given, header",
    [
        (True, False, "Training: 5 seed(s), 100,000 frames of Mini (200,000 of RandomNegative), "),
        (True, True, "Training: 5 seed(s), 100,000 frames of Mini, explore policy, "),
        (False, False, "Training: 5 seed(s), 200,000 frames of RandomNegative, "),
        (False, True, "Models given: mini: m.schema, random-negative: rn.schema. Play: "),
    ],
)
def test_the_table_says_which_models_were_learned_and_which_given(trained, negative_given, header):
    results = Results(
        protocol=asdict(Protocol()),
        models={"mini": ["m.schema"], "random-negative": ["rn.schema"]},
        trained=trained,
        negative_given=negative_given,
    )
    text = markdown_table(results)
    assert text.startswith(header)
    assert ("Models given: " in text) == (not trained or negative_given)
    assert ("rn.schema" in text) == negative_given
    assert ("Mini frames mirrored too" in text) == trained  # only what this run learned


def test_eval_cli_plays_with_the_decision_budget_it_is_given(tmp_path, capsys):
    args = ["eval", "--models", str(EXAMPLE), "--negative-models", str(EXAMPLE)]
    args += ["--no-baselines", "--max-frames", "20", "-o", str(tmp_path), "--json"]
    assert main([*args, "--decision-budget", "0.25"]) == 0
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["protocol"]["decision_budget"] == 0.25
    assert "0.25 nominal second(s) of work per decision" in (tmp_path / "results.md").read_text()
    # progress: each seed set's scores as its games end, with the games done and the time
    progress = capsys.readouterr().err.splitlines()
    assert len(progress) == 4  # the quick preset's four variants, one game each (no curve)
    line = r"eval: agent standard 0: \[-?\d+\.0\] \(1 of 4 games\) \[\d+s\]"
    assert re.fullmatch(line, progress[0])
    assert progress[-1].startswith("eval: agent half-negative 0: [")
    assert progress[-1].endswith("s]") and "(4 of 4 games)" in progress[-1]
    with pytest.raises(SystemExit) as refused:
        main([*args, "--decision-budget", "0"])
    assert refused.value.code == 2 and "expected a number > 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    "flag, mirrored",
    [
        ([], {"mini"}),  # the protocol's default
        (["--mirror"], {"mini", "random-negative"}),
        (["--mirror", "mini"], {"mini"}),
        (["--mirror", "none"], set()),
    ],
)
def test_eval_mirror_learns_the_named_environments_from_mirror_images_too(
    tmp_path, monkeypatch, flag, mirrored
):
    from schemalang.agent import evaluation

    jobs = []

    def learned(job, path, **_):  # the example model stands in for a learned one
        jobs.append(job)
        path.write_text(f"# {evaluation.learned_by(job)}; window w.\n" + EXAMPLE.read_text())

    monkeypatch.setattr(evaluation, "run_learn", learned)
    args = ["eval", "--frames", "2000", "--max-frames", "10", "--no-baselines", *flag]
    assert main([*args, "-o", str(tmp_path), "--json"]) == 0
    assert len(jobs) == 3  # Mini, its half-budget curve point and RandomNegative
    assert {job.env for job in jobs if job.mirror} == mirrored
    saved = json.loads((tmp_path / "results.json").read_text())
    assert set(saved["protocol"]["mirror"]) == mirrored
    table = (tmp_path / "results.md").read_text()
    names = " and ".join(n for e, n in evaluation.LEARNED_NAMES.items() if e in mirrored)
    assert (f"deterministic engine, {names} frames mirrored too." in table) is bool(mirrored)


def test_the_curves_models_read_seed_0s_kept_streams(tmp_path, monkeypatch):
    """Seed 0's Mini collection keeps the streams the curve's smaller models play, they read
    them from there, and the folder is gone once the curve is learned."""
    from schemalang.agent import evaluation

    streams_of = {}

    def learned(job, path, streams=None, **_):
        streams_of[(job.env, job.frames, job.seed)] = streams
        if streams is not None:
            streams.folder.mkdir(parents=True, exist_ok=True)
        path.write_text(f"# {evaluation.learned_by(job)}; window w.\n" + EXAMPLE.read_text())

    monkeypatch.setattr(evaluation, "run_learn", learned)
    monkeypatch.setattr(evaluation, "CHUNK_FRAMES", 1000)  # the curve's 1000 frames: 1 stream
    args = ["eval", "--frames", "2000", "--train-seeds", "2", "--max-frames", "10"]
    assert main([*args, "--no-baselines", "-o", str(tmp_path), "--json"]) == 0
    cache = streams_of[("mini", 2000, 0)]
    assert cache is not None and cache.streams == 1 and cache.folder.parent == tmp_path
    assert streams_of[("mini", 1000, 0)] is cache
    assert streams_of[("mini", 2000, 1)] is None
    assert all(s is None for (env, *_), s in streams_of.items() if env != "mini")
    assert not cache.folder.exists()


def test_eval_mirror_none_goes_alone_and_the_help_shows_the_protocols_default(capsys):
    from schemalang.agent.evaluation import Protocol
    from schemalang.cli.evaluate import MIRROR_DEFAULT

    assert main(["eval", "--mirror", "none", "mini"]) == EXIT_INPUT
    assert "--mirror: none goes alone" in capsys.readouterr().err
    assert (", ".join(Protocol().mirror) or "none") == MIRROR_DEFAULT


def test_eval_refuses_a_kept_model_learned_another_way(tmp_path, monkeypatch, capsys):
    from schemalang.agent import evaluation

    def learned(job, path, **_):
        path.write_text(f"# {evaluation.learned_by(job)}; window w.\n" + EXAMPLE.read_text())

    monkeypatch.setattr(evaluation, "run_learn", learned)
    args = ["eval", "--frames", "2000", "--max-frames", "10", "--no-baselines", "-o", str(tmp_path)]
    assert main([*args, "--json"]) == 0
    learned_lines = [line for line in capsys.readouterr().err.splitlines() if "models)" in line]
    # Mini, its half-budget curve point and RandomNegative, counted as they are learned
    assert [line.split(" [")[0] for line in learned_lines] == [
        "eval: learned mini-seed0.schema (1 of 3 models)",
        "eval: learned random-negative-seed0.schema (2 of 3 models)",
        "eval: learned mini-1000.schema (3 of 3 models)",
    ]
    assert main([*args, "--mirror", "none"]) == EXIT_INPUT  # the kept Mini models are mirrored
    err = capsys.readouterr().err
    assert "mini-seed0.schema: a model kept from another run" in err
    assert "Traceback" not in err
    assert main([*args, "--json"]) == 0  # the same settings reuse them
    assert "eval: kept mini-seed0.schema, learned before (1 of 3 models)" in capsys.readouterr().err


def test_the_protocol_parses_a_model_once_per_process_while_the_file_is_unchanged(
    tmp_path, monkeypatch
):
    from schemalang.agent import evaluation

    model = tmp_path / "model.schema"
    model.write_text(EXAMPLE.read_text())
    loads, load = [], schemalang.load
    monkeypatch.setattr(schemalang, "load", lambda path: loads.append(path) or load(path))
    forget_models()
    first = evaluation._network(model, "standard")
    second = evaluation._network(model, "juggling")
    assert len(loads) == 1 and first.program is second.program
    model.write_text(EXAMPLE.read_text().replace("schema ", "schema  ", 1))  # edited
    evaluation._network(model, "standard")
    assert len(loads) == 2
    forget_models()


def test_a_model_just_learned_reaches_the_games_unparsed(tmp_path, monkeypatch):
    from schemalang.agent import evaluation

    forget_models()
    model = tmp_path / "mini.schema"
    run_learn(LearnJob("mini", 700, 4, "track", True), model, workers=1)
    monkeypatch.setattr(schemalang, "load", lambda path: pytest.fail(f"parsed {path}"))
    network = evaluation._network(model, "standard")
    monkeypatch.undo()
    assert schemalang.dumps(network.program) == model.read_text(encoding="utf-8")
    model.write_text(model.read_text(encoding="utf-8") + "\n")  # changed: read again
    assert evaluation._network(model, "standard").program is not network.program
    forget_models()


def test_line_plot_is_a_png(tmp_path):
    path = tmp_path / "curve.png"
    write_line_plot(path, {"score": [(1000, 1.0), (2000, 3.5)]})
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_training_by_planning_resumes_to_the_same_model(tmp_path):
    from schemalang.agent.train import TrainJob, run_train

    job = TrainJob("mini", 500, 0, rounds=1, agent_share=0.2, horizon=12)
    whole = tmp_path / "whole.schema"
    report = run_train(job, whole, workers=1)
    assert [r["round"] for r in report["rounds"]] == [0, 1]
    assert report["rounds"][1]["frames"] == 500 and report["rounds"][1]["score"] is not None

    class Killed(Exception):
        pass

    def die_after_round_0(message):
        if message.startswith("round 0"):
            raise Killed

    cut = tmp_path / "cut.schema"
    with pytest.raises(Killed):
        run_train(job, cut, workers=1, log=die_after_round_0)
    assert not cut.exists() and (tmp_path / "cut.schema.train" / "state.pkl").exists()
    run_train(job, cut, resume=True, workers=1)
    assert cut.read_text() == whole.read_text()
    assert not (tmp_path / "cut.schema.train").exists()


def test_a_training_checkpoint_of_another_version_is_refused(tmp_path):
    import json
    import pickle
    from dataclasses import asdict

    from schemalang.agent.train import TrainJob, run_train
    from schemalang.errors import InputError

    job = TrainJob("mini", 500, 0, rounds=1, agent_share=0.2, horizon=12)
    ckpt = tmp_path / "m.schema.train"
    ckpt.mkdir()
    (ckpt / "job.json").write_text(json.dumps(asdict(job)))
    (ckpt / "state.pkl").write_bytes(pickle.dumps({"round": 1, "store": None, "history": []}))
    with pytest.raises(InputError, match="another version"):
        run_train(job, tmp_path / "m.schema", resume=True, workers=1)


# `schemalang learn mini --frames 100000 --seed 0 --deterministic --policy mixed`, gzipped
LEARNED = Path(__file__).resolve().parent / "data" / "mini-100k-mixed.schema.gz"


@pytest.fixture(scope="module")
def learned_program():
    import gzip

    return schemalang.parse(gzip.decompress(LEARNED.read_bytes()).decode(), str(LEARNED))


CATCH = """attribute b, u0, u1, u2, p0, p1, p2, t, empty, wall
action noop, left, right
reward gain = +1
reward pain = -1
outside wall
absence empty: p0, p1, p2
schema falls: b@(0,1) & empty -> b
schema b_leaves: b -> not b
schema lost: b & wall@(0,-1) -> reward pain
schema caught_left: b & p0@(0,-1) -> u0
schema caught_middle: b & p1@(0,-1) -> u1
schema caught_right: b & p2@(0,-1) -> u2
schema rises_left: u0@(1,-1) -> u0
schema rises: u1@(0,-1) -> u1
schema rises_right: u2@(-1,-1) -> u2
schema u0_leaves: u0 -> not u0
schema u1_leaves: u1 -> not u1
schema u2_leaves: u2 -> not u2
schema hit_left: u0 & t@(0,1) -> reward gain
schema hit: u1 & t@(0,1) -> reward gain
schema hit_right: u2 & t@(0,1) -> reward gain
"""
CATCH_ATTRIBUTES = ["b", "u0", "u1", "u2", "p0", "p1", "p2", "t", "empty", "wall"]
for part in ("p0", "p1", "p2"):
    CATCH += (
        f"schema {part}_right: {part}@(-1,0) & right -> {part}\n"
        f"schema {part}_left: {part}@(1,0) & left -> {part}\n"
        f"schema {part}_off_right: {part} & right -> not {part}\n"
        f"schema {part}_off_left: {part} & left -> not {part}\n"
    )


def catch_world(parts: tuple[str, ...], program: str = CATCH) -> tuple[PlanningAgent, np.ndarray]:
    """A ball falling down column 7 of a 10 x 15 world onto a paddle of ``parts`` at columns
    2.. of the bottom row; a ball caught on the paddle's middle rises straight into the target
    above column 7 (reward at step 17), caught on an end part it rises diagonally, past it.
    Horizon 12: the fall (penalty at step 10) is in sight, the reward is not."""
    network = schemalang.compile_program(schemalang.parse(program), CATCH_ATTRIBUTES)
    state = np.zeros((len(CATCH_ATTRIBUTES), 10, 15), dtype=bool)
    attribute = CATCH_ATTRIBUTES.index
    state[attribute("b"), 0, 7] = True
    state[attribute("t"), 0, 7] = True
    for col, part in enumerate(parts, start=2 if len(parts) == 3 else 3):
        state[attribute(part), 9, col] = True
    state[attribute("empty")] = ~state[[attribute(p) for p in parts]].any(axis=0)
    return PlanningAgent(network, horizon=12, decision_budget=None, aim=30), state


def test_aiming_takes_the_soonest_reward_past_the_horizon():
    """The agent's own plan catches the ball on the paddle's right end (no reward); four moves
    right put the middle under it instead, and the aimed plan idles up to the reward at step 17,
    which the network's rollout of it confirms."""
    agent, state = catch_world(("p0", "p1", "p2"))
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    plan = agent.aim_plan(state, [right] * 3 + [noop] * 9)
    assert plan == [right] * 4 + [noop] * 13
    _, rewards = agent.planner.imagine(state, plan)
    assert [t for t, r in enumerate(rewards, start=1) if r.any()] == [17]
    assert rewards[-1][agent.network.rewards.index("gain")]


def test_aiming_prefers_the_catch_that_hits_more_bricks_per_step():
    """A paddle of three middle parts then three right ends, columns 0-5: the agent's plan
    (five moves right) catches the ball on a middle part, which rises into the one target above
    it at step 14; three moves catch it on a right end, and the diagonal rise passes two
    targets, the first later (step 16). Over the aim's 30 steps that is twice the rate, so the
    agent aims there, although the brick is not the soonest."""
    agent, state = catch_world(("p0", "p1", "p2"))
    attribute = CATCH_ATTRIBUTES.index
    for part in ("p0", "p1", "p2"):
        state[attribute(part)] = False
    state[attribute("p1"), 9, 0:3] = True
    state[attribute("p2"), 9, 3:6] = True
    state[attribute("empty")] = ~state[[attribute("p1"), attribute("p2")]].any(axis=0)
    state[attribute("t"), 0, 7] = False
    state[attribute("t"), 3, 7] = True  # above the middle's rise
    state[attribute("t"), 1, 13] = state[attribute("t"), 0, 14] = True  # on the right end's
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    plan = [right] * 5 + [noop] * 7

    def rewarded_steps(actions):
        _, rewards = agent.planner.imagine(state, actions + [noop] * (30 - len(actions)))
        return [t for t, r in enumerate(rewards[:30], start=1) if r.any()]

    assert rewarded_steps(plan) == [14]
    assert rewarded_steps([right] * 3) == [16, 17]
    assert agent.aim_plan(state, plan) == [right] * 3 + [noop] * 13


def test_aiming_looks_past_a_horizon_in_which_nothing_happens():
    """With a horizon of 6 the fall (step 10) is out of sight and no action meets any event
    within it, but beyond it the plan (a catch on the right end, no reward) and idling (the
    fall) part: the agent aims as it does with the fall in sight."""
    agent, state = catch_world(("p0", "p1", "p2"))
    agent = PlanningAgent(agent.network, horizon=6, decision_budget=None, aim=30)
    agent.AIM_MOVES = (1, 2, 3, 4, 5, 6)  # the longest probe no longer than the horizon
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    assert agent.aim_plan(state, [right] * 3 + [noop] * 3) == [right] * 4 + [noop] * 13


def test_with_no_brick_in_reach_aiming_still_keeps_the_ball():
    """No target anywhere, the paddle's middle under the ball: the plan (six moves left, safe
    within the horizon of 6) loses the ball at step 10, idling catches it. No plan hits
    anything, so the aim is the plan that keeps the ball: idling, up to step 10 (a one-step
    move either way still catches)."""
    agent, state = catch_world(("p0", "p1", "p2"))
    agent = PlanningAgent(agent.network, horizon=6, decision_budget=None, aim=30)
    attribute = CATCH_ATTRIBUTES.index
    state[attribute("t")] = False
    for part in ("p0", "p1", "p2"):
        state[attribute(part)] = False
    for col, part in enumerate(("p0", "p1", "p2"), start=6):
        state[attribute(part), 9, col] = True
    state[attribute("empty")] = ~state[[attribute(p) for p in ("p0", "p1", "p2")]].any(axis=0)
    left, noop = agent.network.actions.index("left"), agent.network.actions.index("noop")
    _, rewards = agent.planner.imagine(state, [left] * 6 + [noop] * 6)
    assert [t for t, r in enumerate(rewards, start=1) if r.any()] == [10]  # the fall
    assert agent.aim_plan(state, [left] * 6) == [noop] * 10


def test_with_nothing_to_hit_the_aim_plays_only_the_candidates_it_needs(monkeypatch):
    """No target anywhere, the paddle under the ball. Idling catches it: no move can hit
    anything and none is needed, so the aim gives nothing without playing its candidates (only
    the plan and the probes that tell whether the actions matter). Six moves left lose it: the
    first candidate, idling, keeps it over the whole aim, and no later one can keep it longer,
    so none is played."""
    agent, state = catch_world(("p0", "p1", "p2"))
    agent = PlanningAgent(agent.network, horizon=6, decision_budget=None, aim=30)
    asked: list[tuple[int, ...]] = []
    play = agent_module.KeptRollouts.play
    monkeypatch.setattr(
        agent_module.KeptRollouts,
        "play",
        lambda self, actions, *rest: asked.append(tuple(actions)) or play(self, actions, *rest),
    )
    names = agent.network.actions
    noop, left, right = names.index("noop"), names.index("left"), names.index("right")
    attribute = CATCH_ATTRIBUTES.index
    paddle = [attribute(part) for part in ("p0", "p1", "p2")]
    state[paddle] = False
    for col, part in enumerate(paddle, start=6):
        state[part, 9, col] = True
    state[attribute("empty")] = ~state[paddle].any(axis=0)
    state[attribute("t")] = False
    longest = max(agent.AIM_MOVES)
    assert agent.aim_plan(state, [noop] * 6) is None
    assert (right,) * longest in asked and (right,) * 2 not in asked
    asked.clear()
    assert agent.aim_plan(state, [left] * 6) == [noop] * 10
    assert (right,) * 2 not in asked and (left,) * 2 not in asked
    state[attribute("t"), 0, 7] = True  # a target: every candidate is played for its rate
    asked.clear()
    agent.aim_plan(state, [noop] * 6)
    assert (right,) * 2 in asked and (left,) * 2 in asked


SLIDE = """attribute paddle, wall
action noop, left, right
reward pain = -1
outside wall
schema to_right: paddle@(-1,0) & right -> paddle
schema to_left: paddle@(1,0) & left -> paddle
schema off_right: paddle & right -> not paddle
schema off_left: paddle & left -> not paddle
"""


def slide_world(program: str = SLIDE) -> tuple[PlanningAgent, np.ndarray]:
    """A 3-cell paddle at columns 0-2 of a 1 x 15 world; it slides a cell per move."""
    network = schemalang.compile_program(schemalang.parse(program), ["paddle", "wall"])
    state = np.zeros((2, 1, 15), dtype=bool)
    state[0, 0, 0:3] = True
    return PlanningAgent(network, horizon=10, decision_budget=None), state


def test_with_a_ball_lost_for_certain_the_paddle_goes_to_the_middle():
    """The ball respawns near the middle, out of the network's sight: six moves right bring
    the paddle's centre from column 1 to 7 (the world's middle, 7.5), then it idles."""
    agent, state = slide_world()
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    assert agent.centre_plan(state, [noop] * 10) == [right] * 6 + [noop] * 4
    state[0, 0, 0:3], state[0, 0, 6:9] = False, True  # already there
    assert agent.centre_plan(state, [noop] * 10) is None


def test_the_paddle_does_not_go_to_the_middle_at_the_cost_of_a_penalty():
    agent, state = slide_world(SLIDE + "schema jolt: paddle & right -> reward pain\n")
    noop = agent.network.actions.index("noop")
    assert agent.centre_plan(state, [noop] * 10) is None


def test_a_state_seen_again_is_a_loop_the_agent_leaves():
    """Idling, nothing in the slide world changes: the second time the agent sees the same
    state it moves (once left, the shortest move, then idles) rather than idle for ever."""
    agent, state = slide_world()
    state[0, 0, 0:3], state[0, 0, 6:9] = False, True
    left, noop = agent.network.actions.index("left"), agent.network.actions.index("noop")
    assert agent.act(state) == noop
    assert agent.act(state) == left
    assert agent.plan == (noop,) * 9
    state[0, 0, 8], state[0, 0, 5] = False, True  # where the move took it: not seen before
    assert agent.act(state) == noop


def test_a_state_seen_again_gets_the_decision_made_there_without_deciding_again():
    """A ball in an orbit nothing changes (MiddleWall's pocket) shows the agent the same states
    over and over: the decision made from a state is recalled, not made again, and it is the
    one a fresh decision gives."""

    class NoMemory(dict):
        def __setitem__(self, key, value):
            pass

    def played(recall: bool) -> tuple[list[str], int, int]:
        agent, state = slide_world()
        state[0, 0, 0:3], state[0, 0, 6:9] = False, True
        if not recall:
            agent._decided = NoMemory()
        actions = []
        for _ in range(3):
            actions.append(agent.network.actions[agent.act(state)])
            agent._plan = []  # as if the plan broke: decide again from the same state
        return actions, agent.stats.decisions, agent.stats.recalled

    assert played(recall=False) == (["noop", "left", "left"], 3, 0)
    assert played(recall=True) == (["noop", "left", "left"], 2, 1)


def test_leaving_a_loop_takes_no_penalty():
    agent, state = slide_world(SLIDE + "schema jolt: paddle & left -> reward pain\n")
    state[0, 0, 0:3], state[0, 0, 6:9] = False, True
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    assert [agent.act(state), agent.act(state)] == [noop, right]


def test_aiming_commits_to_the_plan_when_its_own_catch_is_the_best():
    """The agent's plan already catches the ball on the middle (reward at step 17, past the
    horizon) and no other catch hits faster: the plan itself comes back, up to its reward, so
    that the agent keeps it rather than decide afresh halfway."""
    agent, state = catch_world(("p0", "p1", "p2"))
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    assert agent.aim_plan(state, [right] * 4 + [noop] * 8) == [right] * 4 + [noop] * 13


def test_aiming_refuses_a_catch_that_a_one_step_slip_would_lose():
    """With the paddle's middle and right end only, four moves right send the ball into the
    target, but five lose it: a one-step slip would, so that aim is refused and the agent keeps
    its own plan (three moves: caught on the right end)."""
    agent, state = catch_world(("p1", "p2"))
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    _, rewards = agent.planner.imagine(state, [right] * 4 + [noop] * 13)
    assert rewards[16].any() and not any(r.any() for r in rewards[:16])
    assert agent.aim_plan(state, [right] * 3 + [noop] * 9) is None


def test_a_plan_keeps_the_ball_where_the_network_knows_what_it_does_next():
    """Without a schema for a ball rising off the paddle's left end, a catch there makes the
    ball vanish from the network's imagination: catching it on the middle (three moves) or
    the left end (four) avoid the fall alike, and the planner takes the catch it can follow."""
    agent, state = catch_world(("p0", "p1"), CATCH.replace("schema rises_left", "# "))
    ball = ("b", "u0", "u1", "u2")
    planner = Planner(agent.network, horizon=12, vanishing=ball)
    right, noop = agent.network.actions.index("right"), agent.network.actions.index("noop")
    watched = planner.vanishing
    _, rewards = rollout(agent.network, state, [right] * 4 + [noop] * 8, vanishing=watched)
    assert [t for t, r in enumerate(rewards, start=1) if r.any()] == [10]  # vanished
    assert not rewards[9][: len(agent.network.rewards)].any()
    result = planner.decide(state)
    assert result.penalties == () and result.vanishings == ()
    _, rewards = rollout(agent.network, state, result.actions, vanishing=watched)
    assert not any(r.any() for r in rewards[:12])
    plain = Planner(agent.network, horizon=12).decide(state)
    assert plain.penalties == () and plain.vanishings == ()  # nothing watched, none counted


def test_aiming_is_not_tried_where_no_action_matters_within_the_horizon(monkeypatch):
    """The ball already rising: the plan, idling and the longest moves all meet the same first
    event, so no aiming rollout beyond the probes is made."""
    agent, state = catch_world(("p0", "p1", "p2"))
    b, u1 = CATCH_ATTRIBUTES.index("b"), CATCH_ATTRIBUTES.index("u1")
    state[b, 0, 7], state[u1, 5, 7] = False, True
    calls = []
    original = agent_module.Imagination.play

    def counted(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(agent_module.Imagination, "play", counted)
    assert agent.aim_plan(state, [0] * 12) is None
    assert len(calls) == 4  # the plan, idling and the two longest moves


def test_aiming_beyond_the_horizon_gets_the_reward_it_promises(learned_program):
    """A ball falling towards the paddle of Standard, its next brick out of the horizon's
    reach: the agent aims — a plan to catch it where it hits bricks fastest — and in
    the real deterministic game the brick is hit at the step the model promised, past the
    horizon; without aiming the agent plans no reward."""
    network = schemalang.compile_program(learned_program, vocabulary_of("standard"))
    env, state = observe_env("standard", seed=2, steps=180, deterministic=True)
    plain = PlanningAgent(network, horizon=HORIZON, decision_budget=None)
    plain.act(state)
    assert plain.reward_due is None
    agent = PlanningAgent(network, horizon=HORIZON, decision_budget=None, aim=130)
    plan = [agent.act(state), *agent.plan]
    promised = agent.reward_due + 1  # one action already taken
    assert HORIZON < promised == len(plan) <= 130
    game = deterministic_copy(env.unwrapped.engine)
    rewards = [game.step(action)[0] for action in plan]
    assert [t for t, r in enumerate(rewards, start=1) if r] == [promised]
    assert rewards[-1] > 0


def test_a_model_learned_on_mini_plans_like_the_oracle(learned_program):
    """Zero-shot: on states of four variants, the soonest reward the learned model plans for is
    the true engine's (breadth-first oracle), and the plan gets it in the real game."""
    reachable = 0
    for variant in ("mini", "standard", "middle-wall", "offset-paddle"):
        network = schemalang.compile_program(learned_program, vocabulary_of(variant))
        planner = Planner(network, horizon=HORIZON)
        rng = np.random.default_rng(11)
        for scene in range(8):
            env, state = observe_env(variant, seed=scene, steps=int(rng.integers(5, 200)))
            engine = env.unwrapped.engine
            oracle = earliest_reward(deterministic_copy(engine), HORIZON)
            result = planner.earliest(state, timeout=WorkBudget(60))
            assert result.step == oracle.step, (variant, scene)
            if result.reachable:
                game = deterministic_copy(engine)
                rewards = [game.step(network.actions.index(a))[0] for a in result.actions]
                assert rewards[result.step - 1] > 0
                reachable += 1
    assert reachable >= 8
