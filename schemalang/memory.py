"""Giving freed memory back to the system between the phases of a long job."""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import cache


@cache
def _malloc_trim():
    """glibc's ``malloc_trim``, or None where the C library has none (macOS, musl)."""
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):
        return None


def release_freed_memory() -> None:
    """Return the heap's free pages to the system. numpy's arrays below glibc's mmap threshold
    live on the heap, and a phase that made and dropped many of them leaves the process
    holding them: after a 100k-frame merge, 190 MB that every forked learning worker would
    count again."""
    trim = _malloc_trim()
    if trim is not None:
        trim(0)
