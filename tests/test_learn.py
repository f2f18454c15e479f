import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from schemalang.solver import features as features_module
from schemalang.solver import greedy
from schemalang.solver.features import DenseFeatures, WindowFeatures
from schemalang.solver.greedy import ANCHOR_RARITY, _anchor, _Positives, holds, learn_conjunctions
from schemalang.solver.learn import Learner
from schemalang.solver.rows import RowStore, Window

import schemalang
from schemalang.agent.collect import ACTIONS, collect_rows, vocabulary_of
from schemalang.agent.score import score


def planted_problem(seed: int):
    rng = np.random.default_rng(seed)
    n, d = 6000, 120
    matrix = rng.random((n, d)) < 0.08
    planted = [(3, 17, 42), (5, 99), (7, 8, 9, 10)]
    for body in planted:
        rows = rng.choice(n, 150, replace=False)
        matrix[np.ix_(rows, body)] = True
    label = np.zeros(n, dtype=bool)
    for body in planted:
        label |= matrix[:, body].all(axis=1)
    return DenseFeatures(matrix), label, planted


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_planted_schemas_are_recovered_exactly(seed):
    features, label, planted = planted_problem(seed)
    positives, negatives = np.flatnonzero(label), np.flatnonzero(~label)
    learned, stats = learn_conjunctions(
        features, [np.array([p]) for p in positives], np.ones(len(positives)), negatives
    )
    assert sorted(c.features for c in learned) == sorted(planted)
    assert stats.unexplained_bags == 0


def scenery_problem():
    """Feature 0: the paddle beside the target; 1: the target empty; 2: the floor far below
    (always there in training, also when the ball is in the target); 3: the ball in the target;
    4: a wall in the target. The target turns paddle unless it is the wall. Six rows have
    neither 1 nor 3 (something unseen in the target): only the floor explains them."""
    positive = [[0, 1, 2]] * 100 + [[0, 3, 2]] * 5 + [[0, 2]] * 6
    rows = positive + [[0, 4]] * 50 + [[1, 2]] * 300 + [[3, 2]] * 30  # the paddle is rarest
    matrix = np.zeros((len(rows), 5), dtype=bool)
    for i, on in enumerate(rows):
        matrix[i, on] = True
    label = np.zeros(len(rows), dtype=bool)
    label[: len(positive)] = True
    return DenseFeatures(matrix), label


def test_priced_scenery_gives_way_to_a_local_literal_that_loses_little_coverage():
    features, label = scenery_problem()
    positives, negatives = np.flatnonzero(label), np.flatnonzero(~label)
    bags = [np.array([p]) for p in positives]

    def learned(floor_price: float):
        price = np.array([0.0, 0.0, floor_price, 0.0, 0.0])
        far = np.array([1.0, 1.0, 1.04, 1.0, 1.0])  # as the learner's, a little per cell
        found, stats = learn_conjunctions(
            features, bags, np.ones(len(bags)), negatives, feature_cost=far, layout_cost=price
        )
        assert stats.unexplained_bags == 0
        return sorted(c.features for c in found)

    assert learned(0.0) == [(0, 2)]  # free, the floor covers everything at once
    # the floor would cost 0.2 of the 111 positives, `empty` loses 11 of them: empty, and the
    # rows it misses get their own schemas (the floor only where nothing else separates)
    assert learned(0.2) == [(0, 1), (0, 2), (0, 3)]
    assert learned(0.05) == [(0, 2)]  # a price below the coverage lost is paid


def tie_problem(near: int, far: int):
    """Feature 0: the ball about to enter the target (the anchor); ``near``: the floor just
    below the target; ``far``: the paddle's colour two cells away, there in Mini's data on as
    many floor entries as the floor (the explorer's balls pass just beside the paddle).
    Either separates the target's positives from its negatives."""
    rows = [[0, near, far]] * 5 + [[0, near]] * 2 + [[0, far]] * 2
    n_positive = len(rows)
    rows += [[0]] * 20 + [[near, far]] * 50 + [[near]] * 40 + [[far]] * 40
    matrix = np.zeros((len(rows), 3), dtype=bool)
    for i, on in enumerate(rows):
        matrix[i, on] = True
    label = np.zeros(len(rows), dtype=bool)
    label[:n_positive] = True
    return DenseFeatures(matrix), label


@pytest.mark.parametrize("near, far", [(1, 2), (2, 1)])
def test_of_two_literals_that_separate_as_well_the_nearer_one_is_taken(near, far):
    features, label = tie_problem(near, far)
    positives, negatives = np.flatnonzero(label), np.flatnonzero(~label)
    cost = np.ones(3)
    cost[near], cost[far] = 1.01, 1.04  # as the learner's: 1 plus a little per cell of distance
    found, _ = learn_conjunctions(
        features,
        [np.array([p]) for p in positives],
        np.ones(len(positives)),
        negatives,
        feature_cost=cost,
        min_support=3,  # what the other literal would cover alone is too rare to keep
    )
    assert [c.features for c in found] == [tuple(sorted((0, near)))]


def test_row_sums_taken_in_blocks_equal_the_whole_product(monkeypatch):
    rng = np.random.default_rng(3)
    matrix, values = rng.random((1000, 37)) < 0.3, rng.random(37)
    whole = matrix.astype(np.float64) @ values
    monkeypatch.setattr(greedy, "PATTERN_BLOCK", 37 * 64)  # 64 rows a block
    assert np.allclose(greedy._row_sums(matrix, values), whole, rtol=0, atol=1e-12)
    assert greedy._row_sums(matrix[:0], values).shape == (0,)


def test_multiple_instance_bags_are_explained_by_one_row_each():
    features, label, _ = planted_problem(3)
    rng = np.random.default_rng(0)
    positives, negatives = np.flatnonzero(label), np.flatnonzero(~label)
    # each positive hides in a bag with negatives... that are not negatives of the target
    spare = rng.permutation(negatives)[: 2 * len(positives)].reshape(-1, 2)
    bags = [np.array([p, *s]) for p, s in zip(positives, spare, strict=True)]
    remaining = np.setdiff1d(negatives, spare.ravel())
    learned, _ = learn_conjunctions(features, bags, np.ones(len(bags)), remaining)
    everything = np.arange(features.n_rows)
    fires = np.zeros(features.n_rows, dtype=bool)
    for c in learned:
        fires |= holds(features, everything, c.features)
    assert not fires[remaining].any()  # zero false positives
    assert all(fires[bag].any() for bag in bags)  # every bag explained


@pytest.mark.parametrize("whole_weights", [True, False])
def test_the_anchor_search_finds_the_best_ratio_and_the_first_on_ties(whole_weights):
    rng = np.random.default_rng(5)
    # features of very different rarity, many duplicated columns (ties)
    base = rng.random((3000, 40)) < np.geomspace(0.002, 0.9, 40)
    features = DenseFeatures(np.concatenate([base, base[:, ::3]], axis=1))
    for trial in range(30):
        rows = np.sort(rng.choice(3000, 400, replace=False))
        weights = rng.integers(1, 4, size=len(rows)).astype(np.float64)
        if not whole_weights:
            weights /= rng.integers(1, 4, size=len(rows))
        active = np.flatnonzero(features.matrix[rows[trial]])
        positives = _Positives(
            rows, weights, np.arange(len(rows)), weights, 0.0, exact_sums=whole_weights
        )
        at, with_anchor = _anchor(features, active, positives)
        present = features.matrix[np.ix_(rows, active)]
        ratio = (weights @ present) / (features.totals()[active] + 1.0) ** ANCHOR_RARITY
        assert at == int(np.argmax(ratio))
        assert np.array_equal(with_anchor, np.flatnonzero(present[:, at]))


@pytest.mark.parametrize("budget", [None, 1])
def test_window_features_read_the_cell_types_attributes(mini_learner, monkeypatch, budget):
    f = mini_learner.features
    if budget is not None:  # every rare-row index evicted as soon as another is built
        monkeypatch.setattr(features_module, "RARE_ROWS_BUDGET", budget)
        monkeypatch.setattr(features_module, "RARE_ROWS_SHARE", 0.0)
        ds = mini_learner.dataset
        f = WindowFeatures(ds.windows, ds.actions, ds.type_attrs, len(ACTIONS))
    rng = np.random.default_rng(0)
    rows = np.sort(rng.choice(f.n_rows, 400, replace=False))
    # the features of a few rows (present: rare and common ones) and some absent ones
    features = np.union1d(
        np.concatenate([f.active(int(r)) for r in rows[:3]]),
        rng.choice(f.n_features, 100, replace=False),
    )
    got = f.values(rows, features)
    windows = f.windows.full()
    for j, feature in enumerate(features.tolist()):
        if feature >= f.n_cell_features:
            everywhere = f.actions == feature - f.n_cell_features
        else:
            k, a = divmod(feature, f.n_attributes)
            everywhere = f.type_attrs[windows[:, k], a]
        assert np.array_equal(got[:, j], everywhere[rows])
        assert np.array_equal(f.rows_with(feature, among=rows), rows[everywhere[rows]])
        assert np.array_equal(f.rows_with(feature), np.flatnonzero(everywhere))
    assert budget is None or len(f._rare) == 1


def test_a_rare_row_index_returns_the_rows_of_its_rare_types_across_blocks():
    rng = np.random.default_rng(3)
    n = 3 * 65536 + 1234  # rows in several 65536-row blocks
    column = rng.choice(6, n, p=[0.9, 0.04, 0.03, 0.02, 0.008, 0.002]).astype(np.uint16)
    index = features_module._RareRows(column, 7, share=20)  # rare: fewer than n / 20 rows
    assert index.rows_of(np.array([0])) is None and index.rows_of(np.array([0, 3])) is None
    for types in ([1], [5], [6], [2, 4], [1, 3, 5]):
        expected = np.flatnonzero(np.isin(column, types))
        assert np.array_equal(index.rows_of(np.array(types)), expected)


@pytest.fixture(scope="module")
def mini_learner():
    dataset = collect_rows("mini", 800, seed=1, deterministic=True)
    return Learner(dataset, vocabulary_of("mini"), ACTIONS)


def test_static_scenery_is_priced_by_its_distance_beyond_the_adjacent_cells(mini_learner):
    learner = mini_learner
    vocabulary = learner.vocabulary
    n_cells = len(learner.distance)
    price = learner.layout_cost[: n_cells * len(vocabulary)].reshape(n_cells, -1)
    floor, ball = vocabulary.index("floor"), vocabulary.index("ball")
    assert np.allclose(price[:, floor], learner.LAYOUT_COST * np.maximum(learner.distance - 1, 0))
    assert price[learner.distance == 1, floor].max() == 0  # the floor just below is free
    assert price[learner.distance > 1, floor].min() > 0
    assert not price[:, ball].any()  # what moves is never priced
    assert not learner.layout_cost[n_cells * len(vocabulary) :].any()  # nor the actions


def test_no_learned_schema_fires_on_a_training_negative(mini_learner):
    learner = mini_learner
    vocabulary = learner.vocabulary
    checked = 0
    for name in (
        "ball",
        "moving[1,1]",
        "paddle[0,0]",
        "paddle[22,3]",
        "red",
        "empty",
        "brick[0,3]",
    ):
        a = vocabulary.index(name)
        off, on = learner.learn_attribute(a)
        label, clear, _ = learner.dataset.labels(a)
        current = learner.dataset.current(a)
        rows = np.arange(learner.dataset.n_rows)
        for conjunction in off.raw:
            fires = holds(learner.features, rows, conjunction.features)
            assert not (fires & current & clear & label).any()
            checked += 1
        for conjunction in on.raw:
            fires = holds(learner.features, rows, conjunction.features)
            assert not (fires & clear & ~label).any()
            checked += 1
    assert checked > 10


def far_touch_dataset():
    """A 1 x 9 world of [empty, ball, part]: the part at column 4 vanishes when the ball is three
    cells from it, beyond the narrow window (radius 1) but inside the wide one (3)."""
    rng = np.random.default_rng(0)
    store = RowStore(3, np.zeros(3, dtype=bool), Window(radius=1, wide_x=3), 1, [0, 0, 1])
    for _ in range(200):
        ball = int(rng.choice([c for c in range(9) if c != 4]))
        state = np.zeros((3, 1, 9), dtype=bool)
        state[0], state[1, 0, ball], state[2, 0, 4] = True, True, True
        state[0, 0, [ball, 4]] = False
        after = state.copy()
        if abs(ball - 4) == 3:
            after[2, 0, 4], after[0, 0, 4] = False, True
        store.start_episode(state)
        store.add(0, after, 0)
    return store.dataset()


def test_a_schema_reading_the_wide_window_only_fires_on_object_parts():
    learner = Learner(far_touch_dataset(), ["empty", "ball", "part"], ["noop"])
    n_attributes, centre = 3, learner.dataset.centre
    narrow = learner.dataset.window.narrow_size
    _, on = learner.learn_attribute(0)  # empty: on where the part vanished
    assert on.raw and on.unexplained == 0
    for conjunction in on.raw:
        cells, attributes = np.divmod(np.array(conjunction.features), n_attributes)
        cell_feature = np.array(conjunction.features) < learner.features.n_cell_features
        assert (cells[cell_feature] >= narrow).any()  # it reads the ball three cells away
        assert learner.only_on_parts[attributes[cell_feature & (cells == centre)]].any()
    assert learner.only_on_parts.tolist() == [False, False, True]


def run_learn_cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "schemalang", "learn", *args, "--quiet"],
        capture_output=True,
        text=True,
        timeout=900,
        **kwargs,
    )


LEARN_ARGS = ("mini", "--frames", "700", "--seed", "4", "--deterministic")


@pytest.fixture(scope="module")
def learned_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("model") / "mini.schema"
    result = run_learn_cli(*LEARN_ARGS, "-o", str(out))
    assert result.returncode == 0, result.stderr
    return out


def test_same_seed_gives_a_byte_identical_file(learned_model, tmp_path):
    again = tmp_path / "again.schema"
    result = run_learn_cli(*LEARN_ARGS, "-o", str(again), "--workers", "1")
    assert result.returncode == 0, result.stderr
    assert again.read_bytes() == learned_model.read_bytes()
    program = schemalang.load(again)  # a valid, checked program: none sets a derived one
    assert len(program.schemas) > 50
    # computed from other attributes of the cell, not learned
    assert [(kind, key) for kind, key, _ in program.derived()] == [
        ("absence", "empty"),
        ("presence", "brick_pixel"),
    ]
    assert all(s.meta("support") is not None for s in program.schemas)


def test_a_killed_run_resumes_to_the_same_file(learned_model, tmp_path):
    out = tmp_path / "resumed.schema"
    progress = tmp_path / "resumed.schema.ckpt" / "targets.json"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "schemalang",
            "learn",
            *LEARN_ARGS,
            "-o",
            str(out),
            "--quiet",
            "--workers",
            "1",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and process.poll() is None:
        if progress.exists() and len(json.loads(progress.read_text() or "{}")) >= 3:
            break
        time.sleep(0.05)
    assert process.poll() is None, "the run finished before it could be interrupted"
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert not out.exists()
    result = run_learn_cli(*LEARN_ARGS, "-o", str(out), "--resume")
    assert result.returncode == 0, result.stderr
    assert out.read_bytes() == learned_model.read_bytes()
    assert not progress.parent.exists()


def test_resume_refuses_a_checkpoint_of_another_job(tmp_path):
    out = tmp_path / "m.schema"
    ckpt = tmp_path / "m.schema.ckpt"
    ckpt.mkdir()
    (ckpt / "job.json").write_text(json.dumps({"env": "standard"}))
    result = run_learn_cli(*LEARN_ARGS, "-o", str(out), "--resume")
    assert result.returncode == 3 and "different job" in result.stderr


def test_learned_mini_model_predicts_ball_paddle_and_motion(learned_model):
    network = schemalang.compile_program(schemalang.load(learned_model), vocabulary_of("mini"))
    report = score(network, "mini", 400, seed=77, deterministic=True)
    assert report.transitions > 300
    # 700 frames only (the test must stay quick): the paddle is learned completely, the ball's
    # flight partly (bench/learn.py measures larger budgets); precision must hold regardless.
    checked = 0
    for name, counts in report.attributes.items():
        if counts.tp + counts.fn < 20:
            continue
        if name.startswith("paddle["):
            assert counts.precision >= 0.99 and counts.recall >= 0.95, (name, counts)
            checked += 1
        elif name.startswith("moving[") or name == "ball":
            assert counts.precision is None or counts.precision >= 0.97, (name, counts)
            assert name != "ball" or counts.recall >= 0.4, (name, counts)
            checked += 1
    assert checked > 50


def test_score_cli_reports_json(learned_model):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "schemalang",
            "score",
            str(learned_model),
            "mini",
            "--frames",
            "100",
            "--deterministic",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["transitions"] > 90 and "ball" in report["attributes"]
