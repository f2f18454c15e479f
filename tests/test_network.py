import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemalang import compile_program, parse
from schemalang import nodes as N
from schemalang.errors import InputError

DECLS = "attribute a, b, wall\naction noop, go\nreward r = +1\nreward pain = -1\n"


def net(schemas: str, outside: str = ""):
    return compile_program(parse(DECLS + outside + schemas))


def grid(**planes):
    """A 3 x 4 state from {attribute: [(row, col), ...]}."""
    state = np.zeros((3, 3, 4), dtype=bool)
    for name, cells in planes.items():
        for r, c in cells:
            state[["a", "b", "wall"].index(name), r, c] = True
    return state


def cells(state, name):
    return sorted(map(tuple, np.argwhere(state[["a", "b", "wall"].index(name)]).tolist()))


def test_no_schema_means_everything_stays():
    state = grid(a=[(0, 0)], b=[(2, 3)])
    next_state, rewards = net("").predict(state, "noop")
    assert np.array_equal(next_state, state) and not rewards.any()


def test_activation_at_an_offset_and_the_self_transition():
    network = net("schema right: a@(-1,0) -> a\n")
    next_state, _ = network.predict(grid(a=[(1, 1)]), "noop")
    assert cells(next_state, "a") == [(1, 1), (1, 2)]  # a stays: nothing deactivates it


def test_dy_points_up():
    network = net("schema up: a@(0,-1) -> b\n")  # b above an a: the a is one row below
    next_state, _ = network.predict(grid(a=[(2, 1)]), "noop")
    assert cells(next_state, "b") == [(1, 1)]


def test_deactivation_breaks_the_self_transition():
    network = net("schema move: a@(-1,0) -> a\nschema leave: a & b@(1,0) -> not a\n")
    next_state, _ = network.predict(grid(a=[(0, 0), (1, 0)], b=[(0, 1)]), "noop")
    # (0,0) had b to its right: it leaves; (1,0) stays; both move one cell right
    assert cells(next_state, "a") == [(0, 1), (1, 0), (1, 1)]


def test_activation_wins_over_deactivation():
    network = net("schema on: b -> a\nschema off: a -> not a\n")
    next_state, _ = network.predict(grid(a=[(0, 0), (0, 1)], b=[(0, 1)]), "noop")
    assert cells(next_state, "a") == [(0, 1)]


def test_several_schemas_are_ored():
    network = net("schema one: a -> b\nschema two: wall -> b\n")
    next_state, _ = network.predict(grid(a=[(0, 0)], wall=[(2, 2)]), "noop")
    assert cells(next_state, "b") == [(0, 0), (2, 2)]


def test_action_literals_select_the_schema():
    network = net("schema pushed: a & go -> b\n")
    state = grid(a=[(1, 1)])
    assert cells(network.predict(state, "go")[0], "b") == [(1, 1)]
    assert cells(network.predict(state, "noop")[0], "b") == []
    assert cells(network.predict(state, 1)[0], "b") == [(1, 1)]


def test_rewards_are_ored_over_cells():
    network = net("schema paid: a & b -> reward r\nschema hurt: wall & go -> reward pain\n")
    _, rewards = network.predict(grid(a=[(0, 0), (2, 3)], b=[(0, 0), (2, 3)]), "noop")
    assert rewards.tolist() == [True, False]
    _, rewards = network.predict(grid(a=[(0, 0)], wall=[(1, 1)]), "go")
    assert rewards.tolist() == [False, True]
    hits = network.explain(grid(a=[(0, 0), (2, 3)], b=[(0, 0), (2, 3)]), "noop", reward="r")
    assert sorted(hits) == [("paid", (0, 0)), ("paid", (2, 3))]


def test_the_screen_border_reads_as_the_outside_value():
    rule = "schema edge: a & wall@(1,0) -> not a\n"
    state = grid(a=[(0, 3), (1, 1)])
    with_walls = net(rule, outside="outside wall\n")
    assert cells(with_walls.predict(state, "noop")[0], "a") == [(1, 1)]
    without = net(rule)
    assert cells(without.predict(state, "noop")[0], "a") == [(0, 3), (1, 1)]
    # a schema made only of outside-true literals fires along the edge
    border = net("schema rim: wall@(0,1) -> b\n", outside="outside wall\n")
    assert cells(border.predict(grid(), "noop")[0], "b") == [(0, 0), (0, 1), (0, 2), (0, 3)]


def test_explain_names_the_schemas_for_a_cell():
    network = net("schema one: a -> b\nschema two: a & go -> b\nschema three: b -> not b\n")
    state = grid(a=[(1, 2)], b=[(0, 0)])
    assert sorted(network.explain(state, "go", attribute="b", cell=(1, 2))) == [
        ("one", (1, 2)),
        ("two", (1, 2)),
    ]
    assert network.explain(state, "go", attribute="b", cell=(0, 0)) == [("three", (0, 0))]


def test_bad_states_and_names_are_input_errors():
    network = net("schema one: a -> b\n")
    with pytest.raises(InputError):
        network.predict(np.zeros((2, 3, 4), dtype=bool), "noop")
    with pytest.raises(InputError):
        network.predict(grid(), "jump")
    with pytest.raises(InputError, match="not in the vocabulary"):
        compile_program(parse(DECLS + "schema one: a -> b\n"), vocabulary=["a", "wall"])


def test_compiles_against_a_larger_vocabulary_in_its_order():
    program = parse(DECLS + "schema one: a -> b\n")
    network = compile_program(program, vocabulary=["x", "b", "a", "wall"])
    state = np.zeros((4, 2, 2), dtype=bool)
    state[2, 1, 1] = True  # a
    next_state, _ = network.predict(state, "noop")
    assert next_state[1, 1, 1]


# ----------------------------------------------- against a brute-force reference evaluator
def reference_predict(program: N.Program, state: np.ndarray, action: str):
    names = program.attributes()
    rewards = list(program.rewards())
    outside = set(program.outside())
    _, height, width = state.shape

    def holds(key, row, col):
        if 0 <= row < height and 0 <= col < width:
            return bool(state[names.index(key), row, col])
        return key in outside

    act = np.zeros_like(state)
    deact = np.zeros_like(state)
    got = [False] * len(rewards)
    for schema in program.schemas:
        for row in range(height):
            for col in range(width):
                ok = True
                for lit in schema.body:
                    if lit.key in program.actions():
                        ok &= lit.key == action
                    else:
                        ok &= holds(lit.key, row - lit.offset[1], col + lit.offset[0])
                if not ok:
                    continue
                head = schema.head
                if isinstance(head, N.RewardHead):
                    got[rewards.index(head.name)] = True
                elif head.activate:
                    act[names.index(head.ref.key), row, col] = True
                else:
                    deact[names.index(head.ref.key), row, col] = True
    return act | (state & ~deact), np.array(got)


KEYS = ["a", "b", "wall"]


@st.composite
def cases(draw):
    lines = []
    for k in range(draw(st.integers(1, 6))):
        body = {
            (draw(st.sampled_from(KEYS)), draw(st.integers(-2, 2)), draw(st.integers(-2, 2)))
            for _ in range(draw(st.integers(1, 3)))
        }
        text = " & ".join(f"{n}@({dx},{dy})" for n, dx, dy in sorted(body))
        if draw(st.booleans()):
            text += " & " + draw(st.sampled_from(["noop", "go"]))
        head = draw(st.sampled_from(["a", "b", "not a", "not b", "reward r", "reward pain"]))
        lines.append(f"schema s{k}: {text} -> {head}")
    outside = draw(st.sampled_from(["", "outside wall\n", "outside a, b\n"]))
    program = parse(DECLS + outside + "\n".join(lines) + "\n")
    h, w = draw(st.integers(1, 5)), draw(st.integers(1, 5))
    state = np.array(draw(st.lists(st.booleans(), min_size=3 * h * w, max_size=3 * h * w)))
    return program, state.reshape(3, h, w), draw(st.sampled_from(["noop", "go"]))


@settings(max_examples=300, deadline=None)
@given(cases())
def test_predict_equals_the_reference_definition(case):
    program, state, action = case
    expected_state, expected_rewards = reference_predict(program, state, action)
    next_state, rewards = compile_program(program).predict(state, action)
    assert np.array_equal(next_state, expected_state)
    assert np.array_equal(rewards, expected_rewards)


# ----------------------------------------------- which rewards may ever come
def test_a_reward_is_possible_only_through_what_may_become_true():
    state = grid(a=[(1, 1)])
    assert net("schema paid: b -> reward r\n").possible_rewards(state).tolist() == [False, False]
    # a chain a -> b -> reward, whatever action the first link needs
    chain = net("schema make: a & go -> b\nschema paid: b@(1,0) -> reward r\n")
    assert chain.possible_rewards(state).tolist() == [True, False]
    assert chain.possible_rewards(grid()).tolist() == [False, False]  # nothing to start from
    # beyond the screen an outside attribute reads true: a schema on it may fire at the edge
    hurt = "schema hurt: wall@(0,3) -> reward pain\n"
    assert net(hurt, outside="outside wall\n").possible_rewards(grid()).tolist() == [False, True]
    assert net(hurt).possible_rewards(grid()).tolist() == [False, False]


def test_derived_attributes_may_be_true_as_their_members_are():
    decls = DECLS + "attribute thing, nothing\npresence thing: a\nabsence nothing: a, b\n"
    program = parse(decls + "schema p: thing -> reward r\nschema q: nothing -> reward pain\n")
    network = compile_program(program)
    state = np.zeros((5, 2, 2), dtype=bool)
    assert network.possible_rewards(state).tolist() == [False, True]  # any entry may be empty
    state[0, 1, 1] = True  # an a: its presence
    assert network.possible_rewards(state).tolist() == [True, True]


@st.composite
def chains(draw):
    """Short programs whose activations feed one another, on states where some attributes
    are nowhere true: the case the analysis is for."""
    lines = []
    for k in range(draw(st.integers(2, 5))):
        body = {(draw(st.sampled_from(KEYS)), draw(st.integers(-1, 1))) for _ in range(2)}
        text = " & ".join(f"{n}@({dx},0)" for n, dx in sorted(body))
        head = draw(st.sampled_from(["a", "b", "not a", "reward r", "reward pain"]))
        lines.append(f"schema s{k}: {text} -> {head}")
    program = parse(DECLS + draw(st.sampled_from(["", "outside wall\n"])) + "\n".join(lines))
    width = draw(st.integers(1, 5))
    state = np.array(draw(st.lists(st.booleans(), min_size=3 * width, max_size=3 * width)))
    state = state.reshape(3, 1, width)
    state[sorted(draw(st.sets(st.integers(0, 2))))] = False
    return program, state


@settings(max_examples=300, deadline=None)
@given(chains(), st.lists(st.sampled_from(["noop", "go"]), min_size=6, max_size=6))
def test_a_reward_said_impossible_never_comes(case, actions):
    program, state = case
    network = compile_program(program)
    possible = network.possible_rewards(state)
    for action in actions:
        state, rewards = network.predict(state, action)
        assert not (rewards & ~possible).any()
