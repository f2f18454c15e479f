"""Model files as parsed programs, kept per process while the file is unchanged.

The protocol plays some 100 games with 12 models in forked workers, and parsing a learned model
(1-1.6 MB) takes about 2 s where compiling it takes 0.13: each process parses a model once, and
a model the process has just learned is not parsed at all, its program handed over by the
learner (the workers fork after it and inherit it)."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import schemalang
from schemalang import nodes as N

KEPT = 16  # programs kept (~26 MB each)
_programs: OrderedDict[tuple[Path, int, int], N.Program] = OrderedDict()


def _key(path: Path) -> tuple[Path, int, int]:
    stat = path.stat()
    return path.resolve(), stat.st_mtime_ns, stat.st_size


def _keep(key: tuple[Path, int, int], program: N.Program) -> None:
    _programs[key] = program
    _programs.move_to_end(key)
    while len(_programs) > KEPT:
        _programs.popitem(last=False)


def model_program(path: Path) -> N.Program:
    """The program in the model file ``path``, parsed once while the file is unchanged."""
    key = _key(path)
    program = _programs.get(key)
    if program is None:
        program = schemalang.load(path)
    _keep(key, program)
    return program


def remember_model(path: Path, program: N.Program) -> None:
    """``program`` was just written to ``path``: later reads of the file take it unparsed."""
    _keep(_key(path), program)


def forget_models() -> None:
    """Drop every kept program (the next read of each file parses it)."""
    _programs.clear()
