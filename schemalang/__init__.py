"""schemalang: Schema Networks as a language, a learner and a SAT planner.

program = schemalang.load("model.schema")      # parse + check, positioned errors
text = schemalang.dumps(program)               # canonical text
network = schemalang.compile_program(program, vocabulary)
next_state, rewards = network.predict(state, "left")
"""

from __future__ import annotations

from pathlib import Path

from schemalang._version import __version__
from schemalang.check import check_program
from schemalang.network import Network, compile_program
from schemalang.nodes import Literal, Program, Schema
from schemalang.parser import parse
from schemalang.printer import dumps


def load(path: str | Path, check: bool = True) -> Program:
    """Read and parse a schema file (checked unless ``check=False``)."""
    path = Path(path)
    return parse(path.read_text(encoding="utf-8"), str(path), check=check)


def dump(program: Program, path: str | Path) -> None:
    """Write ``program``'s canonical text to ``path`` atomically."""
    from schemalang.fileio import atomic_write_text

    atomic_write_text(path, dumps(program))


__all__ = [
    "Literal",
    "Network",
    "Program",
    "Schema",
    "__version__",
    "check_program",
    "compile_program",
    "dump",
    "dumps",
    "load",
    "parse",
]
