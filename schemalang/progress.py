"""A minimal progress line on stderr: redrawn in place on a terminal, a line per step elsewhere."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(
        self, label: str, total: int | None = None, enabled: bool = True, every_seconds: float = 5.0
    ):
        self.label, self.total, self.enabled = label, total, enabled
        self.tty = sys.stderr.isatty()
        self.every = every_seconds
        self.start = self._last = time.monotonic()

    def update(self, done: int, note: str = "") -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if (
            not self.tty
            and now - self._last < self.every
            and (self.total is None or done < self.total)
        ):
            return
        self._last = now
        total = f"/{self.total}" if self.total else ""
        text = f"{self.label}: {done}{total} {note} [{now - self.start:.0f}s]"
        if self.tty:
            sys.stderr.write("\r\033[K" + text)
        else:
            sys.stderr.write(text + "\n")
        sys.stderr.flush()

    def close(self, note: str = "") -> None:
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        end = f"{self.label}: done {note} [{elapsed:.0f}s]"
        sys.stderr.write(("\r\033[K" if self.tty else "") + end + "\n")
        sys.stderr.flush()
