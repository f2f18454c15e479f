"""``learn`` end to end: collect rows, learn every target (in parallel), checkpoint, write.

A checkpoint folder ``MODEL.ckpt`` beside the output holds the rows and every finished target;
``resume=True`` continues from it (a killed run redoes neither), and it is removed once the model
file has been written (atomically).
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

from schemalang import nodes as N
from schemalang.agent.collect import (
    ACTIONS,
    DEFAULT_WINDOW,
    DERIVED,
    OUTSIDE,
    REWARDS,
    StreamCache,
    collect_rows,
    vocabulary_of,
)
from schemalang.agent.dataset_file import load_dataset, save_dataset
from schemalang.agent.models import remember_model
from schemalang.errors import InputError
from schemalang.fileio import atomic_write_text
from schemalang.memory import release_freed_memory
from schemalang.parser import parse
from schemalang.printer import dumps, schema_lines
from schemalang.solver.learn import LearnConfig, Learner, program_header
from schemalang.solver.rows import Dataset, Window
from schemalang.workers import fork_pool


@dataclass(frozen=True)
class LearnJob:
    env: str
    frames: int
    seed: int
    policy: str = "track"
    deterministic: bool = False
    radius: int = 4
    arm_x: int = 24
    arm_y: int = 0
    radius_y: int | None = None
    wide_x: int = DEFAULT_WINDOW.wide_x
    wide_y: int = DEFAULT_WINDOW.wide_y
    budget: int = 2000
    min_support: float = 3.0
    mirror: bool = False  # learn from each frame's left-right mirror image too
    upside_down: bool = False  # and from the upside-down image of each step near the top wall


def learned_by(job: LearnJob) -> str:
    """How the job learns its model, as the model file's first comment starts."""
    mode = "deterministic" if job.deterministic else "stochastic"
    return (
        f"Learned by schemalang from {job.frames} frames of {job.env} ({mode}, {job.policy} "
        f"policy, seed {job.seed}{', and their mirror images' if job.mirror else ''}"
        f"{', and upside down near the top wall' if job.upside_down else ''})"
    )


def checkpoint_dir(output: Path) -> Path:
    return output.with_name(output.name + ".ckpt")


def _cached_or_collected(
    job: LearnJob,
    rows_path: Path,
    log,
    workers: int,
    saver: ThreadPoolExecutor,
    streams: StreamCache | None = None,
) -> tuple[Dataset, Future | None]:
    """The job's rows: from the checkpoint if a killed run left them, else collected now (the
    streams ``streams`` keeps read from there) and written to it by ``saver``, in the
    background (the future of that write)."""
    if rows_path.exists():
        return load_dataset(rows_path), None

    def collected(done: int) -> None:
        if log:
            log("collect", done, job.frames * (2 if job.mirror else 1))  # mirror images count

    window = Window(job.radius, job.arm_x, job.arm_y, job.radius_y, job.wide_x, job.wide_y)
    dataset = collect_rows(
        job.env,
        job.frames,
        job.seed,
        job.policy,
        job.deterministic,
        window,
        progress=collected,
        workers=workers,
        mirror=job.mirror,
        upside_down=job.upside_down,
        cache=streams,
    )
    return dataset, saver.submit(save_dataset, dataset, rows_path)


_LEARNER: Learner | None = None  # inherited by forked workers


def _learn_unit(unit: tuple[str, object]) -> tuple[list[N.Schema], list[dict]]:
    kind, what = unit
    results = (
        _LEARNER.learn_attribute(what) if kind == "attribute" else [_LEARNER.learn_reward(what)]
    )
    release_freed_memory()  # a worker's peak is its index plus one target's leftovers
    return [s for r in results for s in r.schemas], [r.summary() for r in results]


def run_learn(
    job: LearnJob,
    output: Path,
    resume: bool = False,
    workers: int = 0,
    log: Callable[[str, int, int | None], None] | None = None,
    dataset: Dataset | None = None,
    comment: str | None = None,
    streams: StreamCache | None = None,
) -> dict:
    """Learn a model for ``job`` into ``output`` with ``workers`` processes (0: one per core);
    returns a report (rows, targets, schemas). The result does not depend on ``workers``.

    ``dataset`` gives rows collected elsewhere (training by planning) instead of collecting
    them for ``job``; ``comment`` replaces the file's header line; ``streams`` keeps the
    rows of streams for other jobs that play them (see :class:`StreamCache`)."""
    global _LEARNER
    ckpt = checkpoint_dir(output)
    meta_path, rows_path, done_path = ckpt / "job.json", ckpt / "rows.npz", ckpt / "targets.json"
    if resume and ckpt.exists():
        if not meta_path.exists() or json.loads(meta_path.read_text()) != asdict(job):
            raise InputError(
                f"{ckpt}: checkpoint belongs to a different job; remove it or drop --resume"
            )
    elif ckpt.exists():
        shutil.rmtree(ckpt)
    ckpt.mkdir(parents=True, exist_ok=True)
    atomic_write_text(meta_path, json.dumps(asdict(job), indent=1))
    vocabulary = vocabulary_of(job.env)
    # the rows' checkpoint is compressed in a thread while the learner sets up (zlib lets go of
    # the interpreter lock), and finished before the workers fork: a fork copies no thread
    saver, saving = ThreadPoolExecutor(1), None
    if dataset is None:
        dataset, saving = _cached_or_collected(job, rows_path, log, workers, saver, streams)
    finished: dict[str, dict] = json.loads(done_path.read_text()) if done_path.exists() else {}
    config = LearnConfig(budget=job.budget, min_support=job.min_support)
    derived = [d.attribute.key for d in DERIVED]
    learner = Learner(dataset, vocabulary, ACTIONS, config, derived=derived)
    units = [("attribute", a) for a in learner.changing_attributes()]
    units += [("reward", name) for name in REWARDS]
    names = [vocabulary[w] if k == "attribute" else f"reward {w}" for k, w in units]
    # the rewards first: learned last, the positive reward (~7 s) left one worker idle; the
    # model lists the targets in ``units`` order whatever the order they are learned in
    order = sorted(range(len(units)), key=lambda i: units[i][0] != "reward")
    todo = [units[i] for i in order if names[i] not in finished]
    todo_names = [names[i] for i in order if names[i] not in finished]
    _LEARNER = learner
    if saving is not None:
        saving.result()  # raises what the write raised
    saver.shutdown()
    release_freed_memory()  # before the workers fork: each would count what the heap holds
    workers = workers or os.cpu_count() or 1
    done_count = len(units) - len(todo)
    if log:
        log("learn", done_count, len(units))

    learned: dict[str, list[N.Schema]] = {}  # this run's targets (the checkpoint has text)

    def record(name: str, schemas: list[N.Schema], summaries: list[dict]) -> None:
        nonlocal done_count
        learned[name] = schemas
        texts = ["\n".join(schema_lines(s)) for s in schemas]
        finished[name] = {"schemas": texts, "reports": summaries}
        atomic_write_text(done_path, json.dumps(finished))
        done_count += 1
        if log:
            log("learn", done_count, len(units))

    if workers > 1 and len(todo) > 1:
        with fork_pool(workers) as pool:
            for name, (learned_schemas, summaries) in zip(
                todo_names, pool.map(_learn_unit, todo), strict=True
            ):
                record(name, learned_schemas, summaries)
    else:
        for name, unit in zip(todo_names, todo, strict=True):
            record(name, *_learn_unit(unit))
    _LEARNER = None
    schemas: list[N.Schema] = []
    for name in names:
        if name in learned:
            schemas += learned[name]
        else:  # finished by the run a resume continues: parsing 17k schemas takes 3 s
            text = "\n".join(finished[name]["schemas"])
            schemas += parse(text, check=False).schemas if text else []
    header = program_header(vocabulary, ACTIONS, REWARDS, OUTSIDE, dataset.window.reach, DERIVED)
    default_comment = f" {learned_by(job)}; window {dataset.window.describe()}."
    program = N.Program(
        header + tuple(schemas), header=(f" {comment}" if comment else default_comment,)
    )
    atomic_write_text(output, dumps(program))
    remember_model(output, program)  # the games that follow need not parse it
    shutil.rmtree(ckpt, ignore_errors=True)
    reports = [r for name in names for r in finished[name]["reports"]]
    return {
        "output": str(output),
        "frames": dataset.transitions + dataset.excluded_steps,
        "rows": dataset.n_rows,
        "row_occurrences": dataset.occurrences,
        "excluded_unpredictable_steps": dataset.excluded_steps,
        "cell_types": len(dataset.type_attrs),
        "targets": len(reports),
        "schemas": len(schemas),
        "contradictory_rows": {
            r["target"]: r["contradictory_rows"] for r in reports if r["contradictory_rows"]
        },
        "unexplained": {r["target"]: r["unexplained"] for r in reports if r["unexplained"]},
    }
