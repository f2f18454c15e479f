"""The schema language's grammar, shipped as package data (``schema.lark``)."""

from importlib.resources import files


def grammar_text() -> str:
    """The text of ``schema.lark``, read from wherever the package is installed."""
    return files(__name__).joinpath("schema.lark").read_text(encoding="utf-8")
