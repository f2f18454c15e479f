"""Exceptions shared by every layer, and the exit codes the CLI maps them to (DESIGN §8)."""

from __future__ import annotations

from dataclasses import dataclass

EXIT_OK = 0
EXIT_UNREACHABLE = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_TIMEOUT = 4


class SchemalangError(Exception):
    """An error that is the user's to fix; the CLI prints it without a traceback."""

    exit_code = EXIT_INPUT


class UsageError(SchemalangError):
    """A command was called with arguments that cannot work together."""

    exit_code = EXIT_USAGE


class InputError(SchemalangError):
    """An input file or value is unreadable or invalid."""

    exit_code = EXIT_INPUT


@dataclass(frozen=True)
class SourcePosition:
    """A 1-based line and column in a named source text."""

    line: int
    column: int


@dataclass(frozen=True)
class Diagnostic:
    """One problem in a source file: ``path:line:col: message``, then the line and a caret."""

    path: str
    line: int
    column: int
    message: str
    source_line: str = ""

    def format(self) -> str:
        head = f"{self.path}:{self.line}:{self.column}: {self.message}"
        if not self.source_line:
            return head
        caret = " " * (max(self.column, 1) - 1) + "^"
        return f"{head}\n    {self.source_line}\n    {caret}"

    def to_json(self) -> dict:
        return {
            "path": self.path,
            "line": self.line,
            "column": self.column,
            "message": self.message,
        }


class SourceError(InputError):
    """One or more diagnostics about a source file (schema file, scene file)."""

    def __init__(self, diagnostics: list[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(d.format() for d in self.diagnostics))


def source_lines(text: str) -> list[str]:
    """The lines of a source as parsers number them: split at newlines only.

    (``str.splitlines`` also splits at form feeds and other separators, which would shift the
    line numbers of every diagnostic after one.)
    """
    return [line.removesuffix("\r") for line in text.split("\n")]


def diagnostic_at(text: str, path: str, line: int, column: int, message: str) -> Diagnostic:
    """Build a diagnostic, taking the offending source line from ``text``."""
    lines = source_lines(text)
    source_line = lines[line - 1] if 1 <= line <= len(lines) else ""
    return Diagnostic(path, line, column, message, source_line)


class SchemaSyntaxError(SourceError):
    """A schema file does not follow the grammar."""


class SchemaSemanticError(SourceError):
    """A schema file parses but means nothing (unknown names, duplicates, ...)."""
