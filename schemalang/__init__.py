"""schemalang: Schema Networks as a language, a learner and a SAT planner."""

from schemalang._version import __version__

__all__ = ["__version__"]
