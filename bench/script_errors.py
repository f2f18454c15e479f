"""How the bench scripts report a user's mistake: as the CLI does, a message and exit status 3."""

from __future__ import annotations

import os
import sys
from typing import NoReturn

from schemalang.errors import EXIT_INPUT


def fail(message: str) -> NoReturn:
    """The message on stderr, named by the running script, and exit status 3."""
    script = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    print(f"{script}: {message}", file=sys.stderr)
    raise SystemExit(EXIT_INPUT)
