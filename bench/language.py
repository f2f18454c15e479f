"""Language speed: parse + check a 10,000-schema file, and predict with 2,000 schemas.

    python bench/language.py [--schemas 10000] [--predict-schemas 2000] [--repeat 50]

Targets (issue: the schema language): parse + check <= 2 s; predict on a Standard-size state
(157 attributes x 117 x 94) with 2,000 schemas <= 5 ms.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from schemalang.envs import make
from schemalang.envs.policies import track_policy

import schemalang
from schemalang import nodes as N


def breakout_program(n_schemas: int, vocabulary: list[str], seed: int = 0) -> N.Program:
    """Random schemas over the Breakout vocabulary, shaped like the learner's output."""
    rng = np.random.default_rng(seed)
    anchors = [n for n in vocabulary if n.startswith(("ball", "moving", "paddle", "brick"))]
    others = [n for n in vocabulary if n != "empty"]
    schemas = []
    for k in range(n_schemas):
        body = [
            N.Literal.of(
                str(rng.choice(anchors)), int(rng.integers(-2, 3)), int(rng.integers(-2, 3))
            )
        ]
        for _ in range(int(rng.integers(1, 6))):
            name = str(rng.choice(others)) if rng.random() < 0.7 else "empty"
            literal = N.Literal.of(name, int(rng.integers(-3, 4)), int(rng.integers(-3, 4)))
            if all((b.key, b.offset) != (literal.key, literal.offset) for b in body):
                body.append(literal)
        action = str(rng.choice(["noop", "left", "right"])) if rng.random() < 0.3 else None
        head_kind = rng.random()
        head = str(rng.choice(others))
        head = head if head_kind < 0.5 else f"not {head}" if head_kind < 0.9 else "reward positive"
        schemas.append(N.Schema.build(f"s{k}", head, body, action, {"support": int(k % 97)}))
    names = sorted({n.split("[")[0] for n in vocabulary})
    decls = []
    for name in names:
        members = [v for v in vocabulary if v.split("[")[0] == name]
        if "[" in members[0]:
            idx = np.array([N.split_key(m)[1] for m in members])
            dims = tuple(
                N.Dimension(int(lo), int(hi)) for lo, hi in zip(idx.min(0), idx.max(0), strict=True)
            )
            decls.append(N.AttributeDecl((N.AttributePattern(name, dims),)))
        else:
            decls.append(N.AttributeDecl((N.AttributePattern(name),)))
    decls += [
        N.ActionDecl(("noop", "left", "right")),
        N.RewardDecl("positive", 1),
        N.RewardDecl("negative", -1),
        N.OutsideDecl((N.AttributeRef("wall"),)),
        N.RadiusDecl(4),
    ]
    return N.Program(tuple(decls) + tuple(schemas))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--schemas", type=int, default=10_000)
    parser.add_argument("--predict-schemas", type=int, default=2_000)
    parser.add_argument("--repeat", type=int, default=50)
    args = parser.parse_args()

    env = make("standard", entities=True)
    vocabulary = list(env.unwrapped.vocabulary.names)
    text = schemalang.dumps(breakout_program(args.schemas, vocabulary))
    schemalang.parse("attribute a\n")  # build the grammar once, as any real session would
    start = time.perf_counter()
    program = schemalang.parse(text, "bench.schema")
    elapsed = time.perf_counter() - start
    print(
        f"parse + check {len(program.schemas)} schemas ({len(text) / 1e6:.1f} MB): "
        f"{elapsed:.2f} s (target <= 2 s)"
    )

    small = program.with_schemas(program.schemas[: args.predict_schemas])
    network = schemalang.compile_program(small, vocabulary)
    _, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    states = []
    for _ in range(args.repeat):
        _, _, terminated, _, info = env.step(track_policy(env.unwrapped.engine, rng))
        states.append((info["entities"], int(rng.integers(3))))
        if terminated:
            _, info = env.reset()
    network.predict(*states[0])
    times = []
    for state, action in states:
        start = time.perf_counter()
        network.predict(state, action)
        times.append(time.perf_counter() - start)
    times_ms = np.array(times) * 1000
    print(
        f"predict, {len(small.schemas)} schemas on {states[0][0].shape}: "
        f"p50 {np.median(times_ms):.2f} ms, max {times_ms.max():.2f} ms (target <= 5 ms)"
    )


if __name__ == "__main__":
    main()
