"""Training by planning (the paper's protocol): gather data with the schemas learned so far.

Round 0 has no model yet, so it plays a model-free policy (``explore``); every later round lets the
planning agent play, ε-greedy, with the model of the round before, adds those transitions to the
same rows, and learns again from everything. A checkpoint folder ``MODEL.train/`` holds the rows
and the round reached, so ``resume`` continues after the last finished round (a round cut short
is played again, identically: every choice flows from the seed).
"""

from __future__ import annotations

import json
import pickle
import shutil
import statistics
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

import schemalang
from schemalang.agent.agent import PlanningAgent
from schemalang.agent.collect import add_transitions, new_row_store, transitions, vocabulary_of
from schemalang.agent.models import model_program
from schemalang.agent.training import LearnJob, run_learn
from schemalang.errors import InputError
from schemalang.fileio import atomic_write_bytes, atomic_write_text
from schemalang.solver.rows import RowStore

STATE_FORMAT = 2  # of the pickled checkpoint: 2 since rows are kept as a WindowMatrix's parts


@dataclass(frozen=True)
class TrainJob:
    env: str
    frames: int
    seed: int
    rounds: int = 2  # rounds of planning after the model-free round 0
    agent_share: float = 0.3  # of the frames, played by the agent
    epsilon: float = 0.1
    horizon: int = 40
    bootstrap: str = "explore"
    deterministic: bool = True

    def round_frames(self) -> list[int]:
        agent = int(self.frames * self.agent_share) if self.rounds else 0
        per_round = [agent // self.rounds] * self.rounds if self.rounds else []
        return [self.frames - sum(per_round), *per_round]


def run_train(
    job: TrainJob,
    output: Path,
    resume: bool = False,
    workers: int = 0,
    log: Callable[[str], None] = lambda message: None,
) -> dict:
    """Train into ``output``; returns per-round frames, schemas and the agent's scores."""
    ckpt = output.with_name(output.name + ".train")
    state_path, job_path = ckpt / "state.pkl", ckpt / "job.json"
    if resume and ckpt.exists():
        if not job_path.exists() or json.loads(job_path.read_text()) != asdict(job):
            raise InputError(f"{ckpt}: checkpoint of a different job; remove it or drop --resume")
    elif ckpt.exists():
        shutil.rmtree(ckpt)
    ckpt.mkdir(parents=True, exist_ok=True)
    atomic_write_text(job_path, json.dumps(asdict(job), indent=1))
    vocabulary = vocabulary_of(job.env)
    if state_path.exists():
        state = pickle.loads(state_path.read_bytes())
        if state.get("format") != STATE_FORMAT:
            raise InputError(
                f"{ckpt}: checkpoint written by another version of schemalang; "
                "remove it or drop --resume"
            )
    else:
        store = new_row_store(vocabulary)
        state = {"format": STATE_FORMAT, "round": 0, "store": store, "history": []}
    plan = job.round_frames()
    done_frames = sum(plan[: state["round"]])
    for r in range(state["round"], len(plan)):
        model = ckpt / f"round{r}.schema"
        scores = _collect_round(job, r, plan[r], state["store"], ckpt / f"round{r - 1}.schema")
        done_frames += plan[r]
        learn_job = LearnJob(job.env, done_frames, job.seed, f"train-round{r}", job.deterministic)
        comment = (
            f"Trained by schemalang on {done_frames} frames of {job.env} (seed {job.seed}): "
            f"{plan[0]} of the {job.bootstrap} policy, then {r} round(s) of planning, "
            f"epsilon {job.epsilon}, horizon {job.horizon}."
        )
        report = run_learn(
            learn_job, model, workers=workers, dataset=state["store"].dataset(), comment=comment
        )
        recent = statistics.fmean(scores) if scores else None
        state["history"].append(
            {"round": r, "frames": done_frames, "schemas": report["schemas"], "score": recent}
        )
        state["round"] = r + 1
        atomic_write_bytes(state_path, pickle.dumps(state))
        shown = "-" if recent is None else f"{recent:+.2f}"
        log(
            f"round {r}: {done_frames}/{job.frames} frames, {report['schemas']} schemas, "
            f"recent score {shown}"
        )
    final = ckpt / f"round{len(plan) - 1}.schema"
    atomic_write_text(output, final.read_text())
    history = state["history"]
    shutil.rmtree(ckpt, ignore_errors=True)
    return {"output": str(output), "rounds": history}


def _collect_round(job: TrainJob, r: int, frames: int, store: RowStore, model: Path) -> list:
    """Play round ``r`` into ``store``; returns the agent's episode scores (none in round 0)."""
    seed = job.seed * 1009 + r
    if r == 0:
        add_transitions(store, transitions(job.env, frames, seed, job.bootstrap, job.deterministic))
        return []
    vocabulary = vocabulary_of(job.env)
    network = schemalang.compile_program(model_program(model), vocabulary)
    agent = PlanningAgent(network, horizon=job.horizon, epsilon=job.epsilon, seed=seed)
    scores, current = [], [0.0]

    def chooser(entity_state: np.ndarray) -> int:
        return agent.act(entity_state)

    def episode_over() -> None:
        scores.append(current[0])
        current[0] = 0.0
        agent.reset()

    stream = transitions(job.env, frames, seed, deterministic=job.deterministic, chooser=chooser)

    def counted():
        for item in stream:
            if item is not None:
                current[0] += item.reward
            yield item

    add_transitions(store, counted(), on_episode=episode_over)
    return scores or [current[0]]
