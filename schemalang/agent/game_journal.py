"""The games a protocol run has finished, one JSON line each, so that a re-run plays only the rest.

A line is ``{"game": {...}, "score": s, "frames": f, "seconds": t}``. The ``game`` object holds
everything the game's outcome depends on (the player, variant and seed, the model file's digest,
the episode length and the agent's settings, the package version), so a game is taken from the
journal only when replaying it would give the same score. Lines are appended and flushed to disk
one game at a time; a line cut short by a crash is skipped, and that game is played again.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterator
from pathlib import Path

Outcome = tuple[float, int, float]  # (score, frames, seconds)


def file_digest(path: Path) -> str:
    """The SHA-256 of a file's bytes: a model is the same model only if this is."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def game_key(game: dict) -> str:
    """The journal's key for a game's description (key order does not matter)."""
    return json.dumps(game, sort_keys=True)


class GameJournal:
    """A JSON-lines file of finished games, read once and appended to game by game."""

    def __init__(self, path: Path):
        self.path = path

    def finished(self) -> dict[str, Outcome]:
        """The outcome of every game the file holds in full, by :func:`game_key`."""
        if not self.path.exists():
            return {}
        return {game_key(game): outcome for game, outcome in self._entries()}

    def _entries(self) -> Iterator[tuple[dict, Outcome]]:
        with self.path.open(encoding="utf-8") as lines:
            for line in lines:
                try:
                    entry = json.loads(line)
                    game = entry["game"]
                    outcome = (float(entry["score"]), int(entry["frames"]), float(entry["seconds"]))
                except (ValueError, KeyError, TypeError):
                    continue  # cut short by a crash, or not ours: the game is played again
                if isinstance(game, dict):
                    yield game, outcome

    def record(self, game: dict, outcome: Outcome) -> None:
        """Append one finished game, on disk before this returns."""
        score, frames, seconds = outcome
        line = json.dumps(
            {"game": game, "score": score, "frames": frames, "seconds": round(seconds, 3)},
            sort_keys=True,
        )
        with self.path.open("a+b") as handle:
            handle.seek(0, os.SEEK_END)
            if handle.tell():  # a line a crash left without its end goes on its own
                handle.seek(-1, os.SEEK_END)
                if handle.read(1) != b"\n":
                    handle.write(b"\n")
            handle.write(line.encode("utf-8") + b"\n")
            handle.flush()
            os.fsync(handle.fileno())
