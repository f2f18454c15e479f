"""The SAT planner against brute force: every action sequence rolled out with ``predict``."""

import gc
import itertools
import time
import weakref
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from pysat.formula import CNF
from pysat.solvers import Solver
from schemalang.solver.plan import Planner, Problem, Status
from schemalang.solver.rollout import (
    FiringsTracker,
    Imagination,
    KeptRollouts,
    same_entries,
)
from schemalang.solver.rollout import rollout as incremental_rollout
from schemalang.solver.sat import SOLVERS, SatSolver
from schemalang.solver.unroll import EffectiveFirings, Firings, Unrolled, prev_vars
from schemalang.solver.work import WorkBudget

from schemalang import compile_program, parse
from schemalang import nodes as N
from schemalang.errors import UsageError
from schemalang.network import DEACTIVATE

DECLS = (
    "attribute a, b, wall\naction noop, left, right\nreward r = +1\nreward pain = -1\n"
    "reward bonus = +2\n"
)
KEYS = ["a", "b", "wall"]
ACTIONS = ["noop", "left", "right"]


def drawn_body(draw, offsets: st.SearchStrategy[int]) -> str:
    """A schema body of one to three literals on the attributes, at ``offsets``."""
    body = {
        (draw(st.sampled_from(KEYS)), draw(offsets), draw(offsets))
        for _ in range(draw(st.integers(1, 3)))
    }
    return " & ".join(f"{n}@({dx},{dy})" for n, dx, dy in sorted(body))


@st.composite
def problems(draw, derived: bool | None = None):
    """A random program, state and horizon; ``derived`` True: wall is a derived attribute and
    a reward reads it (None: either)."""
    lines = []
    for k in range(draw(st.integers(1, 9))):
        text = drawn_body(draw, st.integers(-1, 1))
        if draw(st.integers(0, 2)):
            text += " & " + draw(st.sampled_from(ACTIONS))
        head = draw(
            st.sampled_from(["a", "b", "not a", "not b", "reward r", "reward pain", "reward bonus"])
        )
        lines.append(f"schema s{k}: {text} -> {head}")
    outside = draw(st.sampled_from(["", "outside wall\n", "outside a\n"]))
    # wall is no schema's head: it may be derived from a and b
    if derived is None:
        derived = draw(st.booleans())
    if derived:
        kinds = [
            "absence wall\n",
            "absence wall: a\n",
            "presence wall: a, b\n",
            "presence wall: b\n",
        ]
        outside += draw(st.sampled_from(kinds))
        dx, dy = draw(st.integers(-1, 1)), draw(st.integers(-1, 1))
        other = draw(st.sampled_from(["", " & a", " & b@(1,0)", " & right"]))
        lines.append(f"schema w: wall@({dx},{dy}){other} -> reward r")
    program = parse(DECLS + outside + "\n".join(lines) + "\n")
    h, w = draw(st.integers(1, 3)), draw(st.integers(1, 4))
    bits = draw(st.lists(st.booleans(), min_size=3 * h * w, max_size=3 * h * w))
    horizon = draw(st.integers(1, 5))
    return program, np.array(bits).reshape(3, h, w), horizon


def brute_force(network, state, horizon):
    """(actions, positive-reward steps, penalty steps) for every action sequence."""
    return [
        (actions, *rollout(network, state, actions)[1:])
        for actions in itertools.product(ACTIONS, repeat=horizon)
    ]


def rollout(network, state, actions):
    states, pos, neg = [state], [], []
    for t, action in enumerate(actions, start=1):
        nxt, rewards = network.predict(states[-1], action)
        states.append(nxt)
        if rewards[network.reward_values > 0].any():
            pos.append(t)
        if rewards[network.reward_values < 0].any():
            neg.append(t)
    return states, pos, neg


def vanish_steps(network, state, actions, watched, upto=None):
    """The steps (up to ``upto``) at which the last true entry of the ``watched`` attribute
    ids turns false with no reward, by ``predict``."""
    steps, s = [], state
    for t, action in enumerate(actions[:upto], start=1):
        nxt, rewards = network.predict(s, action)
        if s[watched].any() and not nxt[watched].any() and not rewards.any():
            steps.append(t)
        s = nxt
    return tuple(steps)


def check_model_matches_rollout(problem, network, state, actions):
    """Every entry the solver reasoned about has the value ``predict`` gives it."""
    states, _, _ = rollout(network, state, actions)
    for t in range(1, len(actions) + 1):
        flat, values = problem.model_entries(t)
        assert np.array_equal(states[t].reshape(-1)[flat], values), f"step {t}"


SETTINGS = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(problems(), st.data())
def test_the_incremental_rollout_is_predict_step_by_step(case, data):
    program, state, horizon = case
    network = compile_program(program)
    actions = data.draw(st.lists(st.sampled_from(ACTIONS), min_size=horizon, max_size=3 * horizon))
    states, rewards = incremental_rollout(network, state, actions)
    s = state
    for t, action in enumerate(actions, start=1):
        s, r = network.predict(s, action)
        assert np.array_equal(states[t], s), f"state at step {t}"
        assert np.array_equal(rewards[t - 1], r), f"rewards at step {t}"
    first = next((t for t, r in enumerate(rewards, start=1) if r.any()), len(actions))
    cut_states, cut_rewards = incremental_rollout(network, state, actions, until_reward=True)
    assert len(cut_rewards) == first and len(cut_states) == first + 1
    assert all(np.array_equal(a, b) for a, b in zip(cut_rewards, rewards[:first], strict=False))
    assert np.array_equal(cut_states[-1], states[first])
    negative = network.reward_values < 0  # a mask: only those rewards end it
    until_penalty = next(
        (t for t, r in enumerate(rewards, start=1) if r[negative].any()), len(actions)
    )
    _, penalty_cut = incremental_rollout(network, state, actions, until_reward=negative)
    assert len(penalty_cut) == until_penalty


@SETTINGS
@given(problems(), st.data())
def test_plays_that_share_their_beginnings_reward_as_rollouts_from_scratch(case, data):
    """An imagination replays sequences in any order, each rewound to where it parts from the
    last: every play's rewards are a fresh rollout's, and the state ends as that play left it."""
    program, state, horizon = case
    network = compile_program(program)
    imagination = Imagination(network, state)
    stops = st.sampled_from([False, True, network.reward_values < 0])
    actions = st.lists(st.sampled_from(ACTIONS), max_size=3 * horizon)
    plan: list[str] = []
    for _ in range(data.draw(st.integers(1, 6))):
        # a fresh plan, or the last one with a stretch replaced (moves k times, then idling,
        # for the next k): where the world ignores the difference, the tails are shared
        i = data.draw(st.integers(0, len(plan)))
        fresh = data.draw(st.booleans())
        plan = data.draw(actions) if fresh else plan[:i] + data.draw(actions) + plan[i + 3 :]
        until = data.draw(stops)
        _, expected = incremental_rollout(network, state, plan, until_reward=until)
        played = imagination.play(plan, until)
        assert len(played) == len(expected)
        assert all(np.array_equal(a, b) for a, b in zip(played, expected, strict=True))
        # the state is the one after the path (the play, or more that it shares)
        states, _ = incremental_rollout(network, state, imagination.path)
        assert np.array_equal(imagination.flat[:-2].reshape(state.shape), states[-1])


@SETTINGS
@given(problems(), st.data())
def test_kept_rollouts_answer_as_rollouts_from_scratch(case, data):
    """Questions read from a kept play (shorter, or stopping at more rewards) and questions
    played afresh both give a fresh rollout's rewards."""
    program, state, horizon = case
    network = compile_program(program)
    negative = network.reward_values < 0
    reach = data.draw(st.integers(1, 3 * horizon))
    kept = KeptRollouts(Imagination(network, state), 0, reach, negative)
    untils = st.sampled_from([False, True, negative, network.reward_values > 0])
    for _ in range(data.draw(st.integers(1, 8))):
        actions = data.draw(st.lists(st.integers(0, 2), max_size=horizon + 2))
        limit, until = data.draw(st.integers(0, 3 * horizon)), data.draw(untils)
        answer = kept.play(actions, limit, until, keep=data.draw(st.booleans()))
        played = actions + [0] * (limit - len(actions))
        _, expected = incremental_rollout(network, state, played, until_reward=until)
        assert len(answer) == len(expected)
        assert all(np.array_equal(a, b) for a, b in zip(answer, expected, strict=True))


@SETTINGS
@given(problems(), st.data())
def test_a_rollout_marks_where_a_watched_object_vanishes_unrewarded(case, data):
    program, state, horizon = case
    network = compile_program(program)
    actions = data.draw(st.lists(st.sampled_from(ACTIONS), min_size=1, max_size=3 * horizon))
    _, plain = incremental_rollout(network, state, actions)
    _, watched = incremental_rollout(network, state, actions, vanishing=(0,))
    marked = tuple(t for t, r in enumerate(watched, start=1) if r[-1])
    assert marked == vanish_steps(network, state, actions, [0])
    assert all(np.array_equal(w[:-1], p) for w, p in zip(watched, plain, strict=True))


@given(st.integers(0, 40), st.data())
def test_flat_states_compare_equal_exactly_when_every_entry_does(size, data):
    a = np.array(data.draw(st.lists(st.booleans(), min_size=size, max_size=size)), dtype=bool)
    b = a.copy()
    assert same_entries(a, b)
    if size:
        b[data.draw(st.integers(0, size - 1))] ^= True  # also in the tail beyond the last 8
        assert not same_entries(a, b)
    assert not same_entries(a, np.append(a, False))


@SETTINGS
@given(problems(), st.data())
def test_a_rollout_gives_the_same_states_in_any_order_of_access(case, data):
    program, state, horizon = case
    network = compile_program(program)
    actions = data.draw(st.lists(st.sampled_from(ACTIONS), min_size=1, max_size=2 * horizon))
    states, _ = incremental_rollout(network, state, actions)
    expected = [state]
    for action in actions:
        expected.append(network.predict(expected[-1], action)[0])
    assert len(states) == len(expected)
    order = data.draw(st.permutations(range(len(expected))))
    for i in order:  # backwards and forwards, each a fresh array the caller may change
        assert states.matches(i, expected[i]), f"state {i}"
        other = expected[i].copy()
        other.reshape(-1)[data.draw(st.integers(0, other.size - 1))] ^= True
        assert not states.matches(i, other), f"state {i} with an entry flipped"
        got = states[i]
        assert np.array_equal(got, expected[i]), f"state {i}"
        got[...] = ~got
    assert all(np.array_equal(a, b) for a, b in zip(states[1:], expected[1:], strict=True))
    assert np.array_equal(states[-1], expected[-1])
    n = data.draw(st.integers(1, len(expected)))
    head = states.head(n)
    assert len(head) == n and np.array_equal(head[n - 1], expected[n - 1])


@SETTINGS
@given(problems())
def test_each_layer_counts_the_entries_true_whatever_the_actions(case):
    """The per-attribute counts the unrolling carries from layer to layer are those of its
    "must" state (what the vanishing literals read instead of scanning the layer)."""
    program, state, horizon = case
    network = compile_program(program)
    unrolled = Unrolled(network, state, horizon)
    for t in range(1, horizon + 1):
        unrolled.extend(t)
        must = unrolled._must[:-2].reshape(len(network.attributes), -1)
        assert unrolled.layers[t].must_count.tolist() == must.sum(axis=1).tolist()


def folded_clauses_recounted(unrolled, n_actions):
    """The clauses after folding, counted from the steps' arrays (what the kernel sums)."""
    total = 0
    for t, step in enumerate(unrolled.steps):
        total += 1 + n_actions * (n_actions - 1) // 2 if n_actions else 0
        total += int((step.g_lits >= 0).sum()) + int((step.g_action >= 0).sum())
        total += step.g_var.size
        prev_var = prev_vars(step, unrolled.layers[t].var)
        own = (step.stay > 0) & (step.stay != prev_var)
        n_p = np.diff(step.p_ptr)
        total += int((own & (prev_var > 0)).sum()) + int(n_p[own].sum()) + int(own.sum())
        total += step.h_idx.size + int((step.stay > 0).sum()) + step.stay.size
        total += step.a_idx.size
        total += sum(g.size + 1 for g in step.reward_groundings if g.size)
    return total


@SETTINGS
@given(problems(), problems())
def test_unrollings_stepped_in_turn_equal_unrollings_stepped_alone(case, other):
    """Unrollings in one thread share the step kernel's work arrays: stepping two in turn
    gives what each gives alone, and the clause count after folding is the steps' own."""
    network = compile_program(case[0])
    other_network = compile_program(other[0])
    other_state = np.zeros_like(case[1])  # the same size, so the scratch is shared
    other_state[: min(3, other[1].shape[0])] = True
    alone = Unrolled(network, case[1], case[2])
    alone.extend(case[2])
    mixed, second = Unrolled(network, case[1], case[2]), Unrolled(other_network, other_state, 5)
    for t in range(1, case[2] + 1):
        second.extend(t)
        mixed.extend(t)
    for a, b in zip(alone.steps, mixed.steps, strict=True):
        assert np.array_equal(a.g_lits, b.g_lits) and np.array_equal(a.stay, b.stay)
        assert np.array_equal(a.p_idx, b.p_idx) and np.array_equal(a.a_idx, b.a_idx)
    assert [x.unknown.tolist() for x in alone.layers] == [x.unknown.tolist() for x in mixed.layers]
    assert mixed.folded_clauses == folded_clauses_recounted(mixed, len(network.actions))
    var_of, flags, next_of, cell_mark, cell_slot = mixed._scratch.arrays
    assert (var_of == -1).all() and not flags.any() and (next_of == -1).all()
    assert not cell_mark.any() and (cell_slot == -1).all()


@SETTINGS
@given(problems(), st.sampled_from([Firings, EffectiveFirings]), st.data())
def test_firings_carried_from_state_to_state_equal_a_fresh_evaluation(case, kind, data):
    program, state, _ = case
    network = compile_program(program)
    bits = st.lists(st.booleans(), min_size=state.size, max_size=state.size)
    tracker = FiringsTracker(network, kind)
    for _ in range(3):
        tracker.at(state)
        state = np.array(data.draw(bits)).reshape(state.shape)
        carried, fresh = tracker.at(state), kind(network, state)
        assert np.array_equal(carried.keys, fresh.keys)
        assert np.array_equal(carried.lits, fresh.lits)
        # a rollout or a plan that starts from the carried firings sees the same world
        states, _ = incremental_rollout(network, state, ["left", "noop"], carried)
        assert np.array_equal(states[1], network.predict(state, "left")[0])


@st.composite
def wide_problems(draw):
    """A random program with literals up to 9 cells apart and a sparse state on a screen up
    to 20 x 20 cells, where :func:`problems` has tiny screens and dense states."""
    lines = []
    for k in range(draw(st.integers(1, 6))):
        text = drawn_body(draw, st.integers(-9, 9))
        head = draw(st.sampled_from(["a", "b", "not a", "not b", "reward r"]))
        lines.append(f"schema s{k}: {text} -> {head}")
    program = parse(DECLS + draw(st.sampled_from(["", "outside wall\n"])) + "\n".join(lines))
    height, width = draw(st.integers(9, 20)), draw(st.integers(9, 20))
    return program, sparse_state(draw, (3, height, width))


def sparse_state(draw, shape: tuple[int, int, int]) -> np.ndarray:
    """A state with a few true entries anywhere."""
    state = np.zeros(shape, dtype=bool)
    for a, r, c in draw(st.lists(st.tuples(*(st.integers(0, n - 1) for n in shape)), max_size=40)):
        state[a, r, c] = True
    return state


@SETTINGS
@given(wide_problems(), st.sampled_from([Firings, EffectiveFirings]), st.data())
def test_firings_carried_across_a_wide_screen_equal_a_fresh_evaluation(case, kind, data):
    """Carried firings equal fresh ones wherever on a wide screen a few entries change, with
    gates and literals far from the entry that changed."""
    program, state = case
    network = compile_program(program)
    tracker = FiringsTracker(network, kind)
    tracker.at(state)
    for _ in range(3):
        state = state.copy()
        state[sparse_state(data.draw, state.shape)] ^= True  # a few entries flip
        carried, fresh = tracker.at(state), kind(network, state)
        assert np.array_equal(carried.keys, fresh.keys)
        assert np.array_equal(carried.lits, fresh.lits)


@SETTINGS
@given(problems())
def test_effective_firings_are_the_firings_less_deactivations_of_false_entries(case):
    program, state, _ = case
    network = compile_program(program)
    every, kept = Firings(network, state), EffectiveFirings(network, state)
    schema, cell = np.divmod(every.keys, every.cells)
    head = network.head_index[schema] * every.cells + cell
    idle = (network.head_kind[schema] == DEACTIVATE) & ~state.reshape(-1)[head]
    assert np.array_equal(kept.keys, every.keys[~idle])


# a left at step 1 may turn on a at the wall, whose certain deactivation then turns it off
UNKNOWN_THEN_OFF = (
    parse(
        DECLS + "schema s0: b@(1,0) & left -> a\nschema s1: wall -> not a\nschema s2: b -> not b\n"
    ),
    np.array([[[0, 0]], [[0, 1]], [[1, 0]]], dtype=bool),
    3,
)


@SETTINGS
@given(problems())
@example(UNKNOWN_THEN_OFF)
def test_an_unrolling_from_the_effective_firings_folds_as_one_from_every_firing(case):
    program, state, horizon = case
    network = compile_program(program)
    every = Unrolled(network, state, horizon, firings=Firings(network, state))
    effective = Unrolled(network, state, horizon)  # the effective firings by default
    every.extend(horizon)
    effective.extend(horizon)
    for a, b in zip(every.layers, effective.layers, strict=True):
        assert np.array_equal(a.unknown, b.unknown) and np.array_equal(a.must_count, b.must_count)
    for r in range(len(network.rewards)):
        assert np.array_equal(every.reward_status(r), effective.reward_status(r))
    assert effective.firings_seen <= every.firings_seen
    assert effective.folded_clauses == folded_clauses_recounted(effective, len(network.actions))


@SETTINGS
@given(problems(), st.sampled_from(["g4", "cd195", "m22"]))
def test_earliest_reward_equals_brute_force(case, solver):
    program, state, horizon = case
    network = compile_program(program)
    runs = brute_force(network, state, horizon)
    firsts = [pos[0] for _, pos, _ in runs if pos]
    with Planner(network, horizon=horizon, solver=solver).problem(state) as problem:
        result = problem.earliest()
        if not firsts:
            assert result.status is Status.UNREACHABLE
            return
        assert result.status is Status.REACHABLE
        assert result.step == min(firsts)
        assert result.earliest_possible <= result.step
        assert len(result.actions) == result.step
        _, pos, _ = rollout(network, state, result.actions)
        assert pos and pos[0] == result.step
        check_model_matches_rollout(problem, network, state, result.actions)


@SETTINGS
@given(problems(derived=True))
def test_a_derived_attribute_is_planned_with_as_predict_computes_it(case):
    program, state, horizon = case
    network = compile_program(program)
    firsts = [pos[0] for _, pos, _ in brute_force(network, state, horizon) if pos]
    with Planner(network, horizon=horizon).problem(state) as problem:
        result = problem.earliest()
        assert result.step == (min(firsts) if firsts else None)
        if firsts:
            check_model_matches_rollout(problem, network, state, result.actions)


def test_an_absence_is_the_nor_and_a_presence_the_or_of_its_members():
    text = (
        "attribute a, b, wall\naction noop, left\nreward r = +1\nabsence wall\n"
        "schema s0: a -> not a\nschema s1: a & left -> b\n"
    )
    state = np.zeros((3, 1, 2), dtype=bool)
    state[0, 0, 1] = state[2, 0, 0] = True  # wall | a
    for body, reachable in (("wall@(1,0)", True), ("wall@(1,0) & b@(1,0)", False)):
        network = compile_program(parse(text + f"schema s2: {body} -> reward r\n"))
        assert network.derived[0].members.tolist() == [0, 1]  # every other attribute
        with Planner(network, horizon=3).problem(state) as problem:
            result = problem.earliest()
        assert result.reachable is reachable, body
        if reachable:  # a left makes b, and b rules wall out
            assert result.step == 2 and result.actions[0] == "noop"
    after, _ = network.predict(state, "left")
    assert after[:, 0, 1].tolist() == [False, True, False]
    assert after[:, 0, 0].tolist() == [False, False, True]
    # with members listed, only they rule it out: b at cell 1 no longer does
    network = compile_program(parse(text.replace("absence wall", "absence wall: a")))
    after, _ = network.predict(state, "left")
    assert after[:, 0, 1].tolist() == [False, True, True]
    network = compile_program(parse(text.replace("absence wall", "presence wall: b")))
    after, _ = network.predict(state, "left")
    assert after[:, 0, 1].tolist() == [False, True, True]
    assert after[:, 0, 0].tolist() == [False, False, False]
    text = text.replace("absence wall", "presence wall: b") + "schema s2: wall@(1,0) -> reward r\n"
    with Planner(compile_program(parse(text)), horizon=3).problem(state) as problem:
        result = problem.earliest()
    assert result.step == 2 and result.actions[0] == "left"  # b, hence wall, at cell 1


@SETTINGS
@given(problems(), st.sampled_from([(), ("a",), ("a", "b")]))
def test_fewest_penalties_keeping_the_reward_equals_brute_force(case, vanishing):
    """Also with attributes whose vanishing unrewarded is minimised second."""
    program, state, horizon = case
    network = compile_program(program)
    watched = [network.attributes.index(n) for n in vanishing]
    runs = brute_force(network, state, horizon)
    firsts = [pos[0] for _, pos, _ in runs if pos]
    planner = Planner(network, horizon=horizon, vanishing=vanishing)
    with planner.problem(state) as problem:
        result = problem.decide()
        if firsts:
            k = considered = min(firsts)
            best = min(
                len([t for t in neg if t <= k]) for _, pos, neg in runs if pos and pos[0] <= k
            )
            assert result.status is Status.REACHABLE and result.step == k
            assert result.considered == k and len(result.penalties) == best
            _, pos, neg = rollout(network, state, result.actions)
            assert pos[0] == k and tuple(t for t in neg if t <= k) == result.penalties
            alive = [
                actions
                for actions, pos, neg in runs
                if pos and pos[0] <= k and len([t for t in neg if t <= k]) == best
            ]
        else:
            # in time order: keep avoided the penalties idling avoids, take those no plan
            # avoids, and stop at the first one idling takes that some plan avoids
            alive, considered = runs, horizon
            idling = next(neg for actions, _, neg in runs if set(actions) == {"noop"})
            for t in range(1, horizon + 1):
                avoiding = [run for run in alive if t not in run[2]]
                if t not in idling:
                    alive = avoiding  # idling is one of them
                elif avoiding:
                    alive, considered = avoiding, t
                    break
            assert result.status is Status.UNREACHABLE and result.considered == considered
            _, _, neg = rollout(network, state, result.actions)
            expected = tuple(t for t in alive[0][2] if t <= considered)
            assert tuple(t for t in neg if t <= considered) == expected == result.penalties
            alive = [actions for actions, _, _ in alive]
        # then the fewest vanishings among the plans that do as well
        fewest = min(len(vanish_steps(network, state, a, watched, considered)) for a in alive)
        vanished = vanish_steps(network, state, result.actions, watched, considered)
        assert vanished == result.vanishings and len(vanished) == (fewest if vanishing else 0)
        for t in result.unavoidable:
            assert all(t in neg for _, _, neg in runs)
        assert result.complete


@settings(max_examples=60, deadline=None)
@given(problems())
def test_exported_dimacs_gives_the_same_answer_in_another_solver(case):
    program, state, horizon = case
    network = compile_program(program)
    with Planner(network, horizon=horizon, solver="g4").problem(state) as problem:
        problem.record_clauses()
        result = problem.earliest()
        text = problem.dimacs()
    with Solver(name="cd195", bootstrap_with=CNF(from_string=text).clauses) as other:
        assert other.solve() == (result.status is Status.REACHABLE)


def phantom_penalty_world():
    """a needs left, b needs right, the penalty needs both: the forward pass allows it at
    every step from t=2, no plan takes it."""
    program = parse(
        "attribute a, b, wall\naction noop, left, right\nreward pain = -1\n"
        "schema s1: wall & left -> a\nschema s2: wall & right -> b\n"
        "schema s3: a & b -> reward pain\n"
    )
    state = np.zeros((3, 1, 1), dtype=bool)
    state[2] = True
    return compile_program(program), state


def test_a_penalty_the_forward_pass_allows_but_no_plan_takes_ends_the_scan_cleanly():
    # the phantom at t=2 is the last penalty in reach, so the scan ends on an UNSAT call
    network, state = phantom_penalty_world()
    result = Planner(network, horizon=2).decide(state)
    assert result.status is Status.UNREACHABLE
    assert len(result.actions) == 2 and result.penalties == () and result.unavoidable == ()


def test_a_penalty_idling_avoids_costs_no_search_and_the_scan_goes_on(monkeypatch):
    """A penalty the forward pass allows and idling avoids (the phantom, and in a game a
    raised paddle moved into the ball's path) is settled by propagation alone, with no probe
    of whether some plan takes it (a "no" can be a long proof; a capped "maybe" stopped the
    scan there): the scan covers the whole horizon and the plan idles."""
    network, state = phantom_penalty_world()
    monkeypatch.setattr(Problem, "SLACK_PROPAGATIONS", 0)
    cut = Planner(network, horizon=3).decide(state, timeout=WorkBudget(1.0))
    assert cut.considered == 3 and cut.complete
    assert cut.actions == ("noop",) * 3 and cut.penalties == ()


def test_penalties_that_idling_avoids_are_not_encoded_until_a_search_needs_them():
    """Idling's rollout says which penalties it takes; where it takes none that a plan could
    avoid, the decision is idling with nothing encoded (each step's cone had been encoded,
    and on Juggling that spent the decision's budget)."""
    network, state = phantom_penalty_world()
    with Planner(network, horizon=3).problem(state) as problem:
        result = problem.avoid_earliest_penalties()
        assert result.actions == ("noop",) * 3 and result.penalties == () and result.complete
        assert result.stats.clauses_emitted == 0 and result.stats.solver_calls == 0


def riding_mark_world():
    """A mark rides right from cell 0 and falls off the end at step 6, a penalty, unless a
    `left` drops it quietly first; a `right` while it rides is a penalty at once."""
    program = (
        "attribute m, wall\naction noop, left, right\nreward pain = -1\noutside wall\n"
        "schema rides: m@(-1,0) & noop -> m\nschema rides_on: m@(-1,0) & right -> m\n"
        "schema leaves: m -> not m\nschema jolts: m & right -> reward pain\n"
        "schema falls: m & wall@(1,0) -> reward pain\n"
    )
    network = compile_program(parse(program), ["m", "wall"])
    state = np.zeros((2, 1, 6), dtype=bool)
    state[0, 0, 0] = True
    return network, state


def test_the_earliest_penalty_idling_takes_is_avoided_past_one_it_avoids():
    """The earliest possible penalty (step 1, a `right`) is one idling avoids: the plan must
    still look on and avoid the fall, which idling takes."""
    network, state = riding_mark_world()
    _, _, idling = rollout(network, state, ["noop"] * 8)
    assert idling == [6]
    result = Planner(network, horizon=8).decide(state)
    assert result.status is Status.UNREACHABLE and result.penalties == ()
    _, _, neg = rollout(network, state, result.actions)
    assert neg == [] and "left" in result.actions[:5]


def test_a_network_with_no_schema_idles_and_rolls_out_unchanged():
    """A program of declarations only (a file being started): nothing ever changes, so the
    plan idles and the rollout keeps the state (the firings' index had crashed on it)."""
    network = compile_program(parse("attribute a, wall\naction noop, go\nreward pain = -1\n"))
    state = np.zeros((2, 2, 3), dtype=bool)
    state[0, 0, 0] = True
    result = Planner(network, horizon=3).decide(state)
    assert result.status is Status.UNREACHABLE and result.actions == ("noop",) * 3
    states, rewards = incremental_rollout(
        network, state, ["go", "noop"], EffectiveFirings(network, state)
    )
    assert all(np.array_equal(s, state) for s in states) and not any(r.any() for r in rewards)


def test_with_no_reward_possible_only_what_the_penalties_need_is_unrolled():
    """No positive reward can ever come (none is declared): the search for one builds nothing,
    and avoiding the fall builds the forward pass to the fall's step 6 only. The plan still
    spans the horizon, as it does when the whole horizon is built first (as a possible reward
    makes the search do); where idling takes no penalty (the phantom), nothing is built."""
    network, state = riding_mark_world()
    with Planner(network, horizon=8).problem(state) as problem:
        lazy = problem.decide()
    with Planner(network, horizon=8).problem(state) as problem:
        problem._rewardable = True
        built = problem.decide()
    assert lazy.stats.unrolled_steps == 6 and built.stats.unrolled_steps == 8
    assert len(lazy.actions) == 8 and lazy.actions == built.actions
    assert (lazy.penalties, lazy.considered, lazy.complete) == (
        built.penalties,
        built.considered,
        built.complete,
    )
    network, state = phantom_penalty_world()
    with Planner(network, horizon=3).problem(state) as problem:
        idle = problem.decide()
    assert idle.actions == ("noop",) * 3 and idle.stats.unrolled_steps == 0 and idle.complete


@SETTINGS
@given(problems())
def test_a_decision_is_the_same_whether_or_not_a_reward_was_looked_for(case):
    """Where no positive reward is possible (the program's are dropped), unrolling only as far
    as the penalties need gives the decision that building the whole horizon first (to look
    for a reward) gives."""
    program, state, horizon = case
    unrewarded = [
        item
        for item in program.items
        if not (isinstance(item, N.Schema) and isinstance(item.head, N.RewardHead))
        or item.head.name == "pain"
    ]
    network = compile_program(replace(program, items=tuple(unrewarded)))
    results = []
    for rewardable in (None, True):
        with Planner(network, horizon=horizon).problem(state) as problem:
            if rewardable:
                problem._rewardable = True
            result = problem.decide()
            results.append((result.status, result.actions, result.penalties, result.considered))
    assert results[0] == results[1]


def test_a_finished_problem_is_freed_without_the_garbage_collector():
    """A decision's unrolling (tens of MB on a game frame) goes when its problem does, not
    at the collector's next full pass: nothing in a problem points back at it."""
    program = parse(DECLS + "schema go: a@(-1,0) & right -> a\nschema hit: a & b -> reward r\n")
    state = np.zeros((3, 1, 6), dtype=bool)
    state[0, 0, 0] = state[1, 0, 4] = True
    planner = Planner(compile_program(program), horizon=6)
    enabled = gc.isenabled()
    gc.disable()
    try:
        with planner.problem(state) as problem:
            problem.record_clauses()
            assert problem.decide().step == 5
            freed = weakref.ref(problem), weakref.ref(problem.unrolled)
        del problem
        assert all(ref() is None for ref in freed)
    finally:
        if enabled:
            gc.enable()


def test_a_tiny_budget_times_out_promptly():
    # a chain that needs the right action at every step, over a wide grid
    program = parse(
        DECLS
        + "schema go: a@(-1,0) & right -> a\nschema leave: a & right -> not a\n"
        + "schema stay_put: a & noop -> a\nschema goal: a & wall -> reward r\n"
    )
    state = np.zeros((3, 1, 60), dtype=bool)
    state[0, 0, 0] = True
    state[2, 0, 59] = True
    network = compile_program(program)
    start = time.perf_counter()
    result = Planner(network, horizon=80).earliest(state, timeout=0.0)
    assert result.status is Status.TIMEOUT and time.perf_counter() - start < 5
    result = Planner(network, horizon=80).earliest(state, timeout=WorkBudget(30))
    assert result.status is Status.REACHABLE and result.step == 60  # 59 moves, then the hit
    assert set(result.actions[:59]) == {"right"}


@settings(max_examples=120, deadline=None)
@given(problems(), st.sampled_from([0.0, 1e-7, 1e-6, 3e-6, 1e-5, 3e-5, 1e-4]))
def test_any_budget_gives_a_plan_whose_reported_losses_are_its_own(case, seconds):
    """Cut anywhere by the budget (the second objective, vanishings, included), a decision
    still reports the penalties and vanishings its plan takes."""
    program, state, horizon = case
    network = compile_program(program)
    planner = Planner(network, horizon=horizon, vanishing=("a",))
    result = planner.decide(state, timeout=WorkBudget(seconds))
    if result.actions and result.considered:
        upto = result.considered
        _, _, neg = rollout(network, state, result.actions)
        assert tuple(t for t in neg if t <= upto) == result.penalties
        watched = [network.attributes.index("a")]
        assert vanish_steps(network, state, result.actions, watched, upto) == result.vanishings


def test_a_work_budget_gives_the_same_answer_however_slow_the_machine():
    """A budget in work (nominal seconds) stops the unrolling and the solver at the same
    point whether each step takes no time or 10 ms: the answer does not depend on the load."""
    network, state = spreading_world()
    answers = []
    for delay in (0.0, 0.01):
        with Planner(network, horizon=400).problem(state) as problem:
            extend = problem.unrolled.extend

            def slow_extend(t, out_of_time=None, extend=extend, problem=problem, delay=delay):
                built = len(problem.unrolled.steps)
                while built < t:
                    time.sleep(delay)
                    if extend(built + 1, out_of_time) == built:
                        break  # the budget stopped it
                    built += 1
                return built

            problem.unrolled.extend = slow_extend
            result = problem.decide(timeout=WorkBudget(0.04))
        answers.append((result.status, result.stats.unrolled_steps, result.actions))
    assert answers[0] == answers[1]
    assert answers[0][0] is Status.TIMEOUT and 0 < answers[0][1] < 30  # 29 steps cost > 0.02
    with Planner(network, horizon=400).problem(state) as problem:
        assert problem.decide(timeout=WorkBudget(1.0)).step == 30


@pytest.mark.parametrize("name", ["g4", "cd195", "m22"])
def test_a_propagation_limit_stops_a_hard_query(name):
    from pysat.examples.genhard import PHP

    with SatSolver(name) as solver:
        solver.add(PHP(9).clauses)  # pigeonhole: unsatisfiable, and hard for CDCL
        start = time.perf_counter()
        assert solver.solve([], propagations=10_000) is None
        assert time.perf_counter() - start < 1 and solver.propagations > 0
    with SatSolver(name) as solver:
        solver.add([[1, 2], [-1, 2], [-2, 3]])
        assert solver.solve([], propagations=10_000) is True


@pytest.mark.parametrize("name", SOLVERS)
def test_a_wall_clock_budget_stops_a_hard_query_in_every_offered_solver(name):
    from pysat.examples.genhard import PHP

    with SatSolver(name) as solver:
        solver.add(PHP(9).clauses)
        start = time.perf_counter()
        assert solver.solve([], budget=0.2) is None
        assert time.perf_counter() - start < 2
        assert solver.solve([], budget=0.0) is None  # answers at once, and can be asked again
    with SatSolver(name) as solver:
        solver.add([[1, 2], [-1, 2], [-2, 3]])
        assert solver.solve([], budget=5.0) is True


@pytest.mark.parametrize("name", ["g4", "m22"])
def test_propagation_checks_a_candidate_without_touching_the_solver(name):
    with SatSolver(name) as solver:
        solver.add([[-1, 2], [-2, 3], [-3, -4], [1, 4]])  # 1 -> 2 -> 3 -> not 4
        assert solver.solve([-1]) is True and solver.true_set() == {4}
        assert solver.propagates([1, 4]) is False  # 1 forces not 4
        assert solver.propagates([1]) is True
        assert solver.has_model and solver.true_set() == {4}  # the last model is kept


def test_unknown_and_unsafe_solvers_are_refused():
    with pytest.raises(UsageError, match="unknown solver"):
        SatSolver("nope")
    with pytest.raises(UsageError, match="ignores assumptions"):
        SatSolver("ks")


def spreading_world():
    """A cell that spreads right under `right`, and a reward at the far wall: 29 steps away."""
    program = parse(
        DECLS + "schema spread: a@(-1,0) & right -> a\nschema goal: a & wall -> reward r\n"
    )
    state = np.zeros((3, 1, 30), dtype=bool)
    state[0, 0, 0] = True
    state[2, 0, 29] = True
    return compile_program(program), state


def test_a_grounding_budget_cuts_the_horizon_instead_of_memory():
    from schemalang.solver.unroll import unroll

    network, state = spreading_world()
    assert unroll(network, state, 40).horizon == 40
    cut = unroll(network, state, 40, max_groundings=50)
    assert 0 < cut.horizon < 40 and cut.requested == 40
    assert sum(s.g_var.size for s in cut.steps) <= 50


def test_a_cut_horizon_is_answered_for_what_was_unrolled():
    network, state = spreading_world()
    assert Planner(network, horizon=40).earliest(state).step == 30
    with Planner(network, horizon=40, max_groundings=50).problem(state) as problem:
        result = problem.decide()
    assert result.stats.requested_horizon == 40 and result.stats.horizon < 30
    assert result.status is Status.UNREACHABLE


def test_queries_unroll_only_as_far_as_they_need():
    network, state = spreading_world()
    with Planner(network, horizon=200).problem(state) as problem:
        result = problem.decide()
    assert result.step == 30 and result.stats.unrolled_steps == 30
    assert result.stats.horizon == 200  # no reward before step 30 is proven, none needed after


def test_the_unrolling_leaves_the_solver_its_share_of_the_budget():
    network, state = spreading_world()
    with Planner(network, horizon=400).problem(state) as problem:
        extend = problem.unrolled.extend

        def slow_extend(t, deadline=None):  # 10 ms a step: the reward at 30 is out of time
            built = len(problem.unrolled.steps)
            while built < t:
                time.sleep(0.01)
                if extend(built + 1, deadline) == built:
                    break  # the deadline stopped it
                built += 1
            return built

        problem.unrolled.extend = slow_extend
        start = time.perf_counter()
        result = problem.earliest(timeout=0.2)
    assert time.perf_counter() - start < 0.4
    assert 0 < result.stats.unrolled_steps < 30
    assert result.status is Status.TIMEOUT  # nothing proven for the horizon asked


def test_a_penalty_is_avoided_early_then_the_plan_idles():
    # b ticks right one cell a step and reaches the wall cell at t=5; there, "a & b" is a
    # penalty at t=6 unless a `right` (any of steps 0..4) has cleared a. A plan with slack
    # clears it early and does nothing in the four steps before the penalty would have come.
    program = parse(
        DECLS + "schema tick: b@(-1,0) -> b\nschema untick: b -> not b\n"
        "schema clear: a & right -> not a\nschema hit: a & b -> reward pain\n"
    )
    state = np.zeros((3, 1, 6), dtype=bool)
    state[1, 0, 0] = True  # b
    state[0, 0, 5] = state[2, 0, 5] = True  # a and the wall at the far end
    network = compile_program(program)
    result = Planner(network, horizon=8).decide(state)
    assert result.penalties == ()
    assert "right" in result.actions[:2] and set(result.actions[2:6]) == {"noop"}
    _, _, neg = rollout(network, state, result.actions)
    assert neg == []


PASS_THROUGH = """attribute a, b, m, spot, wall
action noop, left, right
reward pain = -1
outside wall
schema ticks: b@(-1,0) -> b
schema unticks: b -> not b
schema moves: m@(-1,0) -> m
schema unmoves: m -> not m
schema clear: a & right -> not a
schema restore: spot & left -> a
schema marks: b & a -> m
schema falls: m & wall@(1,0) -> reward pain
"""


def test_a_penalty_decided_long_before_it_comes_is_avoided_at_once():
    """b rides right and passes a's spot at step 10; if a is there then, a mark rides on and
    falls off the far end at step 25, a penalty. `right` clears a, `left` restores it, so
    what happens at step 10 decides, long before the penalty (a ball meeting a raised
    paddle). With the solver's phases primed towards moving right at every step, the plan
    clears a at once and idles from then on, where idling only the 8 steps before the
    penalty let it move right up to the decisive moment and beyond."""
    network = compile_program(parse(PASS_THROUGH), ["a", "b", "m", "spot", "wall"])
    state = np.zeros((5, 1, 24), dtype=bool)
    state[1, 0, 0] = True  # b
    state[0, 0, 10] = state[3, 0, 10] = True  # a on its spot
    with Planner(network, horizon=30).problem(state) as problem:
        problem._reach(30)
        right = network.actions.index("right")
        problem.sat.solve(problem._solver_ids([s.actions[right] for s in problem.unrolled.steps]))
        result = problem.decide()
    assert result.penalties == () and result.considered == 25
    assert result.actions[0] == "right" and set(result.actions[1:25]) == {"noop"}
    _, _, neg = rollout(network, state, result.actions)
    assert neg == []


def test_a_penalty_that_standing_still_avoids_is_avoided_by_standing_still():
    """A token rides a conveyor; stepping left as it reaches the end (step 8) drops it, a
    penalty, and anything else is harmless. With the solver's phases primed towards moving
    right at every step (as a big game's first model wanders), the plan still idles up to the
    penalty: a move the model sees no use for is only a risk it may not see (a paddle moved
    onto a ball lets it through)."""
    program = (
        "attribute a, wall\naction noop, left, right\nreward pain = -1\noutside wall\n"
        "schema carried: a@(-1,0) -> a\nschema leaves: a -> not a\n"
        "schema drops: a & wall@(1,0) & left -> reward pain\n"
    )
    network = compile_program(parse(program), ["a", "wall"])
    state = np.zeros((2, 1, 8), dtype=bool)
    state[0, 0, 0] = True
    with Planner(network, horizon=10).problem(state) as problem:
        problem._reach(10)
        right = network.actions.index("right")
        problem.sat.solve(problem._solver_ids([s.actions[right] for s in problem.unrolled.steps]))
        result = problem.avoid_earliest_penalties()
    assert result.penalties == () and result.actions[:8] == ("noop",) * 8
