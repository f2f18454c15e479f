"""The hand-written example schemas agree with the engine wherever they make a prediction."""

from pathlib import Path

import numpy as np
import pytest
from schemalang.envs import make
from schemalang.envs.policies import track_policy

import schemalang
from schemalang.network import ACTIVATE, DEACTIVATE, REWARD

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "breakout_flight.schema"


@pytest.mark.parametrize("short", ["mini", "standard", "middle-wall", "offset-paddle"])
def test_flight_rules_predict_the_engine(short):
    program = schemalang.load(EXAMPLE)
    env = make(short, entities=True, deterministic=True, max_episode_steps=None)
    network = schemalang.compile_program(program, env.unwrapped.vocabulary.names)
    _, info = env.reset(seed=11)
    rng = np.random.default_rng(3)
    fired_ball = covered_flights = flights = rewards_fired = 0
    ball = network.attributes.index("ball")
    sped_up = False
    for _ in range(1500):
        state = info["entities"]
        motions_before = env.unwrapped.tracker.motions
        action = track_policy(env.unwrapped.engine, rng)
        firing = network.fire(state, action)
        radius = info["radius"]
        _, reward, terminated, _, info = env.step(action)
        if info["respawned"]:
            _, info = env.reset(seed=int(rng.integers(1 << 30)))
            continue
        if sped_up:
            # The step after a speed-up re-reads the velocity index in the new table (the
            # original's quirk): no entity state can predict that move, so it is left out.
            sped_up = info["radius"] != radius
            continue
        sped_up = info["radius"] != radius
        if (network.head_kind[firing.schema] == REWARD).any():  # a predicted reward is real
            assert reward > 0
            rewards_fired += 1
        after = info["entities"]
        kinds = network.head_kind[firing.schema]
        heads = network.head_index[firing.schema]
        # precision: every activation / deactivation that fired is what the engine did
        act = kinds == ACTIVATE
        assert after[heads[act], firing.row[act], firing.col[act]].all()
        de = kinds == DEACTIVATE
        assert not after[heads[de], firing.row[de], firing.col[de]].any()
        fired_ball += int((act & (heads == ball)).sum())
        # recall on free flight: a speed-1 ball that kept its velocity into an empty cell is
        # predicted where it lands
        engine = env.unwrapped.engine
        motions = env.unwrapped.tracker.motions
        for b, m, before in zip(engine.balls, motions, motions_before, strict=True):
            if m is not None and m == before and max(abs(m[0]), abs(m[1])) == 1:
                row, col = engine.height - 1 - b.y, b.x
                was_empty = state[network.attributes.index("empty"), row, col]
                if was_empty:
                    flights += 1
                    predicted, _ = network.predict(state, action)
                    covered_flights += bool(predicted[ball, row, col])
        if terminated:
            _, info = env.reset(seed=int(rng.integers(1 << 30)))
    assert fired_ball > 100
    assert flights > 100 and covered_flights == flights
    assert rewards_fired > 0
