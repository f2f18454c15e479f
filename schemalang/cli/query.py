"""``schemalang query``: can a reward be reached within T steps from a state, and how?"""

from __future__ import annotations

import argparse
import sys

from schemalang.cli.common import (
    attribute_names,
    check_attributes,
    emit_json,
    load_network,
    nonnegative_int,
    positive_int,
)
from schemalang.errors import EXIT_OK, EXIT_TIMEOUT, EXIT_UNREACHABLE, UsageError

GOALS = {
    "reward": "the soonest positive reward",
    "avoid": "the fewest penalties (no reward required)",
    "plan": "the paper's procedure: soonest reward, then fewest penalties keeping it",
}


def register(subparsers) -> None:
    from schemalang.solver.sat import DEFAULT_SOLVER, solver_names

    parser = subparsers.add_parser(
        "query",
        help="ask the model whether a reward can be reached within T steps, and how",
        description="Unroll the model from a state (a scene file, or --env after --steps frames) "
        "and answer exactly by SAT. Goals: "
        + "; ".join(f"{k}: {v}" for k, v in GOALS.items())
        + ". Exit 0 reachable (for avoid: every penalty avoided), 1 not within the horizon, "
        "4 out of time.",
    )
    parser.add_argument("model", metavar="MODEL.schema")
    parser.add_argument("scene", metavar="SCENE", nargs="?", help="scene file (or use --env)")
    parser.add_argument("--env", metavar="ENV", help="observe this variation instead of a scene")
    parser.add_argument("--seed", type=int, default=0, help="seed of --env's episode (default 0)")
    parser.add_argument(
        "--steps",
        type=nonnegative_int,
        default=1,
        help="frames of the track policy before the query, with --env (default 1: the ball's "
        "motion is unknown on a first frame)",
    )
    parser.add_argument("--horizon", type=positive_int, default=50, help="T (default 50)")
    parser.add_argument("--goal", choices=list(GOALS), default="reward", help="(default reward)")
    parser.add_argument(
        "--solver",
        default=DEFAULT_SOLVER,
        help=f"python-sat solver (default {DEFAULT_SOLVER}; known: {', '.join(solver_names())})",
    )
    parser.add_argument(
        "--vanishing",
        type=attribute_names,
        default=(),
        metavar="ATTRS",
        help="for avoid and plan: also keep the plans where these attributes' last entry "
        "turns false with no reward to the fewest, second to penalties (the agent's: ball; "
        "default none)",
    )
    parser.add_argument("--timeout", type=float, default=None, help="seconds (default: none)")
    parser.add_argument("--dimacs", metavar="FILE", help='write the CNF of "a reward by T"')
    parser.add_argument("--show", action="store_true", help="print the imagined frames")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.set_defaults(func=run)


def _exit_code(result, goal: str) -> int:
    from schemalang.solver.plan import Status

    if result.status is Status.TIMEOUT:
        return EXIT_TIMEOUT
    if goal == "avoid":
        return EXIT_OK if len(result.penalties) == 0 else EXIT_UNREACHABLE
    return EXIT_OK if result.reachable else EXIT_UNREACHABLE


def _summary(result, goal: str, horizon: int) -> str:

    if result.stats.horizon < horizon:
        horizon = result.stats.horizon
        why = "time" if not result.complete else "grounding"
        note = f"\n(the {why} budget cut the horizon from {result.stats.requested_horizon})"
    else:
        note = ""
    return _answer(result, goal, horizon) + note


def _answer(result, goal: str, horizon: int) -> str:
    from schemalang.solver.plan import Status

    if result.status is Status.TIMEOUT:
        return f"timeout (no answer within the budget; horizon {horizon})"
    lines = []
    if goal != "avoid":
        if result.reachable:
            lines.append(f"reachable at t={result.step}")
        else:
            lines.append(f"unreachable within {horizon}")
    if goal != "reward" and (result.actions or result.penalties):
        taken = ", ".join(map(str, result.penalties)) or "none"
        lines.append(f"penalties at t= {taken} (unavoidable: {len(result.unavoidable)})")
    if result.vanishings:
        lines.append("vanishes at t= " + ", ".join(map(str, result.vanishings)))
    if result.actions:
        lines.append("actions: " + " ".join(result.actions))
    if not result.complete:
        lines.append("(time ran out: the best plan found so far, not proven optimal)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import schemalang
    from schemalang.agent.observe import observe_env, observe_scene, render_state
    from schemalang.envs.scene import load_scene
    from schemalang.fileio import atomic_write_text
    from schemalang.solver.plan import Planner

    if (args.scene is None) == (args.env is None):
        raise UsageError("give either a SCENE file or --env ENV")
    if args.timeout is not None and args.timeout < 0:
        raise UsageError("--timeout must be >= 0")
    schemalang.load(args.model)  # a broken model is reported before any state is made
    if args.scene:
        scene = load_scene(args.scene)
        env, state = observe_scene(scene)
    else:
        env, state = observe_env(args.env, args.seed, args.steps)
    network = load_network(args.model, env.unwrapped.name)
    check_attributes("--vanishing", args.vanishing, network.attributes)
    planner = Planner(network, horizon=args.horizon, solver=args.solver, vanishing=args.vanishing)
    with planner.problem(state) as problem:
        if args.dimacs:
            problem.record_clauses()
        if args.goal == "reward":
            result = problem.earliest(args.timeout)
        elif args.goal == "avoid":
            result = problem.fewest_penalties(None, args.timeout)
        else:
            result = problem.decide(args.timeout)
        if args.dimacs:
            atomic_write_text(args.dimacs, problem.dimacs())
    code = _exit_code(result, args.goal)
    shown = result.actions[: result.step] if result.step else result.actions
    if args.json:
        emit_json(
            {
                "model": args.model,
                "state": args.scene or f"{args.env} seed {args.seed} after {args.steps} steps",
                "goal": args.goal,
                "horizon": args.horizon,
                **result.as_dict(),
            }
        )
        return code
    print(_summary(result, args.goal, args.horizon))
    if args.show and shown:
        states, rewards = planner.imagine(state, shown)
        for t, (frame, got) in enumerate(zip(states[1:], rewards, strict=True), start=1):
            names = [n for n, hit in zip(network.rewards, got, strict=True) if hit]
            mark = f"  reward: {', '.join(names)}" if names else ""
            sys.stdout.write(f"t={t} after {shown[t - 1]}{mark}\n")
            sys.stdout.write(render_state(frame, network.attributes))
    return code
